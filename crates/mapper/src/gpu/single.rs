//! One operator at a time on host data: upload, record the same op the
//! model records, read back. For checking kernels against the CPU operators
//! and for debugging; the model itself never round-trips through the host.
//! Weights (of products, convolutions, the patch embedding) are kept as
//! [`GpuOptions::weights`] says, as in the model.

use super::context::{Gpu, GpuOptions};
use super::conv::GpuConv;
use super::error::GpuError;
use super::operand::{ALoad, Epilogue, View};
use super::pipelines::Pipelines;
use super::recorder::{attention_rows, GemmDims, Recorder};
use crate::decoder::ConvSpec;

/// The backend's kernels, run one by one on host slices.
#[derive(Debug)]
pub struct Kernels {
    gpu: Gpu,
    pipes: Pipelines,
}

fn check(what: &str, got: usize, want: usize) -> Result<(), GpuError> {
    if got != want {
        return Err(GpuError::Shape(format!(
            "{what} has {got} values, expected {want}"
        )));
    }
    Ok(())
}

impl Kernels {
    /// Compiles the kernels for `device`.
    pub async fn new(
        device: ::wgpu::Device,
        queue: ::wgpu::Queue,
        options: GpuOptions,
    ) -> Result<Self, GpuError> {
        let gpu = Gpu::new(device, queue, options)?;
        let pipes = Pipelines::new(&gpu).await?;
        Ok(Self { gpu, pipes })
    }

