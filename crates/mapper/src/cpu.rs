//! The CPU backend: runs the whole model on a [`Preprocessed`] image.

use crate::config::MapperConfig;
use crate::decoder::Decoder;
use crate::input::{ForwardError, InputGrid, MEAN, STD};
use crate::ops::activation::sigmoid;
use crate::ops::matmul::{gemm, Bias, MatRef, PackedB};
use crate::ops::resize::nearest_index;
use crate::preprocess::{ModelCamera, Preprocessed};
use crate::projection::{self, Map};
use crate::spec::TensorSpec;
use crate::tensor::Tensor;
use crate::vit::Vit;
use crate::weights::Weights;

/// A stage of the forward pass, in order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// The ViT image encoder and the feature projection.
    Encoder,
    /// The polar projection to the BEV grid.
    Bev,
    /// The BEV decoder and the class probabilities.
    Decoder,
}

impl Stage {
    /// A short name for progress messages.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Encoder => "encoder",
            Stage::Bev => "BEV projection",
            Stage::Decoder => "decoder",
        }
    }
}

/// Everything one forward pass produces. Tensors use PyTorch's layouts.
#[derive(Debug, Clone)]
pub struct Prediction {
    /// Per-class probabilities (sigmoid), `(classes, Z, X)` with row 0 the
    /// farthest and column `X/2` on the camera axis.
    pub probabilities: Tensor,
    /// Logits before the sigmoid, `(classes, Z, X)`.
    pub logits: Tensor,
    /// Camera frustum, `Z × X` row-major (last Cartesian column dropped).
    pub valid: Vec<bool>,
    /// The image as the ViT sees it: nearest-resized to a multiple of the
    /// patch size and normalised, `(3, hp·p, wp·p)`.
    pub network_input: Tensor,
    /// Projected image features, `(latent, hp, wp)`.
    pub image_features: Tensor,
    /// Scale-classifier logits, `(hp, wp, bins)`.
    pub scale_logits: Tensor,
    /// Polar features, `(latent, Z, wp)`.
    pub polar_features: Tensor,
    /// BEV features before the crop, `(latent, Z, X + 1)`.
    pub bev_features: Tensor,
    /// The camera rescaled to the feature grid.
    pub feature_camera: ModelCamera,
}

/// The model, with weights packed for the CPU.
#[derive(Debug, Clone)]
pub struct CpuBackend {
    config: MapperConfig,
    vit: Vit,
    feat_projection: PackedB,
    feat_bias: Vec<f32>,
    scale_classifier: PackedB,
    scale_bias: Vec<f32>,
    decoder: Decoder,
}

pub(crate) fn chw_from_hwc(m: &Map) -> Tensor {
    let mut out = vec![0.0f32; m.data.len()];
    for p in 0..m.h * m.w {
        for c in 0..m.c {
            out[c * m.h * m.w + p] = m.data[p * m.c + c];
        }
    }
    Tensor::new(vec![m.c, m.h, m.w], out).expect("sized from the map")
}

impl CpuBackend {
    /// Packs validated weights (folds BatchNorm, lays out GEMM operands).
    pub fn new(weights: &Weights) -> Self {
        let config = weights.config().clone();
        let (l, e, s) = (
            config.latent_dim,
            config.vit.embed_dim,
            config.num_scale_bins,
        );
        let spec = weights.spec();
        let data = |t: &TensorSpec| weights.tensor(t).data();
        Self {
            vit: Vit::new(weights),
            feat_projection: PackedB::from_nk(data(&spec.feat_projection.weight), l, e),
            feat_bias: data(&spec.feat_projection.bias).to_vec(),
            scale_classifier: PackedB::from_nk(data(&spec.scale_classifier.weight), s, l),
            scale_bias: data(&spec.scale_classifier.bias).to_vec(),
            decoder: Decoder::new(weights),
            config,
        }
    }

    /// The model configuration.
    pub fn config(&self) -> &MapperConfig {
        &self.config
    }

    /// Runs the model on a preprocessed image.
    pub fn predict(&self, input: &Preprocessed) -> Result<Prediction, ForwardError> {
        self.forward(&input.image, &input.camera)
    }

