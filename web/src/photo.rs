//! Street photos and their cameras: from a Mapillary image entity (online),
//! from the bundled sample (offline) or from the visitor's own JPEG, to the
//! undistorted RGB image, the PINHOLE camera and the pose that both the BEV
//! mask and Mapper need.
//!
//! The image path is the data engine's (`undistort_and_scale` to 512 px on
//! the long side, MIA's size), and a Mapillary image's pose and verdict come
//! from `mapit_mapillary::pair`, so a pair seen here is a pair `mapit
//! curate` would write, or the page says which filter would drop it.

use mapit_mapillary::camera::{undistort_and_scale, CameraModel};
use mapit_mapillary::filters::mia_pipeline;
use mapit_mapillary::graph::{ImageEntity, ImageField};
use mapit_mapillary::pair::{self, PairPose, Verdict, VERDICT_FIELDS};
use mapit_photo::Rgb8Image;
use serde::Deserialize;

/// MIA's image size: the longer side of the undistorted photo, the model's
/// input size.
pub const MAX_SIDE: u32 = mapit_mapper::INPUT_SIZE as u32;

/// Fields the page asks the Graph API for: every field `mapit curate`'s
/// filters read, so the page judges an image as the dataset would.
pub const FIELDS: &[ImageField] = &VERDICT_FIELDS;

/// Where a photo came from.
#[derive(Clone, Debug, PartialEq)]
pub enum Origin {
    /// The bundled sample, with its position in the sample's sequence.
    Sample { index: usize },
    /// Mapillary, by image id.
    Mapillary,
    /// The visitor's own file (never uploaded anywhere).
    Own,
}

/// A photo ready to be shown and predicted on.
#[derive(Clone, Debug)]
pub struct Photo {
    pub id: String,
    pub origin: Origin,
    pub sequence: Option<String>,
    pub lat: f64,
    pub lon: f64,
    /// Degrees clockwise from north.
    pub heading: f64,
    /// Gravity, degrees; zero when unknown (the sample's photos).
    pub roll: f64,
    pub pitch: f64,
    pub captured_at: Option<i64>,
    /// What `mapit curate`'s default pipeline (MIA's `mia`) makes of the
    /// image; `None` for photos that are not Mapillary images.
    pub verdict: Option<Verdict>,
    /// Undistorted, at most [`MAX_SIDE`] on the long side.
    pub image: Rgb8Image,
    /// `[fx, fy, cx, cy]` of `image`, COLMAP convention.
    pub pinhole: [f64; 4],
}

impl Photo {
    /// Mapper's camera for [`Photo::image`].
    pub fn camera(&self) -> mapit_mapper::Camera {
        let [fx, fy, cx, cy] = self.pinhole;
        mapit_mapper::Camera {
            width: self.image.width as usize,
            height: self.image.height as usize,
            fx,
            fy,
            cx,
            cy,
        }
    }

    /// Horizontal field of view, degrees.
    pub fn fov(&self) -> f64 {
        2.0 * (self.image.width as f64 / 2.0 / self.pinhole[0])
            .atan()
            .to_degrees()
    }
}

/// Decodes upright (EXIF Orientation applied: a phone's portrait photo is
/// stored on its side) and undistorts. The radial models are symmetric
/// about the image centre and normalised by the longer side, so they hold
/// for the turned image as they do for the stored one.
fn prepare(bytes: &[u8], model: &CameraModel, id: &str) -> Result<(Rgb8Image, [f64; 4]), String> {
    let rgb = mapit_photo::decode(bytes, 8192)
        .map_err(|e| format!("The photo of image {id} does not decode: {e}"))?
        .image;
    let (img, cam) = undistort_and_scale(&rgb, model, MAX_SIDE)
        .map_err(|e| format!("The photo of image {id} cannot be undistorted: {e}"))?;
    Ok((img, cam.params))
}

