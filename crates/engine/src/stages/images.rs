//! Stage 6: the FPV images, and `dump.json`.
//!
//! Only keyframes are downloaded (`thumb_2048_url`, no token: the signed
//! CDN URL needs none and must not receive it). A body is data only when it
//! decodes as a JPEG; it is then undistorted and scaled exactly as MIA does
//! (`mapit_mapillary::camera::undistort_and_scale`: OpenSfM's mapping,
//! OpenCV's bilinear remap and area resize, longest side 512), encoded as
//! `cv2.imwrite` encodes (quality 95, 4:2:0 chroma, its quantisation
//! tables; checked against a file OpenCV wrote), and written atomically as
//! `images/<id>_undistorted.jpg`, followed by the image's pose record (`cache/views/<id>.json`). The pair
//! is "done" when both exist, so a killed run redoes at most the images in
//! flight, and a truncated file can never pass for an image.
//!
//! An expired signed URL (HTTP 403) is refreshed once through the Graph API.
//! An image that cannot be had goes to `failed.jsonl` and, when the failure
//! is permanent, is replaced by a neighbour in its sequence and tile
//! (`keyframes::with_replacements`), which this stage then downloads.
//!
//! The stage works on the z14 tiles it is given (a shard's units, or all).
//! The finalize step puts `dump.json` together from the records
//! ([`super::dump`]).

use std::collections::{BTreeMap, BTreeSet};

use mapit_config::stage::Stage;
use mapit_dataset::dump::{finite, ViewEntry};
use mapit_dataset::layout;
use mapit_mapillary::camera::{undistort_and_scale, CameraModel, PinholeCamera, Pose};
use mapit_mapillary::graph::{image_request, parse_image, ImageEntity, ImageField};
use mapit_mapillary::pair::PairPose;
use mapit_mapillary::tiles::Tile;
use mapit_photo::Rgb8Image;
use serde::{Deserialize, Serialize};

use super::filter::load_filtered;
use super::keyframes;
use super::places::Boundary;
use crate::config::PlaceSpec;
use crate::ctx::Ctx;
use crate::error::EngineError;
use crate::fsio;
use crate::http::{classify_mapillary, classify_plain, HttpError, Response, Service, Verdict};
use crate::state::{parallel_map, to_json, PlaceDir};

/// What stage 6 stores per processed image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) struct ViewRecord {
    pub(crate) id: String,
    pub(crate) sequence: String,
    pub(crate) captured_at: Option<i64>,
    /// SfM position, for the BEV stage.
    pub(crate) lat: f64,
    pub(crate) lon: f64,
    /// Heading for the BEV mask: `computed_compass_angle` (as MIA's BEV
    /// stage), else the yaw of the rotation.
    pub(crate) heading: f64,
    /// The `dump.json` view, without `index`.
    pub(crate) view: ViewEntry,
    /// The `dump.json` camera.
    pub(crate) camera: PinholeCamera,
}

fn fail(reason: impl Into<String>) -> ImageError {
    ImageError::Permanent(reason.into())
}

enum ImageError {
    Permanent(String),
    Http(HttpError),
    Engine(EngineError),
}

impl From<EngineError> for ImageError {
    fn from(e: EngineError) -> Self {
        ImageError::Engine(e)
    }
}

/// A JPEG body ends with EOI; one cut short is retried, not decoded.
fn classify_jpeg(r: &Response) -> Verdict {
    match classify_plain(r) {
        Verdict::Accept if !r.body.starts_with(&[0xFF, 0xD8]) => {
            Verdict::Retry("body is not a JPEG".into())
        }
        Verdict::Accept if !r.body.ends_with(&[0xFF, 0xD9]) => {
            Verdict::Retry("JPEG is truncated (no end marker)".into())
        }
        v => v,
    }
}

fn decode_jpeg(bytes: &[u8]) -> Result<Rgb8Image, String> {
    // Thumbnails are at most 2048 px; anything claiming more is refused.
    mapit_photo::decode_rgb(bytes, 8192).map_err(|e| e.to_string())
}

fn encode_jpeg(img: &Rgb8Image, quality: u8) -> Result<Vec<u8>, String> {
    let (w, h) = (
        u16::try_from(img.width).map_err(|_| "image too wide for JPEG")?,
        u16::try_from(img.height).map_err(|_| "image too tall for JPEG")?,
    );
    let mut out = Vec::new();
    let mut e = jpeg_encoder::Encoder::new(&mut out, quality);
    // cv2.imwrite's default (libjpeg's): chroma halved both ways. MIA's
    // images are stored so, and are about a fifth smaller than 4:4:4.
    e.set_sampling_factor(jpeg_encoder::SamplingFactor::R_4_2_0);
    e.encode(&img.data, w, h, jpeg_encoder::ColorType::Rgb)
        .map_err(|e| format!("JPEG encoding failed: {e}"))?;
    Ok(out)
}

