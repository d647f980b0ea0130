//! The model's weights on the device, uploaded by walking the
//! [`ModelSpec`](crate::spec::ModelSpec) of the weights: every tensor is
//! fetched with its shape checked, every matrix is kept in the precision
//! [`GpuOptions::weights`] allows, and the matrices are counted against the
//! spec's list of them ([`Role::is_matrix`](crate::spec::Role::is_matrix)).
//!
//! BatchNorm is folded exactly as the CPU backend folds it
//! ([`DecoderSpec`]), so both start from the same numbers.
//!
//! [`GpuOptions::weights`]: super::GpuOptions::weights

use super::context::{Gpu, Matrix};
use super::conv::GpuConv;
use super::error::GpuError;
use crate::decoder::{BlockSpec, ConvSpec, DecoderSpec};
use crate::memo::Memo;
use crate::spec::{
    BlockTensors, ConvTensors, LinearTensors, NormTensors, ResBlockTensors, TensorSpec,
};
use crate::tensor::Tensor;
use crate::vit::PosEmbed;
use crate::weights::Weights;

type Buffer = ::wgpu::Buffer;

/// A weight matrix and its bias.
pub(crate) type Linear = (Matrix, Buffer);

/// A LayerNorm's γ and β.
pub(crate) type Norm = (Buffer, Buffer);

/// One transformer block.
#[derive(Debug)]
pub(crate) struct Block {
    pub(crate) norm1: Norm,
    pub(crate) qkv: Linear,
    pub(crate) proj: Linear,
    pub(crate) ls1: Buffer,
    pub(crate) norm2: Norm,
    pub(crate) fc1: Linear,
    pub(crate) fc2: Linear,
    pub(crate) ls2: Buffer,
}

/// One `BasicBlock` of the decoder.
#[derive(Debug)]
pub(crate) struct ResBlock {
    pub(crate) conv1: GpuConv,
    pub(crate) conv2: GpuConv,
    pub(crate) downsample: Option<GpuConv>,
}

/// How a [`GpuBackend`](super::GpuBackend) keeps its weight matrices
/// (linear, convolution and patch-embedding weights).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WeightStorage {
    /// Weight matrices in all.
    pub matrices: usize,
    /// Those kept as f16.
    pub f16_matrices: usize,
    /// Their device memory in bytes.
    pub bytes: u64,
}

/// Everything the forward pass reads, in the layout of the spec.
#[derive(Debug)]
pub(crate) struct DeviceWeights {
    pub(crate) patch: Linear,
    /// The tokens and the trained positional embedding stay on the host:
    /// they are combined with the input-size-dependent resampling there.
    pub(crate) cls: Vec<f32>,
    pub(crate) registers: Vec<f32>,
    pub(crate) pos: PosEmbed,
    /// [`Self::pos`] resampled for the last input size, on the device.
    pub(crate) pos_on_device: Memo<(usize, usize), Buffer>,
    pub(crate) blocks: Vec<Block>,
    pub(crate) norm: Norm,
    pub(crate) feat: Linear,
    pub(crate) scale: Linear,
    pub(crate) first: GpuConv,
    pub(crate) layers: [[ResBlock; 2]; 3],
    pub(crate) up: [GpuConv; 3],
    pub(crate) head_conv: GpuConv,
    pub(crate) head_out: GpuConv,
    pub(crate) storage: WeightStorage,
}

