// One thread of the Mapper worker's threaded build (src/worker/pool.rs):
// it gets the build's glue script, the compiled module, the shared memory,
// its job and the name of the page's channel for this worker's threads
// from the worker that starts it, instantiates the module over that
// memory, says so, and runs the job (one of rayon's pool threads) until
// the worker ends.
self.onmessage = async (e) => {
  const [glue, module, memory, job, channel] = e.data;
  let started = false;
  try {
    importScripts(glue);
    await wasm_bindgen({ module_or_path: module, memory });
    self.postMessage('ready');
    started = true;
    wasm_bindgen.mapit_thread_run(job);
  } catch (err) {
    const why = `${self.name}: ${err && err.message ? err.message : err}`;
    // Before "ready" the worker waits to hear it; after, the worker's own
    // thread may be blocked on this one's work and hear nothing: the page
    // is told, and ends the worker.
    if (started) new BroadcastChannel(channel).postMessage(why);
    else self.postMessage(why);
  }
};
