//! Rendering masks for poses over a city's [`Scene`].

use mapit_core::mask::{MASK_SIZE, NUM_CLASSES};
use mapit_core::utm::UtmZone;
use mapit_core::{BevMask, LatLon, Pose};
use mapit_osm::OsmData;
use thiserror::Error;
use tiny_skia::{FillRule, Mask, PathBuilder, Rect, Transform};

use crate::camera::Placement;
use crate::coverage::Coverage;
use crate::geometry::push_transformed;
use crate::index::GridIndex;
use crate::scene::{Scene, PX_PER_M};
use crate::style::{Options, Style};

/// Why a pose could not be rendered.
#[derive(Debug, Error, PartialEq)]
pub enum RenderError {
    /// The pose's fields are unusable (the message names the field).
    #[error("{0}")]
    BadPose(String),
    /// The pose lies outside the area the OSM data covers.
    #[error("pose {id} at ({lat:.6}, {lon:.6}) is outside the OSM data ({extent})")]
    OutsideData {
        /// Pose id.
        id: String,
        /// Latitude.
        lat: f64,
        /// Longitude.
        lon: f64,
        /// The data's extent, as text.
        extent: String,
    },
}

/// Why a city could not be prepared.
#[derive(Debug, Error, PartialEq, Eq)]
pub enum CityError {
    /// The OSM data holds no geometry at all.
    #[error("the OSM data is empty")]
    Empty,
}

/// How shapes are turned into pixel coverage.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Rasterizer {
    /// Exact-area coverage accumulation ([`crate::coverage`]); a pixel is
    /// set where coverage exceeds half an 8-bit alpha step, as cairo's
    /// `alpha != 0` in MIA. The default: several times faster.
    #[default]
    Coverage,
    /// tiny-skia's anti-aliased fill (4× supersampled), any coverage. The
    /// reference the fast path is tested against.
    TinySkia,
}

/// Coverage above which a pixel counts as touched: half of one step of an
/// 8-bit alpha channel, i.e. what rounds to a non-zero alpha in cairo.
const TOUCHED: f32 = 0.5 / 255.0;

/// A city's OSM data styled, projected and indexed once, ready to render
/// any number of poses.
pub struct BevRenderer {
    rasterizer: Rasterizer,
    scene: Scene,
    index: GridIndex,
    bounds: Vec<Rect>,
    style: Style,
    zone: UtmZone,
    extent: mapit_osm::Bounds,
}

/// Reusable per-thread buffers, so rendering allocates nothing per pose.
pub struct Scratch {
    masks: Vec<Mask>,
    paths: Vec<PathBuilder>,
    coverage: Coverage<NUM_CLASSES, 12>,
    ids: Vec<u32>,
}

impl Default for Scratch {
    fn default() -> Self {
        Scratch {
            masks: (0..NUM_CLASSES)
                .map(|_| {
                    Mask::new(MASK_SIZE as u32, MASK_SIZE as u32).expect("224×224 is a valid size")
                })
                .collect(),
            paths: (0..NUM_CLASSES).map(|_| PathBuilder::new()).collect(),
            coverage: Coverage::new(MASK_SIZE, MASK_SIZE),
            ids: Vec::new(),
        }
    }
}

/// Half-side of the square of scene pixels a mask can see from its camera:
/// the mask's half diagonal (√2·112 px) plus the camera's possible offset
/// from the centre and a margin for anti-aliasing.
const REACH_PX: f32 = 112.0 * std::f32::consts::SQRT_2 + 4.0;

impl BevRenderer {
    /// Styles and indexes `data`. `options` override the style's defaults.
    pub fn new(data: &OsmData, style: Style, options: Option<Options>) -> Result<Self, CityError> {
        let frame = Scene::frame_for(data).ok_or(CityError::Empty)?;
        let extent = data.bbox().ok_or(CityError::Empty)?;
        let options = options.unwrap_or(style.options);
        let scene = Scene::build(data, &style, options, frame);
        let bounds: Vec<Rect> = scene.shapes.iter().map(|s| s.bounds()).collect();
        let index = GridIndex::new(&bounds);
        let origin = frame.origin();
        Ok(BevRenderer {
            rasterizer: Rasterizer::default(),
            scene,
            index,
            bounds,
            style,
            zone: UtmZone::containing(origin),
            extent,
        })
    }

    /// The styled scene.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The style in use.
    pub fn style(&self) -> &Style {
        &self.style
    }

    /// The UTM zone MIA's crop is computed in (the zone of the data's centre,
    /// as MIA estimates one zone per city).
    pub fn utm_zone(&self) -> UtmZone {
        self.zone
    }

    /// Sets the UTM zone used by the `mia-2024` camera placement.
    pub fn set_utm_zone(&mut self, zone: UtmZone) {
        self.zone = zone;
    }

    /// Chooses the rasteriser (the default is [`Rasterizer::Coverage`]).
    pub fn set_rasterizer(&mut self, r: Rasterizer) {
        self.rasterizer = r;
    }

