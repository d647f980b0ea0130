//! The Mapper's state dict described once: every tensor's name (without
//! `model.`), shape and role, laid out like the PyTorch modules that own
//! them, for a given [`MapperConfig`].
//!
//! Everything that touches weights walks this description instead of
//! spelling names and shapes again: the loader validates a file against it
//! (missing, misshapen, unused and [`LEGACY_TENSORS`]),
//! [`Weights::fetch`](crate::Weights::fetch) checks each tensor's shape
//! against it when a backend fetches one (as candle's `VarBuilder` does),
//! the CPU backend builds its layers from its structure, and the GPU
//! backend uploads from it too, counting the matrices it keeps (as f16
//! where allowed) against those whose [`Role`] is a matrix's.
//!
//! The names do not depend on the sizes, so [`ModelSpec::from_shapes`]
//! reads the sizes back from a file's shapes under the same names.

use std::collections::BTreeMap;

use crate::config::MapperConfig;

/// The DINOv2 backbone's module path.
const BACKBONE: &str = "image_encoder.backbone_model";
/// The backbone's list of transformer blocks, `blocks.{i}`.
const BLOCKS: &str = "blocks";

/// Tensors of the confidence head an older MIA decoder had and the current
/// one does not (names without `model.`): MIA's released checkpoint still
/// holds them, and MIA loads it with `strict=False`. They are dropped
/// without a warning; any other tensor the architecture does not read is
/// dropped with one.
pub const LEGACY_TENSORS: [&str; 3] = [
    "decoder.confidence_head.0.weight",
    "decoder.confidence_head.3.weight",
    "decoder.confidence_head.3.bias",
];

/// What a tensor is to the network.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// The weight of a matrix product: a linear layer, the patch
    /// embedding, the 1×1 feature projection.
    Matrix,
    /// A decoder convolution's kernel, `(cout, cin, k, k)`: its BatchNorm
    /// is folded in and it is then a product's weight like a
    /// [`Matrix`](Self::Matrix).
    Conv,
    /// A product's or convolution's per-output bias.
    Bias,
    /// A LayerNorm's scale (γ) or shift (β).
    LayerNorm(Affine),
    /// An eval-mode BatchNorm's parameter or running statistic, folded into
    /// the preceding convolution.
    BatchNorm(BatchNormPart),
    /// A LayerScale's per-channel γ.
    LayerScale,
    /// A learned token (class, registers).
    Token,
    /// The positional embedding, resampled to each input's patch grid.
    PosEmbed,
    /// Accepted with this shape and never read (`mask_token`,
    /// `num_batches_tracked`); may be absent.
    Unused,
}

/// The two halves of an affine normalisation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Affine {
    /// The multiplier (`weight`).
    Scale,
    /// The addend (`bias`).
    Shift,
}

/// The four tensors of eval-mode BatchNorm that take part in the fold.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BatchNormPart {
    /// γ (`weight`).
    Scale,
    /// β (`bias`).
    Shift,
    /// `running_mean`.
    Mean,
    /// `running_var`.
    Var,
}

impl Role {
    /// Whether the tensor is the weight of a matrix product on the device
    /// (what the GPU backend may keep as f16).
    pub fn is_matrix(self) -> bool {
        matches!(self, Role::Matrix | Role::Conv)
    }

    /// Whether the network reads the tensor, so a file must hold it.
    pub fn is_read(self) -> bool {
        self != Role::Unused
    }
}

/// One tensor of the state dict.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TensorSpec {
    /// Name without the `model.` prefix.
    pub name: String,
    /// Shape the configuration needs.
    pub shape: Vec<usize>,
    /// What it is to the network.
    pub role: Role,
}

/// A module path that tensor names are built under (candle's
/// `VarBuilder::pp`).
struct Path(String);

impl Path {
    fn root(name: &str) -> Self {
        Self(name.to_string())
    }

    fn pp(&self, part: impl std::fmt::Display) -> Self {
        Self(format!("{}.{part}", self.0))
    }

