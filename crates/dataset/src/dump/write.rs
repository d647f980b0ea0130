//! Writing `dump.json` as `mapit curate` does: strict JSON, every view with
//! its rank in its sequence and its camera.
//!
//! The bytes are a pure function of what goes in (sequences and views in
//! name order, keys sorted), so a resumed or sharded run writes the same
//! file as an uninterrupted one.

use mapit_mapillary::camera::{Mat3, PinholeCamera};
use serde::{Deserialize, Serialize};
use serde_json::{json, Map, Value};

use super::keys::{CAMERAS, INDEX, VIEWS};

/// A view's entry in `dump.json` as mapit writes it, less its rank
/// (`index`), which [`DumpBuilder`] adds from the view's place in its
/// sequence. A value that is unknown or not finite is `None` (`null`).
///
/// The fields are declared in the order of their names, the order in which
/// `serde_json` writes a map's keys: an entry reads the same whether it is
/// written as itself or inside the file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ViewEntry {
    /// Camera→world rotation.
    #[serde(rename = "R_c2w")]
    pub r_c2w: Mat3,
    /// The view's camera, named like the view (`<id>_undistorted`).
    pub camera_id: String,
    /// Capture time, milliseconds since the Unix epoch.
    pub capture_time: Option<i64>,
    /// The SfM cluster the pose was computed in.
    pub chunk_id: Option<u64>,
    /// Original (EXIF) compass angle, degrees.
    pub compass_angle: Option<f64>,
    /// Original GPS `[lat, lon, altitude]`.
    pub gps_position: [Option<f64>; 3],
    /// Where the camera stands, `[lat, lon]` degrees.
    pub latlong: [f64; 2],
    /// Roll, pitch, yaw in degrees.
    pub roll_pitch_yaw: [f64; 3],
    /// Camera centre in the place's local east-north-up frame, metres.
    pub t_c2w: [Option<f64>; 3],
}

/// A finite number, or `None`: how [`ViewEntry`] holds a value that may be
/// missing, so that `dump.json` stays strict JSON.
pub fn finite(v: Option<f64>) -> Option<f64> {
    v.filter(|x| x.is_finite())
}

/// `dump.json`, put together sequence by sequence.
#[derive(Clone, Debug, Default)]
pub struct DumpBuilder {
    sequences: Map<String, Value>,
}

impl DumpBuilder {
    /// An empty file (no sequence).
    pub fn new() -> DumpBuilder {
        DumpBuilder::default()
    }

    /// Adds sequence `name` with its views in capture order: a view's rank
    /// there becomes its `index`, and the view and its camera are both
    /// named by the camera's `id` (`<id>_undistorted`).
    pub fn sequence<'a>(
        &mut self,
        name: &str,
        views: impl IntoIterator<Item = (&'a ViewEntry, &'a PinholeCamera)>,
    ) {
        let mut entries = Map::new();
        let mut cameras = Map::new();
        for (index, (view, camera)) in views.into_iter().enumerate() {
            let mut v = serde_json::to_value(view).unwrap_or(Value::Null);
            v[INDEX] = json!(index);
            entries.insert(camera.id.clone(), v);
            cameras.insert(
                camera.id.clone(),
                serde_json::to_value(camera).unwrap_or(Value::Null),
            );
        }
        self.sequences
            .insert(name.to_owned(), json!({VIEWS: entries, CAMERAS: cameras}));
    }

    /// The file: pretty-printed JSON with a final newline.
    pub fn to_bytes(&self) -> Vec<u8> {
        // A map of `Value`s always serialises (its keys are strings).
        let mut bytes =
            serde_json::to_vec_pretty(&self.sequences).unwrap_or_else(|_| b"null".to_vec());
        bytes.push(b'\n');
        bytes
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dump::parse_dump;

    fn entry(id: &str) -> (ViewEntry, PinholeCamera) {
        let name = crate::layout::view_name(id);
        let view = ViewEntry {
            r_c2w: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            camera_id: name.clone(),
            capture_time: Some(1_625_000_000_000),
            chunk_id: None,
            compass_angle: finite(Some(f64::NAN)),
            gps_position: [Some(60.1), Some(24.9), None],
            latlong: [60.1, 24.9],
            roll_pitch_yaw: [0.5, -2.0, 90.0],
            t_c2w: [Some(1.0), Some(2.0), finite(Some(f64::INFINITY))],
        };
        let camera = PinholeCamera {
            id: name,
            model: "PINHOLE".into(),
            width: 512,
            height: 384,
            params: [400.0, 400.0, 256.0, 192.0],
        };
        (view, camera)
    }

    #[test]
    fn fields_are_declared_in_key_order() {
        let (view, _) = entry("7");
        let as_struct = serde_json::to_string(&view).unwrap();
        let as_map = serde_json::to_string(&serde_json::to_value(&view).unwrap()).unwrap();
        assert_eq!(as_struct, as_map);
    }

    #[test]
    fn written_views_read_back_with_their_rank_and_camera() {
        let (a, ca) = entry("11");
        let (b, cb) = entry("22");
        let mut d = DumpBuilder::new();
        d.sequence("seqB", [(&b, &cb), (&a, &ca)]);
        d.sequence("seqA", [(&a, &ca)]);
        let bytes = d.to_bytes();
        assert!(bytes.ends_with(b"}\n"));
        let text = String::from_utf8(bytes.clone()).unwrap();
        assert!(!text.contains("NaN") && !text.contains("inf"), "{text}");
        let v = parse_dump(&bytes).unwrap();
        let got: Vec<(&str, &str, Option<i64>)> = v
            .iter()
            .map(|v| (v.sequence.as_str(), v.id.as_str(), v.index))
            .collect();
        assert_eq!(
            got,
            [
                ("seqA", "11", Some(0)),
                ("seqB", "11", Some(1)),
                ("seqB", "22", Some(0))
            ]
        );
        assert_eq!(v[2].t_c2w, None, "an infinite component is null");
        assert_eq!(v[2].compass_angle, None);
        let c = v[2].camera.as_ref().unwrap();
        assert_eq!((c.model.as_deref(), c.width), (Some("PINHOLE"), Some(512)));
    }
}