/// Downloads a thumbnail, refreshing the signed URL once on 403.
fn download(ctx: &Ctx<'_>, e: &ImageEntity) -> Result<Vec<u8>, ImageError> {
    let url = e
        .thumb_2048_url
        .clone()
        .ok_or_else(|| fail("thumb_2048_url is missing"))?;
    match ctx.client.get(Service::Cdn, &url, &[], &classify_jpeg) {
        Ok(r) => Ok(r.body),
        Err(HttpError::Permanent {
            status: Some(403), ..
        }) => {
            let token = ctx.token("images").map_err(ImageError::Engine)?;
            let req = image_request(
                &ctx.endpoints(),
                token,
                &e.id,
                &[ImageField::Id, ImageField::Thumb2048Url],
            )
            .map_err(|err| fail(err.to_string()))?;
            let resp = ctx
                .client
                .get(
                    Service::Graph,
                    &req.url(),
                    &req.headers,
                    &classify_mapillary,
                )
                .map_err(ImageError::Http)?;
            let fresh = parse_image(resp.status, &resp.body, Some(&e.id))
                .map_err(|err| fail(format!("refreshing the thumbnail URL: {err}")))?;
            let url = fresh
                .thumb_2048_url
                .ok_or_else(|| fail("the refreshed entity has no thumb_2048_url"))?;
            ctx.client
                .get(Service::Cdn, &url, &[], &classify_jpeg)
                .map(|r| r.body)
                .map_err(ImageError::Http)
        }
        Err(err) => Err(ImageError::Http(err)),
    }
}

fn chunk_id(e: &ImageEntity) -> Option<u64> {
    e.sfm_cluster
        .as_ref()
        .and_then(|c| c.id.parse::<u64>().ok())
}

fn process(
    ctx: &Ctx<'_>,
    dir: &PlaceDir,
    e: &ImageEntity,
    b: &Boundary,
) -> Result<bool, ImageError> {
    let img_path = dir.image(&e.id);
    let view_path = dir.view(&e.id);
    if ctx.exists(&img_path) && ctx.exists(&view_path) {
        return Ok(false);
    }
    let model = CameraModel::from_entity(e).map_err(|err| fail(err.to_string()))?;
    let pose = Pose::from_entity(e, &b.projection()).map_err(|err| fail(err.to_string()))?;
    let bytes = download(ctx, e)?;
    let rgb = decode_jpeg(&bytes).map_err(fail)?;
    let (out, mut camera) = undistort_and_scale(&rgb, &model, ctx.config.images.max_size)
        .map_err(|err| fail(err.to_string()))?;
    let jpeg = encode_jpeg(&out, ctx.config.images.quality).map_err(fail)?;
    let name = layout::view_name(&e.id);
    camera.id = name.clone();
    // Where the mask stands and looks: the one definition the browser app
    // uses too.
    let pair = PairPose::from_entity(e).map_err(|err| fail(err.to_string()))?;
    let (lon, lat) = (pair.lon, pair.lat);
    let gps = e.geometry.as_ref().and_then(|g| g.lon_lat());
    let view = ViewEntry {
        camera_id: name,
        latlong: [lat, lon],
        t_c2w: pose.t_c2w.map(|v| finite(Some(v))),
        r_c2w: pose.r_c2w,
        roll_pitch_yaw: pose.roll_pitch_yaw,
        capture_time: e.captured_at,
        gps_position: [
            finite(gps.map(|g| g.1)),
            finite(gps.map(|g| g.0)),
            finite(e.altitude),
        ],
        compass_angle: finite(e.compass_angle),
        chunk_id: chunk_id(e),
    };
    let record = ViewRecord {
        id: e.id.clone(),
        sequence: e.sequence.clone().unwrap_or_default(),
        captured_at: e.captured_at,
        lat,
        lon,
        heading: pair.heading,
        view,
        camera,
    };
    ctx.write(&img_path, &jpeg)?;
    ctx.write(&view_path, &to_json(&record))?;
    Ok(true)
}

/// Runs stage 6 over the keyframes standing in `tiles`, replacing the ones
/// lost for good until none is left to try; returns its summary line.
pub(crate) fn run(
    ctx: &Ctx<'_>,
    dir: &PlaceDir,
    spec: &PlaceSpec,
    b: &Boundary,
    tiles: &BTreeSet<Tile>,
) -> Result<String, EngineError> {
    let filtered = load_filtered(dir, spec)?;
    let by_id: BTreeMap<&str, &ImageEntity> = filtered.iter().map(|e| (e.id.as_str(), e)).collect();
    let mine = |id: &str| {
        by_id
            .get(id)
            .and_then(|e| keyframes::unit_tile(e))
            .is_some_and(|t| tiles.contains(&t))
    };
    fsio::create_dir(&dir.images())?;
    fsio::create_dir(&dir.view_records())?;
    let mut total = [0usize; 5];
    let mut rounds = 0;
    loop {
        rounds += 1;
        let kf = keyframes::current(dir, spec)?;
        let ids: Vec<&str> = kf.ids().into_iter().filter(|id| mine(id)).collect();
        let (counts, permanent) = download_round(ctx, dir, spec, b, &by_id, &ids)?;
        total[0] = ids.len();
        for k in 1..5 {
            total[k] += counts[k];
        }
        // A round that lost none for good leaves nothing to replace; the
        // bound only guards against a server that fails every replacement.
        if permanent == 0 || rounds > 20 {
            break;
        }
    }
    let [n, written, already, permanent, transient] = total;
    Ok(format!(
        "images: {n} keyframes in {} z14 tiles: {written} written, {already} already there, {permanent} lost for good (replaced where the sequence has a neighbour in the tile), {transient} to retry on the next run",
        tiles.len()
    ))
}