    fn tensor(&self, leaf: &str, shape: &[usize], role: Role) -> TensorSpec {
        TensorSpec {
            name: format!("{}.{leaf}", self.0),
            shape: shape.to_vec(),
            role,
        }
    }
}

/// A linear layer (or a convolution used as one): `weight` and `bias`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LinearTensors {
    /// `(out, in…)`, a [`Role::Matrix`].
    pub weight: TensorSpec,
    /// `(out)`.
    pub bias: TensorSpec,
}

impl LinearTensors {
    fn new(at: &Path, out: usize, inputs: &[usize]) -> Self {
        let shape: Vec<usize> = std::iter::once(out).chain(inputs.iter().copied()).collect();
        Self {
            weight: at.tensor("weight", &shape, Role::Matrix),
            bias: at.tensor("bias", &[out], Role::Bias),
        }
    }
}

/// A LayerNorm's `weight` and `bias`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NormTensors {
    /// γ.
    pub weight: TensorSpec,
    /// β.
    pub bias: TensorSpec,
}

impl NormTensors {
    fn new(at: &Path, width: usize) -> Self {
        Self {
            weight: at.tensor("weight", &[width], Role::LayerNorm(Affine::Scale)),
            bias: at.tensor("bias", &[width], Role::LayerNorm(Affine::Shift)),
        }
    }
}

/// One pre-norm transformer block of the ViT.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BlockTensors {
    /// Norm before attention.
    pub norm1: NormTensors,
    /// Fused query/key/value projection, `(3E, E)`.
    pub qkv: LinearTensors,
    /// Attention output projection.
    pub proj: LinearTensors,
    /// LayerScale of the attention branch.
    pub ls1: TensorSpec,
    /// Norm before the MLP.
    pub norm2: NormTensors,
    /// MLP expansion.
    pub fc1: LinearTensors,
    /// MLP contraction.
    pub fc2: LinearTensors,
    /// LayerScale of the MLP branch.
    pub ls2: TensorSpec,
}

/// The DINOv2 image encoder.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EncoderTensors {
    /// Class token, `(1, 1, E)`.
    pub cls_token: TensorSpec,
    /// Positional embedding of the trained grid, `(1, 1 + g², E)`.
    pub pos_embed: TensorSpec,
    /// Register tokens, `(1, R, E)`.
    pub register_tokens: TensorSpec,
    /// The masked-modelling token of pre-training (unused).
    pub mask_token: TensorSpec,
    /// Patch embedding, a stride-`p` convolution read as a product.
    pub patch_embed: LinearTensors,
    /// The transformer blocks.
    pub blocks: Vec<BlockTensors>,
    /// Final norm.
    pub norm: NormTensors,
}

/// An eval-mode BatchNorm.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BatchNormTensors {
    /// γ.
    pub weight: TensorSpec,
    /// β.
    pub bias: TensorSpec,
    /// Running mean.
    pub running_mean: TensorSpec,
    /// Running variance.
    pub running_var: TensorSpec,
    /// Training-step counter (unused).
    pub num_batches_tracked: TensorSpec,
}

impl BatchNormTensors {
    fn new(at: &Path, c: usize) -> Self {
        let part = |leaf, p| at.tensor(leaf, &[c], Role::BatchNorm(p));
        Self {
            weight: part("weight", BatchNormPart::Scale),
            bias: part("bias", BatchNormPart::Shift),
            running_mean: part("running_mean", BatchNormPart::Mean),
            running_var: part("running_var", BatchNormPart::Var),
            num_batches_tracked: at.tensor("num_batches_tracked", &[], Role::Unused),
        }
    }
}

/// A decoder convolution with its geometry, and the BatchNorm or bias that
/// follows it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ConvTensors {
    /// `(cout, cin, k, k)`, a [`Role::Conv`].
    pub weight: TensorSpec,
    /// The BatchNorm folded into it, if any.
    pub batch_norm: Option<BatchNormTensors>,
    /// Its own bias, if any.
    pub bias: Option<TensorSpec>,
    /// Stride.
    pub stride: usize,
    /// Zero padding on every side.
    pub pad: usize,
}

