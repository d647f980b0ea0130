//! The messages between the page and the Mapper worker: [`ToWorker`] one
//! way, [`FromWorker`] the other. Both sides build and match these enums;
//! neither spells a field name, so the two programs cannot drift apart on
//! one (they are two wasm binaries built from this crate, and only this
//! module knows how a message looks in between).
//!
//! On the wire a message is a JS array: its JSON (serde) first, then the
//! typed arrays it carries ([`Moved`]), whose buffers go in the transfer
//! list. A photo's pixels, a local weights file and a prediction move
//! between the threads without a copy, as they did before the enums.

use std::cell::RefCell;
use std::fmt;

use js_sys::{Array, ArrayBuffer, Float32Array, Uint8Array};
use mapit_mapper::ModelCamera;
use serde::de::{DeserializeOwned, Error as _};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use wasm_bindgen::{JsCast, JsValue};

/// The id of the load: its stages and its failure carry it (predictions
/// get ids from 1 up).
pub const LOADING: u64 = 0;

/// The page's requests.
#[derive(Serialize, Deserialize)]
pub enum ToWorker {
    /// Load Mapper's weights and start a backend; answered by
    /// [`FromWorker::Ready`], or [`FromWorker::Failed`] with [`LOADING`].
    Load {
        weights: WeightsFrom,
        /// Where the weights come from, for the messages that name them.
        source: String,
        /// The CPU backend even where WebGPU is offered (`?cpu`).
        cpu: bool,
        /// The CPU backend's threads in the threaded build (`?threads=N`);
        /// `None`: as many as the browser reports, capped.
        threads: Option<usize>,
    },
    /// One forward pass; answered by [`FromWorker::Done`] or
    /// [`FromWorker::Failed`] with the same id.
    Predict {
        id: u64,
        #[serde(with = "CameraFields")]
        camera: ModelCamera,
        /// RGB, planar `3 × height × width` of `camera`.
        image: Moved<Float32Array>,
    },
}

/// Where the worker gets the weights.
#[derive(Serialize, Deserialize)]
pub enum WeightsFrom {
    /// Safetensors or a checkpoint the page holds (a local file).
    Bytes(Moved<Uint8Array>),
    /// A URL the worker downloads, or finds in the Cache API.
    Url(String),
}

/// The worker's answers and reports.
#[derive(Serialize, Deserialize)]
pub enum FromWorker {
    /// The worker's wasm listens: a message sent before this one is lost.
    Started,
    /// What request `id` ([`LOADING`] for the load) is doing now.
    Stage { id: u64, name: String },
    /// The weights download: bytes so far, and the total once known.
    Progress { got: u64, total: Option<u64> },
    /// The load is done.
    Ready(Loaded),
    /// A prediction is done.
    Done(Done),
    /// Request `id` failed, with the message the page shows.
    Failed { id: u64, message: String },
}

/// A loaded model, as the page describes it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Loaded {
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
    /// The CPU backend's threads (1 but in the threaded build).
    pub threads: usize,
}

/// A prediction.
#[derive(Serialize, Deserialize)]
pub struct Done {
    pub id: u64,
    /// The probabilities' tensor shape.
    pub shape: Vec<usize>,
    pub probabilities: Moved<Float32Array>,
    /// Per BEV cell, 1 where the camera sees it.
    pub valid: Moved<Uint8Array>,
    /// The worker's wasm memory after the pass, in bytes: its peak so
    /// far, since a wasm memory never shrinks.
    pub memory: u64,
}

/// [`ModelCamera`]'s fields, for serde (the mapper crate has none).
#[derive(Serialize, Deserialize)]
#[serde(remote = "ModelCamera")]
struct CameraFields {
    width: usize,
    height: usize,
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
}

/// A typed array that a message moves instead of copying: in the JSON it
/// is its place among the message's arrays, and its buffer is
/// transferred. The sender's array is detached (empty) once posted.
pub struct Moved<T>(pub T);

