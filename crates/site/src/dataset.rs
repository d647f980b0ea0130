//! Reading MIA's dataset files from their bytes (fpv-pipeline spec §1.3,
//! §1.10): `dump.json` for poses and cameras, the split file for stages,
//! `image_metadata_filtered_processed.parquet` for makes, models and
//! capture details, and the `.npy` masks.
//!
//! These readers are lenient where MIA's writers are loose: `dump.json`
//! comes from Python's `json.dump`, which writes bare `NaN` tokens, and
//! metadata columns drift between int64 and double as NaNs come and go. A
//! field that is missing or of the wrong type is `None`, never an error;
//! only a file that cannot be read as a whole is one.

use std::borrow::Cow;
use std::collections::HashMap;

use mapit_core::mask::{MASK_SIZE, NUM_CLASSES};
use mapit_core::npy::{self, Dtype};
use mapit_core::{BevMask, VisibilityMask};
use serde_json::Value;

use crate::SiteError;

/// The split name of samples that the split file does not list (or of all
/// samples, without a split file).
pub const UNASSIGNED: &str = "unassigned";

/// A camera as `dump.json` describes it (OrienterNet's format).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Camera {
    /// Camera model (`PINHOLE` for MIA's undistorted images).
    pub model: Option<String>,
    /// Image width, pixels.
    pub width: Option<u64>,
    /// Image height, pixels.
    pub height: Option<u64>,
    /// Intrinsics, `[fx, fy, cx, cy]` for PINHOLE.
    pub params: Vec<f64>,
}

/// One view of `dump.json`: an undistorted image and its pose.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct View {
    /// The sequence it belongs to (the top-level key).
    pub sequence: String,
    /// The view name, `<id>_undistorted`; the image is `images/<view>.jpg`.
    pub view: String,
    /// The image id (`view` up to the first `_`, as MIA's loader does); the
    /// masks are `semantic_masks/<id>.npy` and `flood_fill/<id>.npy`.
    pub id: String,
    /// Latitude, degrees (`latlong[0]`).
    pub lat: Option<f64>,
    /// Longitude, degrees (`latlong[1]`).
    pub lon: Option<f64>,
    /// Camera centre in the city's local ENU frame, metres.
    pub t_c2w: Option<[f64; 3]>,
    /// Roll, pitch, yaw in degrees.
    pub roll_pitch_yaw: Option<[f64; 3]>,
    /// Capture time, milliseconds since the Unix epoch.
    pub capture_time_ms: Option<i64>,
    /// Original GPS `[lat, lon, altitude]`.
    pub gps_position: Option<Vec<f64>>,
    /// Original (EXIF) compass angle, degrees.
    pub compass_angle: Option<f64>,
    /// Rank among the sequence's processed keyframes.
    pub index: Option<i64>,
    /// The view's camera, from the sequence's `cameras`.
    pub camera: Option<Camera>,
}

/// Replaces the bare `NaN`, `Infinity` and `-Infinity` tokens Python's
/// `json.dump` writes with `null`, outside strings, so a standard JSON
/// parser reads the file.
pub fn python_json_to_json(bytes: &[u8]) -> Cow<'_, [u8]> {
    if !bytes.windows(3).any(|w| w == b"NaN") && !bytes.windows(8).any(|w| w == b"Infinity") {
        return Cow::Borrowed(bytes);
    }
    let mut out = Vec::with_capacity(bytes.len());
    let (mut i, mut in_string, mut escaped) = (0, false, false);
    while i < bytes.len() {
        let b = bytes[i];
        if in_string {
            out.push(b);
            if escaped {
                escaped = false;
            } else if b == b'\\' {
                escaped = true;
            } else if b == b'"' {
                in_string = false;
            }
            i += 1;
            continue;
        }
        let rest = &bytes[i..];
        if b == b'"' {
            in_string = true;
            out.push(b);
            i += 1;
        } else if rest.starts_with(b"NaN") {
            out.extend_from_slice(b"null");
            i += 3;
        } else if rest.starts_with(b"-Infinity") {
            out.extend_from_slice(b"null");
            i += 9;
        } else if rest.starts_with(b"Infinity") {
            out.extend_from_slice(b"null");
            i += 8;
        } else {
            out.push(b);
            i += 1;
        }
    }
    Cow::Owned(out)
}