impl ConvTensors {
    /// A bias-free convolution followed by BatchNorm at `bn`.
    fn with_bn(at: &Path, bn: &Path, (cout, cin, k): (usize, usize, usize), stride: usize) -> Self {
        Self {
            batch_norm: Some(BatchNormTensors::new(bn, cout)),
            ..Self::plain(at, (cout, cin, k), stride, false)
        }
    }

    /// A convolution padded to keep the size at stride 1, with or without
    /// its own bias.
    fn plain(at: &Path, (cout, cin, k): (usize, usize, usize), stride: usize, bias: bool) -> Self {
        Self {
            weight: at.tensor("weight", &[cout, cin, k, k], Role::Conv),
            batch_norm: None,
            bias: bias.then(|| at.tensor("bias", &[cout], Role::Bias)),
            stride,
            pad: k / 2,
        }
    }
}

/// A torchvision `BasicBlock`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ResBlockTensors {
    /// 3×3, possibly strided, + BN + ReLU.
    pub conv1: ConvTensors,
    /// 3×3 + BN, before the residual add and ReLU.
    pub conv2: ConvTensors,
    /// 1×1 strided conv + BN on the identity path, when the shape changes.
    pub downsample: Option<ConvTensors>,
}

impl ResBlockTensors {
    fn new(at: &Path, cin: usize, cout: usize, stride: usize, downsample: bool) -> Self {
        Self {
            conv1: ConvTensors::with_bn(&at.pp("conv1"), &at.pp("bn1"), (cout, cin, 3), stride),
            conv2: ConvTensors::with_bn(&at.pp("conv2"), &at.pp("bn2"), (cout, cout, 3), 1),
            downsample: downsample.then(|| {
                ConvTensors::with_bn(
                    &at.pp("downsample.0"),
                    &at.pp("downsample.1"),
                    (cout, cin, 1),
                    stride,
                )
            }),
        }
    }
}

/// The ResNet-18-style BEV decoder, in the order the forward pass uses it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DecoderTensors {
    /// 7×7 stride-2 conv + BN + ReLU.
    pub first: ConvTensors,
    /// `layer1..layer3`, two blocks each.
    pub layers: [[ResBlockTensors; 2]; 3],
    /// The 1×1 convs of `up3_skip`, `up2_skip`, `up1_skip`.
    pub up: [ConvTensors; 3],
    /// The head's 3×3 conv (followed by InstanceNorm and ReLU).
    pub head_conv: ConvTensors,
    /// The final 1×1 conv to class logits (with bias).
    pub head_out: ConvTensors,
}

/// Every tensor of the Mapper for one configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelSpec {
    config: MapperConfig,
    /// The image encoder.
    pub encoder: EncoderTensors,
    /// Projection of the patch tokens to the latent width (a 1×1 conv).
    pub feat_projection: LinearTensors,
    /// Per-patch scale (depth-bin) classifier.
    pub scale_classifier: LinearTensors,
    /// The BEV decoder.
    pub decoder: DecoderTensors,
}

