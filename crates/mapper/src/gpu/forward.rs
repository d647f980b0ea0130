//! Recording one forward pass: preprocessing, the ViT (one command buffer
//! per transformer block, so a long run never sits in a single
//! submission), the feature projection and scale classifier, the polar and
//! Cartesian projections, then the decoder ([`super::decode`]).
//!
//! What depends only on the input size or the camera (the positional
//! embedding's resampling, the nearest-resize indices, the depth-bin and
//! Cartesian taps) arrives computed on the host by the CPU backend's own
//! functions, so it is bit-identical between backends.

use super::context::Gpu;
use super::decode;
use super::error::GpuError;
use super::operand::{ALoad, Epilogue, View};
use super::pipelines::Pipelines;
use super::recorder::{attention_rows, GemmDims, Recorder};
use super::upload::DeviceWeights;
use crate::config::MapperConfig;
use crate::input::{InputGrid, MEAN, STD};
use crate::ops::resize::nearest_index;
use crate::preprocess::ModelCamera;
use crate::projection::{depth_bin_taps, CellTaps};
use crate::tensor::Tensor;
use crate::vit::LN_EPS;

type Buffer = ::wgpu::Buffer;

/// One input, checked and sized, with what the host computed for it.
pub(crate) struct Input<'a> {
    /// The `(3, H, W)` image in [0, 1].
    pub(crate) image: &'a Tensor,
    /// Its patch grid.
    pub(crate) grid: InputGrid,
    /// The camera rescaled to the feature grid.
    pub(crate) fcam: ModelCamera,
    /// Bilinear taps of each Cartesian cell into the polar map.
    pub(crate) taps: &'a [CellTaps],
    /// Depths of the BEV.
    pub(crate) nz: usize,
    /// Columns of the Cartesian grid before the crop.
    pub(crate) nx: usize,
}

/// Buffers of one forward pass that are read back.
pub(crate) struct Outputs {
    pub(crate) network_input: Buffer,
    pub(crate) feats: Buffer,
    pub(crate) scales: Buffer,
    pub(crate) polar: Buffer,
    pub(crate) bev: Buffer,
    pub(crate) logits: Buffer,
    pub(crate) probs: Buffer,
}

/// Records and submits the whole forward pass; synchronous so that the
/// caller's error scope covers it (see [`Gpu::scope`]).
pub(crate) fn record(
    gpu: &Gpu,
    pipes: &Pipelines,
    model: &DeviceWeights,
    cfg: &MapperConfig,
    input: &Input<'_>,
) -> Result<Outputs, GpuError> {
    let g = gpu;
    let d = input.grid;
    let (e, r, heads) = (cfg.vit.embed_dim, cfg.vit.num_registers, cfg.vit.num_heads);
    let (l, s) = (cfg.latent_dim, cfg.num_scale_bins);
    let np = d.hp * d.wp;
    let n = 1 + r + np;

    // Network preprocessing: nearest resize + normalisation.
    let img = g.upload("image", input.image.data())?;
    let src: Vec<u32> = (0..d.nh)
        .map(|y| nearest_index(y, d.h, d.nh) as u32)
        .chain((0..d.nw).map(|x| nearest_index(x, d.w, d.nw) as u32))
        .collect();
    let src = g.upload("nearest indices", &src)?;
    let network_input = g.storage("network input", 3 * d.nh * d.nw)?;
    let mut rec = Recorder::new(gpu, pipes);
    #[repr(C)]
    #[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
    struct Prep {
        size: [u32; 4],
        mean: [f32; 4],
        std: [f32; 4],
    }
    let params = g.uniform(&Prep {
        size: [d.h as u32, d.w as u32, d.nh as u32, d.nw as u32],
        mean: [MEAN[0], MEAN[1], MEAN[2], 0.0],
        std: [STD[0], STD[1], STD[2], 1.0],
    });
    rec.dispatch(
        &pipes.prep,
        &[&params, &img, &src, &network_input],
        g.groups_1d("preprocessing", 3 * d.nh * d.nw)?,
    );

    // Tokens: [cls + pos₀, registers, patches + pos].
    let pos = model.pos.for_grid(&cfg.vit, d.hp, d.wp);
    let mut head: Vec<f32> = model
        .cls
        .iter()
        .zip(pos.iter())
        .map(|(c, p)| c + p)
        .collect();
    head.extend_from_slice(&model.registers);
    let x = g.storage("tokens", n * e)?;
    g.queue.write_buffer(&x, 0, bytemuck::cast_slice(&head));
    let pos = model
        .pos_on_device
        .get_or_make((d.hp, d.wp), || g.upload("positional embedding", &pos[..]))?;
    let patch = cfg.vit.patch_size;
    let kp = 3 * patch * patch;
    rec.gemm(
        GemmDims {
            m: np,
            n: e,
            k: kp,
            batch: 1,
        },
        ALoad::Patch {
            buf: &network_input,
            h: d.nh,
            w: d.nw,
            patch,
            out_w: d.wp,
        },
        View::matrix(&model.patch.0, kp),
        View::rows(&x, e).at((1 + r) * e),
        Epilogue::plain()
            .bias(Some(&model.patch.1))
            .add(View::rows(&pos, e).at(e)),
    )?;

    let xn = g.storage("normed tokens", n * e)?;
    let qkv = g.storage("qkv", n * 3 * e)?;
    let merged = g.storage("attention output", n * e)?;
    let mlp = cfg.vit.mlp_hidden;
    let hidden = g.storage("mlp hidden", n * mlp)?;
    let chunk = attention_rows(g, n, heads)?;
    let scores = g.storage("attention scores", heads * chunk * n)?;
    let rows = |b| View::rows(b, e);
    for blk in &model.blocks {
        let (norm1, norm2) = ((&blk.norm1.0, &blk.norm1.1), (&blk.norm2.0, &blk.norm2.1));
        rec.layer_norm((&x, 0), (n, e), norm1, LN_EPS, (&xn, 0))?;
        let epi = Epilogue::plain().bias(Some(&blk.qkv.1));
        rec.linear(
            rows(&xn),
            n,
            &blk.qkv.0,
            (e, 3 * e),
            View::rows(&qkv, 3 * e),
            epi,
        )?;
        rec.attention(&qkv, (n, heads, e), &scores, chunk, &merged)?;
        let epi = Epilogue::plain().bias(Some(&blk.proj.1)).residual(&blk.ls1);
        rec.linear(rows(&merged), n, &blk.proj.0, (e, e), rows(&x), epi)?;
        rec.layer_norm((&x, 0), (n, e), norm2, LN_EPS, (&xn, 0))?;
        let epi = Epilogue::plain().bias(Some(&blk.fc1.1)).gelu();
        rec.linear(
            rows(&xn),
            n,
            &blk.fc1.0,
            (e, mlp),
            View::rows(&hidden, mlp),
            epi,
        )?;
        let epi = Epilogue::plain().bias(Some(&blk.fc2.1)).residual(&blk.ls2);
        rec.linear(
            View::rows(&hidden, mlp),
            n,
            &blk.fc2.0,
            (mlp, e),
            rows(&x),
            epi,
        )?;
        // One submission per block keeps each command buffer short.
        rec.submit();
    }

    // Final norm of the patch tokens, projection, scale classifier.
    let tokens = g.storage("patch tokens", np * e)?;
    let norm = (&model.norm.0, &model.norm.1);
    rec.layer_norm((&x, (1 + r) * e), (np, e), norm, LN_EPS, (&tokens, 0))?;
    let feats = g.storage("image features", np * l)?;
    let epi = Epilogue::plain().bias(Some(&model.feat.1));
    rec.linear(
        rows(&tokens),
        np,
        &model.feat.0,
        (e, l),
        View::rows(&feats, l),
        epi,
    )?;
    let scales = g.storage("scale logits", np * s)?;
    let epi = Epilogue::plain().bias(Some(&model.scale.1));
    let (feat_rows, scale_rows) = (View::rows(&feats, l), View::rows(&scales, s));
    rec.linear(feat_rows, np, &model.scale.0, (l, s), scale_rows, epi)?;

    let (polar, bev, cropped) = project(&mut rec, cfg, input, &feats, &scales)?;
    let nxc = input.nx - 1;
    let (logits, probs) = decode::record(&mut rec, model, &cropped, (input.nz, nxc))?;
    rec.finish();
    Ok(Outputs {
        network_input,
        feats,
        scales,
        polar,
        bev,
        logits,
        probs,
    })
}