fn f64_at(v: &Value, i: usize) -> Option<f64> {
    v.get(i).and_then(Value::as_f64).filter(|x| x.is_finite())
}

fn triple(v: &Value) -> Option<[f64; 3]> {
    Some([f64_at(v, 0)?, f64_at(v, 1)?, f64_at(v, 2)?])
}

fn as_int(v: &Value) -> Option<i64> {
    v.as_i64()
        .or_else(|| v.as_f64().filter(|x| x.is_finite()).map(|x| x as i64))
}

fn camera(v: &Value) -> Option<Camera> {
    let o = v.as_object()?;
    Some(Camera {
        model: o.get("model").and_then(Value::as_str).map(str::to_string),
        width: o.get("width").and_then(Value::as_u64),
        height: o.get("height").and_then(Value::as_u64),
        params: o
            .get("params")
            .and_then(Value::as_array)
            .map(|a| a.iter().filter_map(Value::as_f64).collect())
            .unwrap_or_default(),
    })
}

/// The views of a `dump.json`, sorted by sequence and view name (the file's
/// own order is a Python dict's, which nothing downstream relies on).
pub fn parse_dump(bytes: &[u8]) -> Result<Vec<View>, SiteError> {
    let json = python_json_to_json(bytes);
    let root: Value = serde_json::from_slice(&json).map_err(|e| SiteError::Json {
        what: "dump.json",
        message: e.to_string(),
    })?;
    let seqs = root.as_object().ok_or(SiteError::Json {
        what: "dump.json",
        message: "the top level is not an object of sequences".into(),
    })?;
    let mut out = Vec::new();
    for (seq, s) in seqs {
        let Some(views) = s.get("views").and_then(Value::as_object) else {
            continue;
        };
        let cameras = s.get("cameras");
        for (name, v) in views {
            let id = name.split('_').next().unwrap_or(name).to_string();
            out.push(View {
                sequence: seq.clone(),
                view: name.clone(),
                id,
                lat: f64_at(&v["latlong"], 0),
                lon: f64_at(&v["latlong"], 1),
                t_c2w: triple(&v["t_c2w"]),
                roll_pitch_yaw: triple(&v["roll_pitch_yaw"]),
                capture_time_ms: as_int(&v["capture_time"]),
                gps_position: v["gps_position"]
                    .as_array()
                    .map(|a| a.iter().filter_map(Value::as_f64).collect()),
                compass_angle: v["compass_angle"].as_f64(),
                index: as_int(&v["index"]),
                camera: cameras.and_then(|c| c.get(name.as_str())).and_then(camera),
            });
        }
    }
    out.sort_by(|a, b| (&a.sequence, &a.view).cmp(&(&b.sequence, &b.view)));
    Ok(out)
}

/// A split file, `{stage: {scene: [ids]}}` (MIA's `data.split`, read by
/// Mapper's `parse_splits`): which stage each image of each scene (place)
/// belongs to.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Splits {
    by_scene: HashMap<String, HashMap<String, String>>,
    /// Stage names in the order the file gives them.
    pub stages: Vec<String>,
}

impl Splits {
    /// Parses a split file. Ids may be JSON strings or integers.
    pub fn parse(bytes: &[u8]) -> Result<Splits, SiteError> {
        let err = |message: String| SiteError::Json {
            what: "split file",
            message,
        };
        let root: Value = serde_json::from_slice(bytes).map_err(|e| err(e.to_string()))?;
        let stages = root
            .as_object()
            .ok_or_else(|| err("the top level is not an object {stage: {scene: [ids]}}".into()))?;
        let mut out = Splits::default();
        for (stage, scenes) in stages {
            out.stages.push(stage.clone());
            let scenes = scenes
                .as_object()
                .ok_or_else(|| err(format!("stage {stage:?} is not an object {{scene: [ids]}}")))?;
            for (scene, ids) in scenes {
                let ids = ids
                    .as_array()
                    .ok_or_else(|| err(format!("{stage}/{scene} is not a list of ids")))?;
                let m = out.by_scene.entry(scene.clone()).or_default();
                for id in ids {
                    let id = match id {
                        Value::String(s) => s.clone(),
                        Value::Number(n) => n.to_string(),
                        other => {
                            return Err(err(format!(
                                "{stage}/{scene}: id {other} is not a string or integer"
                            )))
                        }
                    };
                    m.insert(id, stage.clone());
                }
            }
        }
        Ok(out)
    }