impl ModelSpec {
    /// The tensors `config` needs.
    pub fn new(config: &MapperConfig) -> Self {
        let v = &config.vit;
        let (e, l) = (v.embed_dim, config.latent_dim);
        let bb = Path::root(BACKBONE);
        let block = |i: usize| {
            let b = bb.pp(BLOCKS).pp(i);
            BlockTensors {
                norm1: NormTensors::new(&b.pp("norm1"), e),
                qkv: LinearTensors::new(&b.pp("attn.qkv"), 3 * e, &[e]),
                proj: LinearTensors::new(&b.pp("attn.proj"), e, &[e]),
                ls1: b.tensor("ls1.gamma", &[e], Role::LayerScale),
                norm2: NormTensors::new(&b.pp("norm2"), e),
                fc1: LinearTensors::new(&b.pp("mlp.fc1"), v.mlp_hidden, &[e]),
                fc2: LinearTensors::new(&b.pp("mlp.fc2"), e, &[v.mlp_hidden]),
                ls2: b.tensor("ls2.gamma", &[e], Role::LayerScale),
            }
        };
        let encoder = EncoderTensors {
            cls_token: bb.tensor("cls_token", &[1, 1, e], Role::Token),
            pos_embed: bb.tensor(
                "pos_embed",
                &[1, v.pos_grid * v.pos_grid + 1, e],
                Role::PosEmbed,
            ),
            register_tokens: bb.tensor("register_tokens", &[1, v.num_registers, e], Role::Token),
            mask_token: bb.tensor("mask_token", &[1, e], Role::Unused),
            patch_embed: LinearTensors::new(
                &bb.pp("patch_embed.proj"),
                e,
                &[3, v.patch_size, v.patch_size],
            ),
            blocks: (0..v.depth).map(block).collect(),
            norm: NormTensors::new(&bb.pp("norm"), e),
        };
        let s = config.num_scale_bins;
        Self {
            encoder,
            feat_projection: LinearTensors::new(
                &Path::root("image_encoder.feat_projection"),
                l,
                &[e, 1, 1],
            ),
            scale_classifier: LinearTensors::new(&Path::root("scale_classifier"), s, &[l]),
            decoder: Self::decoder(config),
            config: config.clone(),
        }
    }

    fn decoder(config: &MapperConfig) -> DecoderTensors {
        let l = config.latent_dim;
        let [c1, c2, c3] = config.decoder.widths;
        let d = Path::root("decoder");
        let layer = |i: usize, cin: usize, cout: usize, stride: usize| {
            let at = d.pp(format!("layer{i}"));
            [
                ResBlockTensors::new(&at.pp(0), cin, cout, stride, i > 1),
                ResBlockTensors::new(&at.pp(1), cout, cout, 1, false),
            ]
        };
        let up = |name: &str, cout: usize, cin: usize| {
            ConvTensors::plain(&d.pp(name).pp("upsample_layer.1"), (cout, cin, 1), 1, false)
        };
        let head = d.pp("segmentation_head");
        let k = config.decoder.num_classes;
        DecoderTensors {
            first: ConvTensors::with_bn(&d.pp("first_conv"), &d.pp("bn1"), (c1, l, 7), 2),
            layers: [
                layer(1, c1, c1, 1),
                layer(2, c1, c2, 2),
                layer(3, c2, c3, 2),
            ],
            up: [
                up("up3_skip", c2, c3),
                up("up2_skip", c1, c2),
                up("up1_skip", l, c1),
            ],
            head_conv: ConvTensors::plain(&head.pp(0), (l, l, 3), 1, false),
            head_out: ConvTensors::plain(&head.pp(4), (k, l, 1), 1, true),
        }
    }

