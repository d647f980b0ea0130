//! The DINOv2 ViT image encoder with register tokens (eval mode).
//!
//! Tokens are `[cls, registers…, patches (row-major)]`; only the final
//! LayerNorm-ed patch tokens leave the encoder. Positional embeddings are
//! trained on a 37×37 grid and resampled to the input's grid with
//! antialiased bicubic interpolation (a = −0.5), which depends only on the
//! input size.

use crate::config::VitConfig;
use crate::ops::activation::{gelu_inplace, softmax_inplace};
use crate::ops::matmul::{gemm, gemm_seq, Bias, MatRef, PackedB};
use crate::ops::norm::layer_norm;
use crate::ops::resize::{resize_aa, Filter};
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
        gemm(
            MatRef {
                data: x,
                m,
                stride: self.w.k(),
            },
            &self.w,
            Bias::Col(&self.b),
            &mut out,
            self.w.n(),
        );
        out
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

/// The image encoder, with weights packed for [`gemm`].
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
        for blk in &self.blocks {
            layer_norm(&x, e, &blk.norm1.0, &blk.norm1.1, LN_EPS, &mut normed);
            let attn = self.attention(blk, &normed, n);
            for ((xv, &av), &g) in x.iter_mut().zip(&attn).zip(blk.ls1.iter().cycle()) {
                *xv += g * av;
            }
            layer_norm(&x, e, &blk.norm2.0, &blk.norm2.1, LN_EPS, &mut normed);
            let mut hidden = blk.fc1.apply(&normed, n);
            gelu_inplace(&mut hidden);
            let mlp = blk.fc2.apply(&hidden, n);
            for ((xv, &mv), &g) in x.iter_mut().zip(&mlp).zip(blk.ls2.iter().cycle()) {
                *xv += g * mv;
            }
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

    fn attention(&self, blk: &Block, x: &[f32], n: usize) -> Vec<f32> {
        let e = self.cfg.embed_dim;
        let heads = self.cfg.num_heads;
        let d = e / heads;
        let mut qkv = blk.qkv.apply(x, n);
        let scale = (d as f32).powf(-0.5);
        // Scaling q before the product, as DINOv2 does.
        for row in qkv.chunks_exact_mut(3 * e) {
            row[..e].iter_mut().for_each(|v| *v *= scale);
        }
        let mut merged = vec![0.0f32; n * e];
        // Blocks of query rows, so each block's scores (rows × n) stay in
        // cache from the product through the softmax to the product with V,
        // instead of an n × n matrix going through memory three times.
        const ROWS: usize = 64;
        for hd in 0..heads {
            let kt = PackedB::from_fn(d, n, |kk, j| qkv[j * 3 * e + e + hd * d + kk]);
            let v = PackedB::from_fn(n, d, |kk, j| qkv[kk * 3 * e + 2 * e + hd * d + j]);
            crate::ops::par::for_each_chunk(&mut merged, ROWS * e, |blk_i, out| {
                let r0 = blk_i * ROWS;
                let rows = out.len() / e;
                let mut scores = vec![0.0f32; rows * n];
                gemm_seq(
                    MatRef {
                        data: &qkv[r0 * 3 * e + hd * d..],
                        m: rows,
                        stride: 3 * e,
                    },
                    &kt,
                    Bias::None,
                    &mut scores,
                    n,
                );
                scores.chunks_exact_mut(n).for_each(softmax_inplace);
                gemm_seq(
                    MatRef {
                        data: &scores,
                        m: rows,
                        stride: n,
                    },
                    &v,
                    Bias::None,
                    &mut out[hd * d..],
                    e,
                );
            });
        }
        blk.proj.apply(&merged, n)
    }
}
