//! The loaded extract and everything the page derives from it.
//!
//! Kept free of DOM code so that parsing, the overview projection and the
//! per-style renderers are plain Rust: errors come back as text for the
//! page to show, never as panics.

use mapit_bev::{BevRenderer, Style};
use mapit_core::{BevMask, Pose};
use mapit_osm::{Bounds, LatLon, OsmData};

/// The styles the page offers, by their built-in names.
pub const STYLES: [&str; 2] = ["mapit", "mia-2024"];

/// One parsed extract with the renderers built for it so far.
pub struct City {
    data: OsmData,
    bounds: Bounds,
    /// Built on first use per style: styling and indexing the whole extract
    /// is the expensive step, so it happens once, not per pose.
    renderers: Vec<(&'static str, BevRenderer)>,
}

/// What rendering one pose produced.
pub struct Rendered {
    /// The mask.
    pub mask: BevMask,
    /// Milliseconds spent styling and indexing the extract for this style,
    /// when this call had to do it.
    pub build_ms: Option<f64>,
}

impl City {
    /// Parses OSM data in any format `mapit bev` reads (PBF, OSM XML,
    /// Overpass JSON), with `mapit bev`'s default options, so the masks are
    /// the CLI's. `what` names the data in messages.
    pub fn parse(bytes: &[u8], what: &str) -> Result<City, String> {
        let data =
            mapit_osm::read_any(bytes).map_err(|e| format!("{what} could not be parsed: {e}"))?;
        let bounds = data
            .bbox()
            .ok_or_else(|| format!("{what} holds no map data here."))?;
        Ok(City {
            data,
            bounds,
            renderers: Vec::new(),
        })
    }

    /// The extract's parsed elements.
    pub fn data(&self) -> &OsmData {
        &self.data
    }

    /// The extract's extent.
    pub fn bounds(&self) -> Bounds {
        self.bounds
    }

    /// Whether a point lies inside the extract's extent.
    pub fn contains(&self, p: LatLon) -> bool {
        let b = self.bounds;
        (b.min.lat..=b.max.lat).contains(&p.lat) && (b.min.lon..=b.max.lon).contains(&p.lon)
    }

    /// Renders `pose` in `style`, building that style's renderer first if
    /// needed. `now` reads a millisecond clock (the page passes
    /// `performance.now`), so this module needs no browser API.
    pub fn render(
        &mut self,
        style: &str,
        pose: &Pose,
        now: impl Fn() -> f64,
    ) -> Result<Rendered, String> {
        let name = STYLES
            .into_iter()
            .find(|s| *s == style)
            .ok_or_else(|| format!("Unknown style {style:?}."))?;
        let mut build_ms = None;
        if !self.renderers.iter().any(|(n, _)| *n == name) {
            let t0 = now();
            let style = Style::builtin(name).map_err(|e| format!("Style {name}: {e}"))?;
            let renderer = BevRenderer::new(&self.data, style, None)
                .map_err(|e| format!("The extract cannot be rendered: {e}"))?;
            build_ms = Some(now() - t0);
            self.renderers.push((name, renderer));
        }
        let renderer = self
            .renderers
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, r)| r)
            .ok_or_else(|| format!("The {name} renderer is missing."))?;
        let mask = renderer.render(pose).map_err(|e| e.to_string())?;
        Ok(Rendered { mask, build_ms })
    }
}

/// An equirectangular map of the extract's bounds onto an SVG of at most
/// `max_w` × `max_h` pixels. Over a city the error against a conformal
/// projection is far below a pixel, and it inverts exactly for clicks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Projection {
    min_lon: f64,
    max_lat: f64,
    /// Pixels per degree of longitude and of latitude.
    kx: f64,
    ky: f64,
    /// The SVG's size in pixels.
    pub width: f64,
    pub height: f64,
}

impl Projection {
    /// Fits `bounds` into `max_w` × `max_h`, keeping metres square.
    pub fn fit(bounds: Bounds, max_w: f64, max_h: f64) -> Projection {
        let lat0 = (bounds.min.lat + bounds.max.lat) / 2.0;
        // A degenerate extent (one node) still gets a finite scale.
        let dlon = (bounds.max.lon - bounds.min.lon).max(1e-6) * lat0.to_radians().cos();
        let dlat = (bounds.max.lat - bounds.min.lat).max(1e-6);
        let k = (max_w / dlon).min(max_h / dlat);
        Projection {
            min_lon: bounds.min.lon,
            max_lat: bounds.max.lat,
            kx: k * lat0.to_radians().cos(),
            ky: k,
            width: (dlon * k).round(),
            height: (dlat * k).round(),
        }
    }

    /// Pixel position of a point.
    pub fn to_px(self, p: LatLon) -> (f64, f64) {
        (
            (p.lon - self.min_lon) * self.kx,
            (self.max_lat - p.lat) * self.ky,
        )
    }

