//! Reading `dump.json` as MIA and mapit write it: Python's bare `NaN`
//! tokens are taken for `null`, and a field that is missing or of the wrong
//! type is `None`.

use std::borrow::Cow;

use serde_json::Value;

use super::keys::{CAMERAS, INDEX, VIEWS};
use crate::layout::id_of_view;

/// A `dump.json` that does not parse or is not an object of sequences.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("dump.json: {0}")]
pub struct DumpError(pub String);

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
    /// The view name, `<id>_undistorted`; the image is `images/<view>.jpg`
    /// ([`Place::image`](crate::Place::image)).
    pub view: String,
    /// The image id (`view` up to the first `_`, as MIA's loader does); the
    /// masks are `semantic_masks/<id>.npy` and `flood_fill/<id>.npy` (or
    /// `.npz`).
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
pub fn parse_dump(bytes: &[u8]) -> Result<Vec<View>, DumpError> {
    let json = python_json_to_json(bytes);
    let root: Value = serde_json::from_slice(&json).map_err(|e| DumpError(e.to_string()))?;
    let seqs = root
        .as_object()
        .ok_or_else(|| DumpError("the top level is not an object of sequences".into()))?;
    let mut out = Vec::new();
    for (seq, s) in seqs {
        let Some(views) = s.get(VIEWS).and_then(Value::as_object) else {
            continue;
        };
        let cameras = s.get(CAMERAS);
        for (name, v) in views {
            let id = id_of_view(name).to_string();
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
                index: as_int(&v[INDEX]),
                camera: cameras.and_then(|c| c.get(name.as_str())).and_then(camera),
            });
        }
    }
    out.sort_by(|a, b| (&a.sequence, &a.view).cmp(&(&b.sequence, &b.view)));
    Ok(out)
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
        assert!(matches!(parse_dump(b"[1, 2]"), Err(DumpError(_))));
        assert!(matches!(parse_dump(b"{\"a\": "), Err(DumpError(_))));
    }
}