    /// The spec of the architecture a file's tensor shapes describe (names
    /// without `model.`). The number of attention heads is not visible in
    /// any shape; DINOv2 always uses 64-wide heads, so `heads =
    /// embed_dim / 64`. Dimensions whose defining tensor is absent keep the
    /// ViT-B value, so validation can still list everything that is wrong.
    pub fn from_shapes(shapes: &BTreeMap<String, Vec<usize>>) -> Self {
        let mut c = MapperConfig::vit_b14();
        // The ViT-B spec's names, which every size shares.
        let names = Self::new(&c);
        let dim = |t: &TensorSpec, axis: usize| shapes.get(&t.name)?.get(axis).copied();
        let enc = &names.encoder;
        if let Some(e) = dim(&enc.cls_token, 2) {
            c.vit.embed_dim = e;
        }
        c.vit.num_heads = (c.vit.embed_dim / 64).max(1);
        if let Some(p) = dim(&enc.patch_embed.weight, 2) {
            c.vit.patch_size = p;
        }
        if let Some(r) = dim(&enc.register_tokens, 1) {
            c.vit.num_registers = r;
        }
        if let Some(n) = dim(&enc.pos_embed, 1) {
            c.vit.pos_grid = ((n.saturating_sub(1)) as f64).sqrt().round() as usize;
        }
        let blocks = format!("{BACKBONE}.{BLOCKS}.");
        let depth = shapes
            .keys()
            .filter_map(|k| {
                k.strip_prefix(&blocks)?
                    .split('.')
                    .next()?
                    .parse::<usize>()
                    .ok()
            })
            .max()
            .map(|m| m + 1);
        if let Some(d) = depth {
            c.vit.depth = d;
        }
        if let Some(h) = dim(&enc.blocks[0].fc1.weight, 0) {
            c.vit.mlp_hidden = h;
        }
        if let Some(l) = dim(&names.feat_projection.weight, 0) {
            c.latent_dim = l;
        }
        if let Some(s) = dim(&names.scale_classifier.weight, 0) {
            c.num_scale_bins = s;
        }
        let dec = &names.decoder;
        let widths = [
            &dec.first.weight,
            &dec.layers[1][0].conv1.weight,
            &dec.layers[2][0].conv1.weight,
        ];
        for (w, t) in c.decoder.widths.iter_mut().zip(widths) {
            if let Some(v) = dim(t, 0) {
                *w = v;
            }
        }
        if let Some(k) = dim(&dec.head_out.weight, 0) {
            c.decoder.num_classes = k;
        }
        Self::new(&c)
    }

    /// The configuration the spec was built for.
    pub fn config(&self) -> &MapperConfig {
        &self.config
    }

    /// Every tensor, in the order of the modules: encoder, projection,
    /// scale classifier, decoder.
    pub fn tensors(&self) -> Vec<&TensorSpec> {
        let mut out = Vec::new();
        self.encoder.walk(&mut out);
        self.feat_projection.walk(&mut out);
        self.scale_classifier.walk(&mut out);
        self.decoder.walk(&mut out);
        out
    }

    /// The weights of matrix products ([`Role::is_matrix`]), in the same
    /// order.
    pub fn matrices(&self) -> impl Iterator<Item = &TensorSpec> {
        self.tensors().into_iter().filter(|t| t.role.is_matrix())
    }
}

/// Lists a module's tensors in order.
trait Walk {
    fn walk<'a>(&'a self, out: &mut Vec<&'a TensorSpec>);
}

impl Walk for TensorSpec {
    fn walk<'a>(&'a self, out: &mut Vec<&'a TensorSpec>) {
        out.push(self);
    }
}

impl<T: Walk> Walk for Option<T> {
    fn walk<'a>(&'a self, out: &mut Vec<&'a TensorSpec>) {
        if let Some(t) = self {
            t.walk(out);
        }
    }
}

impl<T: Walk> Walk for [T] {
    fn walk<'a>(&'a self, out: &mut Vec<&'a TensorSpec>) {
        self.iter().for_each(|t| t.walk(out));
    }
}

impl<T: Walk, const N: usize> Walk for [T; N] {
    fn walk<'a>(&'a self, out: &mut Vec<&'a TensorSpec>) {
        self.as_slice().walk(out);
    }
}

/// `Walk` for a struct: its fields in declaration order.
macro_rules! walk_fields {
    ($ty:ty: $($field:ident),+) => {
        impl Walk for $ty {
            fn walk<'a>(&'a self, out: &mut Vec<&'a TensorSpec>) {
                $(self.$field.walk(out);)+
            }
        }
    };
}

walk_fields!(LinearTensors: weight, bias);
walk_fields!(NormTensors: weight, bias);
walk_fields!(BlockTensors: norm1, qkv, proj, ls1, norm2, fc1, fc2, ls2);
walk_fields!(EncoderTensors: cls_token, pos_embed, register_tokens, mask_token, patch_embed, blocks, norm);
walk_fields!(BatchNormTensors: weight, bias, running_mean, running_var, num_batches_tracked);
walk_fields!(ConvTensors: weight, batch_norm, bias);
walk_fields!(ResBlockTensors: conv1, conv2, downsample);
walk_fields!(DecoderTensors: first, layers, up, head_conv, head_out);