/// Checks what the page needs of an entity before its photo is fetched;
/// returns its camera model and its pair's pose. The pose is the one
/// `mapit curate` gives the pair ([`PairPose`]: SfM position and heading):
/// an image without SfM fields has no pair, as in the dataset.
pub fn check_entity(e: &ImageEntity) -> Result<(CameraModel, PairPose), String> {
    let model = CameraModel::from_entity(e).map_err(|err| err.to_string())?;
    if model.focal().is_none() {
        return Err(format!(
            "Image {} is a 360° panorama: Mapper needs a perspective photo.",
            e.id
        ));
    }
    if e.thumb_1024_url.is_none() {
        return Err(format!("Image {} has no thumbnail URL.", e.id));
    }
    let pose = PairPose::from_entity(e).map_err(|err| {
        format!("{err}: it has no SfM pose, so mapit curate makes no pair of it.")
    })?;
    Ok((model, pose))
}

/// What `mapit curate` with its default pipeline makes of `e`.
pub fn curate_verdict(e: &ImageEntity) -> Verdict {
    pair::verdict(&pair::curate_pipeline(mia_pipeline()), e)
}

/// A Mapillary photo, at its pair's pose.
pub fn from_entity(e: &ImageEntity, jpeg: &[u8]) -> Result<Photo, String> {
    let (model, pose) = check_entity(e)?;
    let (image, pinhole) = prepare(jpeg, &model, &e.id)?;
    Ok(Photo {
        id: e.id.clone(),
        origin: Origin::Mapillary,
        sequence: e.sequence.clone(),
        lat: pose.lat,
        lon: pose.lon,
        heading: pose.heading,
        roll: pose.roll,
        pitch: pose.pitch,
        captured_at: e.captured_at,
        verdict: Some(curate_verdict(e)),
        image,
        pinhole,
    })
}

/// The horizontal field of view assumed for a photo whose EXIF gives no
/// focal length, until the visitor sets it: a phone's main camera.
pub const DEFAULT_FOV: f64 = 65.0;

/// A visitor's own photo, decoded upright and scaled to [`MAX_SIDE`] once;
/// what its EXIF says about where it was taken, where it looked and its
/// lens. What is missing the visitor sets on the page.
#[derive(Clone, Debug)]
pub struct OwnPhoto {
    /// The file's name, for the labels.
    pub name: String,
    /// Upright (EXIF Orientation applied), at most [`MAX_SIDE`] on the long
    /// side, no distortion model (a phone's JPEG is already corrected).
    pub image: Rgb8Image,
    /// The EXIF Orientation that was applied (1–8).
    pub orientation: u8,
    /// `GPSLatitude`/`GPSLongitude`: (lat, lon).
    pub gps: Option<(f64, f64)>,
    /// `GPSImgDirection`, degrees, and whether it is magnetic (the page
    /// cannot correct for declination; it says so).
    pub direction: Option<(f64, bool)>,
    /// Horizontal field of view from `FocalLengthIn35mmFilm`, or from
    /// `FocalLength` with the sensor size.
    pub exif_fov: Option<f64>,
}

/// Horizontal field of view, degrees, of an image `w`×`h` whose focal is
/// `ratio` times its longer side (the OpenSfM/Mapillary normalisation).
pub fn fov_of_ratio(ratio: f64, w: u32, h: u32) -> f64 {
    let f = ratio * f64::from(w.max(h));
    2.0 * (f64::from(w) / 2.0 / f).atan().to_degrees()
}

/// Reads a visitor's JPEG: pixels upright, EXIF position, direction and
/// focal. Errors name the file.
pub fn own_photo(bytes: &[u8], name: &str) -> Result<OwnPhoto, String> {
    let decoded = mapit_photo::decode(bytes, 8192)
        .map_err(|e| format!("{name} cannot be read as a photo: {e}"))?;
    let ratio = decoded.exif.focal_ratio(decoded.stored_size);
    let (w, h) = (decoded.image.width, decoded.image.height);
    let exif_fov = ratio
        .map(|r| fov_of_ratio(r, w, h))
        .filter(|f| (5.0..=170.0).contains(f));
    // Scaling only: any focal describes a distortion-free model, and the
    // page sets fx from the field of view afterwards.
    let model = CameraModel::from_mapillary(name, "perspective", &[1.0, 0.0, 0.0])
        .map_err(|e| e.to_string())?;
    let (image, _) = undistort_and_scale(&decoded.image, &model, MAX_SIDE)
        .map_err(|e| format!("{name} cannot be scaled: {e}"))?;
    Ok(OwnPhoto {
        name: name.to_string(),
        image,
        orientation: decoded.orientation.to_exif(),
        gps: decoded.exif.gps.map(|g| (g.lat, g.lon)),
        direction: decoded
            .exif
            .direction
            .map(|d| (d.degrees, d.north == mapit_photo::exif::North::Magnetic)),
        exif_fov,
    })
}

