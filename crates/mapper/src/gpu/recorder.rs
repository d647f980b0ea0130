//! Recording the model's operators: a [`Recorder`] holds the device, the
//! compiled pipelines and the command encoder, and each operator is a
//! method that checks its sizes against the device, fills the kernel's
//! parameters and records one or a few dispatches. Buffers hold f32
//! values, except weight matrices kept as f16 ([`Matrix`]).
//!
//! Shared by [`super::GpuBackend`] and the single-kernel [`super::Kernels`],
//! so what the per-kernel tests check is exactly what the model runs.

use bytemuck::{Pod, Zeroable};

use super::context::{Gpu, Matrix};
use super::conv::GpuConv;
use super::error::GpuError;
use super::operand::{ALoad, Epilogue, View};
use super::pipelines::Pipelines;
use crate::ops::resize::linear_indices;

type Buffer = ::wgpu::Buffer;

/// Tile of the matrix-product kernel (rows and columns).
const TILE: usize = 64;

/// Mirrors `struct Gemm` in `kernels/gemm.wgsl`.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, Pod, Zeroable)]
struct GemmParams {
    m: u32,
    n: u32,
    k: u32,
    flags: u32,
    a_off: u32,
    a_sm: u32,
    a_sk: u32,
    a_sz: u32,
    b_off: u32,
    b_sk: u32,
    b_sn: u32,
    b_sz: u32,
    c_off: u32,
    ldc: u32,
    c_sz: u32,
    aux_off: u32,
    ldaux: u32,
    alpha: f32,
    _p0: u32,
    _p1: u32,
    in_h: u32,
    in_w: u32,
    cin: u32,
    kw: u32,
    stride: u32,
    pad: u32,
    out_w: u32,
    in_row: u32,
}

/// Four parameter words.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct Quad {
    a: u32,
    b: u32,
    c: u32,
    d: u32,
}

/// Eight parameter words.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct Oct {
    a: [u32; 4],
    b: [u32; 4],
}

fn u(v: usize) -> u32 {
    // Every index is bounded by a buffer that passed the binding-size check
    // (< 4 GiB), so it fits.
    v as u32
}

/// Sizes of `batch` matrix products of `m × k` by `k × n`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct GemmDims {
    pub(crate) m: usize,
    pub(crate) n: usize,
    pub(crate) k: usize,
    pub(crate) batch: usize,
}

/// Operators being recorded into one command encoder.
pub(crate) struct Recorder<'a> {
    gpu: &'a Gpu,
    pipes: &'a Pipelines,
    enc: ::wgpu::CommandEncoder,
}

impl<'a> Recorder<'a> {
    /// Starts recording on `gpu` with its compiled `pipes`.
    pub(crate) fn new(gpu: &'a Gpu, pipes: &'a Pipelines) -> Self {
        Self {
            gpu,
            pipes,
            enc: gpu.encoder(),
        }
    }

