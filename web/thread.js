// One thread of the Mapper worker's threaded build (src/worker/pool.rs):
// it gets the build's glue script, the compiled module and the shared
// memory from the worker that starts it, instantiates the module over that
// memory, says so, and runs the job it was given (one of rayon's pool
// threads) until the worker ends.
self.onmessage = async (e) => {
  const [glue, module, memory, job] = e.data;
  importScripts(glue);
  const wasm = await wasm_bindgen({ module_or_path: module, memory });
  self.postMessage('ready');
  wasm_bindgen.mapit_thread_run(job);
};
