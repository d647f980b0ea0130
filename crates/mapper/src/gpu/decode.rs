//! Recording the BEV decoder: the ResNet layers, the upsampling skip
//! connections, the head and the planar logits and probabilities, the same
//! steps as [`crate::decoder::Decoder::forward`] on channels-last maps.

use super::conv::GpuConv;
use super::error::GpuError;
use super::operand::{Epilogue, View};
use super::recorder::Recorder;
use super::upload::{DeviceWeights, ResBlock};

type Buffer = ::wgpu::Buffer;

/// A channels-last map on the device: buffer, rows, columns.
type Map = (Buffer, usize, usize);

/// The decoder on a channels-last `h × w × latent` map; returns planar
/// logits and probabilities.
pub(crate) fn record(
    rec: &mut Recorder<'_>,
    model: &DeviceWeights,
    bev: &Buffer,
    (h, w): (usize, usize),
) -> Result<(Buffer, Buffer), GpuError> {
    let g = rec.gpu();
    let (mut x, mut xh, mut xw) = conv(rec, &model.first, bev, (h, w), Epilogue::plain().relu())?;
    // Outputs of layer1..layer3: (map, rows, columns, channels).
    let mut outs = Vec::with_capacity(3);
    for layer in &model.layers {
        for b in layer {
            (x, xh, xw) = block(rec, b, &x, (xh, xw))?;
        }
        outs.push((x.clone(), xh, xw, layer[1].conv2.cout));
    }
    let [(s2, h2, w2, _), (s3, h3, w3, _), (x3, h4, w4, c4)] = &outs[..] else {
        return Err(GpuError::Shape("decoder has three layers".into()));
    };
    let [up3, up2, up1] = &model.up;
    let y = up_add(rec, up3, x3, (*h4, *w4, *c4), s3, (*h3, *w3))?;
    let y = up_add(rec, up2, &y, (*h3, *w3, up3.cout), s2, (*h2, *w2))?;
    let y = up_add(rec, up1, &y, (*h2, *w2, up2.cout), bev, (h, w))?;
    let head = &model.head_conv;
    let (t, th, tw) = conv(rec, head, &y, (h, w), Epilogue::plain())?;
    let stats = g.storage("instance norm stats", 2 * head.cout)?;
    rec.instance_norm(&t, (th * tw, head.cout), &stats, true, None)?;
    let (lg, lh, lw) = conv(rec, &model.head_out, &t, (th, tw), Epilogue::plain())?;
    let k = model.head_out.cout;
    let logits = g.storage("logits", k * lh * lw)?;
    let probs = g.storage("probabilities", k * lh * lw)?;
    let params = g.uniform(&[(lh * lw) as u32, k as u32, 0, 0]);
    rec.dispatch(
        &rec.pipelines().output,
        &[&params, &lg, &logits, &probs],
        g.groups_1d("output", k * lh * lw)?,
    );
    Ok((logits, probs))
}

/// `c` on `x` into a new map.
fn conv(
    rec: &mut Recorder<'_>,
    c: &GpuConv,
    x: &Buffer,
    (h, w): (usize, usize),
    epi: Epilogue<'_>,
) -> Result<Map, GpuError> {
    let (oh, ow) = c.out_size(h, w)?;
    let y = rec.gpu().storage("decoder activation", oh * ow * c.cout)?;
    rec.conv(c, x, (h, w), &y, epi)?;
    Ok((y, oh, ow))
}

/// A `BasicBlock`: conv + ReLU, conv + identity (or downsample) + ReLU.
fn block(
    rec: &mut Recorder<'_>,
    b: &ResBlock,
    x: &Buffer,
    hw: (usize, usize),
) -> Result<Map, GpuError> {
    let (t, oh, ow) = conv(rec, &b.conv1, x, hw, Epilogue::plain().relu())?;
    let ds = match &b.downsample {
        Some(dc) => Some(conv(rec, dc, x, hw, Epilogue::plain())?.0),
        None => None,
    };
    let id = ds.as_ref().unwrap_or(x);
    let epi = Epilogue::plain()
        .add(View::rows(id, b.conv2.cout))
        .relu_after();
    conv(rec, &b.conv2, &t, (oh, ow), epi)
}

/// ×2 bilinear upsample → 1×1 conv `c` → InstanceNorm → (resize to the
/// skip's size if it differs) → + skip.
fn up_add(
    rec: &mut Recorder<'_>,
    c: &GpuConv,
    x: &Buffer,
    (h, w, ch): (usize, usize, usize),
    skip: &Buffer,
    (sh, sw): (usize, usize),
) -> Result<Buffer, GpuError> {
    let g = rec.gpu();
    let (uh, uw) = (2 * h, 2 * w);
    let up = g.storage("upsampled", uh * uw * ch)?;
    // nn.Upsample(scale_factor=2) hands the kernel 1/2 as the scale.
    rec.resize(x, (h, w, ch), (uh, uw), (0.5, 0.5), None, &up)?;
    let (y, yh, yw) = conv(rec, c, &up, (uh, uw), Epilogue::plain())?;
    let stats = g.storage("instance norm stats", 2 * c.cout)?;
    if (yh, yw) == (sh, sw) {
        rec.instance_norm(&y, (yh * yw, c.cout), &stats, false, Some(skip))?;
        return Ok(y);
    }
    rec.instance_norm(&y, (yh * yw, c.cout), &stats, false, None)?;
    let out = g.storage("upsampling add", sh * sw * c.cout)?;
    // F.interpolate(size=…) uses in/out as the scale.
    let scales = (yh as f32 / sh as f32, yw as f32 / sw as f32);
    rec.resize(&y, (yh, yw, c.cout), (sh, sw), scales, Some(skip), &out)?;
    Ok(out)
}
