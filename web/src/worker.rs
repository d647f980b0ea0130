//! Mapper off the page's thread: the Web Worker's side (the binary
//! `mapit-worker`, loaded by `mapit-worker_loader.js`) and the page's
//! handle to it ([`Mapper`]).
//!
//! Why a worker: the CPU backend's forward pass with the real ViT-B takes
//! tens of seconds of single-threaded wasm, and assembling, converting and
//! parsing a 350 MB weights file takes seconds too; on the page's thread
//! either freezes the page. The worker downloads the weights itself (by
//! ranges, into the Cache API), so they never cross into the page.
//! In the worker the page keeps answering, shows the stage the worker
//! reports, and cancels by terminating the worker (a new one starts and
//! gets the weights again, from the Cache API, without a download).
//! WebGPU works in workers, so both backends run there.
//!
//! The messages are plain JS objects (`kind` plus fields), the large
//! arrays moved, not copied (transfer lists):
//!
//! | page → worker | fields |
//! |---|---|
//! | `load` | `bytes` (Uint8Array: safetensors or a checkpoint) or `url` (downloaded there, see `crate::model`), `source`, `cpu` (bool) |
//! | `predict` | `id`, `image` (Float32Array, 3×H×W), `camera` ([w, h, fx, fy, cx, cy]) |
//!
//! | worker → page | fields |
//! |---|---|
//! | `ready` | `backend` (`webgpu`/`cpu`), `note`, `depth`, `width` (the ViT's), `size`, `fromCache`, `weightStorage` (`f16`/`mixed`/`f32`) |
//! | `stage` | `id` (0 while loading), `name` |
//! | `progress` | `got`, `total` (bytes of the download; `total` null until known) |
//! | `done` | `id`, `probabilities` (Float32Array), `shape`, `valid` (Uint8Array) |
//! | `failed` | `id` (0 while loading), `message` |

use std::cell::RefCell;
use std::collections::HashMap;
use std::rc::Rc;

use js_sys::{Array, Float32Array, Object, Reflect, Uint8Array};
use mapit_mapper::wgpu::{api, request_device, GpuBackend, GpuError, WeightStorage};
use mapit_mapper::{CpuBackend, ModelCamera, Stage, StoreAs, Tensor, Weights};
use wasm_bindgen::prelude::*;
use wasm_bindgen::JsCast;

fn get(o: &JsValue, k: &str) -> JsValue {
    Reflect::get(o, &k.into()).unwrap_or(JsValue::UNDEFINED)
}

fn object(fields: &[(&str, JsValue)]) -> JsValue {
    let o = Object::new();
    for (k, v) in fields {
        let _ = Reflect::set(&o, &(*k).into(), v);
    }
    o.into()
}

// ------------------------------------------------------------ the worker

enum Backend {
    Gpu(Box<GpuBackend>),
    Cpu(Box<CpuBackend>),
}

thread_local! {
    static MODEL: RefCell<Option<Rc<Backend>>> = const { RefCell::new(None) };
}

fn scope() -> web_sys::DedicatedWorkerGlobalScope {
    js_sys::global().unchecked_into()
}

fn post(msg: &JsValue, transfer: &[JsValue]) {
    let list = Array::new();
    for t in transfer {
        list.push(t);
    }
    let _ = scope().post_message_with_transfer(msg, &list);
}

/// A message about request `id` (`0` while loading): `kind` with one field.
fn report(kind: &str, id: f64, field: &str, value: JsValue) {
    post(
        &object(&[("kind", kind.into()), ("id", id.into()), (field, value)]),
        &[],
    );
}

fn stage(id: f64, name: &str) {
    report("stage", id, "name", name.into());
}

fn failed(id: f64, message: String) {
    report("failed", id, "message", message.into());
}

fn has_webgpu() -> bool {
    let nav = get(&js_sys::global(), "navigator");
    let gpu = get(&nav, "gpu");
    !gpu.is_undefined() && !gpu.is_null()
}

