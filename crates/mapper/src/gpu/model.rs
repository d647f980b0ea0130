//! The whole model on the GPU: weights uploaded once ([`super::upload`]),
//! then each forward pass recorded ([`super::forward`]) and read back in
//! one go into the same [`Prediction`] the CPU backend returns.
//!
//! Everything that depends only on the input size or the camera — the
//! positional-embedding resampling, the nearest-resize source indices, the
//! depth-bin and Cartesian sampling taps and the frustum mask — is computed
//! on the host with the CPU backend's own functions, so those stay
//! bit-identical between backends; all per-pixel and per-channel work runs
//! in WGSL.

use super::context::{Gpu, GpuOptions};
use super::error::GpuError;
use super::forward::{self, Input};
use super::pipelines::Pipelines;
use super::upload::{DeviceWeights, WeightStorage};
use crate::config::MapperConfig;
use crate::cpu::{chw_from_hwc, Prediction};
use crate::input::InputGrid;
use crate::preprocess::{ModelCamera, Preprocessed};
use crate::projection::{cartesian_taps, Map};
use crate::tensor::Tensor;
use crate::weights::Weights;

/// The Mapper model with its weights on a GPU.
#[derive(Debug)]
pub struct GpuBackend {
    gpu: Gpu,
    pipes: Pipelines,
    config: MapperConfig,
    weights: DeviceWeights,
}

impl GpuBackend {
    /// Uploads validated weights (BatchNorm folded exactly as the CPU
    /// backend does) and compiles the kernels for `device`.
    pub async fn new(
        weights: &Weights,
        device: ::wgpu::Device,
        queue: ::wgpu::Queue,
    ) -> Result<Self, GpuError> {
        Self::with_options(weights, device, queue, GpuOptions::default()).await
    }

    /// [`Self::new`] with explicit [`GpuOptions`].
    pub async fn with_options(
        weights: &Weights,
        device: ::wgpu::Device,
        queue: ::wgpu::Queue,
        options: GpuOptions,
    ) -> Result<Self, GpuError> {
        let gpu = Gpu::new(device, queue, options)?;
        let pipes = Pipelines::new(&gpu).await?;
        let scope = gpu.scope();
        let uploaded = DeviceWeights::upload(&gpu, weights);
        scope.end().await?;
        Ok(Self {
            weights: uploaded?,
            config: weights.config().clone(),
            gpu,
            pipes,
        })
    }

    /// Opens the default adapter (see [`super::request_device`]) and builds
    /// the model on it.
    pub async fn from_default_adapter(weights: &Weights) -> Result<Self, GpuError> {
        let (device, queue, _) = super::request_device().await?;
        Self::new(weights, device, queue).await
    }

    /// The model configuration.
    pub fn config(&self) -> &MapperConfig {
        &self.config
    }

    /// How the weight matrices are kept on the device (see
    /// [`GpuOptions::weights`]).
    pub fn weight_storage(&self) -> WeightStorage {
        self.weights.storage
    }

    /// The adapter the model runs on.
    pub fn adapter_info(&self) -> ::wgpu::AdapterInfo {
        self.gpu.device.adapter_info()
    }

    /// Runs the model on a preprocessed image.
    pub async fn predict(&self, input: &Preprocessed) -> Result<Prediction, GpuError> {
        self.forward(&input.image, &input.camera).await
    }

    /// Runs the model on a `(3, H, W)` RGB image in [0, 1] (not normalised)
    /// and its camera; the same contract and outputs as
    /// [`crate::CpuBackend::forward`].
    pub async fn forward(
        &self,
        image: &Tensor,
        camera: &ModelCamera,
    ) -> Result<Prediction, GpuError> {
        let grid = InputGrid::new(image, camera, self.config.vit.patch_size)?;
        let (hp, wp) = (grid.hp, grid.wp);
        let bev = &self.config.bev;
        let fcam = grid.feature_camera(camera);
        let nz = bev.num_depths();
        let (taps, valid_full) = cartesian_taps(nz, wp, fcam.fx as f32, fcam.cx as f32, bev);
        let input = Input {
            image,
            grid,
            fcam,
            taps: &taps,
            nz,
            nx: bev.num_columns(),
        };

        let scope = self.gpu.scope();
        let encoded = forward::record(&self.gpu, &self.pipes, &self.weights, &self.config, &input);
        scope.end().await?;
        let out = encoded?;
        let (nh, nw, nx) = (grid.nh, grid.nw, input.nx);

        let (l, s, classes) = (
            self.config.latent_dim,
            self.config.num_scale_bins,
            self.config.decoder.num_classes,
        );
        let nxc = nx - 1;
        let read = self
            .gpu
            .read(&[
                (&out.network_input, 3 * nh * nw),
                (&out.feats, hp * wp * l),
                (&out.scales, hp * wp * s),
                (&out.polar, nz * wp * l),
                (&out.bev, nz * nx * l),
                (&out.logits, classes * nz * nxc),
                (&out.probs, classes * nz * nxc),
            ])
            .await?;
        let mut read = read.into_iter();
        let mut next = || read.next().unwrap_or_default();
        let tensor = |shape: Vec<usize>, v: Vec<f32>| {
            Tensor::new(shape, v).ok_or_else(|| GpuError::Readback("short read".into()))
        };
        let map = |h: usize, w: usize, c: usize, data: Vec<f32>| Map { h, w, c, data };
        let network_input = tensor(vec![3, nh, nw], next())?;
        let image_features = chw_from_hwc(&map(hp, wp, l, next()));
        let scale_logits = tensor(vec![hp, wp, s], next())?;
        let polar_features = chw_from_hwc(&map(nz, wp, l, next()));
        let bev_features = chw_from_hwc(&map(nz, nx, l, next()));
        let logits = tensor(vec![classes, nz, nxc], next())?;
        let probabilities = tensor(vec![classes, nz, nxc], next())?;
        let valid = valid_full
            .chunks_exact(nx)
            .flat_map(|row| row[..nxc].iter().copied())
            .collect();
        Ok(Prediction {
            probabilities,
            logits,
            valid,
            network_input,
            image_features,
            scale_logits,
            polar_features,
            bev_features,
            feature_camera: input.fcam,
        })
    }
}