    /// The device (for buffers the caller creates).
    pub(crate) fn gpu(&self) -> &'a Gpu {
        self.gpu
    }

    /// The compiled kernels (for the model's own dispatches).
    pub(crate) fn pipelines(&self) -> &'a Pipelines {
        self.pipes
    }

    /// Submits what is recorded so far and goes on in a new command buffer,
    /// so that no single submission grows long.
    pub(crate) fn submit(&mut self) {
        let enc = std::mem::replace(&mut self.enc, self.gpu.encoder());
        self.gpu.queue.submit([enc.finish()]);
    }

    /// Submits the rest of the recording.
    pub(crate) fn finish(self) {
        self.gpu.queue.submit([self.enc.finish()]);
    }

    /// Records one dispatch; `buffers[i]` is bound at `@binding(i)`.
    pub(crate) fn dispatch(
        &mut self,
        pipeline: &::wgpu::ComputePipeline,
        buffers: &[&Buffer],
        groups: [u32; 3],
    ) {
        let entries: Vec<::wgpu::BindGroupEntry<'_>> = buffers
            .iter()
            .enumerate()
            .map(|(i, b)| ::wgpu::BindGroupEntry {
                binding: i as u32,
                resource: b.as_entire_binding(),
            })
            .collect();
        let bind = self
            .gpu
            .device
            .create_bind_group(&::wgpu::BindGroupDescriptor {
                label: None,
                layout: &pipeline.get_bind_group_layout(0),
                entries: &entries,
            });
        let mut pass = self
            .enc
            .begin_compute_pass(&::wgpu::ComputePassDescriptor::default());
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, &bind, &[]);
        pass.dispatch_workgroups(groups[0], groups[1], groups[2]);
    }

    /// `C[z] = epilogue(A[z]·B[z])` for the products `dims`; C is written
    /// at `c.off + z·c.batch + i·c.si + j`.
    pub(crate) fn gemm(
        &mut self,
        dims: GemmDims,
        a: ALoad<'_>,
        b: View<'_>,
        c: View<'_>,
        epi: Epilogue<'_>,
    ) -> Result<(), GpuError> {
        let GemmDims { m, n, k, batch } = dims;
        if m == 0 || n == 0 || batch == 0 {
            return Ok(());
        }
        let (gpu, p) = (self.gpu, self.pipes);
        let groups = gpu.groups_3d(
            "matrix product",
            [n.div_ceil(TILE), m.div_ceil(TILE), batch],
        )?;
        let mut q = GemmParams {
            m: u(m),
            n: u(n),
            k: u(k),
            flags: epi.flags(),
            b_off: u(b.off),
            b_sk: u(b.si),
            b_sn: u(b.sj),
            b_sz: u(b.batch),
            c_off: u(c.off),
            ldc: u(c.si),
            c_sz: u(c.batch),
            alpha: epi.alpha,
            ..Default::default()
        };
        if let Some(aux) = epi.aux {
            q.aux_off = u(aux.off);
            q.ldaux = u(aux.si);
        }
        let half = match (b.half, &p.half) {
            (false, _) => None,
            (true, Some(h)) => Some(h),
            (true, None) => {
                return Err(GpuError::Validation(
                    "f16 weights on a device without shader-f16".into(),
                ))
            }
        };
        let (pipeline, abuf) = match a {
            ALoad::Matrix(v) => {
                q.a_off = u(v.off);
                q.a_sm = u(v.si);
                q.a_sk = u(v.sj);
                q.a_sz = u(v.batch);
                (half.map_or(&p.gemm, |h| &h.gemm), v.buf)
            }
            ALoad::Conv {
                buf,
                kernel,
                h,
                w,
                out_w,
            } => {
                (q.in_h, q.in_w, q.cin, q.kw) = (u(h), u(w), u(kernel.cin), u(kernel.k));
                (q.stride, q.pad) = (u(kernel.stride), u(kernel.pad));
                (q.out_w, q.in_row) = (u(out_w), u(w));
                (half.map_or(&p.conv, |h| &h.conv), buf)
            }
            ALoad::Patch {
                buf,
                h,
                w,
                patch,
                out_w,
            } => {
                (q.in_h, q.in_w, q.kw, q.out_w) = (u(h), u(w), u(patch), u(out_w));
                (half.map_or(&p.patch, |h| &h.patch), buf)
            }
        };
        let params = gpu.uniform(&q);
        let d = gpu.dummy();
        self.dispatch(
            pipeline,
            &[
                &params,
                abuf,
                b.buf,
                epi.bias.unwrap_or(d),
                epi.residual_gamma.unwrap_or(d),
                epi.aux.map_or(d, |v| v.buf),
                c.buf,
            ],
            groups,
        );
        Ok(())
    }

    /// `y = x·Wᵀ + b` for row-major `x` (`m × k`) and a PyTorch `(n, k)`
    /// weight.
    pub(crate) fn linear(
        &mut self,
        x: View<'_>,
        m: usize,
        w: &Matrix,
        (k, n): (usize, usize),
        y: View<'_>,
        epi: Epilogue<'_>,
    ) -> Result<(), GpuError> {
        let dims = GemmDims { m, n, k, batch: 1 };
        self.gemm(dims, ALoad::Matrix(x), View::matrix(w, k), y, epi)
    }

    /// Softmax in place over `rows` contiguous rows of `len` values at `off`.
    pub(crate) fn softmax_rows(
        &mut self,
        x: &Buffer,
        off: usize,
        rows: usize,
        len: usize,
    ) -> Result<(), GpuError> {
        if rows == 0 || len == 0 {
            return Ok(());
        }
        let groups = self.gpu.groups_rows("softmax", rows)?;
        let params = self.gpu.uniform(&Quad {
            a: u(rows),
            b: u(len),
            c: u(off),
            d: 0,
        });
        self.dispatch(&self.pipes.softmax, &[&params, x], groups);
        Ok(())
    }

    /// LayerNorm of `rows` rows of `d` values from `x` (at `in_off`) into
    /// `y` (at `out_off`).
    pub(crate) fn layer_norm(
        &mut self,
        (x, in_off): (&Buffer, usize),
        (rows, d): (usize, usize),
        (gamma, beta): (&Buffer, &Buffer),
        eps: f32,
        (y, out_off): (&Buffer, usize),
    ) -> Result<(), GpuError> {
        if rows == 0 {
            return Ok(());
        }
        let groups = self.gpu.groups_rows("layer norm", rows)?;
        let params = self.gpu.uniform(&Oct {
            a: [u(rows), u(d), u(in_off), u(out_off)],
            b: [eps.to_bits(), 0, 0, 0],
        });
        self.dispatch(
            &self.pipes.layer_norm,
            &[&params, x, gamma, beta, y],
            groups,
        );
        Ok(())
    }

    /// GELU in place on the first `len` values.
    pub(crate) fn gelu(&mut self, x: &Buffer, len: usize) -> Result<(), GpuError> {
        let groups = self.gpu.groups_1d("gelu", len)?;
        let params = self.gpu.uniform(&Quad {
            a: u(len),
            b: 0,
            c: 0,
            d: 0,
        });
        self.dispatch(&self.pipes.gelu, &[&params, x], groups);
        Ok(())
    }

    /// Multi-head self-attention of `n` tokens from the fused `qkv` matrix
    /// (`n × 3E`, rows `[q | k | v]`, each head-major) into `out` (`n × E`):
    /// per chunk of query rows, scores = (q·kᵀ)/√d for all heads at once, a
    /// row softmax, then scores·v. `scores` must hold `heads × chunk × n`
    /// values (see [`attention_rows`]).
    pub(crate) fn attention(
        &mut self,
        qkv: &Buffer,
        (n, heads, e): (usize, usize, usize),
        scores: &Buffer,
        chunk: usize,
        out: &Buffer,
    ) -> Result<(), GpuError> {
        let d = e / heads.max(1);
        // DINOv2 scales q by d^-1/2 before the product; for d = 64 that is a
        // power of two, so scaling the product instead is bit-identical.
        let alpha = (d as f32).powf(-0.5);
        let mut r0 = 0;
        while r0 < n {
            let rows = chunk.min(n - r0);
            let q = View::rows(qkv, 3 * e).at(r0 * 3 * e).batched(d);
            let kt = View::weight(qkv, 3 * e).at(e).batched(d);
            let s = View::rows(scores, n).batched(rows * n);
            let qk = GemmDims {
                m: rows,
                n,
                k: d,
                batch: heads,
            };
            self.gemm(qk, ALoad::Matrix(q), kt, s, Epilogue::plain().alpha(alpha))?;
            self.softmax_rows(scores, 0, heads * rows, n)?;
            let v = View::rows(qkv, 3 * e).at(2 * e).batched(d);
            let o = View::rows(out, e).at(r0 * e).batched(d);
            let pv = GemmDims {
                m: rows,
                n: d,
                k: n,
                batch: heads,
            };
            self.gemm(pv, ALoad::Matrix(s), v, o, Epilogue::plain())?;
            r0 += rows;
        }
        Ok(())
    }

    /// Convolves the channels-last `h × w × cin` map `x` with `conv` into
    /// `y` (`oh × ow × cout`), adding its bias and then `epi`'s steps;
    /// returns `(oh, ow)`.
    pub(crate) fn conv(
        &mut self,
        conv: &GpuConv,
        x: &Buffer,
        (h, w): (usize, usize),
        y: &Buffer,
        epi: Epilogue<'_>,
    ) -> Result<(usize, usize), GpuError> {
        let (oh, ow) = conv.out_size(h, w)?;
        let kk = conv.kernel.taps();
        let a = if conv.kernel.is_pointwise() {
            ALoad::Matrix(View::rows(x, conv.kernel.cin))
        } else {
            ALoad::Conv {
                buf: x,
                kernel: conv.kernel,
                h,
                w,
                out_w: ow,
            }
        };
        let dims = GemmDims {
            m: oh * ow,
            n: conv.cout,
            k: kk,
            batch: 1,
        };
        self.gemm(
            dims,
            a,
            View::matrix(conv.weight(), kk),
            View::rows(y, conv.cout),
            epi.bias(conv.bias.as_ref()),
        )?;
        Ok((oh, ow))
    }

    /// InstanceNorm in place on a channels-last `hw × c` map, then ReLU or
    /// a skip addition; `stats` must hold `2c` values.
    pub(crate) fn instance_norm(
        &mut self,
        x: &Buffer,
        (hw, c): (usize, usize),
        stats: &Buffer,
        relu: bool,
        skip: Option<&Buffer>,
    ) -> Result<(), GpuError> {
        let gpu = self.gpu;
        let groups = gpu.groups_3d("instance norm", [c, 1, 1])?;
        let params = gpu.uniform(&Quad {
            a: u(hw),
            b: u(c),
            c: crate::decoder::IN_EPS.to_bits(),
            d: 0,
        });
        self.dispatch(&self.pipes.in_stats, &[&params, x, stats], groups);
        let groups = gpu.groups_1d("instance norm", hw * c)?;
        let params = gpu.uniform(&Quad {
            a: u(hw * c),
            b: u(c),
            c: u32::from(relu),
            d: u32::from(skip.is_some()),
        });
        self.dispatch(
            &self.pipes.in_apply,
            &[&params, x, stats, skip.unwrap_or(gpu.dummy())],
            groups,
        );
        Ok(())
    }

    /// Bilinear resize (align_corners=False) of a channels-last `h × w × c`
    /// map into `y` (`oh × ow × c`), plus `skip` if given. `scales` are the
    /// (height, width) input/output ratios PyTorch uses (see
    /// [`linear_indices`]).
    pub(crate) fn resize(
        &mut self,
        x: &Buffer,
        (h, w, c): (usize, usize, usize),
        (oh, ow): (usize, usize),
        scales: (f32, f32),
        skip: Option<&Buffer>,
        y: &Buffer,
    ) -> Result<(), GpuError> {
        if h == 0 || w == 0 {
            return Err(GpuError::Shape("resize of an empty map".into()));
        }
        let gpu = self.gpu;
        let mut table = Vec::with_capacity(3 * (oh + ow));
        for l in linear_indices(h, oh, scales.0)
            .into_iter()
            .chain(linear_indices(w, ow, scales.1))
        {
            table.extend([u(l.i0), u(l.i1), l.lambda.to_bits()]);
        }
        let table = gpu.upload("resize table", &table)?;
        let groups = gpu.groups_1d("resize", oh * ow * c)?;
        let params = gpu.uniform(&Oct {
            a: [u(oh), u(ow), u(c), u(w)],
            b: [u32::from(skip.is_some()), 0, 0, 0],
        });
        self.dispatch(
            &self.pipes.resize,
            &[&params, x, &table, skip.unwrap_or(gpu.dummy()), y],
            groups,
        );
        Ok(())
    }
}

/// Query rows per attention chunk so that `heads × rows × n` scores fit
/// both the configured scratch budget and the device's binding limit.
pub(crate) fn attention_rows(gpu: &Gpu, n: usize, heads: usize) -> Result<usize, GpuError> {
    let budget = gpu.options.attention_scratch_bytes.min(gpu.max_binding());
    let per_row = 4 * (heads * n.max(1)) as u64;
    let rows = (budget / per_row) as usize;
    if rows == 0 {
        return Err(GpuError::Limit {
            what: format!("one row of attention scores ({heads} heads × {n} tokens)"),
            limit: "max_storage_buffer_binding_size",
            needed: per_row,
            available: budget,
        });
    }
    // Whole tiles, unless the chunk is smaller than one.
    let rows = if rows >= TILE {
        rows / TILE * TILE
    } else {
        rows
    };
    Ok(rows.min(n.max(1)))
}
