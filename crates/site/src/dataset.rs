//! A sample as the site shows it: a view of `dump.json`, its place and
//! split, and its row of the metadata table.
//!
//! Reading MIA's files (`dump.json`, the split file, the metadata table,
//! the masks) is `mapit-dataset`'s job; the types the pages use are
//! re-exported here.

pub use mapit_dataset::dump::{Camera, View};
pub use mapit_dataset::tables::Metadata;

/// The split name of samples that the split file does not list (or of all
/// samples, without a split file).
pub const UNASSIGNED: &str = "unassigned";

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
    let (y, m, d) = mapit_core::time::civil_from_days(days);
    format!(
        "{y:04}-{m:02}-{d:02} {:02}:{:02}:{:02} UTC",
        sod / 3600,
        sod / 60 % 60,
        sod % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utc_dates() {
        assert_eq!(format_utc(0), "1970-01-01 00:00:00 UTC");
        assert_eq!(format_utc(1_625_000_000_000), "2021-06-29 20:53:20 UTC");
        assert_eq!(format_utc(951_782_400_000), "2000-02-29 00:00:00 UTC");
        assert_eq!(format_utc(-1), "1969-12-31 23:59:59 UTC");
    }
}