/// The polar projection (fy), then the Cartesian one (fx, cx) and the
/// crop of its last column: `(polar, bev, cropped bev)`.
fn project(
    rec: &mut Recorder<'_>,
    cfg: &MapperConfig,
    input: &Input<'_>,
    feats: &Buffer,
    scales: &Buffer,
) -> Result<(Buffer, Buffer, Buffer), GpuError> {
    let (g, pp) = (rec.gpu(), rec.pipelines());
    let (d, nz, nx) = (input.grid, input.nz, input.nx);
    let (l, s) = (cfg.latent_dim, cfg.num_scale_bins);
    let mut bins = Vec::with_capacity(4 * nz);
    for t in depth_bin_taps(input.fcam.fy as f32, s, &cfg.bev) {
        for tap in t {
            let (b, wt) = tap.unwrap_or((0, 0.0));
            bins.extend([b as u32, wt.to_bits()]);
        }
    }
    let bins = g.upload("depth bins", &bins)?;
    let prob = g.storage("depth distributions", d.wp * nz * d.hp)?;
    let params = g.uniform(&[
        d.hp as u32,
        d.wp as u32,
        s as u32,
        nz as u32,
        l as u32,
        0,
        0,
        0,
    ]);
    rec.dispatch(
        &pp.polar_prob,
        &[&params, scales, &bins, &prob],
        g.groups_1d("polar projection", d.wp * nz)?,
    );
    let polar = g.storage("polar features", nz * d.wp * l)?;
    rec.dispatch(
        &pp.polar_pool,
        &[&params, feats, &prob, &polar],
        g.groups_1d("polar projection", nz * d.wp * l)?,
    );
    let mut cart = Vec::with_capacity(8 * input.taps.len());
    for cell in input.taps {
        for tap in cell {
            let (row, col, wt) = tap.unwrap_or((0, 0, 0.0));
            cart.extend([(row * d.wp + col) as u32, wt.to_bits()]);
        }
    }
    let cart = g.upload("cartesian taps", &cart)?;
    let bev = g.storage("bev features", nz * nx * l)?;
    let cropped = g.storage("cropped bev", nz * (nx - 1) * l)?;
    let params = g.uniform(&[(nz * nx) as u32, nx as u32, l as u32, 0]);
    rec.dispatch(
        &pp.cartesian,
        &[&params, &polar, &cart, &bev, &cropped],
        g.groups_1d("cartesian projection", nz * nx * l)?,
    );
    Ok((polar, bev, cropped))
}
