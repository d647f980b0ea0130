//! The BEV decoder: a ResNet-18-style U-Net (torchvision `BasicBlock`s,
//! no max-pool) with bilinear-upsampling skip connections.
//!
//! Eval-mode BatchNorm is an affine map per channel, so it is folded into
//! the preceding convolution when the decoder is built. InstanceNorm has no
//! parameters and uses per-map statistics, so it runs at inference.

use crate::ops::conv::{Conv2d, Kernel};
use crate::ops::norm::instance_norm_hwc;
use crate::ops::resize::resize_bilinear_hwc;
use crate::projection::Map;
use crate::spec::{BatchNormTensors, ConvTensors, ResBlockTensors, TensorSpec};
use crate::weights::Weights;

const BN_EPS: f64 = 1e-5;
pub(crate) const IN_EPS: f32 = 1e-5;

/// A convolution's parameters as the model uses them: PyTorch-layout
/// `(cout, cin, k, k)` weights with any BatchNorm already folded in, so every
/// backend starts from the same numbers.
#[derive(Debug, Clone)]
pub struct ConvSpec {
    /// `cout × cin × k × k` weights.
    pub weight: Vec<f32>,
    /// Per-output-channel bias (the folded BatchNorm shift, or the conv's own).
    pub bias: Option<Vec<f32>>,
    /// Output channels.
    pub cout: usize,
    /// Input channels.
    pub cin: usize,
    /// Kernel side.
    pub k: usize,
    /// Stride.
    pub stride: usize,
    /// Zero padding on every side.
    pub pad: usize,
}

impl ConvSpec {
    /// The convolution `t` describes, with its BatchNorm (eval mode)
    /// folded in where it has one.
    fn new(weights: &Weights, t: &ConvTensors) -> Self {
        let w = weights.tensor(&t.weight);
        let (cout, cin, k) = (w.shape()[0], w.shape()[1], w.shape()[2]);
        let mut weight = w.data().to_vec();
        let bias = match &t.batch_norm {
            Some(bn) => Some(fold(weights, bn, &mut weight)),
            None => t.bias.as_ref().map(|b| weights.tensor(b).data().to_vec()),
        };
        Self {
            weight,
            bias,
            cout,
            cin,
            k,
            stride: t.stride,
            pad: t.pad,
        }
    }

    /// Its geometry.
    pub(crate) fn kernel(&self) -> Kernel {
        Kernel {
            cin: self.cin,
            k: self.k,
            stride: self.stride,
            pad: self.pad,
        }
    }

    fn build(&self) -> Conv2d {
        Conv2d::with_kernel(&self.weight, self.cout, self.kernel(), self.bias.clone())
    }
}

/// Folds eval-mode BatchNorm into the `(cout, …)` weights before it;
/// returns the bias it leaves.
fn fold(weights: &Weights, bn: &BatchNormTensors, weight: &mut [f32]) -> Vec<f32> {
    let get = |t: &TensorSpec| weights.tensor(t).data();
    let (gamma, beta, mean, var) = (
        get(&bn.weight),
        get(&bn.bias),
        get(&bn.running_mean),
        get(&bn.running_var),
    );
    let cout = gamma.len();
    let per = weight.len() / cout.max(1);
    let mut bias = vec![0.0f32; cout];
    for o in 0..cout {
        let s = f64::from(gamma[o]) / (f64::from(var[o]) + BN_EPS).sqrt();
        weight[o * per..(o + 1) * per]
            .iter_mut()
            .for_each(|v| *v = (f64::from(*v) * s) as f32);
        bias[o] = (f64::from(beta[o]) - f64::from(mean[o]) * s) as f32;
    }
    bias
}

/// A torchvision `BasicBlock`'s convolutions.
#[derive(Debug, Clone)]
pub struct BlockSpec {
    /// 3×3, possibly strided, + BN + ReLU.
    pub conv1: ConvSpec,
    /// 3×3 + BN, before the residual add and ReLU.
    pub conv2: ConvSpec,
    /// 1×1 strided conv + BN on the identity path, when the shape changes.
    pub downsample: Option<ConvSpec>,
}

impl BlockSpec {
    fn new(weights: &Weights, t: &ResBlockTensors) -> Self {
        Self {
            conv1: ConvSpec::new(weights, &t.conv1),
            conv2: ConvSpec::new(weights, &t.conv2),
            downsample: t.downsample.as_ref().map(|d| ConvSpec::new(weights, d)),
        }
    }
}

/// Every convolution of the decoder, BatchNorm folded, in the order the
/// forward pass uses them.
#[derive(Debug, Clone)]
pub struct DecoderSpec {
    /// 7×7 stride-2 conv + BN + ReLU.
    pub first: ConvSpec,
    /// `layer1..layer3`, two blocks each.
    pub layers: [[BlockSpec; 2]; 3],
    /// The 1×1 convs of `up3_skip`, `up2_skip`, `up1_skip`.
    pub up: [ConvSpec; 3],
    /// The head's 3×3 conv (followed by InstanceNorm and ReLU).
    pub head_conv: ConvSpec,
    /// The final 1×1 conv to class logits (with bias).
    pub head_out: ConvSpec,
}

impl DecoderSpec {
    /// Reads and folds the decoder's weights.
    pub fn new(weights: &Weights) -> Self {
        let t = &weights.spec().decoder;
        let conv = |c: &ConvTensors| ConvSpec::new(weights, c);
        Self {
            first: conv(&t.first),
            layers: t
                .layers
                .each_ref()
                .map(|l| l.each_ref().map(|b| BlockSpec::new(weights, b))),
            up: t.up.each_ref().map(conv),
            head_conv: conv(&t.head_conv),
            head_out: conv(&t.head_out),
        }
    }
}

#[derive(Debug, Clone)]
struct BasicBlock {
    conv1: Conv2d,
    conv2: Conv2d,
    downsample: Option<Conv2d>,
}

impl BasicBlock {
    fn new(spec: &BlockSpec) -> Self {
        Self {
            conv1: spec.conv1.build(),
            conv2: spec.conv2.build(),
            downsample: spec.downsample.as_ref().map(ConvSpec::build),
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
        let spec = DecoderSpec::new(weights);
        let block = |b: &[BlockSpec; 2]| [BasicBlock::new(&b[0]), BasicBlock::new(&b[1])];
        Self {
            first: spec.first.build(),
            layers: [
                block(&spec.layers[0]),
                block(&spec.layers[1]),
                block(&spec.layers[2]),
            ],
            up: spec
                .up
                .each_ref()
                .map(|c| UpsamplingAdd { conv: c.build() }),
            head_conv: spec.head_conv.build(),
            head_out: spec.head_out.build(),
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