    /// The point under a pixel position.
    pub fn to_latlon(self, x: f64, y: f64) -> LatLon {
        LatLon::new(self.max_lat - y / self.ky, self.min_lon + x / self.kx)
    }
}

/// One stroked layer of the overview: a CSS class and one SVG path.
#[derive(Clone, Debug, PartialEq)]
pub struct Layer {
    /// The CSS class that styles it (`major`, `minor`, `path`, `rail`).
    pub class: &'static str,
    /// SVG path data.
    pub d: String,
}

/// Which overview line a way is: 0 rail, 1 path, 2 minor, 3 major road.
fn line_kind(way: &mapit_osm::Way) -> Option<usize> {
    Some(match (way.tags.get("highway"), way.tags.get("railway")) {
        (Some(h), _) => match h {
            "motorway" | "trunk" | "primary" | "secondary" | "tertiary" | "motorway_link"
            | "trunk_link" | "primary_link" | "secondary_link" | "tertiary_link" => 3,
            "footway" | "path" | "cycleway" | "pedestrian" | "steps" | "bridleway" => 1,
            _ => 2,
        },
        (None, Some("rail" | "tram" | "light_rail" | "subway")) => 0,
        _ => return None,
    })
}

/// The extract's lines as GeoJSON for the web map (drawn where no raster
/// tiles are available, e.g. offline), one feature per kind of line.
pub fn lines_geojson(data: &OsmData) -> String {
    let style = [
        ("#82563c", 1.0),
        ("#c9b77a", 0.8),
        ("#8a8a92", 1.5),
        ("#44444c", 3.0),
    ];
    let mut lines: Vec<Vec<Vec<[f64; 2]>>> = vec![Vec::new(); 4];
    for way in &data.ways {
        if let Some(k) = line_kind(way) {
            lines[k].push(way.coords.iter().map(|c| [c.lon, c.lat]).collect());
        }
    }
    let features: Vec<serde_json::Value> = lines
        .into_iter()
        .zip(style)
        .filter(|(l, _)| !l.is_empty())
        .map(|(l, (color, width))| {
            serde_json::json!({
                "type": "Feature",
                "properties": {"color": color, "width": width},
                "geometry": {"type": "MultiLineString", "coordinates": l},
            })
        })
        .collect();
    serde_json::json!({"type": "FeatureCollection", "features": features}).to_string()
}

/// The overview's layers: one path per kind of line, so the DOM holds four
/// elements instead of one per way.
pub fn overview_layers(data: &OsmData, proj: &Projection) -> Vec<Layer> {
    use std::fmt::Write;
    let classes = ["rail", "path", "minor", "major"];
    let mut ds: Vec<String> = classes.iter().map(|_| String::new()).collect();
    for way in &data.ways {
        let Some(kind) = line_kind(way) else {
            continue;
        };
        let d = &mut ds[kind];
        for (i, p) in way.coords.iter().enumerate() {
            let (x, y) = proj.to_px(*p);
            // Writing to a String cannot fail.
            let _ = write!(d, "{}{x:.1} {y:.1}", if i == 0 { "M" } else { "L" });
        }
    }
    classes
        .into_iter()
        .zip(ds)
        .filter(|(_, d)| !d.is_empty())
        .map(|(class, d)| Layer { class, d })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sample_renders_and_reports_poses_outside_it() {
        let bytes = include_bytes!("../../static/sample/helsinki.osm.pbf");
        let mut city = City::parse(bytes, "the sample").expect("the bundled sample parses");
        let pose = |lat, lon| Pose {
            id: "t".into(),
            lat,
            lon,
            heading: 177.8,
        };
        for style in STYLES {
            let r = city
                .render(style, &pose(60.1687974, 24.9509871), || 0.0)
                .expect("hel-05 is inside the sample");
            assert!(r.mask.count(mapit_core::BevClass::Road) > 0, "{style}");
        }
        let e = city
            .render("mapit", &pose(61.0, 25.0), || 0.0)
            .err()
            .expect("a pose far north is outside");
        assert!(e.contains("outside"), "{e}");
        assert!(City::parse(b"not osm", "x")
            .err()
            .is_some_and(|e| e.starts_with("x could not be parsed")));
        assert!(lines_geojson(city.data()).contains("MultiLineString"));
        assert!(city.render("nope", &pose(60.17, 24.95), || 0.0).is_err());
    }

    #[test]
    fn projection_round_trips() {
        let b = Bounds {
            min: LatLon::new(60.16, 24.93),
            max: LatLon::new(60.18, 24.96),
        };
        let p = Projection::fit(b, 560.0, 640.0);
        assert!(p.width <= 560.0 && p.height <= 640.0);
        let q = LatLon::new(60.17, 24.95);
        let (x, y) = p.to_px(q);
        let r = p.to_latlon(x, y);
        assert!((r.lat - q.lat).abs() < 1e-12 && (r.lon - q.lon).abs() < 1e-12);
    }
}