    /// Adds another file's assignments (a place's own `split.json`);
    /// where both list an image, `other` wins.
    pub fn merge(&mut self, other: Splits) {
        for st in other.stages {
            if !self.stages.contains(&st) {
                self.stages.push(st);
            }
        }
        for (scene, ids) in other.by_scene {
            self.by_scene.entry(scene).or_default().extend(ids);
        }
    }

    /// The stage of image `id` of `place`, if the file lists it.
    pub fn stage(&self, place: &str, id: &str) -> Option<&str> {
        self.by_scene.get(place)?.get(id).map(String::as_str)
    }
}

/// What the metadata table adds about an image.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Metadata {
    /// Camera make (normalised by the engine).
    pub make: Option<String>,
    /// Camera model.
    pub model: Option<String>,
    /// `perspective`, `fisheye`, `spherical`, `equirectangular`.
    pub camera_type: Option<String>,
    /// Capture time, ms since the epoch.
    pub captured_at: Option<i64>,
    /// SfM heading, degrees clockwise from north.
    pub computed_compass_angle: Option<f64>,
    /// Mapillary's quality score in [0, 1].
    pub quality_score: Option<f64>,
    /// Uploader's user name.
    pub creator: Option<String>,
    /// Original upload width and height, pixels.
    pub original_size: Option<(i64, i64)>,
}

/// The metadata rows of `image_metadata_filtered_processed.parquet`, by
/// image id (the `id` column, or pandas' index column where `id` became
/// the index).
pub fn parse_metadata(bytes: &[u8]) -> Result<HashMap<String, Metadata>, SiteError> {
    let t = mapit_table::Table::from_parquet(bytes)?;
    let ids = t
        .utf8("id")
        .or_else(|_| t.utf8("__index_level_0__"))
        .map(<[Option<String>]>::to_vec)
        .or_else(|_| {
            t.int64("id")
                .map(|v| v.iter().map(|x| x.map(|x| x.to_string())).collect())
        })?;
    let s = |name: &str| t.utf8(name).ok();
    // Integer columns turn into doubles where NaNs appear (spec §1.10).
    let int = |name: &str, row: usize| -> Option<i64> {
        if let Ok(v) = t.int64(name) {
            return v[row];
        }
        t.float64(name)
            .ok()
            .and_then(|v| v[row])
            .filter(|x| x.is_finite())
            .map(|x| x as i64)
    };
    let float = |name: &str, row: usize| -> Option<f64> {
        if let Ok(v) = t.float64(name) {
            return v[row].filter(|x| x.is_finite());
        }
        t.int64(name).ok().and_then(|v| v[row]).map(|x| x as f64)
    };
    let (make, model, ctype, creator) = (
        s("make"),
        s("model"),
        s("camera_type"),
        s("creator.username"),
    );
    let get = |c: Option<&[Option<String>]>, row: usize| c.and_then(|c| c[row].clone());
    let mut out = HashMap::with_capacity(ids.len());
    for (row, id) in ids.into_iter().enumerate() {
        let Some(id) = id else { continue };
        let size = match (int("width", row), int("height", row)) {
            (Some(w), Some(h)) => Some((w, h)),
            _ => None,
        };
        out.insert(
            id,
            Metadata {
                make: get(make, row),
                model: get(model, row),
                camera_type: get(ctype, row),
                captured_at: int("captured_at", row),
                computed_compass_angle: float("computed_compass_angle", row),
                quality_score: float("quality_score", row),
                creator: get(creator, row),
                original_size: size,
            },
        );
    }
    Ok(out)
}

/// Decodes a semantic mask, `bool (224, 224, 9)`.
pub fn decode_mask(bytes: &[u8]) -> Result<BevMask, SiteError> {
    let a = npy::decode(bytes).map_err(|e| SiteError::Mask(e.to_string()))?;
    if a.dtype != Dtype::Bool || a.shape != [MASK_SIZE, MASK_SIZE, NUM_CLASSES] {
        return Err(SiteError::Mask(format!(
            "expected bool (224, 224, 9), found {:?} {:?}",
            a.dtype, a.shape
        )));
    }
    BevMask::from_bytes(a.data).ok_or_else(|| SiteError::Mask("wrong data length".into()))
}