    /// Renders one pose with fresh buffers.
    pub fn render(&self, pose: &Pose) -> Result<BevMask, RenderError> {
        self.render_with(pose, &mut Scratch::default())
    }

    /// Renders one pose, reusing `scratch`.
    pub fn render_with(&self, pose: &Pose, scratch: &mut Scratch) -> Result<BevMask, RenderError> {
        let mut mask = BevMask::new();
        self.render_into(pose, scratch, &mut mask)?;
        Ok(mask)
    }

    /// Renders one pose into `mask` (overwriting it), reusing `scratch`:
    /// the allocation-free form for rendering many poses.
    pub fn render_into(
        &self,
        pose: &Pose,
        scratch: &mut Scratch,
        mask: &mut BevMask,
    ) -> Result<(), RenderError> {
        pose.validate().map_err(RenderError::BadPose)?;
        let p = LatLon::new(pose.lat, pose.lon);
        let e = &self.extent;
        if !(e.min.lat..=e.max.lat).contains(&p.lat) || !(e.min.lon..=e.max.lon).contains(&p.lon) {
            return Err(RenderError::OutsideData {
                id: pose.id.clone(),
                lat: pose.lat,
                lon: pose.lon,
                extent: format!(
                    "lat {:.6}..{:.6}, lon {:.6}..{:.6}",
                    e.min.lat, e.max.lat, e.min.lon, e.max.lon
                ),
            });
        }
        let [ce, cn] = self.scene.frame.to_local(p);
        let cam = [ce * PX_PER_M, -cn * PX_PER_M];
        let placement = Placement::for_style(self.style.camera, p, pose.heading, self.zone);
        let ts = placement.transform(&self.scene.frame, p, cam, pose.heading);

        self.index
            .query(cam[0] as f32, cam[1] as f32, REACH_PX, &mut scratch.ids);
        let (x0, y0) = (cam[0] as f32 - REACH_PX, cam[1] as f32 - REACH_PX);
        let (x1, y1) = (cam[0] as f32 + REACH_PX, cam[1] as f32 + REACH_PX);
        let size = MASK_SIZE as f32;
        let near = scratch.ids.iter().map(|&i| i as usize).filter(|&i| {
            let b = self.bounds[i];
            if b.right() < x0 || b.left() > x1 || b.bottom() < y0 || b.top() > y1 {
                return false;
            }
            // The box as it lands in the mask: shapes wholly outside it
            // cannot touch a pixel (and would cost a full pass of edges).
            let mut corners = [
                tiny_skia::Point::from_xy(b.left(), b.top()),
                tiny_skia::Point::from_xy(b.right(), b.top()),
                tiny_skia::Point::from_xy(b.left(), b.bottom()),
                tiny_skia::Point::from_xy(b.right(), b.bottom()),
            ];
            ts.map_points(&mut corners);
            let (mut lo_x, mut hi_x, mut lo_y, mut hi_y) = (f32::MAX, f32::MIN, f32::MAX, f32::MIN);
            for p in corners {
                lo_x = lo_x.min(p.x);
                hi_x = hi_x.max(p.x);
                lo_y = lo_y.min(p.y);
                hi_y = hi_y.max(p.y);
            }
            hi_x > 0.0 && lo_x < size && hi_y > 0.0 && lo_y < size
        });
        match self.rasterizer {
            Rasterizer::Coverage => {
                for i in near {
                    let shape = &self.scene.shapes[i];
                    scratch
                        .coverage
                        .add_polygons(shape.class.channel(), &shape.polygons, &ts);
                }
                scratch.coverage.resolve(TOUCHED, mask.as_bytes_mut());
            }
            Rasterizer::TinySkia => {
                for m in &mut scratch.masks {
                    m.clear();
                }
                for pb in &mut scratch.paths {
                    pb.clear();
                }
                for i in near {
                    let shape = &self.scene.shapes[i];
                    push_transformed(&mut scratch.paths[shape.class.channel()], &shape.path, &ts);
                }
                // One fill per class: shapes are stored with positive
                // winding, so the non-zero union is the union of areas.
                for (pb, mask) in scratch.paths.iter_mut().zip(&mut scratch.masks) {
                    if pb.is_empty() {
                        continue;
                    }
                    let builder = std::mem::take(pb);
                    if let Some(path) = builder.finish() {
                        mask.fill_path(&path, FillRule::Winding, true, Transform::identity());
                        *pb = path.clear();
                    }
                }
                // Any coverage at all counts, as MIA keys on alpha != 0.
                let out = mask.as_bytes_mut();
                for (c, m) in scratch.masks.iter().enumerate() {
                    for (i, &a) in m.data().iter().enumerate() {
                        out[i * NUM_CLASSES + c] = (a != 0) as u8;
                    }
                }
            }
        }
        for [a, b] in &self.style.subtract {
            let (a, b) = (a.0.channel(), b.0.channel());
            if a == b {
                continue;
            }
            for px in mask.as_bytes_mut().chunks_exact_mut(NUM_CLASSES) {
                px[a] &= px[b] ^ 1;
            }
        }
        Ok(())
    }
}