    /// [`CpuBackend::predict`], calling `on_stage` as each stage begins
    /// (for a page that shows where a long pass is).
    pub fn predict_observed(
        &self,
        input: &Preprocessed,
        on_stage: &mut dyn FnMut(Stage),
    ) -> Result<Prediction, ForwardError> {
        self.forward_observed(&input.image, &input.camera, on_stage)
    }

    /// Runs the model on a `(3, H, W)` RGB image in [0, 1] (not normalised)
    /// and its camera.
    pub fn forward(
        &self,
        image: &Tensor,
        camera: &ModelCamera,
    ) -> Result<Prediction, ForwardError> {
        self.forward_observed(image, camera, &mut |_| {})
    }

    /// [`CpuBackend::forward`] with a call to `on_stage` as each stage
    /// begins.
    pub fn forward_observed(
        &self,
        image: &Tensor,
        camera: &ModelCamera,
        on_stage: &mut dyn FnMut(Stage),
    ) -> Result<Prediction, ForwardError> {
        let grid = InputGrid::new(image, camera, self.config.vit.patch_size)?;
        let InputGrid {
            h,
            w,
            hp,
            wp,
            nh,
            nw,
        } = grid;
        // Nearest resize to a multiple of the patch, then ImageNet norm.
        let src = image.data();
        let mut x = vec![0.0f32; 3 * nh * nw];
        for c in 0..3 {
            for y in 0..nh {
                let sy = nearest_index(y, h, nh);
                for xx in 0..nw {
                    let v = src[c * h * w + sy * w + nearest_index(xx, w, nw)];
                    x[c * nh * nw + y * nw + xx] = (v - MEAN[c]) / STD[c];
                }
            }
        }
        on_stage(Stage::Encoder);
        let tokens = self.vit.forward(&x, hp, wp);
        let network_input = Tensor::new(vec![3, nh, nw], x).expect("sized above");

        let (e, l, s) = (
            self.config.vit.embed_dim,
            self.config.latent_dim,
            self.config.num_scale_bins,
        );
        let np = hp * wp;
        let mut feats = vec![0.0f32; np * l];
        gemm(
            MatRef {
                data: &tokens,
                m: np,
                stride: e,
            },
            &self.feat_projection,
            Bias::Col(&self.feat_bias),
            &mut feats,
            l,
        );
        let mut scales = vec![0.0f32; np * s];
        gemm(
            MatRef {
                data: &feats,
                m: np,
                stride: l,
            },
            &self.scale_classifier,
            Bias::Col(&self.scale_bias),
            &mut scales,
            s,
        );
        let features = Map {
            h: hp,
            w: wp,
            c: l,
            data: feats,
        };
        let scales = Map {
            h: hp,
            w: wp,
            c: s,
            data: scales,
        };

        on_stage(Stage::Bev);
        let fcam = grid.feature_camera(camera);
        let bev_cfg = &self.config.bev;
        let polar = projection::polar(&features, &scales, fcam.fy as f32, bev_cfg);
        let (bev, valid_full) =
            projection::cartesian(&polar, fcam.fx as f32, fcam.cx as f32, bev_cfg);

        // Drop the last column (x = +x_max) before decoding.
        let (nz, nxf) = (bev.h, bev.w);
        let nx = nxf - 1;
        let mut cropped = Vec::with_capacity(nz * nx * l);
        let mut valid = Vec::with_capacity(nz * nx);
        for r in 0..nz {
            cropped.extend_from_slice(&bev.data[r * nxf * l..(r * nxf + nx) * l]);
            valid.extend_from_slice(&valid_full[r * nxf..r * nxf + nx]);
        }
        on_stage(Stage::Decoder);
        let logits_map = self.decoder.forward(&Map {
            h: nz,
            w: nx,
            c: l,
            data: cropped,
        });
        let logits = chw_from_hwc(&logits_map);
        let probabilities = Tensor::new(
            logits.shape().to_vec(),
            logits.data().iter().map(|&v| sigmoid(v)).collect(),
        )
        .expect("same shape");
        Ok(Prediction {
            probabilities,
            logits,
            valid,
            network_input,
            image_features: chw_from_hwc(&features),
            scale_logits: Tensor::new(vec![hp, wp, s], scales.data).expect("sized above"),
            polar_features: chw_from_hwc(&polar),
            bev_features: chw_from_hwc(&bev),
            feature_camera: fcam,
        })
    }
}