impl OwnPhoto {
    /// The photo at a pose, with a horizontal field of view in degrees;
    /// roll and pitch are unknown (taken as level, as for the samples).
    pub fn at(&self, lat: f64, lon: f64, heading: f64, fov: f64) -> Photo {
        let (w, h) = (f64::from(self.image.width), f64::from(self.image.height));
        let f = w / 2.0 / (fov.clamp(5.0, 170.0).to_radians() / 2.0).tan();
        Photo {
            id: self.name.clone(),
            origin: Origin::Own,
            sequence: None,
            lat,
            lon,
            heading: heading.rem_euclid(360.0),
            roll: 0.0,
            pitch: 0.0,
            captured_at: None,
            verdict: None,
            image: self.image.clone(),
            pinhole: [f, f, w / 2.0, h / 2.0],
        }
    }
}

/// `sample/lund.json`: the bundled photos.
#[derive(Clone, Debug, Deserialize, PartialEq)]
pub struct SampleSet {
    pub source: String,
    pub photos: Vec<SamplePhoto>,
}

/// One bundled photo.
#[derive(Clone, Debug, Deserialize, PartialEq)]
pub struct SamplePhoto {
    pub id: String,
    /// Relative to `sample/`.
    pub file: String,
    pub lat: f64,
    pub lon: f64,
    pub heading: f64,
    pub camera_type: String,
    pub camera_parameters: Vec<f64>,
}

impl SampleSet {
    pub fn parse(bytes: &[u8]) -> Result<SampleSet, String> {
        serde_json::from_slice(bytes).map_err(|e| format!("sample/lund.json is not valid: {e}"))
    }
}

/// A bundled photo, decoded and undistorted like a Mapillary one.
pub fn from_sample(s: &SamplePhoto, index: usize, jpeg: &[u8]) -> Result<Photo, String> {
    let model = CameraModel::from_mapillary(&s.id, &s.camera_type, &s.camera_parameters)
        .map_err(|e| e.to_string())?;
    let (image, pinhole) = prepare(jpeg, &model, &s.id)?;
    Ok(Photo {
        id: s.id.clone(),
        origin: Origin::Sample { index },
        sequence: Some("sample".into()),
        lat: s.lat,
        lon: s.lon,
        heading: s.heading,
        roll: 0.0,
        pitch: 0.0,
        captured_at: None,
        verdict: None,
        image,
        pinhole,
    })
}

/// Great-circle distance in metres (a sphere is plenty to rank neighbours).
pub fn distance_m(a: (f64, f64), b: (f64, f64)) -> f64 {
    let (la1, lo1, la2, lo2) = (
        a.0.to_radians(),
        a.1.to_radians(),
        b.0.to_radians(),
        b.1.to_radians(),
    );
    let h = ((la2 - la1) / 2.0).sin().powi(2)
        + la1.cos() * la2.cos() * ((lo2 - lo1) / 2.0).sin().powi(2);
    2.0 * 6_371_008.8 * h.sqrt().asin()
}

