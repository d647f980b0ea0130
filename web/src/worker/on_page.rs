//! The page's side of the Mapper worker: [`Mapper`], a handle that starts
//! a worker, loads the weights into it and sends it predictions, each
//! request waiting for its own answer (by id) while stages and download
//! progress go to the page's callbacks. Cancelling is terminating: the
//! worker that is starting ([`cancel_starting`]) or running
//! ([`Mapper::terminate`]) stops at once and every request still waiting
//! fails with the reason. A thread of a threaded worker that fails says so
//! on a `BroadcastChannel` named like its worker (see `pool`): the worker
//! is ended, and it and every later request fail with the reason, which
//! the page also hears at once (a thread may fail between requests).

use std::cell::RefCell;
use std::collections::HashMap;
use std::rc::Rc;

use js_sys::{Float32Array, Uint8Array};
use mapit_mapper::Tensor;
use wasm_bindgen::prelude::*;
use wasm_bindgen::JsCast;

use super::protocol::{Done, FromWorker, Loaded, Moved, ToWorker, WeightsFrom, LOADING};
use crate::net::js_text;

/// The id the worker's [`FromWorker::Started`] answers (never a request's).
const STARTED: u64 = u64::MAX;

/// What the worker said, to the request that waits for it.
type Waiter = Box<dyn FnOnce(Result<FromWorker, String>)>;

/// Where the worker gets Mapper's weights.
pub enum Source {
    /// Bytes the page has (a local file), moved to the worker.
    Bytes(Uint8Array),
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
        end(&worker, &state);
        fail_waiting(&state, why);
    }
}

/// The page's handle to a worker with Mapper loaded.
pub struct Mapper {
    worker: web_sys::Worker,
    /// What the worker said about the model it loaded.
    pub loaded: Loaded,
    state: Rc<RefCell<Shared>>,
}

#[derive(Default)]
struct Shared {
    next_id: u64,
    waiting: HashMap<u64, Waiter>,
    on_stage: Option<OnStage>,
    on_progress: Option<OnProgress>,
    /// Where the worker's threads say they failed.
    threads_channel: Option<web_sys::BroadcastChannel>,
    /// Why the worker was ended by a failed thread: every request fails so.
    dead: Option<String>,
    /// Hears that reason when it comes.
    on_failure: Option<OnFailure>,
}

/// Terminates `worker` and stops hearing its threads.
fn end(worker: &web_sys::Worker, state: &Rc<RefCell<Shared>>) {
    worker.terminate();
    if let Some(c) = state.borrow_mut().threads_channel.take() {
        c.close();
    }
}

/// Hears a stage: the request's id (`0` while loading) and the stage.
pub type OnStage = Rc<dyn Fn(u64, String)>;
/// Hears the download: bytes so far and the total once known.
pub type OnProgress = Rc<dyn Fn(u64, Option<u64>)>;
/// Hears why a failed thread ended the worker.
pub type OnFailure = Rc<dyn Fn(String)>;

/// Fails every request still waiting (the worker stopped or failed).
fn fail_waiting(state: &Rc<RefCell<Shared>>, why: &str) {
    let ids: Vec<u64> = state.borrow().waiting.keys().copied().collect();
    for id in ids {
        answer(state, id, Err(why.to_string()));
    }
}

fn answer(state: &Rc<RefCell<Shared>>, id: u64, r: Result<FromWorker, String>) {
    let w = state.borrow_mut().waiting.remove(&id);
    if let Some(w) = w {
        w(r);
    }
}

/// Hands a message of the worker's to whoever waits for it.
fn route(state: &Rc<RefCell<Shared>>, msg: FromWorker) {
    match msg {
        FromWorker::Stage { id, name } => {
            let f = state.borrow().on_stage.clone();
            if let Some(f) = f {
                f(id, name);
            }
        }
        FromWorker::Progress { got, total } => {
            let f = state.borrow().on_progress.clone();
            if let Some(f) = f {
                f(got, total);
            }
        }
        FromWorker::Started => answer(state, STARTED, Ok(msg)),
        FromWorker::Ready(_) => answer(state, LOADING, Ok(msg)),
        FromWorker::Done(d) => answer(state, d.id, Ok(FromWorker::Done(d))),
        FromWorker::Failed { id, message } => answer(state, id, Err(message)),
    }
}

