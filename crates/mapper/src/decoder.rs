//! The BEV decoder: a ResNet-18-style U-Net (torchvision `BasicBlock`s,
//! no max-pool) with bilinear-upsampling skip connections.
//!
//! Eval-mode BatchNorm is an affine map per channel, so it is folded into
//! the preceding convolution when the decoder is built. InstanceNorm has no
//! parameters and uses per-map statistics, so it runs at inference.

use crate::ops::conv::Conv2d;
use crate::ops::norm::instance_norm_hwc;
use crate::ops::resize::resize_bilinear_hwc;
use crate::projection::Map;
use crate::vit::tensor;
use crate::weights::Weights;

const BN_EPS: f64 = 1e-5;
const IN_EPS: f32 = 1e-5;

/// A convolution followed by eval-mode BatchNorm, folded into one conv.
fn conv_bn(weights: &Weights, conv: &str, bn: &str, stride: usize, pad: usize) -> Conv2d {
    let w = tensor(weights, &format!("decoder.{conv}.weight"));
    let (cout, cin, k) = (w.shape()[0], w.shape()[1], w.shape()[2]);
    let get = |p: &str| tensor(weights, &format!("decoder.{bn}.{p}")).data();
    let (gamma, beta, mean, var) = (
        get("weight"),
        get("bias"),
        get("running_mean"),
        get("running_var"),
    );
    let per = cin * k * k;
    let mut folded = w.data().to_vec();
    let mut bias = vec![0.0f32; cout];
    for o in 0..cout {
        let s = f64::from(gamma[o]) / (f64::from(var[o]) + BN_EPS).sqrt();
        folded[o * per..(o + 1) * per]
            .iter_mut()
            .for_each(|v| *v = (f64::from(*v) * s) as f32);
        bias[o] = (f64::from(beta[o]) - f64::from(mean[o]) * s) as f32;
    }
    Conv2d::new(&folded, cout, cin, k, stride, pad, Some(bias))
}

fn plain_conv(weights: &Weights, name: &str, stride: usize, pad: usize, with_bias: bool) -> Conv2d {
    let w = tensor(weights, &format!("decoder.{name}.weight"));
    let (cout, cin, k) = (w.shape()[0], w.shape()[1], w.shape()[2]);
    let bias = with_bias.then(|| {
        tensor(weights, &format!("decoder.{name}.bias"))
            .data()
            .to_vec()
    });
    Conv2d::new(w.data(), cout, cin, k, stride, pad, bias)
}

#[derive(Debug, Clone)]
struct BasicBlock {
    conv1: Conv2d,
    conv2: Conv2d,
    downsample: Option<Conv2d>,
}

impl BasicBlock {
    fn new(weights: &Weights, name: &str, stride: usize, downsample: bool) -> Self {
        Self {
            conv1: conv_bn(
                weights,
                &format!("{name}.conv1"),
                &format!("{name}.bn1"),
                stride,
                1,
            ),
            conv2: conv_bn(
                weights,
                &format!("{name}.conv2"),
                &format!("{name}.bn2"),
                1,
                1,
            ),
            downsample: downsample.then(|| {
                conv_bn(
                    weights,
                    &format!("{name}.downsample.0"),
                    &format!("{name}.downsample.1"),
                    stride,
                    0,
                )
            }),
        }
    }

    fn forward(&self, x: &Map) -> Map {
        let (mut y, h, w) = self.conv1.forward(&x.data, x.h, x.w);
        relu(&mut y);
        let (mut y, h, w) = self.conv2.forward(&y, h, w);
        match &self.downsample {
            Some(d) => {
                let (id, _, _) = d.forward(&x.data, x.h, x.w);
                y.iter_mut().zip(&id).for_each(|(a, b)| *a += b);
            }
            None => y.iter_mut().zip(&x.data).for_each(|(a, b)| *a += b),
        }
        relu(&mut y);
        Map {
            h,
            w,
            c: self.conv2.cout(),
            data: y,
        }
    }
}

