//! The device the backend runs on: limit checks, buffer creation and
//! readback, shared by the model and the single-kernel API (recording is
//! [`super::recorder`]'s).
//!
//! Readback never blocks on wasm: the mapping callback completes a small
//! future, and only native builds drive the device with a blocking poll
//! (the browser polls on its own).

use std::future::Future;
use std::pin::Pin;
use std::sync::{Arc, Mutex};
use std::task::{Context, Poll, Waker};

use ::wgpu::util::DeviceExt;

use super::error::{from_wgpu, GpuError};

/// Invocations per workgroup of every kernel (WebGPU's default maximum).
pub(crate) const WORKGROUP: u32 = 256;

/// Tunables of the GPU backend.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GpuOptions {
    /// Upper bound in bytes for the attention score buffer. Queries are
    /// processed in chunks of rows so that `heads × rows × tokens` scores fit;
    /// the device's `max_storage_buffer_binding_size` caps it further. The
    /// default, 32 MiB, splits ViT-B at 512² (12 × 1301² scores, 81 MB)
    /// into three chunks.
    pub attention_scratch_bytes: u64,
    /// How the matrices of the weights (linear, convolution and
    /// patch-embedding weights: nearly all of the model's bytes) are kept on
    /// the device. Biases, norms and activations are always f32.
    pub weights: WeightPrecision,
}

impl Default for GpuOptions {
    fn default() -> Self {
        Self {
            attention_scratch_bytes: 32 << 20,
            weights: WeightPrecision::Auto,
        }
    }
}

/// The storage of the weight matrices on the device. f16 needs WebGPU's
/// `shader-f16` feature ([`request_device`] asks for it where the adapter
/// has it); without it every choice is f32. Products always accumulate in
/// f32.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum WeightPrecision {
    /// f16 for each matrix whose values are all exactly f16 (weights from an
    /// f16 file, such as `mapit weights convert --f16` or the browser app's
    /// converted cache), f32 for the rest: half the memory where that loses
    /// nothing, so results equal the f32 CPU backend's on the same weights.
    #[default]
    Auto,
    /// f16 for every matrix, rounding (to nearest even) what is not exact.
    F16,
    /// f32 everywhere.
    F32,
}

/// A weight matrix on the device, in the precision it was kept in.
#[derive(Debug)]
pub(crate) struct Matrix {
    pub(crate) buf: ::wgpu::Buffer,
    /// f16 values (the product reads it with the f16-weight kernels).
    pub(crate) half: bool,
}