/// Decodes a visibility ("flood") mask, `uint8 (224, 224)`.
pub fn decode_visibility(bytes: &[u8]) -> Result<VisibilityMask, SiteError> {
    let a = npy::decode(bytes).map_err(|e| SiteError::Mask(e.to_string()))?;
    if a.dtype != Dtype::U8
        || a.shape != [MASK_SIZE, MASK_SIZE]
        || a.data.len() != MASK_SIZE * MASK_SIZE
    {
        return Err(SiteError::Mask(format!(
            "expected uint8 (224, 224), found {:?} {:?}",
            a.dtype, a.shape
        )));
    }
    Ok(VisibilityMask { data: a.data })
}

/// One FPV/BEV pair as the site shows it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Sample {
    /// The place (directory name).
    pub place: String,
    /// The stage from the split file, or [`UNASSIGNED`].
    pub split: String,
    /// Pose and camera.
    pub view: View,
    /// Metadata table row, if there is one.
    pub meta: Option<Metadata>,
    /// Whether a visibility mask exists (and so a picture of it).
    pub has_visibility: bool,
}

impl Sample {
    /// Capture time from the dump, else from the metadata table.
    pub fn capture_time_ms(&self) -> Option<i64> {
        self.view
            .capture_time_ms
            .or_else(|| self.meta.as_ref().and_then(|m| m.captured_at))
    }
}

/// Civil date and time (UTC) of a Unix time in milliseconds, as
/// `YYYY-MM-DD HH:MM:SS UTC` (proleptic Gregorian).
pub fn format_utc(ms: i64) -> String {
    let secs = ms.div_euclid(1000);
    let (days, sod) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    let (y, m, d) = civil_from_days(days);
    format!(
        "{y:04}-{m:02}-{d:02} {:02}:{:02}:{:02} UTC",
        sod / 3600,
        sod / 60 % 60,
        sod % 60
    )
}

