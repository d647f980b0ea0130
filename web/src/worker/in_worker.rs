//! The worker's program (the binary `mapit-worker`): it answers the
//! page's [`ToWorker`] requests one at a time — loads the weights (a local
//! file's bytes, or a URL it downloads itself through `crate::weights`),
//! starts a backend, runs forward passes — and reports stages and
//! download progress as it goes.

use std::cell::RefCell;
use std::rc::Rc;

use js_sys::{Float32Array, Uint8Array};
use mapit_mapper::wgpu::api;
use mapit_mapper::{ModelCamera, Stage, StoreAs, Tensor};
use wasm_bindgen::prelude::*;
use wasm_bindgen::JsCast;

use super::backend::{self, Backend};
use super::protocol::{Done, FromWorker, Loaded, Moved, ToWorker, WeightsFrom, LOADING};
use crate::weights::{self, Fetched};

thread_local! {
    static MODEL: RefCell<Option<Rc<Backend>>> = const { RefCell::new(None) };
}

fn scope() -> web_sys::DedicatedWorkerGlobalScope {
    js_sys::global().unchecked_into()
}

fn post(msg: FromWorker) {
    let _ = msg.post(&scope());
}

fn stage(id: u64, name: &str) {
    post(FromWorker::Stage {
        id,
        name: name.to_string(),
    });
}

fn failed(id: u64, message: String) {
    post(FromWorker::Failed { id, message });
}

async fn load(from: WeightsFrom, source: String, force_cpu: bool, threads: Option<usize>) {
    // The device comes first: whether it reads f16 decides what a download
    // is converted to.
    let device = backend::open_device(force_cpu).await;
    let precision = match &device {
        Ok((d, ..)) if d.features().contains(api::Features::SHADER_F16) => StoreAs::F16,
        _ => StoreAs::F32,
    };
    let fetched = match from {
        // Downloaded here (by ranges for a checkpoint, converted to
        // safetensors, kept in the Cache API), with progress for the page.
        WeightsFrom::Url(url) => {
            stage(LOADING, "downloading the weights");
            let progress = |got: u64, total: Option<u64>| post(FromWorker::Progress { got, total });
            weights::fetch_weights(&url, precision, progress).await
        }
        WeightsFrom::Bytes(Moved(bytes)) => {
            stage(LOADING, "reading the weights");
            let bytes = bytes.to_vec();
            weights::parse(&bytes, &source).map(|weights| Fetched {
                warning: weights.ignored_warning(),
                weights,
                size: bytes.len() as u64,
                from_cache: false,
            })
        }
    };
    let Fetched {
        weights,
        size,
        from_cache,
        warning,
    } = match fetched {
        Ok(f) => f,
        Err(e) => return failed(LOADING, e),
    };
    let c = weights.config().clone();
    stage(LOADING, "starting the backend");
    let (backend, mut note, threads) = backend::start(&weights, device, threads).await;
    drop(weights);
    if let Some(w) = warning {
        note = format!("{note} Warning: {w}.");
    }
    let (kind, storage) = backend.names();
    MODEL.with(|m| *m.borrow_mut() = Some(Rc::new(backend)));
    post(FromWorker::Ready(Loaded {
        backend: kind.into(),
        note,
        depth: c.vit.depth,
        width: c.vit.embed_dim,
        size,
        from_cache,
        weight_storage: storage.into(),
        threads,
    }));
}

async fn predict(id: u64, camera: ModelCamera, image: Float32Array) {
    let Some(model) = MODEL.with(|m| m.borrow().clone()) else {
        return failed(id, "Mapper's weights are not loaded in the worker.".into());
    };
    let Some(image) = Tensor::new(vec![3, camera.height, camera.width], image.to_vec()) else {
        return failed(id, "The worker got an image of the wrong size.".into());
    };
    let result = match &*model {
        Backend::Cpu(m) => m
            .forward_observed(&image, &camera, &mut |s: Stage| stage(id, s.name()))
            .map_err(|e| format!("Mapper failed on the CPU: {e}")),
        Backend::Gpu(m) => {
            stage(id, "encoder, BEV projection and decoder on the GPU");
            m.forward(&image, &camera)
                .await
                .map_err(|e| format!("Mapper failed on the GPU: {e}"))
        }
    };
    match result {
        Ok(p) => {
            let valid: Vec<u8> = p.valid.iter().map(|&v| u8::from(v)).collect();
            post(FromWorker::Done(Done {
                id,
                shape: p.probabilities.shape().to_vec(),
                probabilities: Moved(Float32Array::from(p.probabilities.data())),
                valid: Moved(Uint8Array::from(valid.as_slice())),
                memory: memory_bytes(),
            }));
        }
        Err(m) => failed(id, m),
    }
}

/// The size of this worker's wasm memory.
fn memory_bytes() -> u64 {
    let memory: js_sys::WebAssembly::Memory = wasm_bindgen::memory().unchecked_into();
    // A SharedArrayBuffer in the threaded build, an ArrayBuffer otherwise.
    js_sys::Reflect::get(&memory.buffer(), &"byteLength".into())
        .ok()
        .and_then(|v| v.as_f64())
        .unwrap_or(0.0) as u64
}

/// The worker's entry point: answers the page's messages one at a time
/// (a second `predict` waits for the first; the page sends one at a time).
pub fn run() {
    console_error_panic_hook::set_once();
    let on_message =
        Closure::<dyn FnMut(web_sys::MessageEvent)>::new(|e: web_sys::MessageEvent| {
            match ToWorker::read(e.data()) {
                Ok(ToWorker::Load {
                    weights,
                    source,
                    cpu,
                    threads,
                }) => wasm_bindgen_futures::spawn_local(load(weights, source, cpu, threads)),
                Ok(ToWorker::Predict { id, camera, image }) => {
                    wasm_bindgen_futures::spawn_local(predict(id, camera, image.0))
                }
                // Uncaught, it reaches the page's `onerror`, which fails
                // every request waiting: none waits forever on an answer
                // that will not come.
                Err(e) => wasm_bindgen::throw_str(&format!(
                    "the Mapper worker could not read the page's request: {e}"
                )),
            }
        });
    scope().set_onmessage(Some(on_message.as_ref().unchecked_ref()));
    on_message.forget();
    post(FromWorker::Started);
}
