//! The DINOv2 ViT image encoder with register tokens (eval mode).
//!
//! Tokens are `[cls, registers…, patches (row-major)]`; only the final
//! LayerNorm-ed patch tokens leave the encoder. Positional embeddings are
//! trained on a 37×37 grid and resampled to the input's grid with
//! antialiased bicubic interpolation (a = −0.5), which depends only on the
//! input size.

use std::convert::Infallible;
use std::sync::Arc;

use crate::config::VitConfig;
use crate::memo::Memo;
use crate::ops::attention::{attend, HeadKv, QUERY_BLOCK};
use crate::ops::matmul::{gemm_ex, gemm_rows, Bias, Epilogue, MatRef, PackedB, RowSource};
use crate::ops::norm::layer_norm;
use crate::ops::par;
use crate::ops::resize::{resize_aa, Filter};
use crate::spec::{BlockTensors, LinearTensors, NormTensors, TensorSpec};
use crate::weights::Weights;

pub(crate) const LN_EPS: f32 = 1e-6;

#[derive(Debug, Clone)]
struct Linear {
    w: PackedB,
    b: Vec<f32>,
}

impl Linear {
    fn new(weights: &Weights, t: &LinearTensors) -> Self {
        let w = weights.tensor(&t.weight);
        let shape = w.shape();
        let (out, inp) = (shape[0], shape[1..].iter().product());
        Self {
            w: PackedB::from_nk(w.data(), out, inp),
            b: weights.tensor(&t.bias).data().to_vec(),
        }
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

fn norm(weights: &Weights, t: &NormTensors) -> (Vec<f32>, Vec<f32>) {
    (
        weights.tensor(&t.weight).data().to_vec(),
        weights.tensor(&t.bias).data().to_vec(),
    )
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

/// The trained positional embedding, and its resampling for the last patch
/// grid asked for ([`Memo`]): each backend resamples once per input size
/// instead of once per forward pass (in the browser the resampling runs in
/// wasm before every GPU pass).
#[derive(Debug, Clone)]
pub(crate) struct PosEmbed {
    trained: Vec<f32>,
    resampled: Memo<(usize, usize), Arc<[f32]>>,
}

impl PosEmbed {
    /// The trained `(1 + g·g) × embed_dim` table.
    pub(crate) fn new(trained: Vec<f32>) -> Self {
        Self {
            trained,
            resampled: Memo::default(),
        }
    }

    /// [`interpolate_pos_embed`] for an `hp × wp` grid, kept for the next
    /// call with the same grid.
    pub(crate) fn for_grid(&self, cfg: &VitConfig, hp: usize, wp: usize) -> Arc<[f32]> {
        let make = || Ok::<_, Infallible>(interpolate_pos_embed(&self.trained, cfg, hp, wp).into());
        let Ok(pos) = self.resampled.get_or_make((hp, wp), make);
        pos
    }
}

/// The image encoder, with weights packed for [`gemm`](crate::ops::matmul::gemm).
#[derive(Debug, Clone)]
pub struct Vit {
    cfg: VitConfig,
    patch: Linear,
    cls: Vec<f32>,
    pos: PosEmbed,
    registers: Vec<f32>,
    blocks: Vec<Block>,
    norm: (Vec<f32>, Vec<f32>),
}

impl Vit {
    /// Builds the encoder from validated weights.
    pub fn new(weights: &Weights) -> Self {
        let t = &weights.spec().encoder;
        let vec_of = |s: &TensorSpec| weights.tensor(s).data().to_vec();
        let block = |b: &BlockTensors| Block {
            norm1: norm(weights, &b.norm1),
            qkv: Linear::new(weights, &b.qkv),
            proj: Linear::new(weights, &b.proj),
            ls1: vec_of(&b.ls1),
            norm2: norm(weights, &b.norm2),
            fc1: Linear::new(weights, &b.fc1),
            fc2: Linear::new(weights, &b.fc2),
            ls2: vec_of(&b.ls2),
        };
        Self {
            patch: Linear::new(weights, &t.patch_embed),
            cls: vec_of(&t.cls_token),
            pos: PosEmbed::new(vec_of(&t.pos_embed)),
            registers: vec_of(&t.register_tokens),
            norm: norm(weights, &t.norm),
            blocks: t.blocks.iter().map(block).collect(),
            cfg: weights.config().vit.clone(),
        }
    }

    /// The configuration.
    pub fn config(&self) -> &VitConfig {
        &self.cfg
    }

    /// Positional embeddings for an `hp × wp` patch grid: row 0 is the class
    /// token's (never resampled), then one row per patch.
    pub fn pos_embed(&self, hp: usize, wp: usize) -> Arc<[f32]> {
        self.pos.for_grid(&self.cfg, hp, wp)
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
        // The patch embedding is a stride-p convolution: each patch, in the
        // conv weight's (c, ky, kx) order, is gathered as a row of the
        // product's left operand while it is packed.
        let patches = PatchRows {
            image,
            h,
            w,
            p,
            wp,
            rows: np,
        };
        let mut embedded = vec![0.0f32; np * e];
        gemm_rows(
            patches,
            &self.patch.w,
            Bias::Col(&self.patch.b),
            Epilogue::None,
            &mut embedded,
            e,
        );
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
        let qkv = &scratch.qkv[..];
        // Every head's keys and values packed once, the heads in parallel.
        let mut packed: Vec<Option<HeadKv>> = vec![None; heads];
        par::for_each_chunk(&mut packed, 1, |hd, slot| {
            let rows = |at: usize| MatRef {
                data: &qkv[at + hd * d..],
                m: n,
                stride: 3 * e,
            };
            slot[0] = Some(HeadKv::new(rows(e), rows(2 * e), d));
        });
        // All (head, query block) pairs form one parallel loop, so the
        // threads stay balanced; each writes its own rows of a head-major
        // output.
        const ROWS: usize = QUERY_BLOCK;
        let blocks = n.div_ceil(ROWS);
        let stride = blocks * ROWS * d;
        // Scaling q before the product, as DINOv2 does; folded into the
        // copy that transposes it.
        let scale = (d as f32).powf(-0.5);
        scratch.per_head.resize(heads * stride, 0.0);
        par::for_each_chunk(&mut scratch.per_head, ROWS * d, |task, out| {
            let (hd, b) = (task / blocks, task % blocks);
            let r0 = b * ROWS;
            let rows = ROWS.min(n - r0);
            let kv = packed[hd].as_ref().expect("packed above");
            let q = MatRef {
                data: &qkv[r0 * 3 * e + hd * d..],
                m: rows,
                stride: 3 * e,
            };
            let qt = PackedB::from_transposed(q, d, scale);
            attend(kv, &qt, out, d);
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

/// The patches of a planar `(3, h, w)` image as rows of `3·p·p` values
/// (channel, then patch row, then column), patch `py·wp + px` first at
/// `(py·p, px·p)`.
#[derive(Clone, Copy)]
struct PatchRows<'a> {
    image: &'a [f32],
    h: usize,
    w: usize,
    p: usize,
    wp: usize,
    rows: usize,
}

impl RowSource for PatchRows<'_> {
    fn rows(&self) -> usize {
        self.rows
    }

    fn segment<'a>(&'a self, i: usize, k0: usize, tmp: &'a mut [f32]) -> &'a [f32] {
        let (py, px, p) = (i / self.wp, i % self.wp, self.p);
        let end = k0 + tmp.len();
        let mut col = k0;
        while col < end {
            // One run of a patch row: (c, ky), columns kx.. of p.
            let (line, kx) = (col / p, col % p);
            let (c, ky) = (line / p, line % p);
            let run = (p - kx).min(end - col);
            let at = c * self.h * self.w + (py * p + ky) * self.w + px * p + kx;
            tmp[col - k0..col - k0 + run].copy_from_slice(&self.image[at..at + run]);
            col += run;
        }
        tmp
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
    const ROWS: usize = 64;
    let e = gamma.len();
    par::for_each_chunk(x, ROWS * e, |c, xs| {
        let ys = &y[c * ROWS * e..];
        for (xr, yr) in xs.chunks_exact_mut(e).zip(ys.chunks_exact(e)) {
            for ((xv, &yv), &g) in xr.iter_mut().zip(yr).zip(gamma) {
                *xv += g * yv;
            }
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_resampled_embedding_is_kept_for_its_grid_only() {
        let cfg = VitConfig {
            embed_dim: 3,
            depth: 1,
            num_heads: 1,
            mlp_hidden: 4,
            patch_size: 14,
            num_registers: 0,
            pos_grid: 5,
        };
        let trained: Vec<f32> = (0..(1 + 25) * 3).map(|i| (i as f32 * 0.37).sin()).collect();
        let pos = PosEmbed::new(trained.clone());
        let a = pos.for_grid(&cfg, 4, 3);
        assert_eq!(&a[..], &interpolate_pos_embed(&trained, &cfg, 4, 3)[..]);
        assert!(Arc::ptr_eq(&a, &pos.for_grid(&cfg, 4, 3)), "kept");
        let b = pos.for_grid(&cfg, 3, 4);
        assert_eq!(&b[..], &interpolate_pos_embed(&trained, &cfg, 3, 4)[..]);
        assert_ne!(&a[..], &b[..], "another grid, another table");
        assert_eq!(&pos.clone().for_grid(&cfg, 5, 5)[..], &trained[..]);
    }
}