async fn load(msg: JsValue) {
    let source = get(&msg, "source").as_string().unwrap_or_default();
    // The device comes first: whether it reads f16 decides what a download
    // is converted to.
    let force_cpu = get(&msg, "cpu").as_bool().unwrap_or(false);
    let device = open_device(force_cpu).await;
    let precision = match &device {
        Ok((d, ..)) if d.features().contains(api::Features::SHADER_F16) => StoreAs::F16,
        _ => StoreAs::F32,
    };
    let fetched = match get(&msg, "url").as_string() {
        // Downloaded here (by ranges for a checkpoint, converted to
        // safetensors, kept in the Cache API), with progress for the page.
        Some(url) => {
            stage(0.0, "downloading the weights");
            let progress = |got: u64, total: Option<u64>| {
                post(
                    &object(&[
                        ("kind", "progress".into()),
                        ("got", (got as f64).into()),
                        ("total", total.map_or(JsValue::NULL, |t| (t as f64).into())),
                    ]),
                    &[],
                )
            };
            crate::model::fetch_weights(&url, precision, progress).await
        }
        None => {
            stage(0.0, "reading the weights");
            let bytes = get(&msg, "bytes")
                .dyn_into::<Uint8Array>()
                .map(|a| a.to_vec())
                .unwrap_or_default();
            crate::model::parse(&bytes, &source).map(|weights| crate::model::Fetched {
                warning: weights.ignored_warning(),
                weights,
                size: bytes.len() as u64,
                from_cache: false,
            })
        }
    };
    let crate::model::Fetched {
        weights,
        size,
        from_cache,
        warning,
    } = match fetched {
        Ok(f) => f,
        Err(e) => return failed(0.0, e),
    };
    let c = weights.config().clone();
    stage(0.0, "starting the backend");
    let (backend, mut note) = start(&weights, device).await;
    drop(weights);
    if let Some(w) = warning {
        note = format!("{note} Warning: {w}.");
    }
    let (kind, storage) = match &backend {
        Backend::Gpu(g) => ("webgpu", storage_name(g.weight_storage())),
        Backend::Cpu(_) => ("cpu", "f32"),
    };
    MODEL.with(|m| *m.borrow_mut() = Some(Rc::new(backend)));
    post(
        &object(&[
            ("kind", "ready".into()),
            ("backend", kind.into()),
            ("note", note.into()),
            ("depth", (c.vit.depth as f64).into()),
            ("width", (c.vit.embed_dim as f64).into()),
            ("size", (size as f64).into()),
            ("fromCache", from_cache.into()),
            ("weightStorage", storage.into()),
        ]),
        &[],
    );
}

/// `f16`, `f32`, or `mixed` (f16 where exact: a converted file's
/// transformer, with the decoder's BatchNorm-folded convolutions in f32).
fn storage_name(s: WeightStorage) -> &'static str {
    match s.f16_matrices {
        0 => "f32",
        k if k == s.matrices => "f16",
        _ => "mixed",
    }
}

/// The WebGPU device, or why the CPU backend runs instead.
async fn open_device(force_cpu: bool) -> Result<(api::Device, api::Queue), String> {
    if force_cpu {
        return Err("WebGPU was turned off for this page".to_string());
    }
    if !has_webgpu() {
        return Err("this browser offers no WebGPU".to_string());
    }
    match request_device().await {
        Ok((device, queue, _)) => Ok((device, queue)),
        // The backend's own message is written for native use (it suggests
        // installing a Vulkan driver); say what it means here.
        Err(GpuError::NoAdapter(_)) => {
            Err("the browser's WebGPU offers no GPU adapter".to_string())
        }
        Err(e) => Err(format!("WebGPU could not start ({e})")),
    }
}

/// WebGPU on `device` when there is one and the model starts on it, else
/// the CPU backend, with the note the page shows.
async fn start(
    weights: &Weights,
    device: Result<(api::Device, api::Queue), String>,
) -> (Backend, String) {
    let why_cpu = match device {
        Err(why) => why,
        Ok((device, queue)) => {
            let f16 = device.features().contains(api::Features::SHADER_F16);
            match GpuBackend::new(weights, device, queue).await {
                Ok(gpu) => {
                    let info = gpu.adapter_info();
                    let name = if info.name.is_empty() {
                        "browser adapter".to_string()
                    } else {
                        info.name.clone()
                    };
                    let s = gpu.weight_storage();
                    let mb = s.bytes as f64 / 1e6;
                    let kept = match (s.f16_matrices, f16) {
                        (0, false) => {
                            format!("weights in f32 ({mb:.0} MB; the adapter has no shader-f16)")
                        }
                        (0, true) => format!("weights in f32 ({mb:.0} MB)"),
                        (k, _) => {
                            format!("{k} of {} weight matrices in f16 ({mb:.0} MB)", s.matrices)
                        }
                    };
                    return (
                        Backend::Gpu(Box::new(gpu)),
                        format!(
                            "Running on the GPU through WebGPU ({name}), in a Web Worker; {kept}."
                        ),
                    );
                }
                Err(e) => format!("WebGPU could not start ({e})"),
            }
        }
    };
    (
        Backend::Cpu(Box::new(CpuBackend::new(weights))),
        format!(
            "Running on the CPU in WebAssembly, in a Web Worker (the page stays responsive, \
             but single-threaded and much slower): {why_cpu}."
        ),
    )
}

