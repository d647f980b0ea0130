//! The DINOv2 ViT image encoder with register tokens (eval mode).
//!
//! Tokens are `[cls, registers…, patches (row-major)]`; only the final
//! LayerNorm-ed patch tokens leave the encoder. Positional embeddings are
//! trained on a 37×37 grid and resampled to the input's grid with
//! antialiased bicubic interpolation (a = −0.5), which depends only on the
//! input size.

use crate::config::VitConfig;
use crate::ops::activation::exp_nonpositive_lanes;
use crate::ops::matmul::{
    gemm_ex, gemm_packed_seq, pack_a_rows, Bias, Epilogue, MatRef, PackedB, MR,
};
use crate::ops::norm::layer_norm;
use crate::ops::par;
use crate::ops::resize::{resize_aa, Filter};
use crate::ops::simd::{dispatch, with_scratch, Slot};
use crate::weights::Weights;

pub(crate) const LN_EPS: f32 = 1e-6;

#[derive(Debug, Clone)]
struct Linear {
    w: PackedB,
    b: Vec<f32>,
}

impl Linear {
    fn new(weights: &Weights, name: &str) -> Self {
        let w = tensor(weights, &format!("{name}.weight"));
        let shape = w.shape();
        let (out, inp) = (shape[0], shape[1..].iter().product());
        Self {
            w: PackedB::from_nk(w.data(), out, inp),
            b: tensor(weights, &format!("{name}.bias")).data().to_vec(),
        }
    }

    /// `x·Wᵀ + b` for `x` of `m` rows.
    fn apply(&self, x: &[f32], m: usize) -> Vec<f32> {
        let mut out = vec![0.0f32; m * self.w.n()];
        self.apply_into(x, m, Epilogue::None, &mut out);
        out
    }

    /// `epilogue(x·Wᵀ + b)` into `out` (`m × out_features`), which callers
    /// reuse from block to block: fresh buffers of this size would be
    /// page-faulted in again every time.
    fn apply_into(&self, x: &[f32], m: usize, epilogue: Epilogue, out: &mut [f32]) {
        gemm_ex(
            MatRef {
                data: x,
                m,
                stride: self.w.k(),
            },
            &self.w,
            Bias::Col(&self.b),
            epilogue,
            &mut out[..m * self.w.n()],
            self.w.n(),
        );
    }
}

pub(crate) fn tensor<'a>(weights: &'a Weights, name: &str) -> &'a crate::tensor::Tensor {
    // Weights are validated against the same configuration before any
    // module is built, so a miss here is a bug in this crate.
    weights
        .get(name)
        .unwrap_or_else(|| panic!("validated weights lack {name}"))
}

fn vec_of(weights: &Weights, name: &str) -> Vec<f32> {
    tensor(weights, name).data().to_vec()
}

#[derive(Debug, Clone)]
struct Block {
    norm1: (Vec<f32>, Vec<f32>),
    qkv: Linear,
    proj: Linear,
    ls1: Vec<f32>,
    norm2: (Vec<f32>, Vec<f32>),
    fc1: Linear,
    fc2: Linear,
    ls2: Vec<f32>,
}

/// Resamples the trained `(1 + g·g) × embed_dim` positional embedding `pos`
/// to an `hp × wp` patch grid: row 0 is the class token's (never
/// resampled), then one row per patch. It depends only on the input size, so
/// every backend computes it here on the CPU.
pub fn interpolate_pos_embed(pos: &[f32], cfg: &VitConfig, hp: usize, wp: usize) -> Vec<f32> {
    let (g, e) = (cfg.pos_grid, cfg.embed_dim);
    if hp == g && wp == g {
        return pos.to_vec();
    }
    // (g·g, e) → planar (e, g, g), resample, back to (hp·wp, e).
    let grid = &pos[e..];
    let mut planar = vec![0.0f32; e * g * g];
    for t in 0..g * g {
        for c in 0..e {
            planar[c * g * g + t] = grid[t * e + c];
        }
    }
    let resized = resize_aa(&planar, e, g, g, hp, wp, Filter::Cubic);
    let mut out = Vec::with_capacity((1 + hp * wp) * e);
    out.extend_from_slice(&pos[..e]);
    for t in 0..hp * wp {
        out.extend((0..e).map(|c| resized[c * hp * wp + t]));
    }
    out
}

