//! Model hyper-parameters, derived from the weights rather than trusted from
//! a config file.
//!
//! Every width comes from a tensor shape
//! ([`ModelSpec::from_shapes`](crate::spec::ModelSpec::from_shapes)), so the
//! same code runs the released ViT-B/14 model, a ViT-S/14 retrain or the
//! small test model; the tensors each configuration needs are listed in
//! [`crate::spec`].

/// The DINOv2 image encoder.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct VitConfig {
    /// Token width (768 for ViT-B, 384 for ViT-S).
    pub embed_dim: usize,
    /// Number of transformer blocks.
    pub depth: usize,
    /// Attention heads (`embed_dim / 64`).
    pub num_heads: usize,
    /// Hidden width of the MLP.
    pub mlp_hidden: usize,
    /// Patch side in pixels (14).
    pub patch_size: usize,
    /// Register tokens inserted after the class token (4).
    pub num_registers: usize,
    /// Side of the square grid the positional embedding was trained for (37).
    pub pos_grid: usize,
}

/// The ResNet-18-style BEV decoder.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DecoderConfig {
    /// Channels of `layer1`, `layer2`, `layer3` (64, 128, 256).
    pub widths: [usize; 3],
    /// Output classes (6).
    pub num_classes: usize,
}

/// Geometry of the bird's-eye view.
#[derive(Debug, Clone, PartialEq)]
pub struct BevConfig {
    /// Farthest depth in metres (50).
    pub z_max: f32,
    /// Half width in metres (25).
    pub x_max: f32,
    /// Cells per metre (2, i.e. 0.5 m cells).
    pub pixels_per_meter: f32,
    /// log2 range of the scale bins (`[0, 9]`).
    pub scale_range: (f32, f32),
}

impl BevConfig {
    /// Cell size in metres.
    pub fn step(&self) -> f32 {
        1.0 / self.pixels_per_meter
    }

    /// Rows of the BEV (and depths of the polar map): 100.
    pub fn num_depths(&self) -> usize {
        (self.z_max * self.pixels_per_meter).round() as usize
    }

    /// Columns of the Cartesian grid before the last one is dropped: 101.
    pub fn num_columns(&self) -> usize {
        (2.0 * self.x_max * self.pixels_per_meter).round() as usize + 1
    }
}

/// Everything needed to run the model.
#[derive(Debug, Clone, PartialEq)]
pub struct MapperConfig {
    /// Image encoder.
    pub vit: VitConfig,
    /// Channels of the projected image features and the BEV (128).
    pub latent_dim: usize,
    /// Bins of the scale classifier (32).
    pub num_scale_bins: usize,
    /// Decoder widths.
    pub decoder: DecoderConfig,
    /// BEV geometry.
    pub bev: BevConfig,
}

impl MapperConfig {
    /// The released model: DINOv2 ViT-B/14 with 4 registers.
    pub fn vit_b14() -> Self {
        Self {
            vit: VitConfig {
                embed_dim: 768,
                depth: 12,
                num_heads: 12,
                mlp_hidden: 3072,
                patch_size: 14,
                num_registers: 4,
                pos_grid: 37,
            },
            latent_dim: 128,
            num_scale_bins: 32,
            decoder: DecoderConfig {
                widths: [64, 128, 256],
                num_classes: 6,
            },
            bev: BevConfig {
                z_max: 50.0,
                x_max: 25.0,
                pixels_per_meter: 2.0,
                scale_range: (0.0, 9.0),
            },
        }
    }

    /// Checks the derived sizes form a runnable model (shapes alone can
    /// describe, e.g., an embedding that 64-wide heads cannot split).
    pub fn check(&self) -> Result<(), String> {
        let v = &self.vit;
        if v.embed_dim == 0 || !v.embed_dim.is_multiple_of(v.num_heads) {
            return Err(format!(
                "embed_dim {} does not split into {} heads",
                v.embed_dim, v.num_heads
            ));
        }
        let dims = [
            ("patch size", v.patch_size),
            ("MLP width", v.mlp_hidden),
            ("positional grid", v.pos_grid),
            ("latent_dim", self.latent_dim),
            (
                "decoder width",
                self.decoder.widths.iter().copied().min().unwrap_or(0),
            ),
            ("classes", self.decoder.num_classes),
        ];
        if let Some((what, _)) = dims.iter().find(|(_, d)| *d == 0) {
            return Err(format!("{what} is zero"));
        }
        if self.num_scale_bins < 2 {
            return Err("the scale classifier needs at least 2 bins".into());
        }
        Ok(())
    }
}