fn relu(x: &mut [f32]) {
    x.iter_mut().for_each(|v| *v = v.max(0.0));
}

/// ×2 bilinear upsample → 1×1 conv → InstanceNorm → (resize to the skip's
/// size if it differs) → + skip.
#[derive(Debug, Clone)]
struct UpsamplingAdd {
    conv: Conv2d,
}

impl UpsamplingAdd {
    fn forward(&self, x: &Map, skip: &Map) -> Map {
        let (uh, uw) = (x.h * 2, x.w * 2);
        // nn.Upsample(scale_factor=2) hands the kernel 1/2 as the scale.
        let up = resize_bilinear_hwc(&x.data, (x.h, x.w, x.c), (uh, uw), (0.5, 0.5));
        let (mut y, h, w) = self.conv.forward(&up, uh, uw);
        let c = self.conv.cout();
        instance_norm_hwc(&mut y, c, IN_EPS);
        let mut y = if (h, w) != (skip.h, skip.w) {
            // F.interpolate(size=…) uses in/out as the scale.
            let scales = (h as f32 / skip.h as f32, w as f32 / skip.w as f32);
            resize_bilinear_hwc(&y, (h, w, c), (skip.h, skip.w), scales)
        } else {
            y
        };
        y.iter_mut().zip(&skip.data).for_each(|(a, b)| *a += b);
        Map {
            h: skip.h,
            w: skip.w,
            c,
            data: y,
        }
    }
}

/// The decoder with BatchNorm folded.
#[derive(Debug, Clone)]
pub struct Decoder {
    first: Conv2d,
    layers: [[BasicBlock; 2]; 3],
    up: [UpsamplingAdd; 3],
    head_conv: Conv2d,
    head_out: Conv2d,
}

impl Decoder {
    /// Builds the decoder from validated weights.
    pub fn new(weights: &Weights) -> Self {
        let layer = |i: usize, stride: usize| {
            [
                BasicBlock::new(weights, &format!("layer{i}.0"), stride, i > 1),
                BasicBlock::new(weights, &format!("layer{i}.1"), 1, false),
            ]
        };
        let up = |name: &str| UpsamplingAdd {
            conv: plain_conv(weights, &format!("{name}.upsample_layer.1"), 1, 0, false),
        };
        Self {
            first: conv_bn(weights, "first_conv", "bn1", 2, 3),
            layers: [layer(1, 1), layer(2, 2), layer(3, 2)],
            up: [up("up3_skip"), up("up2_skip"), up("up1_skip")],
            head_conv: plain_conv(weights, "segmentation_head.0", 1, 1, false),
            head_out: plain_conv(weights, "segmentation_head.4", 1, 0, true),
        }
    }

    /// Decodes a channels-last BEV feature map into per-class logits
    /// (channels-last, same size).
    pub fn forward(&self, bev: &Map) -> Map {
        let (mut y, h, w) = self.first.forward(&bev.data, bev.h, bev.w);
        relu(&mut y);
        let mut x = Map {
            h,
            w,
            c: self.first.cout(),
            data: y,
        };
        for b in &self.layers[0] {
            x = b.forward(&x);
        }
        let skip2 = x.clone();
        for b in &self.layers[1] {
            x = b.forward(&x);
        }
        let skip3 = x.clone();
        for b in &self.layers[2] {
            x = b.forward(&x);
        }
        let x = self.up[0].forward(&x, &skip3);
        let x = self.up[1].forward(&x, &skip2);
        let x = self.up[2].forward(&x, bev);
        let (mut y, h, w) = self.head_conv.forward(&x.data, x.h, x.w);
        instance_norm_hwc(&mut y, self.head_conv.cout(), IN_EPS);
        relu(&mut y);
        let (y, h, w) = self.head_out.forward(&y, h, w);
        Map {
            h,
            w,
            c: self.head_out.cout(),
            data: y,
        }
    }
}