/// The image encoder, with weights packed for [`gemm`](crate::ops::matmul::gemm).
#[derive(Debug, Clone)]
pub struct Vit {
    cfg: VitConfig,
    patch: Linear,
    cls: Vec<f32>,
    pos: Vec<f32>,
    registers: Vec<f32>,
    blocks: Vec<Block>,
    norm: (Vec<f32>, Vec<f32>),
}

impl Vit {
    /// Builds the encoder from validated weights.
    pub fn new(weights: &Weights) -> Self {
        let cfg = weights.config().vit.clone();
        let p = "image_encoder.backbone_model.";
        let blocks = (0..cfg.depth)
            .map(|i| {
                let b = format!("{p}blocks.{i}.");
                Block {
                    norm1: (
                        vec_of(weights, &format!("{b}norm1.weight")),
                        vec_of(weights, &format!("{b}norm1.bias")),
                    ),
                    qkv: Linear::new(weights, &format!("{b}attn.qkv")),
                    proj: Linear::new(weights, &format!("{b}attn.proj")),
                    ls1: vec_of(weights, &format!("{b}ls1.gamma")),
                    norm2: (
                        vec_of(weights, &format!("{b}norm2.weight")),
                        vec_of(weights, &format!("{b}norm2.bias")),
                    ),
                    fc1: Linear::new(weights, &format!("{b}mlp.fc1")),
                    fc2: Linear::new(weights, &format!("{b}mlp.fc2")),
                    ls2: vec_of(weights, &format!("{b}ls2.gamma")),
                }
            })
            .collect();
        Self {
            patch: Linear::new(weights, &format!("{p}patch_embed.proj")),
            cls: vec_of(weights, &format!("{p}cls_token")),
            pos: vec_of(weights, &format!("{p}pos_embed")),
            registers: vec_of(weights, &format!("{p}register_tokens")),
            norm: (
                vec_of(weights, &format!("{p}norm.weight")),
                vec_of(weights, &format!("{p}norm.bias")),
            ),
            blocks,
            cfg,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &VitConfig {
        &self.cfg
    }

    /// Positional embeddings for an `hp × wp` patch grid: row 0 is the class
    /// token's (never resampled), then one row per patch.
    pub fn pos_embed(&self, hp: usize, wp: usize) -> Vec<f32> {
        interpolate_pos_embed(&self.pos, &self.cfg, hp, wp)
    }

    /// Encodes a normalised planar `(3, hp·p, wp·p)` image; returns the
    /// final-norm patch tokens, `hp·wp × embed_dim` row-major.
    pub fn forward(&self, image: &[f32], hp: usize, wp: usize) -> Vec<f32> {
        let (e, p, r) = (
            self.cfg.embed_dim,
            self.cfg.patch_size,
            self.cfg.num_registers,
        );
        let (h, w) = (hp * p, wp * p);
        assert_eq!(image.len(), 3 * h * w, "image size");
        let np = hp * wp;
        // Patchify in the conv weight's (c, ky, kx) order.
        let kdim = 3 * p * p;
        let mut patches = vec![0.0f32; np * kdim];
        for py in 0..hp {
            for px in 0..wp {
                let row = &mut patches[(py * wp + px) * kdim..(py * wp + px + 1) * kdim];
                for c in 0..3 {
                    for ky in 0..p {
                        let src = c * h * w + (py * p + ky) * w + px * p;
                        row[(c * p + ky) * p..(c * p + ky) * p + p]
                            .copy_from_slice(&image[src..src + p]);
                    }
                }
            }
        }
        let embedded = self.patch.apply(&patches, np);
        let pos = self.pos_embed(hp, wp);
        let n = 1 + r + np;
        let mut x = vec![0.0f32; n * e];
        for c in 0..e {
            x[c] = self.cls[c] + pos[c];
        }
        x[e..(1 + r) * e].copy_from_slice(&self.registers);
        for t in 0..np {
            let dst = &mut x[(1 + r + t) * e..(2 + r + t) * e];
            for c in 0..e {
                dst[c] = embedded[t * e + c] + pos[(1 + t) * e + c];
            }
        }
        let mut normed = vec![0.0f32; n * e];
        let mut scratch = AttentionScratch::default();
        let mut attn = vec![0.0f32; n * e];
        let hidden_dim = self.blocks.first().map_or(0, |b| b.fc1.w.n());
        let mut hidden = vec![0.0f32; n * hidden_dim];
        for blk in &self.blocks {
            layer_norm(&x, e, &blk.norm1.0, &blk.norm1.1, LN_EPS, &mut normed);
            self.attention(blk, &normed, n, &mut scratch);
            blk.proj
                .apply_into(&scratch.merged, n, Epilogue::None, &mut attn);
            add_scaled_rows(&mut x, &attn, &blk.ls1);
            layer_norm(&x, e, &blk.norm2.0, &blk.norm2.1, LN_EPS, &mut normed);
            // GELU fused into the product: applied to each tile while it is
            // still in cache rather than in another pass over 4·e·n values.
            blk.fc1.apply_into(&normed, n, Epilogue::Gelu, &mut hidden);
            blk.fc2.apply_into(&hidden, n, Epilogue::None, &mut attn);
            add_scaled_rows(&mut x, &attn, &blk.ls2);
        }
        let patch_tokens = &x[(1 + r) * e..];
        let mut out = vec![0.0f32; np * e];
        layer_norm(
            patch_tokens,
            e,
            &self.norm.0,
            &self.norm.1,
            LN_EPS,
            &mut out,
        );
        out
    }

    /// Multi-head self-attention of the normalised tokens `x` (`n × e`),
    /// heads merged into `scratch.merged` (`n × e`, before the projection).
    fn attention(&self, blk: &Block, x: &[f32], n: usize, scratch: &mut AttentionScratch) {
        let e = self.cfg.embed_dim;
        let heads = self.cfg.num_heads;
        let d = e / heads;
        scratch.qkv.resize(n * 3 * e, 0.0);
        blk.qkv.apply_into(x, n, Epilogue::None, &mut scratch.qkv);
        let qkv = &mut scratch.qkv[..];
        let scale = (d as f32).powf(-0.5);
        // Scaling q before the product, as DINOv2 does.
        par::for_each_chunk(qkv, 64 * 3 * e, |_, rows| {
            for row in rows.chunks_exact_mut(3 * e) {
                row[..e].iter_mut().for_each(|v| *v *= scale);
            }
        });
        let qkv = &scratch.qkv[..];
        // K of every head packed as the left operand of Sᵀ = K·Qᵀ and V as
        // the right operand of P·V, the heads in parallel.
        let mut packed: Vec<Option<(Vec<f32>, PackedB)>> = vec![None; heads];
        par::for_each_chunk(&mut packed, 1, |hd, slot| {
            let k = pack_a_rows(
                MatRef {
                    data: &qkv[e + hd * d..],
                    m: n,
                    stride: 3 * e,
                },
                d,
            );
            let v = PackedB::from_fn(n, d, |kk, j| qkv[kk * 3 * e + 2 * e + hd * d + j]);
            slot[0] = Some((k, v));
        });
        // Blocks of query rows, so each block's scores (rows × n) stay in
        // cache from the product through the softmax to the product with V,
        // instead of an n × n matrix going through memory three times. All
        // (head, block) pairs form one parallel loop, so the threads stay
        // balanced; each writes its own rows of a head-major output.
        //
        // The scores are computed transposed, Sᵀ = K·Qᵀ (n × rows): the
        // softmax over keys then runs down the columns, vectorised across
        // the block's queries, and writes the probabilities directly in the
        // packed layout of P·V's left operand, so nothing is transposed or
        // repacked.
        const ROWS: usize = ATTENTION_ROWS;
        let blocks = n.div_ceil(ROWS);
        let stride = blocks * ROWS * d;
        scratch.per_head.resize(heads * stride, 0.0);
        par::for_each_chunk(&mut scratch.per_head, ROWS * d, |task, out| {
            let (hd, b) = (task / blocks, task % blocks);
            let r0 = b * ROWS;
            let rows = ROWS.min(n - r0);
            let (kpack, v) = packed[hd].as_ref().expect("packed above");
            let qt = PackedB::from_fn(d, rows, |kk, j| qkv[(r0 + j) * 3 * e + hd * d + kk]);
            let ppack_len = rows.div_ceil(MR) * MR * n;
            with_scratch(Slot::Scores, rows * n + ppack_len, |buf| {
                let (st, ppack) = buf.split_at_mut(rows * n);
                gemm_packed_seq(kpack, n, &qt, Bias::None, st, rows);
                let mut inv = [0.0f32; ROWS];
                dispatch(
                    #[inline(always)]
                    || softmax_columns(st, rows, ppack, &mut inv[..rows]),
                );
                gemm_packed_seq(ppack, rows, v, Bias::None, out, d);
                // The softmax's normalisation, applied to the d products
                // instead of the n probabilities of each row.
                for (o, &i) in out.chunks_exact_mut(d).zip(&inv[..rows]) {
                    o.iter_mut().for_each(|v| *v *= i);
                }
            });
        });
        scratch.merged.resize(n * e, 0.0);
        let per_head = &scratch.per_head;
        par::for_each_chunk(&mut scratch.merged, 64 * e, |c, rows| {
            for (i, row) in rows.chunks_exact_mut(e).enumerate() {
                let t = c * 64 + i;
                for hd in 0..heads {
                    let at = hd * stride + t * d;
                    row[hd * d..(hd + 1) * d].copy_from_slice(&per_head[at..at + d]);
                }
            }
        });
    }
}

/// Query rows per attention block: exactly 3 column panels of Qᵀ and 8 row
/// panels of P, and a 1301-key block's scores and probabilities (2 × 500
/// KB) still fit L2 next to K and V.
const ATTENTION_ROWS: usize = 96;

/// Softmax over the keys of a transposed score block `st` (`n × rows`,
/// one column per query), unnormalised: `e^(s − max)` is written into
/// `ppack` in the packed-`A` layout of [`gemm_packed_seq`] (`rows × n`,
/// padding rows zeroed) and `1/Σ` of each query into `inv`.
#[inline(always)]
fn softmax_columns(st: &[f32], rows: usize, ppack: &mut [f32], inv: &mut [f32]) {
    const MAXQ: usize = ATTENTION_ROWS;
    assert!(rows <= MAXQ);
    let n = st.len() / rows;
    // Column maxima, then e^(s − max) and the sums, both row by row of Sᵀ
    // so every inner loop runs over contiguous queries. (`if >` rather than
    // `f32::max`, whose NaN rule LLVM does not vectorise; NaN scores are
    // skipped either way.)
    let mut max = [f32::NEG_INFINITY; MAXQ];
    for row in st.chunks_exact(rows) {
        for (m, &s) in max.iter_mut().zip(row) {
            *m = if s > *m { s } else { *m };
        }
    }
    // f64 sums: 1301 terms in f32 could lose ~1e-5 relative in the worst
    // case; the extra cost is one vector add per eight queries and key.
    let mut sum = [0.0f64; MAXQ];
    // Lanes past `rows` stay −inf, so e^x = 0: the packed layout's padding
    // rows.
    let mut ex = [f32::NEG_INFINITY; MAXQ];
    for (kk, row) in st.chunks_exact(rows).enumerate() {
        for ((x, &s), &m) in ex.iter_mut().zip(row).zip(&max) {
            *x = s - m;
        }
        ex[rows..].fill(f32::NEG_INFINITY);
        exp_nonpositive_lanes(&mut ex);
        for (acc, &x) in sum.iter_mut().zip(&ex[..rows]) {
            *acc += f64::from(x);
        }
        for (p, chunk) in ex[..rows.div_ceil(MR) * MR].chunks_exact(MR).enumerate() {
            ppack[p * MR * n + kk * MR..p * MR * n + (kk + 1) * MR].copy_from_slice(chunk);
        }
    }
    for (i, (&s, &m)) in inv.iter_mut().zip(sum.iter().zip(max.iter())) {
        // A query whose scores are all −inf or NaN gets NaN, as in PyTorch.
        *i = if m.is_finite() {
            (1.0 / s) as f32
        } else {
            f32::NAN
        };
    }
}

/// Buffers of [`Vit::attention`], kept from block to block.
#[derive(Default)]
struct AttentionScratch {
    qkv: Vec<f32>,
    per_head: Vec<f32>,
    merged: Vec<f32>,
}

/// `x[t][c] += gamma[c] · y[t][c]` (LayerScale then the residual add).
fn add_scaled_rows(x: &mut [f32], y: &[f32], gamma: &[f32]) {
    let e = gamma.len();
    for (xr, yr) in x.chunks_exact_mut(e).zip(y.chunks_exact(e)) {
        for ((xv, &yv), &g) in xr.iter_mut().zip(yr).zip(gamma) {
            *xv += g * yv;
        }
    }
}