/// Howard Hinnant's `civil_from_days`.
fn civil_from_days(days: i64) -> (i64, i64, i64) {
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    (yoe + era * 400 + (m <= 2) as i64, m, d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn python_nan_tokens_become_null_outside_strings() {
        let src =
            br#"{"a": NaN, "b": [Infinity, -Infinity, 1.5], "c": "NaN \" Infinity", "d": -1}"#;
        let v: Value = serde_json::from_slice(&python_json_to_json(src)).unwrap();
        assert!(v["a"].is_null());
        assert_eq!(v["b"], serde_json::json!([null, null, 1.5]));
        assert_eq!(v["c"], "NaN \" Infinity");
        assert_eq!(v["d"], -1);
        assert!(matches!(
            python_json_to_json(b"{\"x\": 1}"),
            Cow::Borrowed(_)
        ));
    }

    #[test]
    fn dump_views_with_cameras_and_missing_fields() {
        let dump = br#"{
          "seqB": {"views": {"22_undistorted": {"latlong": [60.1, 24.9], "capture_time": 1625000000000,
                     "roll_pitch_yaw": [0.5, -2.0, 90.1], "t_c2w": [1, 2, NaN], "index": 3}},
                   "cameras": {"22_undistorted": {"model": "PINHOLE", "width": 512, "height": 384,
                     "params": [400.0, 400.0, 256.0, 192.0]}}},
          "seqA": {"views": {"11_undistorted": {"latlong": [NaN, NaN], "capture_time": 1.6e12}}}
        }"#;
        let v = parse_dump(dump).unwrap();
        assert_eq!(v.len(), 2);
        assert_eq!((v[0].sequence.as_str(), v[0].id.as_str()), ("seqA", "11"));
        assert_eq!(v[0].lat, None);
        assert_eq!(v[0].capture_time_ms, Some(1_600_000_000_000));
        assert_eq!(v[0].camera, None);
        let b = &v[1];
        assert_eq!((b.id.as_str(), b.view.as_str()), ("22", "22_undistorted"));
        assert_eq!((b.lat, b.lon), (Some(60.1), Some(24.9)));
        assert_eq!(b.t_c2w, None, "a NaN component makes the vector unknown");
        assert_eq!(b.roll_pitch_yaw, Some([0.5, -2.0, 90.1]));
        assert_eq!(b.index, Some(3));
        let c = b.camera.as_ref().unwrap();
        assert_eq!(
            (c.model.as_deref(), c.width, c.height),
            (Some("PINHOLE"), Some(512), Some(384))
        );
        assert_eq!(c.params, vec![400.0, 400.0, 256.0, 192.0]);
        assert!(matches!(parse_dump(b"[1, 2]"), Err(SiteError::Json { .. })));
        assert!(matches!(
            parse_dump(b"{\"a\": "),
            Err(SiteError::Json { .. })
        ));
    }

    #[test]
    fn split_files_by_scene_and_id() {
        let s = Splits::parse(
            br#"{"train": {"lund": ["1", 2], "helsinki": ["3"]}, "val": {"lund": ["4"]}}"#,
        )
        .unwrap();
        assert_eq!(s.stage("lund", "1"), Some("train"));
        assert_eq!(s.stage("lund", "2"), Some("train"));
        assert_eq!(s.stage("lund", "4"), Some("val"));
        assert_eq!(s.stage("helsinki", "3"), Some("train"));
        assert_eq!(s.stage("helsinki", "1"), None);
        assert_eq!(s.stage("paris", "1"), None);
        assert_eq!(s.stages, vec!["train", "val"]);
        let mut m = s.clone();
        m.merge(Splits::parse(br#"{"test": {"lund": ["1"], "kotka": ["9"]}}"#).unwrap());
        assert_eq!(m.stage("lund", "1"), Some("test"));
        assert_eq!(m.stage("lund", "4"), Some("val"));
        assert_eq!(m.stage("kotka", "9"), Some("test"));
        assert_eq!(m.stages, vec!["train", "val", "test"]);
        for bad in [
            &b"[]"[..],
            br#"{"train": []}"#,
            br#"{"train": {"x": 1}}"#,
            br#"{"train": {"x": [null]}}"#,
            b"{",
        ] {
            assert!(matches!(
                Splits::parse(bad),
                Err(SiteError::Json {
                    what: "split file",
                    ..
                })
            ));
        }
    }

    #[test]
    fn metadata_rows_by_id_with_drifting_types() {
        use mapit_table::{Column, Table};
        let t = Table::new(vec![
            Column::utf8("id", vec![Some("1".into()), Some("2".into()), None]),
            Column::utf8("make", vec![Some("<Apple>".into()), None, Some("x".into())]),
            Column::utf8("model", vec![Some("iPhone 12".into()), None, None]),
            Column::float64("captured_at", vec![Some(1.6e12), Some(f64::NAN), None]),
            Column::int64("computed_compass_angle", vec![Some(90), None, None]),
            Column::int64("width", vec![Some(4032), Some(1), None]),
            Column::int64("height", vec![Some(3024), None, None]),
        ])
        .unwrap();
        let m = parse_metadata(&t.to_parquet()).unwrap();
        assert_eq!(m.len(), 2);
        let a = &m["1"];
        assert_eq!(a.make.as_deref(), Some("<Apple>"));
        assert_eq!(a.captured_at, Some(1_600_000_000_000));
        assert_eq!(a.computed_compass_angle, Some(90.0));
        assert_eq!(a.original_size, Some((4032, 3024)));
        assert_eq!(m["2"], Metadata::default());
        assert!(parse_metadata(b"not parquet").is_err());
    }

    #[test]
    fn masks_decode_or_say_why_not() {
        let mut raw = vec![0u8; 224 * 224 * 9];
        raw[9 * 5] = 1; // road at (0, 5)
        let m = decode_mask(&npy::encode(Dtype::Bool, &[224, 224, 9], &raw)).unwrap();
        assert!(m.get(0, 5, mapit_core::BevClass::Road));
        assert!(matches!(
            decode_mask(&npy::encode(Dtype::U8, &[224, 224], &[0; 224 * 224])),
            Err(SiteError::Mask(_))
        ));
        assert!(matches!(decode_mask(b"garbage"), Err(SiteError::Mask(_))));
        let v = decode_visibility(&npy::encode(Dtype::U8, &[224, 224], &[127; 224 * 224])).unwrap();
        assert_eq!(v.visible_count(), 0);
        assert!(decode_visibility(&npy::encode(Dtype::Bool, &[224, 224, 9], &raw)).is_err());
    }

    #[test]
    fn utc_dates() {
        assert_eq!(format_utc(0), "1970-01-01 00:00:00 UTC");
        assert_eq!(format_utc(1_625_000_000_000), "2021-06-29 20:53:20 UTC");
        assert_eq!(format_utc(951_782_400_000), "2000-02-29 00:00:00 UTC");
        assert_eq!(format_utc(-1), "1969-12-31 23:59:59 UTC");
    }
}