/// The answer to a request that is not the one it waits for.
const OUT_OF_TURN: &str = "The Mapper worker answered out of turn.";

/// A probability map from the worker.
#[derive(Clone, Debug)]
pub struct Predicted {
    pub probabilities: Tensor,
    pub valid: Vec<bool>,
    /// The worker's wasm memory after the pass (its peak), in bytes.
    pub memory: u64,
}

impl Mapper {
    /// Starts a worker and loads the weights into it; `on_stage` hears the
    /// loading and prediction stages (`0` while loading, else the
    /// prediction's id), `on_progress` the download's bytes.
    /// `threads`: the CPU backend's thread count in the threaded build
    /// (`None`: the browser's). The first of the builds this browser can
    /// run that starts is the one used (`super::script`).
    pub async fn start(
        weights: Source,
        source: &str,
        force_cpu: bool,
        threads: Option<usize>,
        on_stage: OnStage,
        on_progress: OnProgress,
    ) -> Result<Mapper, String> {
        let state = Rc::new(RefCell::new(Shared {
            next_id: 1,
            on_stage: Some(on_stage),
            on_progress: Some(on_progress),
            ..Shared::default()
        }));
        let builds = super::script::builds();
        let mut started = Err(String::new());
        for (i, &build) in builds.iter().enumerate() {
            let url = build.url;
            // Unique to this worker: its threads' channel to the page.
            let name = format!("mapit-worker-{}", (js_sys::Math::random() * 1e15) as u64);
            let options = web_sys::WorkerOptions::new();
            options.set_name(&name);
            let worker = web_sys::Worker::new_with_options(url, &options).map_err(|e| {
                format!("The Mapper worker ({url}) could not start: {}", js_text(e))
            })?;
            STARTING.with(|s| *s.borrow_mut() = Some((worker.clone(), state.clone())));
            started = Self::listen(&worker, &name, &state)
                .await
                .map(|()| (worker, build));
            let cancelled = STARTING.with(|s| s.borrow().is_none());
            // A build this site lacks (its script missing) fails here,
            // before any request: the next one is tried.
            if started.is_ok() || cancelled || i + 1 == builds.len() {
                break;
            }
        }
        let started = match started {
            Ok((worker, build)) => Self::load(worker, state, weights, source, force_cpu, threads)
                .await
                .map(|mut m| {
                    if let Some(why) = build.one_thread {
                        if m.loaded.backend == "cpu" {
                            m.loaded.note = format!("{} One thread: {why}.", m.loaded.note);
                        }
                    }
                    m
                }),
            Err(e) => Err(e),
        };
        // Done starting (or cancelled): nothing left to cancel here.
        STARTING.with(|s| s.borrow_mut().take());
        started
    }

