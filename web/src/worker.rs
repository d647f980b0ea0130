//! Mapper off the page's thread, in a Web Worker: the worker's program
//! (the binary `mapit-worker`, loaded by `mapit-worker_loader.js`) and the
//! page's handle to it ([`Mapper`]), two programs that share only the
//! messages between them.
//!
//! Why a worker: the CPU backend's forward pass with the real ViT-B takes
//! tens of seconds of single-threaded wasm, and assembling, converting and
//! parsing a 350 MB weights file takes seconds too; on the page's thread
//! either freezes the page. The worker downloads the weights itself (by
//! ranges, into the Cache API: `crate::weights`), so they never cross into
//! the page. In the worker the page keeps answering, shows the stage the
//! worker reports, and cancels by terminating the worker (a new one starts
//! and gets the weights again, from the Cache API, without a download).
//! WebGPU works in workers, so both backends run there.
//!
//! Module map: `protocol` (the messages, one enum each way, their large
//! arrays transferred rather than copied), `in_worker` (the worker's
//! message loop: load, predict), `backend` (WebGPU or the CPU, and the
//! note that says which and why), `on_page` (the page's side: start,
//! requests and their answers, cancel), `script` (which of the worker's
//! four builds, SIMD128 or relaxed SIMD, each with or without threads,
//! this browser runs), `pool` (the threaded builds' Web Workers as
//! rayon's thread pool).

mod backend;
mod in_worker;
mod on_page;
#[cfg(feature = "threads")]
mod pool;
mod protocol;
mod script;

pub use in_worker::run;
pub use on_page::{cancel_starting, Mapper, OnFailure, OnProgress, OnStage, Predicted, Source};
pub use protocol::Loaded;
pub use script::has_relaxed_simd;