/// A typed array whose buffer can be transferred.
pub trait Transferable: JsCast + Clone {
    fn buffer(&self) -> ArrayBuffer;
}

impl Transferable for Float32Array {
    fn buffer(&self) -> ArrayBuffer {
        Float32Array::buffer(self)
    }
}

impl Transferable for Uint8Array {
    fn buffer(&self) -> ArrayBuffer {
        Uint8Array::buffer(self)
    }
}

/// The arrays of the message being written or read (serde has no way to
/// hand [`Moved`] a context; wasm has one thread, and writing or reading
/// a message never awaits).
#[derive(Default)]
struct Carried {
    arrays: Vec<JsValue>,
    buffers: Vec<JsValue>,
}

thread_local! {
    static CARRIED: RefCell<Carried> = RefCell::new(Carried::default());
}

impl<T: Transferable> Serialize for Moved<T> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let place = CARRIED.with(|c| {
            let mut c = c.borrow_mut();
            c.buffers.push(self.0.buffer().into());
            c.arrays.push(self.0.clone().into());
            c.arrays.len() - 1
        });
        s.serialize_u64(place as u64)
    }
}

impl<'de, T: Transferable> Deserialize<'de> for Moved<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let place = usize::deserialize(d)?;
        let array = CARRIED
            .with(|c| c.borrow().arrays.get(place).cloned())
            .ok_or_else(|| D::Error::custom(format!("the message carries no array {place}")))?;
        array
            .dyn_into::<T>()
            .map(Moved)
            .map_err(|_| D::Error::custom(format!("the message's array {place} has another type")))
    }
}

/// Why a message could not be read.
#[derive(Debug)]
pub enum ProtocolError {
    /// Not an array that starts with a string.
    NotAMessage,
    /// The JSON does not match the enum (or names an array it lacks).
    Json(serde_json::Error),
}

impl fmt::Display for ProtocolError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ProtocolError::NotAMessage => f.write_str("it is not a message of mapit's"),
            ProtocolError::Json(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for ProtocolError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            ProtocolError::NotAMessage => None,
            ProtocolError::Json(e) => Some(e),
        }
    }
}

/// `m`'s JSON and the arrays it moves (arrays, then their buffers).
fn to_json<M: Serialize>(m: &M) -> (String, Carried) {
    CARRIED.with(|c| c.take());
    // The enums hold strings, numbers and `Moved` only: nothing that JSON
    // cannot say.
    let json = serde_json::to_string(m).expect("a protocol message is JSON");
    (json, CARRIED.with(|c| c.take()))
}

/// The message in `json`, its [`Moved`] arrays taken from `arrays`.
fn from_json<M: DeserializeOwned>(json: &str, arrays: Vec<JsValue>) -> Result<M, ProtocolError> {
    CARRIED.with(|c| {
        *c.borrow_mut() = Carried {
            arrays,
            buffers: Vec::new(),
        }
    });
    // `from_slice`, as the other JSON readers in the app: one copy of the
    // parser in the wasm.
    let m = serde_json::from_slice(json.as_bytes()).map_err(ProtocolError::Json);
    CARRIED.with(|c| c.take());
    m
}

/// `m` as it is posted, and its transfer list.
fn encode<M: Serialize>(m: &M) -> (Array, Array) {
    let (json, carried) = to_json(m);
    let message = Array::new();
    message.push(&json.into());
    for a in &carried.arrays {
        message.push(a);
    }
    let transfer = carried.buffers.iter().collect();
    (message, transfer)
}

/// The message posted as `data`.
fn decode<M: DeserializeOwned>(data: JsValue) -> Result<M, ProtocolError> {
    let message: Array = data.dyn_into().map_err(|_| ProtocolError::NotAMessage)?;
    let json = message
        .get(0)
        .as_string()
        .ok_or(ProtocolError::NotAMessage)?;
    from_json(&json, message.iter().skip(1).collect())
}

