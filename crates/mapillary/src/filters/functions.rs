//! What each of MIA's filter functions keeps, with MIA's exact maths: the
//! comparisons, the angle and haversine distances, and pandas' handling of
//! missing values.

use super::columns::{Cell, Column, Columns};
use mapit_core::time::year_start_ms;

/// Earth radius used by MIA's haversine, metres (WGS84 equatorial radius).
pub const HAVERSINE_RADIUS_M: f64 = 6_378_137.0;

/// A literal in a filter's list or bounds.
#[derive(Debug, Clone, PartialEq)]
pub enum Scalar {
    /// A string.
    Str(String),
    /// A number.
    Num(f64),
    /// A boolean.
    Bool(bool),
}

impl Scalar {
    fn matches(&self, cell: &Cell<'_>) -> bool {
        match (self, cell) {
            (Scalar::Str(a), Cell::Str(b)) => a == b.as_ref(),
            (Scalar::Num(a), c) => c.num() == Some(*a),
            (Scalar::Bool(a), Cell::Bool(b)) => a == b,
            (Scalar::Bool(a), Cell::Num(b)) => f64::from(u8::from(*a)) == *b,
            _ => false,
        }
    }
}

/// The smallest angle between two headings in degrees, in `[0, 180]`:
/// `|((a − b + 180) mod 360) − 180|` with a floored modulo (numpy's `%`).
/// NaN in, NaN out.
pub fn angle_dist(a: f64, b: f64) -> f64 {
    ((a - b + 180.0).rem_euclid(360.0) - 180.0).abs()
}

/// MIA's haversine distance in metres between `(lon1, lat1)` and
/// `(lon2, lat2)` on a sphere of radius [`HAVERSINE_RADIUS_M`].
pub fn haversine(lon1: f64, lat1: f64, lon2: f64, lat2: f64) -> f64 {
    mapit_core::geo::haversine_m(
        mapit_core::LatLon::new(lat1, lon1),
        mapit_core::LatLon::new(lat2, lon2),
        HAVERSINE_RADIUS_M,
    )
}

/// One filter function with its arguments (the names are MIA's).
#[derive(Debug, Clone, PartialEq)]
pub enum FilterFn {
    /// `value_missing_filter(keys)`: every key present (pandas `notna`; an
    /// empty list counts as present).
    ValueMissing {
        /// Columns that must all be present.
        keys: Vec<Column>,
    },
    /// `value_range_filter(key, from_v, to_v)`: equal bounds → `c == from`;
    /// different → `from <= c <= to`; one bound → `>=` or `<=`. Non-numeric
    /// or missing values fail.
    ValueRange {
        /// Column.
        key: Column,
        /// Lower bound (inclusive).
        from: Option<f64>,
        /// Upper bound (inclusive).
        to: Option<f64>,
    },
    /// `value_in_list_filter(key, lst, exclude)`: exact match against the
    /// list (pandas `isin`), negated when `exclude` (then a missing value passes).
    ValueInList {
        /// Column.
        key: Column,
        /// Accepted (or, with `exclude`, rejected) values.
        list: Vec<Scalar>,
        /// Negate.
        exclude: bool,
    },
    /// `date_filter(from_year, to_year)`: `value_range_filter` on
    /// `captured_at` with thresholds at 1 January 00:00 of each year.
    ///
    /// **Deviation:** MIA builds the thresholds from a naive `datetime`, so
    /// they depend on the machine's time zone; here they are always
    /// UTC (2017 → 1 483 228 800 000 ms, MIA's value under Docker's UTC).
    /// MIA's quirks are kept: the upper bound is 1 January of `to_year`
    /// (not 31 December), and `from_year == to_year` keeps only images taken
    /// at exactly that instant.
    Date {
        /// First year kept.
        from_year: Option<i64>,
        /// Upper year bound (its 1 January).
        to_year: Option<i64>,
    },
    /// `quality_score_filter(from_score, to_score)`: `value_range_filter` on
    /// `quality_score`.
    QualityScore {
        /// Lower bound.
        from: Option<f64>,
        /// Upper bound.
        to: Option<f64>,
    },
    /// `angle_discrip_filter(thresh, less_than)`: keep
    /// `angle_dist(computed_compass_angle, compass_angle) < thresh`
    /// (strict), or `> thresh` when `less_than` is false.
    AngleDiscrepancy {
        /// Degrees.
        thresh: f64,
        /// Keep the small discrepancies (true) or the large ones.
        less_than: bool,
    },
    /// `loc_discrip_filter(thresh, less_than)`: keep
    /// `haversine(computed_geometry, geometry) < thresh` metres (strict), or
    /// `> thresh` when `less_than` is false.
    LocationDiscrepancy {
        /// Metres.
        thresh: f64,
        /// Keep the small discrepancies (true) or the large ones.
        less_than: bool,
    },
    /// `processing_fields_filter` (**mapit addition**, not in MIA): keep the
    /// records Stage 5 can process: `computed_rotation` of 3 finite numbers,
    /// a finite `computed_altitude`, `camera_parameters` of 3 finite numbers
    /// (perspective/fisheye), and a `computed_geometry` position. In MIA one
    /// record lacking these aborts its whole sequence, and a NaN altitude
    /// silently stops keyframe selection.
    ProcessingFields,
}

