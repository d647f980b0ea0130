//! The places to curate: what a place is called (and the folder it gets)
//! and how its boundary is found.

use mapit_mapillary::tiles::Bbox;

/// How a place's boundary is found (MIA's `bound_type`).
#[derive(Debug, Clone, PartialEq)]
pub enum Bound {
    /// Nominatim's bounding box.
    AutoBbox,
    /// Nominatim's outline (Polygon or MultiPolygon); tiles are those the
    /// outline touches and points are clipped to it.
    AutoShape,
    /// A given box.
    CustomBbox(Bbox),
    /// A square of `side_km` around Nominatim's bbox centre.
    ///
    /// **Deviation:** MIA's `custom_size: 5` makes a 10 km box (it is used
    /// as a half side) while its own comment says 5 km × 5 km; here it
    /// is the side, as documented.
    CustomSize {
        /// Side of the square, km.
        side_km: f64,
    },
}

impl Bound {
    /// MIA's name of the bound type.
    pub fn mia_name(&self) -> &'static str {
        match self {
            Bound::AutoBbox => "auto_bbox",
            Bound::AutoShape => "auto_shape",
            Bound::CustomBbox(_) => "custom_bbox",
            Bound::CustomSize { .. } => "custom_size",
        }
    }

    /// Whether resolving it needs Nominatim.
    pub fn needs_nominatim(&self) -> bool {
        !matches!(self, Bound::CustomBbox(_))
    }
}

/// One place to curate.
#[derive(Debug, Clone, PartialEq)]
pub struct PlaceSpec {
    /// Name (Nominatim's `city=`; also the folder, lower-cased with `_`).
    pub name: String,
    /// Optional state.
    pub state: Option<String>,
    /// Optional country.
    pub country: Option<String>,
    /// How the boundary is found.
    pub bound: Bound,
}

impl PlaceSpec {
    /// MIA's folder name: lower case, spaces to `_` (`"New York"` → `new_york`).
    /// Path separators and other odd characters also become `_`, so a name
    /// can never escape the output folder.
    pub fn dir_name(&self) -> String {
        self.name
            .to_lowercase()
            .chars()
            .map(|c| {
                if c.is_alphanumeric() || c == '-' || c == '.' {
                    c
                } else {
                    '_'
                }
            })
            .collect::<String>()
            .trim_start_matches('.')
            .to_owned()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dir_names_cannot_escape() {
        let p = |n: &str| PlaceSpec {
            name: n.into(),
            state: None,
            country: None,
            bound: Bound::AutoBbox,
        };
        assert_eq!(p("New York").dir_name(), "new_york");
        assert_eq!(p("../etc").dir_name(), "_etc");
    }
}