impl ToWorker {
    /// Posts the request to `worker`, its arrays transferred.
    pub fn post(&self, worker: &web_sys::Worker) -> Result<(), JsValue> {
        let (message, transfer) = encode(self);
        worker.post_message_with_transfer(&message, &transfer)
    }

    /// The request a `message` event of the worker's carries.
    pub fn read(data: JsValue) -> Result<ToWorker, ProtocolError> {
        decode(data)
    }
}

impl FromWorker {
    /// Posts the message to the page, from the worker's `scope`.
    pub fn post(&self, scope: &web_sys::DedicatedWorkerGlobalScope) -> Result<(), JsValue> {
        let (message, transfer) = encode(self);
        scope.post_message_with_transfer(&message, &transfer)
    }

    /// The message a `message` event on the page's worker carries.
    pub fn read(data: JsValue) -> Result<FromWorker, ProtocolError> {
        decode(data)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn round_trip<M: Serialize + DeserializeOwned>(m: &M) -> M {
        let (json, carried) = to_json(m);
        assert!(carried.arrays.is_empty());
        from_json(&json, Vec::new()).unwrap()
    }

    #[test]
    fn messages_without_arrays_round_trip() {
        let loaded = Loaded {
            backend: "webgpu".into(),
            note: "Running on the GPU.".into(),
            depth: 2,
            width: 128,
            size: 1 << 40,
            from_cache: true,
            weight_storage: "mixed".into(),
            threads: 4,
        };
        match round_trip(&FromWorker::Ready(loaded.clone())) {
            FromWorker::Ready(l) => assert_eq!(l, loaded),
            _ => panic!("not ready"),
        }
        match round_trip(&FromWorker::Progress {
            got: u64::MAX - 1,
            total: None,
        }) {
            FromWorker::Progress { got, total } => assert_eq!((got, total), (u64::MAX - 1, None)),
            _ => panic!("not progress"),
        }
        match round_trip(&FromWorker::Failed {
            id: LOADING,
            message: "no weights".into(),
        }) {
            FromWorker::Failed { id, message } => assert_eq!((id, &*message), (0, "no weights")),
            _ => panic!("not failed"),
        }
        match round_trip(&ToWorker::Load {
            weights: WeightsFrom::Url("https://example.org/m.ckpt".into()),
            source: "m.ckpt".into(),
            cpu: true,
            threads: Some(3),
        }) {
            ToWorker::Load {
                weights: WeightsFrom::Url(u),
                source,
                cpu,
                threads,
            } => assert_eq!(
                (&*u, &*source, cpu, threads),
                ("https://example.org/m.ckpt", "m.ckpt", true, Some(3))
            ),
            _ => panic!("not a load from a URL"),
        }
        assert!(matches!(
            round_trip(&FromWorker::Started),
            FromWorker::Started
        ));
    }

    #[test]
    fn the_camera_crosses_whole() {
        #[derive(Serialize, Deserialize)]
        struct Wrapped(#[serde(with = "CameraFields")] ModelCamera);
        let camera = ModelCamera {
            width: 512,
            height: 384,
            fx: 400.5,
            fy: 401.25,
            cx: 255.5,
            cy: 191.5,
        };
        assert_eq!(round_trip(&Wrapped(camera)).0, camera);
    }

    #[test]
    fn a_missing_array_is_an_error() {
        let json = r#"{"Predict":{"id":7,"camera":{"width":512,"height":384,
            "fx":400.5,"fy":401.25,"cx":255.5,"cy":191.5},"image":0}}"#;
        let e = from_json::<ToWorker>(json, Vec::new()).err().unwrap();
        assert!(e.to_string().contains("no array 0"), "{e}");
    }

    #[test]
    fn junk_is_an_error() {
        assert!(matches!(
            from_json::<FromWorker>(r#"{"Shout":{}}"#, Vec::new()),
            Err(ProtocolError::Json(_))
        ));
    }
}