impl FilterFn {
    /// MIA's function name.
    pub fn function_name(&self) -> &'static str {
        match self {
            FilterFn::ValueMissing { .. } => "value_missing_filter",
            FilterFn::ValueRange { .. } => "value_range_filter",
            FilterFn::ValueInList { .. } => "value_in_list_filter",
            FilterFn::Date { .. } => "date_filter",
            FilterFn::QualityScore { .. } => "quality_score_filter",
            FilterFn::AngleDiscrepancy { .. } => "angle_discrip_filter",
            FilterFn::LocationDiscrepancy { .. } => "loc_discrip_filter",
            FilterFn::ProcessingFields => "processing_fields_filter",
        }
    }

    /// Whether one record passes.
    pub fn keep<R: Columns + ?Sized>(&self, r: &R) -> bool {
        match self {
            FilterFn::ValueMissing { keys } => keys.iter().all(|&k| r.column(k) != Cell::Missing),
            FilterFn::ValueRange { key, from, to } => in_range(r.column(*key).num(), *from, *to),
            FilterFn::ValueInList { key, list, exclude } => {
                let c = r.column(*key);
                list.iter().any(|s| s.matches(&c)) != *exclude
            }
            FilterFn::Date { from_year, to_year } => in_range(
                r.column(Column::CapturedAt).num(),
                from_year.map(|y| year_start_ms(y) as f64),
                to_year.map(|y| year_start_ms(y) as f64),
            ),
            FilterFn::QualityScore { from, to } => {
                in_range(r.column(Column::QualityScore).num(), *from, *to)
            }
            FilterFn::AngleDiscrepancy { thresh, less_than } => {
                let (Some(a), Some(b)) = (
                    r.column(Column::ComputedCompassAngle).num(),
                    r.column(Column::CompassAngle).num(),
                ) else {
                    return false;
                };
                compare(angle_dist(a, b), *thresh, *less_than)
            }
            FilterFn::LocationDiscrepancy { thresh, less_than } => {
                let get = |c| r.column(c).num();
                let (Some(lon1), Some(lat1), Some(lon2), Some(lat2)) = (
                    get(Column::ComputedGeometryLong),
                    get(Column::ComputedGeometryLat),
                    get(Column::GeometryLong),
                    get(Column::GeometryLat),
                ) else {
                    return false;
                };
                compare(haversine(lon1, lat1, lon2, lat2), *thresh, *less_than)
            }
            FilterFn::ProcessingFields => {
                let three = |c| r.column(c).is_three_finite();
                three(Column::ComputedRotation)
                    && three(Column::CameraParameters)
                    && r.column(Column::ComputedAltitude)
                        .num()
                        .is_some_and(f64::is_finite)
                    && r.column(Column::ComputedGeometryLat).num().is_some()
                    && r.column(Column::ComputedGeometryLong).num().is_some()
            }
        }
    }

    /// The columns the filter reads.
    pub fn columns(&self) -> Vec<Column> {
        use Column::*;
        match self {
            FilterFn::ValueMissing { keys } => keys.clone(),
            FilterFn::ValueRange { key, .. } | FilterFn::ValueInList { key, .. } => vec![*key],
            FilterFn::Date { .. } => vec![CapturedAt],
            FilterFn::QualityScore { .. } => vec![QualityScore],
            FilterFn::AngleDiscrepancy { .. } => vec![ComputedCompassAngle, CompassAngle],
            FilterFn::LocationDiscrepancy { .. } => vec![
                ComputedGeometryLong,
                ComputedGeometryLat,
                GeometryLong,
                GeometryLat,
            ],
            FilterFn::ProcessingFields => vec![
                ComputedRotation,
                CameraParameters,
                ComputedAltitude,
                ComputedGeometryLat,
                ComputedGeometryLong,
            ],
        }
    }
}

fn in_range(c: Option<f64>, from: Option<f64>, to: Option<f64>) -> bool {
    let Some(c) = c else { return false };
    match (from, to) {
        (Some(f), Some(t)) if f == t => c == f,
        (Some(f), Some(t)) => f <= c && c <= t,
        (Some(f), None) => c >= f,
        (None, Some(t)) => c <= t,
        (None, None) => false,
    }
}

fn compare(d: f64, thresh: f64, less_than: bool) -> bool {
    if less_than {
        d < thresh
    } else {
        d > thresh
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spec_vectors() {
        // MIA's own results.
        assert_eq!(angle_dist(359.0, 5.0), 6.0);
        assert_eq!(angle_dist(5.0, 359.0), 6.0);
        assert_eq!(angle_dist(190.0, 10.0), 180.0);
        assert!(angle_dist(f64::NAN, 1.0).is_nan());
        let d = haversine(-79.9050, 40.4300, -79.90503, 40.43002);
        assert!((d - 3.3792).abs() < 5e-5, "{d}");
        assert!(!compare(d, 3.0, true), "3.3792 m is rejected at 3 m");
        // A recorded MIA sample entity: angle discrepancy 2.6°, location discrepancy 2.0276 m.
        assert!((angle_dist(90.1, 87.5) - 2.6).abs() < 1e-9);
        let d = haversine(-79.905, 40.43, -79.90502, 40.43001);
        assert!((d - 2.0276).abs() < 5e-5, "{d}");
        assert_eq!(year_start_ms(2017) as f64, 1483228800000.0);
    }

    #[test]
    fn range_semantics() {
        assert!(in_range(Some(1.0), Some(1.0), Some(1.0)));
        assert!(!in_range(Some(1.5), Some(1.0), Some(1.0)));
        assert!(in_range(Some(2.0), Some(1.0), Some(2.0)), "inclusive");
        assert!(in_range(Some(5.0), Some(1.0), None));
        assert!(!in_range(None, Some(1.0), None), "NaN fails");
        assert!(!in_range(Some(0.0), None, None));
    }
}