async fn predict(msg: JsValue) {
    let id = get(&msg, "id").as_f64().unwrap_or(0.0);
    let Some(model) = MODEL.with(|m| m.borrow().clone()) else {
        return failed(id, "Mapper's weights are not loaded in the worker.".into());
    };
    let image = get(&msg, "image")
        .dyn_into::<Float32Array>()
        .map(|a| a.to_vec())
        .unwrap_or_default();
    let cam: Vec<f64> = get(&msg, "camera")
        .dyn_into::<Array>()
        .map(|a| a.iter().filter_map(|v| v.as_f64()).collect())
        .unwrap_or_default();
    let [w, h, fx, fy, cx, cy] = cam[..] else {
        return failed(id, "The worker got no camera.".into());
    };
    let camera = ModelCamera {
        width: w as usize,
        height: h as usize,
        fx,
        fy,
        cx,
        cy,
    };
    let Some(image) = Tensor::new(vec![3, camera.height, camera.width], image) else {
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
            let probs = Float32Array::from(p.probabilities.data());
            let valid: Vec<u8> = p.valid.iter().map(|&v| u8::from(v)).collect();
            let valid = Uint8Array::from(valid.as_slice());
            let shape = Array::new();
            for d in p.probabilities.shape() {
                shape.push(&(*d as f64).into());
            }
            let (pb, vb) = (probs.buffer().into(), valid.buffer().into());
            post(
                &object(&[
                    ("kind", "done".into()),
                    ("id", id.into()),
                    ("probabilities", probs.into()),
                    ("shape", shape.into()),
                    ("valid", valid.into()),
                ]),
                &[pb, vb],
            );
        }
        Err(m) => failed(id, m),
    }
}

/// The worker's entry point: answers the page's messages one at a time
/// (a second `predict` waits for the first; the page sends one at a time).
pub fn run() {
    console_error_panic_hook::set_once();
    let on_message =
        Closure::<dyn FnMut(web_sys::MessageEvent)>::new(|e: web_sys::MessageEvent| {
            let msg = e.data();
            match get(&msg, "kind").as_string().as_deref() {
                Some("load") => wasm_bindgen_futures::spawn_local(load(msg)),
                Some("predict") => wasm_bindgen_futures::spawn_local(predict(msg)),
                _ => {}
            }
        });
    scope().set_onmessage(Some(on_message.as_ref().unchecked_ref()));
    on_message.forget();
    post(&object(&[("kind", "started".into())]), &[]);
}

// -------------------------------------------------------------- the page

/// The worker script trunk writes next to the page (`data-loader-shim`).
const WORKER_URL: &str = "./mapit-worker_loader.js";

/// The id the worker's `started` message answers.
const STARTED: u64 = u64::MAX;

/// What the worker said, to the request that waits for it.
type Waiter = Box<dyn FnOnce(Result<JsValue, String>)>;

/// Where the worker gets Mapper's weights.
pub enum Source {
    /// Bytes the page has (a local file).
    Bytes(Vec<u8>),
    /// A URL the worker downloads (or finds in the Cache API).
    Url(String),
}

thread_local! {
    /// The worker being started (downloading or parsing weights), for
    /// [`cancel_starting`].
    static STARTING: RefCell<Option<(web_sys::Worker, Rc<RefCell<Shared>>)>> =
        const { RefCell::new(None) };
}

/// Terminates the worker that is being started, if any; its start fails
/// with `why`.
pub fn cancel_starting(why: &str) {
    if let Some((worker, state)) = STARTING.with(|s| s.borrow_mut().take()) {
        worker.terminate();
        fail_waiting(&state, why);
    }
}

/// The page's handle to a worker with Mapper loaded.
pub struct Mapper {
    worker: web_sys::Worker,
    /// `webgpu` or `cpu`.
    pub backend: String,
    /// What the page says about the backend.
    pub note: String,
    /// The ViT's depth and width (for the weights summary).
    pub depth: usize,
    pub width: usize,
    /// The weights' size in bytes (safetensors when converted).
    pub size: u64,
    /// Whether the worker found them in the Cache API.
    pub from_cache: bool,
    /// How the GPU keeps the weight matrices: `f16`, `mixed` or `f32`.
    pub weight_storage: String,
    state: Rc<RefCell<Shared>>,
}

