//! What can go wrong on the GPU path, as one error type.
//!
//! Device limits are checked before anything is created, so a model or an
//! input that does not fit a (browser) device fails with the limit's name
//! instead of a validation error deep inside wgpu.

use crate::input::ForwardError;

/// Why the GPU backend could not be built or could not run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GpuError {
    /// No WebGPU/Vulkan/Metal/DX12 adapter is available.
    #[error("no GPU adapter found ({0}); on Linux without a GPU install a software Vulkan driver: apt-get install -y mesa-vulkan-drivers")]
    NoAdapter(String),
    /// The adapter refused to open a device.
    #[error("could not open the GPU device: {0}")]
    RequestDevice(String),
    /// A buffer, binding or dispatch exceeds one of the device's limits.
    #[error("{what} needs {needed}, more than the device's {limit} of {available}")]
    Limit {
        /// What was being created.
        what: String,
        /// The name of the `wgpu::Limits` field.
        limit: &'static str,
        /// What the model needs.
        needed: u64,
        /// What the device allows.
        available: u64,
    },
    /// A WGSL kernel failed to compile or its pipeline failed validation.
    #[error("shader `{kernel}` failed: {message}")]
    Shader {
        /// Kernel name.
        kernel: &'static str,
        /// The compiler's or validator's message.
        message: String,
    },
    /// wgpu rejected a command (a bug in this backend, or a lost device).
    #[error("GPU validation error: {0}")]
    Validation(String),
    /// The device ran out of memory.
    #[error("GPU out of memory: {0}")]
    OutOfMemory(String),
    /// Waiting for the GPU or mapping results back failed.
    #[error("reading GPU results back failed: {0}")]
    Readback(String),
    /// Operand sizes disagree (single-kernel API) or weights are malformed.
    #[error("bad operand: {0}")]
    Shape(String),
    /// The input does not fit the model.
    #[error(transparent)]
    Input(#[from] ForwardError),
}

/// Turns a captured wgpu error into ours.
pub(crate) fn from_wgpu(e: ::wgpu::Error) -> GpuError {
    match e {
        ::wgpu::Error::OutOfMemory { .. } => GpuError::OutOfMemory(e.to_string()),
        other => GpuError::Validation(other.to_string()),
    }
}