impl DeviceWeights {
    /// Uploads validated weights.
    pub(crate) fn upload(gpu: &Gpu, weights: &Weights) -> Result<Self, GpuError> {
        let spec = weights.spec();
        let mut up = Uploader {
            gpu,
            weights,
            storage: WeightStorage {
                matrices: 0,
                f16_matrices: 0,
                bytes: 0,
            },
        };
        let enc = &spec.encoder;
        let blocks = enc
            .blocks
            .iter()
            .map(|b| up.block(b))
            .collect::<Result<Vec<_>, _>>()?;
        let folded = DecoderSpec::new(weights);
        let dec = &spec.decoder;
        let mut layer = |i: usize| -> Result<[ResBlock; 2], GpuError> {
            let (t, f) = (&dec.layers[i], &folded.layers[i]);
            Ok([up.res_block(&t[0], &f[0])?, up.res_block(&t[1], &f[1])?])
        };
        let layers = [layer(0)?, layer(1)?, layer(2)?];
        let mut conv = |i: usize| up.conv(&dec.up[i], &folded.up[i]);
        let ups = [conv(0)?, conv(1)?, conv(2)?];
        Ok(Self {
            patch: up.linear(&enc.patch_embed)?,
            cls: up.data(&enc.cls_token)?.to_vec(),
            registers: up.data(&enc.register_tokens)?.to_vec(),
            pos: PosEmbed::new(up.data(&enc.pos_embed)?.to_vec()),
            pos_on_device: Memo::default(),
            blocks,
            norm: up.norm(&enc.norm)?,
            feat: up.linear(&spec.feat_projection)?,
            scale: up.linear(&spec.scale_classifier)?,
            first: up.conv(&dec.first, &folded.first)?,
            layers,
            up: ups,
            head_conv: up.conv(&dec.head_conv, &folded.head_conv)?,
            head_out: up.conv(&dec.head_out, &folded.head_out)?,
            // Last, once everything is uploaded.
            storage: up.storage()?,
        })
    }
}

/// Uploads tensors of the spec and keeps account of the matrices.
struct Uploader<'a> {
    gpu: &'a Gpu,
    weights: &'a Weights,
    /// The matrices uploaded so far.
    storage: WeightStorage,
}

impl<'a> Uploader<'a> {
    fn data(&self, t: &TensorSpec) -> Result<&'a [f32], GpuError> {
        self.weights
            .fetch(t)
            .map(Tensor::data)
            .map_err(|e| GpuError::Shape(e.to_string()))
    }

    /// A tensor that is not a matrix, in f32.
    fn vector(&self, t: &TensorSpec) -> Result<Buffer, GpuError> {
        self.gpu.upload(&t.name, self.data(t)?)
    }

    /// Counts an uploaded matrix.
    fn keep(&mut self, m: &Matrix) {
        self.storage.matrices += 1;
        self.storage.f16_matrices += usize::from(m.half);
        self.storage.bytes += m.buf.size();
    }

    fn linear(&mut self, t: &LinearTensors) -> Result<Linear, GpuError> {
        let m = self
            .gpu
            .upload_matrix(&t.weight.name, self.data(&t.weight)?)?;
        self.keep(&m);
        Ok((m, self.vector(&t.bias)?))
    }

    fn norm(&self, t: &NormTensors) -> Result<Norm, GpuError> {
        Ok((self.vector(&t.weight)?, self.vector(&t.bias)?))
    }

    fn block(&mut self, t: &BlockTensors) -> Result<Block, GpuError> {
        Ok(Block {
            norm1: self.norm(&t.norm1)?,
            qkv: self.linear(&t.qkv)?,
            proj: self.linear(&t.proj)?,
            ls1: self.vector(&t.ls1)?,
            norm2: self.norm(&t.norm2)?,
            fc1: self.linear(&t.fc1)?,
            fc2: self.linear(&t.fc2)?,
            ls2: self.vector(&t.ls2)?,
        })
    }

    /// The convolution `t`, as `folded` from its tensors.
    fn conv(&mut self, t: &ConvTensors, folded: &ConvSpec) -> Result<GpuConv, GpuError> {
        let c = GpuConv::upload(self.gpu, folded, &t.weight.name)?;
        self.keep(c.weight());
        Ok(c)
    }

    fn res_block(&mut self, t: &ResBlockTensors, folded: &BlockSpec) -> Result<ResBlock, GpuError> {
        let downsample = match (&t.downsample, &folded.downsample) {
            (Some(t), Some(f)) => Some(self.conv(t, f)?),
            (None, None) => None,
            _ => return Err(GpuError::Shape("downsample differs from the spec".into())),
        };
        Ok(ResBlock {
            conv1: self.conv(&t.conv1, &folded.conv1)?,
            conv2: self.conv(&t.conv2, &folded.conv2)?,
            downsample,
        })
    }

    /// The storage of the matrices uploaded, which must be as many as the
    /// spec lists.
    fn storage(&self) -> Result<WeightStorage, GpuError> {
        let listed = self.weights.spec().matrices().count();
        if self.storage.matrices != listed {
            return Err(GpuError::Shape(format!(
                "{} matrices uploaded, the spec lists {listed}",
                self.storage.matrices
            )));
        }
        Ok(self.storage)
    }
}