/// Opens the default adapter (high-performance preference) with WebGPU's
/// default limits, which the backend is designed to fit, and its
/// `shader-f16` feature where it has one, and returns its device, queue and
/// description.
pub async fn request_device(
) -> Result<(::wgpu::Device, ::wgpu::Queue, ::wgpu::AdapterInfo), GpuError> {
    let instance =
        ::wgpu::Instance::new(::wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let adapter = instance
        .request_adapter(&::wgpu::RequestAdapterOptions {
            power_preference: ::wgpu::PowerPreference::HighPerformance,
            ..Default::default()
        })
        .await
        .map_err(|e| GpuError::NoAdapter(e.to_string()))?;
    let info = adapter.get_info();
    let (device, queue) = adapter
        .request_device(&::wgpu::DeviceDescriptor {
            label: Some("mapit-mapper"),
            // f16 weights where the adapter can (see `WeightPrecision`).
            required_features: adapter.features() & ::wgpu::Features::SHADER_F16,
            required_limits: ::wgpu::Limits::default(),
            ..Default::default()
        })
        .await
        .map_err(|e| GpuError::RequestDevice(e.to_string()))?;
    Ok((device, queue, info))
}

/// A device with its limits checked, plus the helpers every op uses.
#[derive(Debug)]
pub(crate) struct Gpu {
    pub(crate) device: ::wgpu::Device,
    pub(crate) queue: ::wgpu::Queue,
    pub(crate) limits: ::wgpu::Limits,
    pub(crate) options: GpuOptions,
    /// Bound where a kernel's optional operand is unused.
    dummy: ::wgpu::Buffer,
}

fn need(what: &str, limit: &'static str, needed: u64, available: u64) -> Result<(), GpuError> {
    if needed > available {
        return Err(GpuError::Limit {
            what: what.to_string(),
            limit,
            needed,
            available,
        });
    }
    Ok(())
}

impl Gpu {
    /// Checks the device can run the kernels at all (workgroup shape and
    /// memory, bindings per kernel).
    pub(crate) fn new(
        device: ::wgpu::Device,
        queue: ::wgpu::Queue,
        options: GpuOptions,
    ) -> Result<Self, GpuError> {
        let l = device.limits();
        let k = "the kernels";
        need(
            k,
            "max_compute_invocations_per_workgroup",
            256,
            l.max_compute_invocations_per_workgroup.into(),
        )?;
        need(
            k,
            "max_compute_workgroup_size_x",
            256,
            l.max_compute_workgroup_size_x.into(),
        )?;
        need(
            k,
            "max_compute_workgroup_size_y",
            16,
            l.max_compute_workgroup_size_y.into(),
        )?;
        // The matrix product stages two 64×16 tiles.
        need(
            k,
            "max_compute_workgroup_storage_size",
            8192,
            l.max_compute_workgroup_storage_size.into(),
        )?;
        need(
            k,
            "max_storage_buffers_per_shader_stage",
            6,
            l.max_storage_buffers_per_shader_stage.into(),
        )?;
        need(
            k,
            "max_uniform_buffer_binding_size",
            128,
            l.max_uniform_buffer_binding_size,
        )?;
        let dummy = device.create_buffer(&::wgpu::BufferDescriptor {
            label: Some("unused operand"),
            size: 16,
            usage: ::wgpu::BufferUsages::STORAGE,
            mapped_at_creation: false,
        });
        Ok(Self {
            device,
            queue,
            limits: l,
            options,
            dummy,
        })
    }

    /// The largest storage buffer a kernel can bind, in bytes.
    pub(crate) fn max_binding(&self) -> u64 {
        self.limits
            .max_storage_buffer_binding_size
            .min(self.limits.max_buffer_size)
    }

    fn check_bytes(&self, what: &str, bytes: u64) -> Result<(), GpuError> {
        need(what, "max_buffer_size", bytes, self.limits.max_buffer_size)?;
        need(
            what,
            "max_storage_buffer_binding_size",
            bytes,
            self.limits.max_storage_buffer_binding_size,
        )
    }

    /// Bytes of `len` f32 values; bindings must not be empty.
    fn size_of(len: usize) -> u64 {
        4 * len.max(4) as u64
    }

    /// An uninitialised storage buffer of `len` f32 values.
    pub(crate) fn storage(&self, what: &str, len: usize) -> Result<::wgpu::Buffer, GpuError> {
        let size = Self::size_of(len);
        self.check_bytes(what, size)?;
        Ok(self.device.create_buffer(&::wgpu::BufferDescriptor {
            label: Some(what),
            size,
            usage: ::wgpu::BufferUsages::STORAGE
                | ::wgpu::BufferUsages::COPY_SRC
                | ::wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        }))
    }

    /// A storage buffer holding `data` (f32 or u32 words).
    pub(crate) fn upload<T: bytemuck::Pod>(
        &self,
        what: &str,
        data: &[T],
    ) -> Result<::wgpu::Buffer, GpuError> {
        let bytes: &[u8] = bytemuck::cast_slice(data);
        if bytes.len() < 16 {
            let buf = self.storage(what, 4)?;
            self.queue.write_buffer(&buf, 0, bytes);
            return Ok(buf);
        }
        self.check_bytes(what, bytes.len() as u64)?;
        Ok(self
            .device
            .create_buffer_init(&::wgpu::util::BufferInitDescriptor {
                label: Some(what),
                contents: bytes,
                usage: ::wgpu::BufferUsages::STORAGE
                    | ::wgpu::BufferUsages::COPY_SRC
                    | ::wgpu::BufferUsages::COPY_DST,
            }))
    }

    /// Whether weight matrices may be kept as f16: the device reads f16
    /// and [`GpuOptions::weights`] does not ask for f32. Decides both the
    /// uploads and whether the f16-weight products are compiled.
    pub(crate) fn f16_weights(&self) -> bool {
        self.options.weights != WeightPrecision::F32
            && self
                .device
                .features()
                .contains(::wgpu::Features::SHADER_F16)
    }

    /// A weight matrix (the product's B operand) in the precision
    /// [`GpuOptions::weights`] asks for, where the device allows it.
    pub(crate) fn upload_matrix(&self, what: &str, data: &[f32]) -> Result<Matrix, GpuError> {
        let halves: Option<Vec<u16>> = if !self.f16_weights() {
            None
        } else if self.options.weights == WeightPrecision::F16 {
            Some(data.iter().map(|&v| crate::dtype::f32_to_f16(v)).collect())
        } else {
            // `Auto`: converted and checked in one pass, which the first
            // inexact value stops.
            data.iter()
                .map(|&v| crate::dtype::to_f16_exact(v))
                .collect()
        };
        let Some(mut halves) = halves else {
            return Ok(Matrix {
                buf: self.upload(what, data)?,
                half: false,
            });
        };
        // Two halves per word; an odd count gets a zero that is never read.
        if halves.len() % 2 == 1 {
            halves.push(0);
        }
        Ok(Matrix {
            buf: self.upload(what, &halves)?,
            half: true,
        })
    }

    /// A uniform buffer with a kernel's parameters.
    pub(crate) fn uniform<T: bytemuck::Pod>(&self, params: &T) -> ::wgpu::Buffer {
        self.device
            .create_buffer_init(&::wgpu::util::BufferInitDescriptor {
                label: Some("params"),
                contents: bytemuck::bytes_of(params),
                usage: ::wgpu::BufferUsages::UNIFORM,
            })
    }

    /// The placeholder for unused operands.
    pub(crate) fn dummy(&self) -> &::wgpu::Buffer {
        &self.dummy
    }

    /// Workgroups for `total` invocations of a 1-D kernel, folded into two
    /// dimensions past the per-dimension limit (kernels rebuild the linear
    /// index from `num_workgroups`).
    pub(crate) fn groups_1d(&self, what: &str, total: usize) -> Result<[u32; 3], GpuError> {
        self.groups_rows(what, total.div_ceil(WORKGROUP as usize))
    }

    /// `rows` workgroups (one per row), folded like [`Self::groups_1d`].
    pub(crate) fn groups_rows(&self, what: &str, rows: usize) -> Result<[u32; 3], GpuError> {
        let max = u64::from(self.limits.max_compute_workgroups_per_dimension);
        let rows = rows.max(1) as u64;
        let x = rows.min(max);
        let y = rows.div_ceil(x);
        need(what, "max_compute_workgroups_per_dimension", y, max)?;
        Ok([x as u32, y as u32, 1])
    }

    /// Checks a 3-D grid against the per-dimension limit.
    pub(crate) fn groups_3d(&self, what: &str, g: [usize; 3]) -> Result<[u32; 3], GpuError> {
        let max = u64::from(self.limits.max_compute_workgroups_per_dimension);
        for v in g {
            need(what, "max_compute_workgroups_per_dimension", v as u64, max)?;
        }
        Ok([g[0].max(1) as u32, g[1].max(1) as u32, g[2].max(1) as u32])
    }

    /// A new command encoder.
    pub(crate) fn encoder(&self) -> ::wgpu::CommandEncoder {
        self.device
            .create_command_encoder(&::wgpu::CommandEncoderDescriptor::default())
    }

    /// Starts capturing validation and out-of-memory errors. The scope must
    /// be ended on the same thread without an `.await` in between (wgpu's
    /// scopes are thread-local), so encoding stays synchronous.
    pub(crate) fn scope(&self) -> Scope {
        let oom = self
            .device
            .push_error_scope(::wgpu::ErrorFilter::OutOfMemory);
        let validation = self
            .device
            .push_error_scope(::wgpu::ErrorFilter::Validation);
        // Field order drops `validation` first, the reverse of the pushes.
        Scope { validation, oom }
    }

    /// Copies the first `len` values of each buffer back to the host, after
    /// everything submitted so far.
    pub(crate) async fn read(
        &self,
        buffers: &[(&::wgpu::Buffer, usize)],
    ) -> Result<Vec<Vec<f32>>, GpuError> {
        // One staging buffer, regions 256-byte aligned (copy and map
        // alignment are 4 and 8).
        let mut offsets = Vec::with_capacity(buffers.len());
        let mut total = 0u64;
        for (_, len) in buffers {
            offsets.push(total);
            total += (4 * *len as u64).div_ceil(256) * 256;
        }
        let total = total.max(256);
        need(
            "readback",
            "max_buffer_size",
            total,
            self.limits.max_buffer_size,
        )?;
        let scope = self.scope();
        let staging = self.device.create_buffer(&::wgpu::BufferDescriptor {
            label: Some("readback"),
            size: total,
            usage: ::wgpu::BufferUsages::MAP_READ | ::wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut enc = self.encoder();
        for ((buf, len), &off) in buffers.iter().zip(&offsets) {
            if *len > 0 {
                enc.copy_buffer_to_buffer(buf, 0, &staging, off, Some(4 * *len as u64));
            }
        }
        self.queue.submit([enc.finish()]);
        let (tx, rx) = oneshot();
        staging
            .slice(..)
            .map_async(::wgpu::MapMode::Read, move |r| tx.send(r));
        scope.end().await?;
        #[cfg(not(target_arch = "wasm32"))]
        self.device
            .poll(::wgpu::PollType::wait_indefinitely())
            .map_err(|e| GpuError::Readback(e.to_string()))?;
        match rx.await {
            Some(Ok(())) => {}
            Some(Err(e)) => return Err(GpuError::Readback(e.to_string())),
            None => return Err(GpuError::Readback("the device dropped the mapping".into())),
        }
        let out = {
            let view = staging
                .slice(..)
                .get_mapped_range()
                .map_err(|e| GpuError::Readback(e.to_string()))?;
            buffers
                .iter()
                .zip(&offsets)
                .map(|((_, len), &off)| {
                    let bytes = &view[off as usize..off as usize + 4 * len];
                    bytes
                        .chunks_exact(4)
                        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                        .collect()
                })
                .collect()
        };
        staging.unmap();
        Ok(out)
    }
}

/// Captured errors of one synchronous stretch of work (see [`Gpu::scope`]).
pub(crate) struct Scope {
    validation: ::wgpu::ErrorScopeGuard,
    oom: ::wgpu::ErrorScopeGuard,
}

impl Scope {
    /// Pops both scopes now; the future reports the first error captured.
    pub(crate) fn end(self) -> impl Future<Output = Result<(), GpuError>> {
        let validation = self.validation.pop();
        let oom = self.oom.pop();
        async move {
            if let Some(e) = validation.await {
                return Err(from_wgpu(e));
            }
            if let Some(e) = oom.await {
                return Err(from_wgpu(e));
            }
            Ok(())
        }
    }
}

/// State shared by the two halves of [`oneshot`].
struct Slot<T> {
    value: Option<T>,
    closed: bool,
    waker: Option<Waker>,
}

/// Sending half: completes the receiver once, or closes it when dropped.
struct Sender<T>(Arc<Mutex<Slot<T>>>);

/// Receiving half: resolves to the value, or `None` if the sender was
/// dropped without sending (e.g. the device was lost).
struct Receiver<T>(Arc<Mutex<Slot<T>>>);

/// A single-value channel whose receiver is a future: the buffer-mapping
/// callback runs on whatever thread polls the device (or the browser's
/// event loop), and the caller just awaits.
fn oneshot<T>() -> (Sender<T>, Receiver<T>) {
    let slot = Arc::new(Mutex::new(Slot {
        value: None,
        closed: false,
        waker: None,
    }));
    (Sender(slot.clone()), Receiver(slot))
}

impl<T> Sender<T> {
    fn send(self, value: T) {
        if let Ok(mut s) = self.0.lock() {
            s.value = Some(value);
        }
    }
}

impl<T> Drop for Sender<T> {
    fn drop(&mut self) {
        if let Ok(mut s) = self.0.lock() {
            s.closed = true;
            if let Some(w) = s.waker.take() {
                w.wake();
            }
        }
    }
}

impl<T> Future for Receiver<T> {
    type Output = Option<T>;

    fn poll(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<Option<T>> {
        let Ok(mut s) = self.0.lock() else {
            return Poll::Ready(None);
        };
        if let Some(v) = s.value.take() {
            return Poll::Ready(Some(v));
        }
        if s.closed {
            return Poll::Ready(None);
        }
        s.waker = Some(cx.waker().clone());
        Poll::Pending
    }
}