    /// Records with `f`, submits, and reads `out` (`len` values) back.
    async fn run(
        &self,
        f: impl FnOnce(&Gpu, &mut Recorder<'_>) -> Result<(::wgpu::Buffer, usize), GpuError>,
    ) -> Result<Vec<f32>, GpuError> {
        let scope = self.gpu.scope();
        let mut rec = Recorder::new(&self.gpu, &self.pipes);
        let recorded = f(&self.gpu, &mut rec);
        if recorded.is_ok() {
            rec.finish();
        }
        scope.end().await?;
        let (out, len) = recorded?;
        let mut v = self.gpu.read(&[(&out, len)]).await?;
        Ok(v.pop().unwrap_or_default())
    }

    /// `a·wᵀ + bias` for row-major `a` (`m × k`) and a PyTorch `(n, k)`
    /// weight `w`.
    pub async fn matmul(
        &self,
        a: &[f32],
        (m, k, n): (usize, usize, usize),
        w: &[f32],
        bias: Option<&[f32]>,
    ) -> Result<Vec<f32>, GpuError> {
        check("a", a.len(), m * k)?;
        check("w", w.len(), n * k)?;
        if let Some(b) = bias {
            check("bias", b.len(), n)?;
        }
        self.run(|g, rec| {
            let (ab, wb) = (g.upload("a", a)?, g.upload_matrix("w", w)?);
            let bb = bias.map(|b| g.upload("bias", b)).transpose()?;
            let c = g.storage("c", m * n)?;
            let epi = Epilogue::plain().bias(bb.as_ref());
            rec.linear(View::rows(&ab, k), m, &wb, (k, n), View::rows(&c, n), epi)?;
            Ok((c, m * n))
        })
        .await
    }

    /// Exact-erf GELU of every value.
    pub async fn gelu(&self, x: &[f32]) -> Result<Vec<f32>, GpuError> {
        self.run(|g, rec| {
            let b = g.upload("x", x)?;
            rec.gelu(&b, x.len())?;
            Ok((b, x.len()))
        })
        .await
    }

    /// Softmax of each row of `len` values.
    pub async fn softmax_rows(&self, x: &[f32], len: usize) -> Result<Vec<f32>, GpuError> {
        if len == 0 || !x.len().is_multiple_of(len) {
            return Err(GpuError::Shape(format!(
                "{} values are not rows of {len}",
                x.len()
            )));
        }
        self.run(|g, rec| {
            let b = g.upload("x", x)?;
            rec.softmax_rows(&b, 0, x.len() / len, len)?;
            Ok((b, x.len()))
        })
        .await
    }

    /// LayerNorm over rows of `gamma.len()` values.
    pub async fn layer_norm(
        &self,
        x: &[f32],
        gamma: &[f32],
        beta: &[f32],
        eps: f32,
    ) -> Result<Vec<f32>, GpuError> {
        let d = gamma.len();
        check("beta", beta.len(), d)?;
        if d == 0 || !x.len().is_multiple_of(d) {
            return Err(GpuError::Shape(format!(
                "{} values are not rows of {d}",
                x.len()
            )));
        }
        self.run(|g, rec| {
            let (xb, gb, bb) = (
                g.upload("x", x)?,
                g.upload("gamma", gamma)?,
                g.upload("beta", beta)?,
            );
            let y = g.storage("y", x.len())?;
            rec.layer_norm((&xb, 0), (x.len() / d, d), (&gb, &bb), eps, (&y, 0))?;
            Ok((y, x.len()))
        })
        .await
    }

    /// Multi-head self-attention (no output projection) of `n` tokens from
    /// a fused `n × 3E` qkv matrix, `heads` heads; returns `n × E`.
    pub async fn attention(
        &self,
        qkv: &[f32],
        n: usize,
        heads: usize,
    ) -> Result<Vec<f32>, GpuError> {
        if n == 0
            || heads == 0
            || !qkv.len().is_multiple_of(3 * n)
            || !(qkv.len() / (3 * n)).is_multiple_of(heads)
        {
            return Err(GpuError::Shape(format!(
                "{} values are not {n} rows of 3 × {heads} heads",
                qkv.len()
            )));
        }
        let e = qkv.len() / (3 * n);
        self.run(|g, rec| {
            let qb = g.upload("qkv", qkv)?;
            let chunk = attention_rows(g, n, heads)?;
            let scores = g.storage("scores", heads * chunk * n)?;
            let out = g.storage("out", n * e)?;
            rec.attention(&qb, (n, heads, e), &scores, chunk, &out)?;
            Ok((out, n * e))
        })
        .await
    }

    /// A convolution of a channels-last `h × w × cin` map with a
    /// PyTorch-layout [`ConvSpec`] (bias, then ReLU if `relu`); returns the
    /// channels-last output and its size.
    pub async fn conv2d(
        &self,
        x: &[f32],
        (h, w): (usize, usize),
        spec: &ConvSpec,
        relu: bool,
    ) -> Result<(Vec<f32>, usize, usize), GpuError> {
        check("x", x.len(), h * w * spec.cin)?;
        let mut size = (0, 0);
        let out = self
            .run(|g, rec| {
                let conv = GpuConv::upload(g, spec, "conv")?;
                let (oh, ow) = conv.out_size(h, w)?;
                size = (oh, ow);
                let xb = g.upload("x", x)?;
                let y = g.storage("y", oh * ow * spec.cout)?;
                let epi = if relu {
                    Epilogue::plain().relu()
                } else {
                    Epilogue::plain()
                };
                rec.conv(&conv, &xb, (h, w), &y, epi)?;
                Ok((y, oh * ow * spec.cout))
            })
            .await?;
        Ok((out, size.0, size.1))
    }

    /// InstanceNorm (no affine, eps 1e-5) of a channels-last map with `c`
    /// channels.
    pub async fn instance_norm(&self, x: &[f32], c: usize) -> Result<Vec<f32>, GpuError> {
        if c == 0 || !x.len().is_multiple_of(c) {
            return Err(GpuError::Shape(format!(
                "{} values are not pixels of {c}",
                x.len()
            )));
        }
        self.run(|g, rec| {
            let xb = g.upload("x", x)?;
            let stats = g.storage("stats", 2 * c)?;
            rec.instance_norm(&xb, (x.len() / c, c), &stats, false, None)?;
            Ok((xb, x.len()))
        })
        .await
    }

    /// Bilinear resize (align_corners=False) of a channels-last map; see
    /// [`crate::ops::resize::resize_bilinear_hwc`] for `scales`.
    pub async fn resize_bilinear(
        &self,
        x: &[f32],
        (h, w, c): (usize, usize, usize),
        (oh, ow): (usize, usize),
        scales: (f32, f32),
    ) -> Result<Vec<f32>, GpuError> {
        check("x", x.len(), h * w * c)?;
        self.run(|g, rec| {
            let xb = g.upload("x", x)?;
            let y = g.storage("y", oh * ow * c)?;
            rec.resize(&xb, (h, w, c), (oh, ow), scales, None, &y)?;
            Ok((y, oh * ow * c))
        })
        .await
    }

    /// The patch embedding: patchify a planar `3 × h × w` image into
    /// `patch × patch` patches and multiply by a PyTorch `(n, 3·patch²)`
    /// weight, plus bias.
    pub async fn patch_embed(
        &self,
        image: &[f32],
        (h, w): (usize, usize),
        patch: usize,
        weight: &[f32],
        bias: &[f32],
    ) -> Result<Vec<f32>, GpuError> {
        check("image", image.len(), 3 * h * w)?;
        let k = 3 * patch * patch;
        let n = bias.len();
        check("weight", weight.len(), n * k)?;
        if patch == 0 {
            return Err(GpuError::Shape("zero patch size".into()));
        }
        let (hp, wp) = (h / patch, w / patch);
        self.run(|g, rec| {
            let (ib, wb, bb) = (
                g.upload("image", image)?,
                g.upload_matrix("w", weight)?,
                g.upload("b", bias)?,
            );
            let y = g.storage("y", hp * wp * n)?;
            let dims = GemmDims {
                m: hp * wp,
                n,
                k,
                batch: 1,
            };
            rec.gemm(
                dims,
                ALoad::Patch {
                    buf: &ib,
                    h,
                    w,
                    patch,
                    out_w: wp,
                },
                View::matrix(&wb, k),
                View::rows(&y, n),
                Epilogue::plain().bias(Some(&bb)),
            )?;
            Ok((y, hp * wp * n))
        })
        .await
    }
}