#[derive(Default)]
struct Shared {
    next_id: u64,
    waiting: HashMap<u64, Waiter>,
    on_stage: Option<OnStage>,
    on_progress: Option<OnProgress>,
}

/// Hears a stage: the request's id (`0` while loading) and the stage.
pub type OnStage = Rc<dyn Fn(u64, String)>;
/// Hears the download: bytes so far and the total once known.
pub type OnProgress = Rc<dyn Fn(u64, Option<u64>)>;

/// Fails every request still waiting (the worker stopped or failed).
fn fail_waiting(state: &Rc<RefCell<Shared>>, why: &str) {
    let ids: Vec<u64> = state.borrow().waiting.keys().copied().collect();
    for id in ids {
        answer(state, id, Err(why.to_string()));
    }
}

fn answer(state: &Rc<RefCell<Shared>>, id: u64, r: Result<JsValue, String>) {
    let w = state.borrow_mut().waiting.remove(&id);
    if let Some(w) = w {
        w(r);
    }
}

/// A probability map from the worker.
#[derive(Clone, Debug)]
pub struct Predicted {
    pub probabilities: Tensor,
    pub valid: Vec<bool>,
}

impl Mapper {
    /// Starts a worker and loads the weights into it; `on_stage` hears the
    /// loading and prediction stages (`0` while loading, else the
    /// prediction's id), `on_progress` the download's bytes.
    pub async fn start(
        weights: Source,
        source: &str,
        force_cpu: bool,
        on_stage: OnStage,
        on_progress: OnProgress,
    ) -> Result<Mapper, String> {
        let worker = web_sys::Worker::new(WORKER_URL).map_err(|e| {
            format!(
                "The Mapper worker ({WORKER_URL}) could not start: {}",
                crate::net::js_text(e)
            )
        })?;
        let state = Rc::new(RefCell::new(Shared {
            next_id: 1,
            on_stage: Some(on_stage),
            on_progress: Some(on_progress),
            ..Shared::default()
        }));
        STARTING.with(|s| *s.borrow_mut() = Some((worker.clone(), state.clone())));
        let started = Self::load(worker, state, weights, source, force_cpu).await;
        // Done starting (or cancelled): nothing left to cancel here.
        STARTING.with(|s| s.borrow_mut().take());
        started
    }

    async fn load(
        worker: web_sys::Worker,
        state: Rc<RefCell<Shared>>,
        weights: Source,
        source: &str,
        force_cpu: bool,
    ) -> Result<Mapper, String> {
        let s = state.clone();
        let on_message =
            Closure::<dyn FnMut(web_sys::MessageEvent)>::new(move |e: web_sys::MessageEvent| {
                let msg = e.data();
                let id = get(&msg, "id").as_f64().unwrap_or(0.0) as u64;
                match get(&msg, "kind").as_string().as_deref() {
                    Some("stage") => {
                        let f = s.borrow().on_stage.clone();
                        if let Some(f) = f {
                            f(id, get(&msg, "name").as_string().unwrap_or_default());
                        }
                    }
                    Some("started") => answer(&s, STARTED, Ok(msg)),
                    Some("progress") => {
                        let f = s.borrow().on_progress.clone();
                        if let Some(f) = f {
                            let total = get(&msg, "total").as_f64().map(|t| t as u64);
                            f(get(&msg, "got").as_f64().unwrap_or(0.0) as u64, total);
                        }
                    }
                    Some("ready" | "done") => answer(&s, id, Ok(msg)),
                    Some("failed") => answer(
                        &s,
                        id,
                        Err(get(&msg, "message").as_string().unwrap_or_default()),
                    ),
                    _ => {}
                }
            });
        worker.set_onmessage(Some(on_message.as_ref().unchecked_ref()));
        on_message.forget();
        let s = state.clone();
        let on_error =
            Closure::<dyn FnMut(web_sys::ErrorEvent)>::new(move |e: web_sys::ErrorEvent| {
                fail_waiting(&s, &format!("The Mapper worker failed: {}", e.message()));
            });
        worker.set_onerror(Some(on_error.as_ref().unchecked_ref()));
        on_error.forget();

        // A message the worker's wasm is not yet listening for is lost:
        // wait until it says it is.
        if let Err(e) = request(&state, STARTED, || Ok(())).await {
            worker.terminate();
            return Err(e);
        }
        let (payload, transfer) = match weights {
            Source::Bytes(b) => {
                let arr = Uint8Array::from(b.as_slice());
                (("bytes", JsValue::from(arr.clone())), Some(arr.buffer()))
            }
            Source::Url(u) => (("url", JsValue::from_str(&u)), None),
        };
        let msg = object(&[
            ("kind", "load".into()),
            payload,
            ("source", source.into()),
            ("cpu", force_cpu.into()),
        ]);
        let ready = request(&state, 0, || {
            let list = Array::new();
            if let Some(t) = &transfer {
                list.push(t);
            }
            worker.post_message_with_transfer(&msg, &list)
        })
        .await;
        let ready = match ready {
            Ok(r) => r,
            Err(e) => {
                worker.terminate();
                return Err(e);
            }
        };
        Ok(Mapper {
            backend: get(&ready, "backend").as_string().unwrap_or_default(),
            note: get(&ready, "note").as_string().unwrap_or_default(),
            depth: get(&ready, "depth").as_f64().unwrap_or(0.0) as usize,
            width: get(&ready, "width").as_f64().unwrap_or(0.0) as usize,
            size: get(&ready, "size").as_f64().unwrap_or(0.0) as u64,
            from_cache: get(&ready, "fromCache").as_bool().unwrap_or(false),
            weight_storage: get(&ready, "weightStorage").as_string().unwrap_or_default(),
            worker,
            state,
        })
    }

