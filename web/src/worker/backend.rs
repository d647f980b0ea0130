//! Which backend runs Mapper in the worker, and the note the page shows
//! about it: WebGPU where the browser offers an adapter and the model
//! starts on it, else the CPU backend, with the reason said. Split from
//! the worker's message loop because the choice has its own failure
//! modes (no `navigator.gpu`, no adapter, a device that fails) that the
//! note must name.

use mapit_mapper::wgpu::{api, request_device, GpuBackend, GpuError, WeightStorage};
use mapit_mapper::{CpuBackend, Weights};
use wasm_bindgen::JsValue;

/// A started model.
pub(super) enum Backend {
    Gpu(Box<GpuBackend>),
    Cpu(Box<CpuBackend>),
}

impl Backend {
    /// What the page calls the backend (`webgpu`/`cpu`) and how it keeps
    /// the weight matrices (`f16`, `mixed`: f16 where exact, a converted
    /// file's transformer with the decoder's BatchNorm-folded convolutions
    /// in f32; or `f32`).
    pub(super) fn names(&self) -> (&'static str, &'static str) {
        match self {
            Backend::Gpu(g) => ("webgpu", storage_name(g.weight_storage())),
            Backend::Cpu(_) => ("cpu", "f32"),
        }
    }
}

fn storage_name(s: WeightStorage) -> &'static str {
    match s.f16_matrices {
        0 => "f32",
        k if k == s.matrices => "f16",
        _ => "mixed",
    }
}

fn has_webgpu() -> bool {
    let get = |o: &JsValue, k: &str| js_sys::Reflect::get(o, &k.into()).ok();
    get(&js_sys::global(), "navigator")
        .and_then(|nav| get(&nav, "gpu"))
        .is_some_and(|gpu| !gpu.is_undefined() && !gpu.is_null())
}

/// The WebGPU device, or why the CPU backend runs instead.
pub(super) async fn open_device(force_cpu: bool) -> Result<(api::Device, api::Queue), String> {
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
/// the CPU backend (on `threads` threads where the build has them), with
/// the note the page shows and the CPU's thread count.
pub(super) async fn start(
    weights: &Weights,
    device: Result<(api::Device, api::Queue), String>,
    threads: Option<usize>,
) -> (Backend, String, usize) {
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
                        1,
                    );
                }
                Err(e) => format!("WebGPU could not start ({e})"),
            }
        }
    };
    let (n, on) = cpu_threads(threads).await;
    (
        Backend::Cpu(Box::new(CpuBackend::new(weights))),
        format!(
            "Running on the CPU in WebAssembly{}, {on}, in a Web Worker (the page stays \
             responsive, but the GPU is much faster): {why_cpu}.",
            if cfg!(feature = "relaxed-simd") {
                " with relaxed SIMD"
            } else if cfg!(target_feature = "simd128") {
                " with SIMD"
            } else {
                ""
            }
        ),
        n,
    )
}

/// The CPU backend's thread pool, and how the note says it.
#[cfg(feature = "threads")]
async fn cpu_threads(wanted: Option<usize>) -> (usize, String) {
    let n = wanted
        .unwrap_or_else(super::pool::available)
        .clamp(1, super::pool::MAX_THREADS);
    match super::pool::start(n).await {
        (1, None) => (1, "on one thread".into()),
        (n, None) => (n, format!("on {n} threads")),
        (n, Some(why)) => (n, format!("on {n} thread(s) ({why})")),
    }
}

/// The build without threads (no shared memory: the page is not
/// cross-origin isolated, or the threaded build is missing).
#[cfg(not(feature = "threads"))]
async fn cpu_threads(_: Option<usize>) -> (usize, String) {
    (1, "on one thread".into())
}
