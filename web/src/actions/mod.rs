//! What the page does in answer to the visitor: pick (a photo, an image, a
//! point), own (the visitor's own photo), show (what both end in: a photo
//! or a bare pose shown, with the OSM around it), mask (render the BEV
//! mask at the pose), predict (weights, Mapper, scores). Actions update
//! [`crate::app`]'s state; the components only read it and call these.

mod mask;
mod own;
mod pick;
mod predict;
mod show;

pub(crate) use mask::render_mask;
pub(crate) use own::{close_own, open_own_file, set_fov};
pub(crate) use pick::{pick_image_id, pick_point, pick_sample_photo, set_heading, turn_towards};
pub(crate) use predict::{cancel_prediction, load_file, load_weights};
pub(crate) use show::free_pose;

use crate::app::{cfg, with, Ui};

/// The map's Mapillary coverage layer follows the token: shown with it,
/// gone without it.
pub(crate) fn refresh_coverage(ui: Ui) {
    let base = cfg().mapillary_tiles;
    let token = ui.token().map(|t| t.expose().to_string());
    with(|h| {
        if let Some(m) = &h.map {
            m.set_coverage(&base, token);
        }
    });
}
