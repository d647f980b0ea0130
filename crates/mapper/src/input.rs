//! What both backends accept and how they size it: the image-shape check,
//! the patch grid the ViT sees, the ImageNet normalisation and the camera
//! rescaled to the feature grid, so the CPU and GPU passes cannot drift
//! apart on any of them.

use crate::preprocess::ModelCamera;
use crate::tensor::Tensor;

/// ImageNet channel means the network input is normalised with.
pub(crate) const MEAN: [f32; 3] = [0.485, 0.456, 0.406];
/// ImageNet channel standard deviations.
pub(crate) const STD: [f32; 3] = [0.229, 0.224, 0.225];

/// Why a forward pass could not run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ForwardError {
    /// The image tensor is not `(3, H, W)` or disagrees with the camera.
    #[error(
        "image tensor has shape {shape:?}; expected (3, {height}, {width}) to match the camera"
    )]
    Shape {
        /// Shape given.
        shape: Vec<usize>,
        /// Camera height.
        height: usize,
        /// Camera width.
        width: usize,
    },
    /// The image is smaller than one patch.
    #[error("image {width}×{height} is smaller than one {patch}×{patch} patch")]
    TooSmall {
        /// Width.
        width: usize,
        /// Height.
        height: usize,
        /// Patch size.
        patch: usize,
    },
}

/// The sizes of one accepted input.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct InputGrid {
    /// Image (and camera) height.
    pub(crate) h: usize,
    /// Image (and camera) width.
    pub(crate) w: usize,
    /// Rows of patches.
    pub(crate) hp: usize,
    /// Columns of patches.
    pub(crate) wp: usize,
    /// Height of the network input, nearest-resized to whole patches.
    pub(crate) nh: usize,
    /// Width of the network input.
    pub(crate) nw: usize,
}

impl InputGrid {
    /// Checks a `(3, H, W)` image against its camera and sizes its grid of
    /// `patch × patch` patches.
    pub(crate) fn new(
        image: &Tensor,
        camera: &ModelCamera,
        patch: usize,
    ) -> Result<Self, ForwardError> {
        let (h, w) = (camera.height, camera.width);
        if image.shape() != [3, h, w] {
            return Err(ForwardError::Shape {
                shape: image.shape().to_vec(),
                height: h,
                width: w,
            });
        }
        let (hp, wp) = (h / patch, w / patch);
        if hp == 0 || wp == 0 {
            return Err(ForwardError::TooSmall {
                width: w,
                height: h,
                patch,
            });
        }
        Ok(Self {
            h,
            w,
            hp,
            wp,
            nh: hp * patch,
            nw: wp * patch,
        })
    }

    /// The camera rescaled to the patch grid (MIA rescales both axes by
    /// `wp / W`).
    pub(crate) fn feature_camera(&self, camera: &ModelCamera) -> ModelCamera {
        let k = self.wp as f64 / self.w as f64;
        camera.scaled(k, k, self.wp, self.hp)
    }
}
