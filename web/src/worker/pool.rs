//! Threads for the CPU backend in the browser (the `threads` feature: the
//! worker's two threaded builds, with shared memory). A wasm module has no threads
//! of its own: each thread is a Web Worker that instantiates the same
//! module over the same `WebAssembly.Memory` (wasm-bindgen's threads
//! support gives each its stack and thread-locals), then runs one of
//! rayon's pool threads until the worker ends. The model's data-parallel
//! loops (`mapit_mapper`'s `parallel` feature) then run on rayon as they do
//! natively.
//!
//! The worker's own thread is the pool's first (rayon's
//! `use_current_thread`): the model's loops are called from it and it
//! computes its share, so `n` threads are `n - 1` more workers, the same
//! number of computing threads as native mapit's `n`. The others are
//! started and heard "ready" before the pool is built: a new worker loads
//! its script through its creator's event loop, so the creator must not
//! block (rayon waits on an atomic) before all of them run. Where they
//! fail to start, the pool is the worker's thread alone. The thread script
//! is `web/thread.js`; the page picks this build only where it is
//! cross-origin isolated (shared memory needs it).
//!
//! A thread that traps later (a panic, memory that cannot grow) leaves the
//! work rayon gave it undone, and the worker's thread waiting for it,
//! blocked: the worker can hear nothing any more. So a thread tells the
//! page itself, on the `BroadcastChannel` named after the worker (the page
//! names each worker it starts), and the page ends the worker.

use std::sync::{mpsc, Mutex};

use js_sys::Array;
use wasm_bindgen::prelude::*;
use wasm_bindgen::JsCast;

/// The script each thread runs (beside the worker's own, `web/thread.js`).
const THREAD_URL: &str = "./mapit-thread.js";
/// The wasm-bindgen glue of this build, which the threads load too
/// (scripts/threaded-worker.sh names the two threaded builds).
const GLUE_URL: &str = if cfg!(feature = "relaxed-simd") {
    "./mapit-worker-threads-relaxed.js"
} else {
    "./mapit-worker-threads.js"
};
/// At most this many threads, whatever the browser reports: past the
/// machine's real cores more threads only add memory (a stack each).
pub(super) const MAX_THREADS: usize = 8;

/// A pool thread's work: rayon's loop, handed over from the creator.
type Job = Box<dyn FnOnce() + Send>;

/// Runs a thread's job (called by `web/thread.js` once the module is
/// instantiated in the thread's worker). `job` is the `Box` pointer
/// [`start`] posted; it is taken exactly once.
#[wasm_bindgen]
pub fn mapit_thread_run(job: u32) {
    // SAFETY: `start` leaked this Box for this one call.
    let job = unsafe { Box::from_raw(job as *mut Job) };
    job();
}

/// The threads the browser reports (its callers cap them at
/// [`MAX_THREADS`]).
pub(super) fn available() -> usize {
    js_sys::global()
        .unchecked_into::<web_sys::WorkerGlobalScope>()
        .navigator()
        .hardware_concurrency() as usize
}

/// Makes rayon's global pool of `n` threads, the calling one included.
/// Returns its size, and why it is 1 where `n - 1` threads failed to start.
pub(super) async fn start(n: usize) -> (usize, Option<String>) {
    // Before the threads start: each takes its builder from here.
    let (send, receive) = mpsc::channel::<rayon::ThreadBuilder>();
    *BUILDERS.lock().unwrap_or_else(|e| e.into_inner()) = Some(receive);
    // Threads that started before one failed get no builder: they end
    // when `send` is dropped.
    let (n, why) = match spawn(n).await {
        Ok(()) => (n, None),
        Err(e) => (1, Some(e)),
    };
    let built = rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .use_current_thread()
        .spawn_handler(move |thread| {
            send.send(thread)
                .map_err(|_| std::io::Error::other("the pool's threads are gone"))
        })
        .build_global();
    match built {
        Ok(()) => (n, why),
        // Built already (a second load in this worker): it stays.
        Err(e) => (
            rayon::current_num_threads(),
            Some(format!("thread pool: {e}")),
        ),
    }
}

/// Where the pool's threads (all but the first) wait for rayon's builder.
static BUILDERS: Mutex<Option<mpsc::Receiver<rayon::ThreadBuilder>>> = Mutex::new(None);

/// Starts `n - 1` workers, each waiting in [`BUILDERS`] for its thread.
async fn spawn(n: usize) -> Result<(), String> {
    // The page's channel for this worker's threads is the worker's name.
    let channel = js_sys::global()
        .unchecked_into::<web_sys::DedicatedWorkerGlobalScope>()
        .name();
    let mut ready = Vec::with_capacity(n);
    for i in 1..n {
        let options = web_sys::WorkerOptions::new();
        options.set_name(&format!("mapit-thread-{i}"));
        let worker = web_sys::Worker::new_with_options(THREAD_URL, &options)
            .map_err(|e| format!("thread {i} could not start: {}", crate::net::js_text(e)))?;
        ready.push(heard_ready(&worker, i));
        let job: Job = Box::new(|| {
            let builder = BUILDERS
                .lock()
                .ok()
                .and_then(|r| r.as_ref().and_then(|r| r.recv().ok()));
            if let Some(b) = builder {
                b.run();
            }
        });
        let job = Box::into_raw(Box::new(job)) as u32;
        let msg = Array::of5(
            &GLUE_URL.into(),
            &wasm_bindgen::module(),
            &wasm_bindgen::memory(),
            &job.into(),
            &JsValue::from_str(&channel),
        );
        worker.post_message(&msg).map_err(|e| {
            format!(
                "thread {i} could not be reached: {}",
                crate::net::js_text(e)
            )
        })?;
    }
    for r in ready {
        wasm_bindgen_futures::JsFuture::from(r)
            .await
            .map_err(crate::net::js_text)?;
    }
    Ok(())
}

/// Resolves when thread `i`'s worker says its module runs; rejects with
/// its error when it fails to load. Either way its handlers are then
/// removed: what a thread says later goes to the page.
fn heard_ready(worker: &web_sys::Worker, i: usize) -> js_sys::Promise {
    let worker = worker.clone();
    js_sys::Promise::new(&mut |resolve, reject| {
        let done = {
            let w = worker.clone();
            move || {
                w.set_onmessage(None);
                w.set_onerror(None);
            }
        };
        let (done_, reject_) = (done.clone(), reject.clone());
        let on_message = Closure::once_into_js(move |e: web_sys::MessageEvent| {
            done_();
            // `web/thread.js` says "ready", or why it could not start.
            match e.data().as_string().as_deref() {
                Some("ready") => resolve.call0(&JsValue::NULL),
                _ => reject_.call1(
                    &JsValue::NULL,
                    &format!(
                        "thread {i} failed to start: {}",
                        crate::net::js_text(e.data())
                    )
                    .into(),
                ),
            }
            .ok();
        });
        let on_error = Closure::once_into_js(move |e: web_sys::ErrorEvent| {
            done();
            let _ = reject.call1(
                &JsValue::NULL,
                &format!("thread {i} failed to load: {}", e.message()).into(),
            );
        });
        worker.set_onmessage(Some(on_message.unchecked_ref()));
        worker.set_onerror(Some(on_error.unchecked_ref()));
    })
}