/// The image nearest to `(lat, lon)` among those the page can use, with
/// its distance.
pub fn nearest(images: &[ImageEntity], lat: f64, lon: f64) -> Option<(&ImageEntity, f64)> {
    images
        .iter()
        .filter_map(|e| {
            let (_, pose) = check_entity(e).ok()?;
            Some((e, distance_m((lat, lon), (pose.lat, pose.lon))))
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fixture(name: &str) -> Vec<u8> {
        std::fs::read(mapit_fixtures::path(name)).unwrap()
    }

    #[test]
    fn a_recorded_entity_and_a_real_photo_make_a_photo() {
        let mut e = mapit_mapillary::graph::parse_image(
            200,
            &fixture("mapillary/graph/135511895288847.json"),
            None,
        )
        .unwrap();
        e.thumb_1024_url = Some("http://127.0.0.1/cdn/x.jpg".into());
        let p = from_entity(&e, &fixture("images/lund/01.jpg")).unwrap();
        assert_eq!((p.image.width, p.image.height), (512, 384));
        assert!((p.heading - e.computed_compass_angle.unwrap()).abs() < 1e-9);
        assert!(p.fov() > 20.0 && p.fov() < 120.0, "{}", p.fov());
        assert!(p.roll.abs() < 20.0 && p.pitch.abs() < 30.0);
        // The recording has no `model`: MIA's camera list drops it, and the
        // page must say so.
        let v = p.verdict.unwrap().to_string();
        assert!(v.contains("camera_model_filter"), "{v}");

        // Without SfM fields there is no pair, whatever the GPS and the EXIF
        // compass say (the page used to fall back to them).
        let mut gps_only = e.clone();
        gps_only.computed_rotation = None;
        gps_only.computed_compass_angle = None;
        gps_only.computed_geometry = None;
        let err = from_entity(&gps_only, &fixture("images/lund/01.jpg")).unwrap_err();
        assert!(err.contains("no SfM pose"), "{err}");
    }

    #[test]
    fn the_bundled_sample_decodes() {
        let dir = format!(
            "{}/../static/sample",
            std::env::var("CARGO_MANIFEST_DIR").unwrap()
        );
        let set = SampleSet::parse(&std::fs::read(format!("{dir}/lund.json")).unwrap()).unwrap();
        assert_eq!(set.photos.len(), 8);
        let s = &set.photos[0];
        let p = from_sample(s, 0, &std::fs::read(format!("{dir}/{}", s.file)).unwrap()).unwrap();
        // 35 mm-equivalent focal on a 36 mm frame: about 54° across.
        assert!((p.fov() - 54.4).abs() < 1.0, "{}", p.fov());
        assert!(from_sample(s, 0, b"not a jpeg")
            .unwrap_err()
            .contains("lund-01"));
    }

    #[test]
    fn an_own_photo_reads_its_exif() {
        // A real camera's JPEG: GPS and FocalLengthIn35mmFilm = 35, no
        // direction.
        let own = own_photo(&fixture("images/lund/01.jpg"), "01.jpg").unwrap();
        let (lat, lon) = own.gps.unwrap();
        assert!((55.69..55.70).contains(&lat) && (13.19..13.20).contains(&lon));
        assert_eq!(own.direction, None);
        assert_eq!(own.orientation, 1);
        // 35 mm on a 36 mm frame across a 4:3 image: 2·atan(18/35) = 54.4°.
        let fov = own.exif_fov.unwrap();
        assert!((fov - 54.44).abs() < 0.05, "{fov}");
        assert_eq!((own.image.width, own.image.height), (512, 384));
        let p = own.at(lat, lon, 370.0, fov);
        assert!((p.fov() - fov).abs() < 1e-9);
        assert_eq!(p.heading, 10.0);
        assert_eq!(p.origin, Origin::Own);
        let err = own_photo(b"GIF89a", "cat.gif").unwrap_err();
        assert!(err.starts_with("cat.gif cannot be read"), "{err}");
    }

    #[test]
    fn nearest_skips_unusable_images() {
        let mut near = mapit_mapillary::graph::parse_image(
            200,
            &fixture("mapillary/graph/135511895288847.json"),
            None,
        )
        .unwrap();
        let far = {
            let mut f = near.clone();
            f.id = "far".into();
            f.thumb_1024_url = Some("u".into());
            f
        };
        // No thumbnail: unusable, so the far one wins.
        near.thumb_1024_url = None;
        let pose = PairPose::from_entity(&near).unwrap();
        let (lat, lon) = (pose.lat, pose.lon);
        let both = [near.clone(), far];
        let (e, _) = nearest(&both, lat, lon).unwrap();
        assert_eq!(e.id, "far");
    }
}
