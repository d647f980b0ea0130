//! Model hyper-parameters, derived from the weights rather than trusted from
//! a config file, and the tensor list the architecture needs.
//!
//! Every width comes from a tensor shape, so the same code runs the released
//! ViT-B/14 model, a ViT-S/14 retrain or the small test model. The number of
//! attention heads is not visible in any shape; DINOv2 always uses 64-wide
//! heads, so `heads = embed_dim / 64`.

use std::collections::BTreeMap;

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

/// Whether the architecture needs a tensor.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Need {
    /// Must be present with this shape.
    Required,
    /// Accepted with this shape but unused (`mask_token`, `num_batches_tracked`).
    Optional,
}

const BB: &str = "image_encoder.backbone_model.";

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

    /// Derives the configuration from tensor shapes (names without the
    /// `model.` prefix). Dimensions whose defining tensor is absent keep the
    /// ViT-B value, so validation can still list everything that is wrong.
    pub fn from_shapes(shapes: &BTreeMap<String, Vec<usize>>) -> Self {
        let mut c = Self::vit_b14();
        let dim = |name: &str, axis: usize| shapes.get(name).and_then(|s| s.get(axis).copied());
        if let Some(e) = dim(&format!("{BB}cls_token"), 2) {
            c.vit.embed_dim = e;
        }
        c.vit.num_heads = (c.vit.embed_dim / 64).max(1);
        if let Some(p) = dim(&format!("{BB}patch_embed.proj.weight"), 2) {
            c.vit.patch_size = p;
        }
        if let Some(r) = dim(&format!("{BB}register_tokens"), 1) {
            c.vit.num_registers = r;
        }
        if let Some(n) = dim(&format!("{BB}pos_embed"), 1) {
            let g = ((n.saturating_sub(1)) as f64).sqrt().round() as usize;
            c.vit.pos_grid = g;
        }
        let blocks = format!("{BB}blocks.");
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
        if let Some(h) = dim(&format!("{BB}blocks.0.mlp.fc1.weight"), 0) {
            c.vit.mlp_hidden = h;
        }
        if let Some(l) = dim("image_encoder.feat_projection.weight", 0) {
            c.latent_dim = l;
        }
        if let Some(s) = dim("scale_classifier.weight", 0) {
            c.num_scale_bins = s;
        }
        if let Some(w) = dim("decoder.first_conv.weight", 0) {
            c.decoder.widths[0] = w;
        }
        if let Some(w) = dim("decoder.layer2.0.conv1.weight", 0) {
            c.decoder.widths[1] = w;
        }
        if let Some(w) = dim("decoder.layer3.0.conv1.weight", 0) {
            c.decoder.widths[2] = w;
        }
        if let Some(k) = dim("decoder.segmentation_head.4.weight", 0) {
            c.decoder.num_classes = k;
        }
        c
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

    /// Every tensor the architecture reads (names without `model.`), with
    /// its shape.
    pub fn expected_tensors(&self) -> Vec<(String, Vec<usize>, Need)> {
        use Need::{Optional, Required};
        let v = &self.vit;
        let e = v.embed_dim;
        let mut out: Vec<(String, Vec<usize>, Need)> = Vec::new();
        let mut add =
            |name: String, shape: &[usize], need: Need| out.push((name, shape.to_vec(), need));
        add(format!("{BB}cls_token"), &[1, 1, e], Required);
        add(
            format!("{BB}pos_embed"),
            &[1, v.pos_grid * v.pos_grid + 1, e],
            Required,
        );
        add(
            format!("{BB}register_tokens"),
            &[1, v.num_registers, e],
            Required,
        );
        add(format!("{BB}mask_token"), &[1, e], Optional);
        add(
            format!("{BB}patch_embed.proj.weight"),
            &[e, 3, v.patch_size, v.patch_size],
            Required,
        );
        add(format!("{BB}patch_embed.proj.bias"), &[e], Required);
        for i in 0..v.depth {
            let b = format!("{BB}blocks.{i}.");
            for (n, s) in [
                ("norm1.weight", vec![e]),
                ("norm1.bias", vec![e]),
                ("attn.qkv.weight", vec![3 * e, e]),
                ("attn.qkv.bias", vec![3 * e]),
                ("attn.proj.weight", vec![e, e]),
                ("attn.proj.bias", vec![e]),
                ("ls1.gamma", vec![e]),
                ("norm2.weight", vec![e]),
                ("norm2.bias", vec![e]),
                ("mlp.fc1.weight", vec![v.mlp_hidden, e]),
                ("mlp.fc1.bias", vec![v.mlp_hidden]),
                ("mlp.fc2.weight", vec![e, v.mlp_hidden]),
                ("mlp.fc2.bias", vec![e]),
                ("ls2.gamma", vec![e]),
            ] {
                add(format!("{b}{n}"), &s, Required);
            }
        }
        add(format!("{BB}norm.weight"), &[e], Required);
        add(format!("{BB}norm.bias"), &[e], Required);
        let l = self.latent_dim;
        add(
            "image_encoder.feat_projection.weight".into(),
            &[l, e, 1, 1],
            Required,
        );
        add("image_encoder.feat_projection.bias".into(), &[l], Required);
        add(
            "scale_classifier.weight".into(),
            &[self.num_scale_bins, l],
            Required,
        );
        add(
            "scale_classifier.bias".into(),
            &[self.num_scale_bins],
            Required,
        );
        let [c1, c2, c3] = self.decoder.widths;
        let bn = |add: &mut dyn FnMut(String, &[usize], Need), name: &str, c: usize| {
            for p in ["weight", "bias", "running_mean", "running_var"] {
                add(format!("decoder.{name}.{p}"), &[c], Required);
            }
            add(format!("decoder.{name}.num_batches_tracked"), &[], Optional);
        };
        add("decoder.first_conv.weight".into(), &[c1, l, 7, 7], Required);
        bn(&mut add, "bn1", c1);
        for (layer, cin, cout) in [(1, c1, c1), (2, c1, c2), (3, c2, c3)] {
            for blk in 0..2 {
                let p = format!("layer{layer}.{blk}");
                let bin = if blk == 0 { cin } else { cout };
                add(
                    format!("decoder.{p}.conv1.weight"),
                    &[cout, bin, 3, 3],
                    Required,
                );
                bn(&mut add, &format!("{p}.bn1"), cout);
                add(
                    format!("decoder.{p}.conv2.weight"),
                    &[cout, cout, 3, 3],
                    Required,
                );
                bn(&mut add, &format!("{p}.bn2"), cout);
                if blk == 0 && layer > 1 {
                    add(
                        format!("decoder.{p}.downsample.0.weight"),
                        &[cout, cin, 1, 1],
                        Required,
                    );
                    bn(&mut add, &format!("{p}.downsample.1"), cout);
                }
            }
        }
        add(
            "decoder.up3_skip.upsample_layer.1.weight".into(),
            &[c2, c3, 1, 1],
            Required,
        );
        add(
            "decoder.up2_skip.upsample_layer.1.weight".into(),
            &[c1, c2, 1, 1],
            Required,
        );
        add(
            "decoder.up1_skip.upsample_layer.1.weight".into(),
            &[l, c1, 1, 1],
            Required,
        );
        add(
            "decoder.segmentation_head.0.weight".into(),
            &[l, l, 3, 3],
            Required,
        );
        let k = self.decoder.num_classes;
        add(
            "decoder.segmentation_head.4.weight".into(),
            &[k, l, 1, 1],
            Required,
        );
        add("decoder.segmentation_head.4.bias".into(), &[k], Required);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The spec's state-dict listing (276 keys, ViT-B/14) must be exactly
    /// what the derived ViT-B configuration expects.
    #[test]
    fn vit_b_matches_spec_listing() {
        let expected = MapperConfig::vit_b14().expected_tensors();
        assert_eq!(expected.len(), 276);
        let listing = include_str!("../tests/data/mapper-state-dict-vitb14.txt");
        let mut shapes = BTreeMap::new();
        for line in listing.lines().filter(|l| !l.is_empty()) {
            let mut cols = line.split('\t');
            let name = cols
                .next()
                .unwrap()
                .strip_prefix("model.")
                .unwrap()
                .to_string();
            let shape: Vec<usize> = cols
                .next()
                .unwrap()
                .trim_matches(|c| c == '(' || c == ')')
                .split(',')
                .filter_map(|s| s.trim().parse().ok())
                .collect();
            shapes.insert(name, shape);
        }
        assert_eq!(shapes.len(), 276);
        for (name, shape, _) in &expected {
            assert_eq!(shapes.get(name), Some(shape), "{name}");
        }
        assert_eq!(MapperConfig::from_shapes(&shapes), MapperConfig::vit_b14());
        let params: usize = expected
            .iter()
            .filter(|(n, _, _)| !n.ends_with("num_batches_tracked"))
            .map(|(_, s, _)| s.iter().product::<usize>())
            .sum();
        // 90,058,278 parameters plus 4,480 BatchNorm running-stat elements.
        assert_eq!(params, 90_058_278 + 4_480);
    }

    /// A ViT-S/14 retrain: 384-wide, 6 heads, projection 384→128.
    #[test]
    fn vit_s_is_derived_from_shapes() {
        let mut c = MapperConfig::vit_b14();
        c.vit.embed_dim = 384;
        c.vit.mlp_hidden = 1536;
        // Shapes as a ViT-S checkpoint would hold them (heads unknown here).
        let shapes: BTreeMap<String, Vec<usize>> = c
            .expected_tensors()
            .into_iter()
            .map(|(n, s, _)| (n, s))
            .collect();
        let derived = MapperConfig::from_shapes(&shapes);
        assert_eq!(derived.vit.num_heads, 6);
        assert_eq!(derived.vit.embed_dim, 384);
        assert_eq!(derived.vit.mlp_hidden, 1536);
        assert_eq!(derived.vit.depth, 12);
        assert!(derived.check().is_ok());
        let mut bad = derived;
        bad.vit.embed_dim = 385;
        assert!(bad.check().is_err());
    }
}