/// Downloads the keyframes `ids` that are not there yet: counts (ids,
/// written, already there, lost for good, transient) and the number lost
/// for good.
fn download_round(
    ctx: &Ctx<'_>,
    dir: &PlaceDir,
    spec: &PlaceSpec,
    b: &Boundary,
    by_id: &BTreeMap<&str, &ImageEntity>,
    ids: &[&str],
) -> Result<([usize; 5], usize), EngineError> {
    ctx.progress
        .begin(&spec.name, Stage::Images, ids.len() as u64);
    let results = parallel_map(ids, ctx.config.limits.concurrency, ctx.stop, |id| {
        let r = match by_id.get(id) {
            Some(e) => process(ctx, dir, e, b),
            None => Err(fail(
                "keyframe is not among the filtered images (stale keyframes.json?)",
            )),
        };
        ctx.progress.advance(1);
        r
    });
    let (mut written, mut already, mut permanent, mut transient) = (0, 0, 0, 0);
    for (id, r) in ids.iter().zip(results) {
        match r {
            None => return Err(EngineError::Aborted),
            Some(Ok(true)) => {
                written += 1;
                dir.clear_failure(ctx, Stage::Images, id)?;
            }
            Some(Ok(false)) => already += 1,
            Some(Err(ImageError::Engine(e))) => return Err(e),
            Some(Err(ImageError::Http(h)))
                if matches!(h, HttpError::Fatal { .. } | HttpError::Stopped { .. }) =>
            {
                return Err(EngineError::Http(h))
            }
            Some(Err(ImageError::Http(h))) => {
                let t = h.is_transient();
                if t {
                    transient += 1;
                } else {
                    permanent += 1;
                }
                dir.record_failure(ctx, Stage::Images, id, &h.to_string(), t)?;
            }
            Some(Err(ImageError::Permanent(reason))) => {
                permanent += 1;
                dir.record_failure(ctx, Stage::Images, id, &reason, false)?;
            }
        }
    }
    Ok((
        [ids.len(), written, already, permanent, transient],
        permanent,
    ))
}

/// The stored view records of keyframes `kf`, by sequence, in capture
/// order.
pub(crate) fn load_views(
    ctx: &Ctx<'_>,
    dir: &PlaceDir,
    kf: &keyframes::Keyframes,
) -> Result<BTreeMap<String, Vec<ViewRecord>>, EngineError> {
    let mut out = BTreeMap::new();
    for (seq, ids) in &kf.sequences {
        let mut views = Vec::new();
        for id in ids {
            let p = dir.view(id);
            if !ctx.exists(&dir.image(id)) {
                continue;
            }
            // Here, or only in the store (written by another machine).
            if let Some(bytes) = ctx.read_optional(&p)? {
                let v = serde_json::from_slice(&bytes).map_err(|e| EngineError::Data {
                    path: p.clone(),
                    message: format!("not the JSON this engine writes: {e}"),
                })?;
                views.push(v);
            }
        }
        if !views.is_empty() {
            out.insert(seq.clone(), views);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// MIA's 512 px images take every height an aspect ratio gives (288
    /// for 16:9, 341 for 3:2, odd ones from crops), none of them a
    /// multiple of 4:2:0's 16-pixel rows: each must come back whole.
    #[test]
    fn subsampled_images_of_any_size_decode_to_their_pixels() {
        for (w, h) in [
            (512, 384),
            (512, 288),
            (512, 341),
            (383, 512),
            (511, 7),
            (1, 1),
        ] {
            let data = (0..w * h * 3)
                .map(|i| {
                    let (p, c) = (i / 3, i % 3);
                    let (x, y) = (p % w, p / w);
                    (x * 200 / w + y * 50 / h + c * 2) as u8
                })
                .collect();
            let img = Rgb8Image::new(w as u32, h as u32, data).unwrap();
            let back = decode_jpeg(&encode_jpeg(&img, 95).unwrap()).unwrap();
            assert_eq!((back.width, back.height), (img.width, img.height));
            let err: f64 = img
                .data
                .iter()
                .zip(&back.data)
                .map(|(&a, &b)| f64::from(a.abs_diff(b)))
                .sum::<f64>()
                / img.data.len() as f64;
            assert!(err < 1.0, "{w}×{h}: mean error {err}");
        }
    }
}
