//! Camera poses: the unit of work for every mask and prediction.

use serde::{Deserialize, Serialize};

/// Where a camera stands and where it looks.
///
/// `heading` is in degrees clockwise from true north, the convention of
/// Mapillary's `compass_angle` and of MIA.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// An identifier unique within a dataset (a Mapillary image id, say);
    /// it names the output files.
    pub id: String,
    /// Latitude in degrees (WGS84).
    pub lat: f64,
    /// Longitude in degrees (WGS84).
    pub lon: f64,
    /// Degrees clockwise from north.
    pub heading: f64,
}

impl Pose {
    /// Checks the fields a renderer relies on; the message names the field.
    pub fn validate(&self) -> Result<(), String> {
        if self.id.is_empty() {
            return Err("empty id".into());
        }
        if !is_safe_file_stem(&self.id) {
            return Err(format!(
                "id {:?} cannot name a file (use letters, digits, '-', '_' and '.')",
                self.id
            ));
        }
        if !(self.lat.is_finite() && (-90.0..=90.0).contains(&self.lat)) {
            return Err(format!(
                "pose {}: latitude {} out of range",
                self.id, self.lat
            ));
        }
        if !(self.lon.is_finite() && (-180.0..=180.0).contains(&self.lon)) {
            return Err(format!(
                "pose {}: longitude {} out of range",
                self.id, self.lon
            ));
        }
        if !self.heading.is_finite() {
            return Err(format!("pose {}: heading is not a number", self.id));
        }
        Ok(())
    }
}

/// Whether a string can be used as a file stem without escaping the output
/// directory or clashing with hidden files.
pub fn is_safe_file_stem(s: &str) -> bool {
    !s.is_empty()
        && !s.starts_with('.')
        && s.len() <= 200
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_ids_that_escape_the_output_dir() {
        let mut p = Pose {
            id: "../etc".into(),
            lat: 0.0,
            lon: 0.0,
            heading: 0.0,
        };
        assert!(p.validate().is_err());
        p.id = "123_ab-c.d".into();
        assert!(p.validate().is_ok());
        p.lat = 91.0;
        assert!(p.validate().unwrap_err().contains("latitude"));
    }

    #[test]
    fn parses_the_documented_json_shape() {
        let poses: Vec<Pose> =
            serde_json::from_str(r#"[{"id": "a", "lat": 60.1, "lon": 24.9, "heading": 90}]"#)
                .unwrap();
        assert_eq!(poses[0].heading, 90.0);
    }
}