    /// One forward pass in the worker. Returns the request's id at once
    /// (through `id`), for the stage messages, and the prediction later.
    pub async fn predict(
        &self,
        input: &mapit_mapper::Preprocessed,
        id: &dyn Fn(u64),
    ) -> Result<Predicted, String> {
        let n = {
            let mut s = self.state.borrow_mut();
            s.next_id += 1;
            s.next_id
        };
        id(n);
        let c = &input.camera;
        let camera = Array::new();
        for v in [c.width as f64, c.height as f64, c.fx, c.fy, c.cx, c.cy] {
            camera.push(&v.into());
        }
        let image = Float32Array::from(input.image.data());
        let msg = object(&[
            ("kind", "predict".into()),
            ("id", (n as f64).into()),
            ("image", image.clone().into()),
            ("camera", camera.into()),
        ]);
        let done = request(&self.state, n, || {
            let list = Array::new();
            list.push(&image.buffer());
            self.worker.post_message_with_transfer(&msg, &list)
        })
        .await?;
        let probs = get(&done, "probabilities")
            .dyn_into::<Float32Array>()
            .map(|a| a.to_vec())
            .map_err(|_| "The worker sent no probabilities.".to_string())?;
        let shape: Vec<usize> = get(&done, "shape")
            .dyn_into::<Array>()
            .map(|a| {
                a.iter()
                    .filter_map(|v| v.as_f64())
                    .map(|v| v as usize)
                    .collect()
            })
            .unwrap_or_default();
        let valid = get(&done, "valid")
            .dyn_into::<Uint8Array>()
            .map(|a| a.to_vec().into_iter().map(|v| v != 0).collect())
            .unwrap_or_default();
        let probabilities = Tensor::new(shape, probs)
            .ok_or_else(|| "The worker's probabilities do not fit their shape.".to_string())?;
        Ok(Predicted {
            probabilities,
            valid,
        })
    }

    /// Stops the worker at once, whatever it is doing; every request still
    /// waiting fails with `why`.
    pub fn terminate(&self, why: &str) {
        self.worker.terminate();
        fail_waiting(&self.state, why);
    }
}

impl Drop for Mapper {
    fn drop(&mut self) {
        self.worker.terminate();
    }
}

/// Sends with `send` and waits for the answer to `id`.
async fn request(
    state: &Rc<RefCell<Shared>>,
    id: u64,
    send: impl FnOnce() -> Result<(), JsValue>,
) -> Result<JsValue, String> {
    let slot: Rc<RefCell<Option<Result<JsValue, String>>>> = Rc::new(RefCell::new(None));
    let promise = {
        let slot = slot.clone();
        let state = state.clone();
        js_sys::Promise::new(&mut move |resolve, _| {
            let slot = slot.clone();
            state.borrow_mut().waiting.insert(
                id,
                Box::new(move |r| {
                    *slot.borrow_mut() = Some(r);
                    let _ = resolve.call0(&JsValue::NULL);
                }),
            );
        })
    };
    if let Err(e) = send() {
        state.borrow_mut().waiting.remove(&id);
        return Err(format!(
            "The Mapper worker could not be reached: {}",
            crate::net::js_text(e)
        ));
    }
    let _ = wasm_bindgen_futures::JsFuture::from(promise).await;
    let r = slot.borrow_mut().take();
    r.unwrap_or_else(|| Err("The Mapper worker stopped.".into()))
}