    /// Hears `worker`'s messages and errors, and its threads' failures on
    /// the channel `name`, and waits until it listens.
    async fn listen(
        worker: &web_sys::Worker,
        name: &str,
        state: &Rc<RefCell<Shared>>,
    ) -> Result<(), String> {
        let s = state.clone();
        let on_message =
            Closure::<dyn FnMut(web_sys::MessageEvent)>::new(move |e: web_sys::MessageEvent| {
                match FromWorker::read(e.data()) {
                    Ok(msg) => route(&s, msg),
                    Err(e) => fail_waiting(
                        &s,
                        &format!("The page could not read the Mapper worker's message: {e}"),
                    ),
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
        if let Ok(channel) = web_sys::BroadcastChannel::new(name) {
            let (s, w) = (state.clone(), worker.clone());
            let on_thread = Closure::<dyn FnMut(web_sys::MessageEvent)>::new(
                move |e: web_sys::MessageEvent| {
                    let why = format!(
                        "A thread of the Mapper worker failed ({}), so the worker was stopped; \
                         reload the page with ?threads=1 to run Mapper on one thread.",
                        js_text(e.data())
                    );
                    end(&w, &s);
                    s.borrow_mut().dead = Some(why.clone());
                    fail_waiting(&s, &why);
                    let heard = s.borrow().on_failure.clone();
                    if let Some(f) = heard {
                        f(why);
                    }
                },
            );
            channel.set_onmessage(Some(on_thread.as_ref().unchecked_ref()));
            on_thread.forget();
            state.borrow_mut().threads_channel = Some(channel);
        }

        // A message the worker's wasm is not yet listening for is lost:
        // wait until it says it is.
        if let Err(e) = request(state, STARTED, || Ok(())).await {
            end(worker, state);
            return Err(e);
        }
        Ok(())
    }

    async fn load(
        worker: web_sys::Worker,
        state: Rc<RefCell<Shared>>,
        weights: Source,
        source: &str,
        force_cpu: bool,
        threads: Option<usize>,
    ) -> Result<Mapper, String> {
        let load = ToWorker::Load {
            weights: match weights {
                Source::Bytes(b) => WeightsFrom::Bytes(Moved(b)),
                Source::Url(u) => WeightsFrom::Url(u),
            },
            source: source.to_string(),
            cpu: force_cpu,
            threads,
        };
        let loaded = match request(&state, LOADING, || load.post(&worker)).await {
            Ok(FromWorker::Ready(l)) => l,
            Ok(_) => {
                end(&worker, &state);
                return Err(OUT_OF_TURN.to_string());
            }
            Err(e) => {
                end(&worker, &state);
                return Err(e);
            }
        };
        Ok(Mapper {
            worker,
            loaded,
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
        let msg = ToWorker::Predict {
            id: n,
            camera: input.camera,
            image: Moved(Float32Array::from(input.image.data())),
        };
        let Done {
            shape,
            probabilities,
            valid,
            memory,
            ..
        } = match request(&self.state, n, || msg.post(&self.worker)).await? {
            FromWorker::Done(d) => d,
            _ => return Err(OUT_OF_TURN.to_string()),
        };
        let probabilities = Tensor::new(shape, probabilities.0.to_vec())
            .ok_or_else(|| "The worker's probabilities do not fit their shape.".to_string())?;
        Ok(Predicted {
            probabilities,
            valid: valid.0.to_vec().into_iter().map(|v| v != 0).collect(),
            memory,
        })
    }

    /// Hears why the worker was ended if one of its threads fails, also
    /// when no request is waiting to fail with it.
    pub fn on_failure(&self, f: OnFailure) {
        self.state.borrow_mut().on_failure = Some(f);
    }

    /// Stops the worker at once, whatever it is doing; every request still
    /// waiting fails with `why`.
    pub fn terminate(&self, why: &str) {
        end(&self.worker, &self.state);
        fail_waiting(&self.state, why);
    }
}

impl Drop for Mapper {
    fn drop(&mut self) {
        end(&self.worker, &self.state);
    }
}

/// Sends with `send` and waits for the answer to `id`.
async fn request(
    state: &Rc<RefCell<Shared>>,
    id: u64,
    send: impl FnOnce() -> Result<(), JsValue>,
) -> Result<FromWorker, String> {
    if let Some(why) = state.borrow().dead.clone() {
        return Err(why);
    }
    let slot: Rc<RefCell<Option<Result<FromWorker, String>>>> = Rc::new(RefCell::new(None));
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
            js_text(e)
        ));
    }
    let _ = wasm_bindgen_futures::JsFuture::from(promise).await;
    let r = slot.borrow_mut().take();
    r.unwrap_or_else(|| Err("The Mapper worker stopped.".into()))
}
