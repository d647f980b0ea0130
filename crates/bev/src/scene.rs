//! From OSM elements to styled shapes: the style applied once per city.
//!
//! A [`Scene`] holds every piece of geometry a mask can show, already
//! classed and expanded into fill outlines in scene pixels (see
//! [`crate::geometry`]). Rendering a pose is then only a matter of choosing
//! the nearby shapes and filling them under the pose's transform.
//!
//! The order of decisions per element follows MapMachine's, which MIA uses:
//! exclusions, then untagged elements are skipped, then the building rule
//! (which does not stop processing), then the first road rule (which does),
//! then every matching way rule.

use std::collections::HashMap;

use mapit_core::{BevClass, LatLon, LocalFrame};
use mapit_osm::{OsmData, Tags};
use tiny_skia::{Path, Point, Rect};

use crate::geometry::{
    area_path, disc, path_area2, reverse_path, stroke_outline, Line, Polygons, StrokeSpec,
};
use crate::style::{
    Cap, DrivingSide, Inferred, Join, OpenRings, Options, RoadRule, Style, WayRule,
};
use crate::tags::Overlay;

/// The only tag keys the renderer's code reads itself. They are not class
/// decisions, which live in the style files alone, but OSM's structure and
/// measures whose meaning no style changes: a relation's `type`, a
/// feature's `level` (under- and overground parts), a road's `lanes` and
/// `width` (how wide to draw it), and the `sidewalk*` keys that the
/// sidewalk bands and the inference read and write. A test
/// (`tests/tag_rule.rs`) fails when code mentions any other key.
pub const STRUCTURAL_TAGS: &[&str] = &[
    "type",
    "level",
    "lanes",
    "width",
    "sidewalk",
    "sidewalk:left",
    "sidewalk:right",
    "sidewalk:both",
];

/// One filled outline of one class, in scene pixels.
#[derive(Clone, Debug)]
pub struct Shape {
    /// Class painted.
    pub class: BevClass,
    /// Outline, filled with the non-zero rule.
    pub path: Path,
    /// The same outline flattened, for the coverage rasteriser.
    pub polygons: Polygons,
}

impl Shape {
    /// Bounding box in scene pixels.
    pub fn bounds(&self) -> Rect {
        self.path.bounds()
    }
}

/// Counts of what building a scene met, for reports and tests.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct SceneStats {
    /// Ways and relations looked at.
    pub elements: usize,
    /// Elements removed by the style's exclusions (tunnels, underground…).
    pub excluded: usize,
    /// Elements drawn as roads.
    pub roads: usize,
    /// Elements drawn as buildings.
    pub buildings: usize,
    /// Area relations assembled.
    pub multipolygons: usize,
    /// Relation members missing from the data.
    pub missing_members: usize,
    /// Open rings left out of fills (style `open_rings = "drop"`).
    pub open_rings_dropped: usize,
    /// Roads whose sidewalks were inferred (not tagged).
    pub sidewalks_inferred: usize,
    /// Connector discs drawn.
    pub connectors: usize,
    /// Tag values that did not parse (`lanes`, `width`, `level`) and were
    /// ignored, as MIA would have crashed or ignored them.
    pub bad_values: usize,
}

/// All styled geometry of a city, in one local metric frame.
pub struct Scene {
    /// The frame scene pixels are measured in (`x = 2·east`, `y = −2·north`).
    pub frame: LocalFrame,
    /// The shapes.
    pub shapes: Vec<Shape>,
    /// What building it met.
    pub stats: SceneStats,
}

/// Scene pixels per metre: masks are 0.5 m per pixel.
pub const PX_PER_M: f64 = 2.0;

struct Builder<'a> {
    style: &'a Style,
    options: Options,
    frame: LocalFrame,
    shapes: Vec<Shape>,
    stats: SceneStats,
    /// Road-matched ways per node: (number of ways, road width px, class,
    /// whether an endpoint of each).
    road_nodes: HashMap<i64, Vec<RoadEnd>>,
}

#[derive(Clone, Copy)]
struct RoadEnd {
    width_px: f32,
    class: Option<BevClass>,
    endpoint: bool,
    pos: Point,
}

/// Geometry of one element as the style sees it.
enum Geometry {
    /// A way: one line, closed or not.
    Way(Line),
    /// An assembled area relation.
    Area {
        outers: Vec<Line>,
        inners: Vec<Line>,
    },
}

impl Scene {
    /// Applies `style` to all of `data`. `frame` is usually centred on the
    /// data; [`Scene::frame_for`] picks one.
    pub fn build(data: &OsmData, style: &Style, options: Options, frame: LocalFrame) -> Scene {
        let mut b = Builder {
            style,
            options,
            frame,
            shapes: Vec::new(),
            stats: SceneStats::default(),
            road_nodes: HashMap::new(),
        };
        for way in &data.ways {
            b.stats.elements += 1;
            let pts: Vec<Point> = way.coords.iter().map(|c| b.project(*c)).collect();
            let line = Line::new(pts, way.is_closed());
            let road = b.element(&way.tags, &Geometry::Way(line.clone()));
            if let Some((width_px, class)) = road {
                let last = way.node_ids.len().saturating_sub(1);
                let mut seen = Vec::with_capacity(way.node_ids.len());
                for (i, id) in way.node_ids.iter().enumerate() {
                    if seen.contains(id) {
                        continue;
                    }
                    seen.push(*id);
                    let pos = b.project(way.coords[i]);
                    b.road_nodes.entry(*id).or_default().push(RoadEnd {
                        width_px,
                        class,
                        endpoint: i == 0 || i == last,
                        pos,
                    });
                }
            }
        }
        for rel in &data.relations {
            let Some(kind) = rel.tags.get("type") else {
                continue;
            };
            if !style.areas.relation_types.iter().any(|t| t == kind) {
                continue;
            }
            b.stats.elements += 1;
            let mp = mapit_osm::assemble_multipolygon(data, rel);
            b.stats.multipolygons += 1;
            b.stats.missing_members += mp.missing_members;
            let lines = |rings: &[mapit_osm::Ring]| -> Vec<Line> {
                rings
                    .iter()
                    .map(|r| Line::new(r.coords.iter().map(|c| b.project(*c)).collect(), r.closed))
                    .collect()
            };
            let geom = Geometry::Area {
                outers: lines(&mp.outers),
                inners: lines(&mp.inners),
            };
            if let Geometry::Area { outers, .. } = &geom {
                if outers.is_empty() {
                    continue;
                }
            }
            b.element(&rel.tags, &geom);
        }
        b.connectors();
        Scene {
            frame,
            shapes: b.shapes,
            stats: b.stats,
        }
    }

    /// A frame centred on the data's extent.
    pub fn frame_for(data: &OsmData) -> Option<LocalFrame> {
        let bb = data.bbox()?;
        Some(LocalFrame::new(LatLon::new(
            (bb.min.lat + bb.max.lat) / 2.0,
            (bb.min.lon + bb.max.lon) / 2.0,
        )))
    }

    /// A position in scene pixels.
    pub fn project(&self, p: LatLon) -> Point {
        project(&self.frame, p)
    }
}

fn project(frame: &LocalFrame, p: LatLon) -> Point {
    let [e, n] = frame.to_local(p);
    Point::from_xy((e * PX_PER_M) as f32, (-n * PX_PER_M) as f32)
}

impl Builder<'_> {
    fn project(&self, p: mapit_osm::LatLon) -> Point {
        project(&self.frame, LatLon::new(p.lat, p.lon))
    }

    fn push(&mut self, class: BevClass, path: Option<Path>) {
        // Shapes of one class are filled together in one non-zero pass, so
        // every shape is stored with positive (clockwise) winding: then
        // overlaps add up instead of cancelling.
        let Some(path) = path else { return };
        let path = if path_area2(&path) < 0.0 {
            reverse_path(&path).unwrap_or(path)
        } else {
            path
        };
        let polygons = Polygons::from_path(&path);
        self.shapes.push(Shape {
            class,
            path,
            polygons,
        });
    }

    fn excluded(&mut self, tags: &Tags) -> bool {
        let ex = &self.style.exclude;
        if ex.any.iter().any(|m| m.matches(tags)) {
            return true;
        }
        if ex.negative_level {
            if let Some(level) = tags.get("level") {
                for v in level.split(';') {
                    match v.trim().parse::<f64>() {
                        Ok(x) if x < 0.0 => return true,
                        Ok(_) => {}
                        Err(_) => self.stats.bad_values += 1,
                    }
                }
            }
        }
        false
    }

    /// Styles one element; returns the road width (px) and class when it
    /// was drawn as a road, for connectors.
    fn element(&mut self, tags: &Tags, geom: &Geometry) -> Option<(f32, Option<BevClass>)> {
        if self.excluded(tags) {
            self.stats.excluded += 1;
            return None;
        }
        if tags.is_empty() {
            return None;
        }
        let b = &self.style.buildings;
        if tags.contains_key(&b.key) && !b.except.iter().any(|m| m.matches(tags)) {
            self.stats.buildings += 1;
            let outline = b.outline_px;
            self.fill(BevClass::Building, geom);
            self.stroke_all(
                BevClass::Building,
                geom,
                &StrokeSpec {
                    width: outline,
                    cap: Cap::Butt,
                    join: Join::Round,
                    dash: None,
                },
            );
        }
        let style = self.style;
        if let Some(rule) = style.roads.iter().find(|r| r.condition.holds(tags)) {
            let line = match geom {
                Geometry::Way(l) => l.clone(),
                Geometry::Area { outers, .. } => outers[0].clone(),
            };
            return Some(self.road(tags, rule, &line));
        }
        for rule in &style.ways {
            if rule.condition.holds(tags) {
                self.way_rule(rule, geom);
            }
        }
        None
    }

    fn fill(&mut self, class: BevClass, geom: &Geometry) {
        let drop_open = self.style.areas.open_rings == OpenRings::Drop;
        let keep = |l: &&Line| l.closed || !drop_open;
        let (outers, inners): (Vec<Line>, Vec<Line>) = match geom {
            Geometry::Way(l) => (vec![l.clone()], vec![]),
            Geometry::Area { outers, inners } => (outers.clone(), inners.clone()),
        };
        let dropped = outers.iter().chain(&inners).filter(|l| !keep(l)).count();
        self.stats.open_rings_dropped += dropped;
        let outers: Vec<Line> = outers.iter().filter(keep).cloned().collect();
        let inners: Vec<Line> = inners.iter().filter(keep).cloned().collect();
        self.push(class, area_path(&outers, &inners));
    }

    fn stroke_all(&mut self, class: BevClass, geom: &Geometry, spec: &StrokeSpec) {
        match geom {
            Geometry::Way(l) => self.push(class, stroke_outline(l, spec)),
            Geometry::Area { outers, inners } => {
                for l in outers.iter().chain(inners) {
                    self.push(class, stroke_outline(l, spec));
                }
            }
        }
    }

    fn way_rule(&mut self, rule: &WayRule, geom: &Geometry) {
        let class = rule.class.0;
        if rule.fill {
            self.fill(class, geom);
        }
        if let Some(width) = rule.stroke_px {
            let spec = StrokeSpec {
                width,
                cap: rule.cap,
                join: rule.join,
                dash: rule.dash.clone(),
            };
            self.stroke_all(class, geom, &spec);
        }
    }

    /// Road width in metres from the rule and the `lanes`/`width` tags.
    fn road_width_m(&mut self, tags: &Tags, rule: &RoadRule) -> f32 {
        let w = &self.style.road_widths;
        let mut width = rule.width_m;
        if w.lanes_override {
            if let Some(lanes) = tags.get("lanes") {
                match parse_python_int(lanes) {
                    Some(n) => width = n as f32 * w.lane_width_m,
                    None => self.stats.bad_values += 1,
                }
            }
        }
        if w.width_tag {
            if let Some(v) = tags.get("width") {
                match parse_width(v, w.width_units) {
                    Some(m) => width = m,
                    None => self.stats.bad_values += 1,
                }
            }
        }
        width
    }

    fn road(&mut self, tags: &Tags, rule: &RoadRule, line: &Line) -> (f32, Option<BevClass>) {
        self.stats.roads += 1;
        let width_px = self.road_width_m(tags, rule) * self.style.road_widths.px_per_m;
        let class = rule.class.map(|c| c.0);

        // The tags the border rules see: inferred sidewalk, or none at all
        // for roads that take no sidewalks.
        let inferred = if rule.sidewalks && self.options.infer_sidewalks {
            self.infer_sidewalk(tags)
        } else {
            None
        };
        let cleared: [(&str, Option<&str>); 4] = [
            ("sidewalk", None),
            ("sidewalk:left", None),
            ("sidewalk:right", None),
            ("sidewalk:both", None),
        ];
        let one: [(&str, Option<&str>); 1] = [("sidewalk", inferred)];
        let view = Overlay {
            base: tags,
            replaced: if !rule.sidewalks {
                &cleared[..]
            } else if inferred.is_some() {
                &one[..]
            } else {
                &[]
            },
        };
        let style = self.style;
        if let Some(border) = style.road_borders.iter().find(|r| r.condition.holds(&view)) {
            for s in &border.strokes {
                let base = if s.offset_px != 0.0 {
                    line.offset(s.offset_px)
                } else {
                    line.clone()
                };
                let spec = StrokeSpec {
                    width: width_px + s.add_px,
                    cap: Cap::Butt,
                    join: Join::Round,
                    dash: None,
                };
                self.push(s.class.0, stroke_outline(&base, &spec));
            }
        }
        if let Some(class) = class {
            let spec = StrokeSpec {
                width: width_px,
                cap: Cap::Butt,
                join: Join::Round,
                dash: None,
            };
            self.push(class, stroke_outline(line, &spec));
            let is_area = style
                .road_widths
                .area_keys
                .iter()
                .any(|k| tags.contains_key(k));
            if line.closed && is_area {
                self.push(class, area_path(std::slice::from_ref(line), &[]));
            }
        }
        (width_px, class)
    }

    /// The `sidewalk` value inference concludes, or `None` to keep the tags.
    fn infer_sidewalk(&mut self, tags: &Tags) -> Option<&'static str> {
        let inf = &self.style.sidewalk_inference;
        let rule = inf.rules.iter().find(|r| r.condition.holds(tags))?;
        let side = |v: Option<&str>| match v {
            None => inf.missing_side_is_sidewalk,
            Some(v) => v != "no",
        };
        let value = match rule.result {
            Inferred::Keep => return None,
            Inferred::None => "none",
            Inferred::Both => "both",
            Inferred::Left => "left",
            Inferred::Right => "right",
            Inferred::DrivingSide => match self.options.driving_side {
                DrivingSide::Right => "right",
                DrivingSide::Left => "left",
            },
            Inferred::FromSides => {
                match (
                    side(tags.get("sidewalk:left")),
                    side(tags.get("sidewalk:right")),
                ) {
                    (true, true) => "both",
                    (true, false) => "left",
                    (false, true) => "right",
                    (false, false) => "none",
                }
            }
        };
        self.stats.sidewalks_inferred += 1;
        Some(value)
    }

    fn connectors(&mut self) {
        let c = &self.style.connectors;
        if !c.enabled {
            return;
        }
        let (min, max, border) = (c.min_ways, c.max_ways, c.border_px);
        let mut nodes: Vec<(i64, Vec<RoadEnd>)> = std::mem::take(&mut self.road_nodes)
            .into_iter()
            .filter(|(_, ends)| ends.len() >= min && (max == 0 || ends.len() <= max))
            .collect();
        // HashMap order is random; shapes are kept in a stable order.
        nodes.sort_unstable_by_key(|(id, _)| *id);
        for (_, ends) in nodes {
            if !ends.iter().any(|e| e.endpoint) {
                continue;
            }
            // MIA tapers between two roads of different widths that meet end
            // to end; a disc of the narrower width covers the same joint
            // without painting past the narrow road's edges.
            let all_ends = ends.iter().all(|e| e.endpoint);
            let width = if all_ends && max == 2 {
                ends.iter()
                    .map(|e| e.width_px)
                    .fold(f32::INFINITY, f32::min)
            } else {
                ends.iter()
                    .filter(|e| e.endpoint)
                    .map(|e| e.width_px)
                    .fold(0.0, f32::max)
            };
            let Some(class) = ends.iter().find_map(|e| e.class) else {
                continue;
            };
            let pos = ends[0].pos;
            self.stats.connectors += 1;
            // The border disc is in the matcher's border colour: road for
            // roads, the track's own class for race and running tracks.
            self.push(class, disc(pos, width / 2.0 + border));
            self.push(class, disc(pos, width / 2.0));
        }
    }
}

/// Python's `int()` on a string: optional sign, digits, optional underscores
/// between digits, surrounding whitespace.
fn parse_python_int(s: &str) -> Option<i64> {
    let t = s.trim();
    let digits = t.strip_prefix(['+', '-']).unwrap_or(t);
    if digits.is_empty()
        || digits.starts_with('_')
        || digits.ends_with('_')
        || digits.contains("__")
    {
        return None;
    }
    if !digits.chars().all(|c| c.is_ascii_digit() || c == '_') {
        return None;
    }
    t.replace('_', "").parse().ok()
}

/// A `width` tag in metres: a plain number (Python `float()` rules, finite
/// and positive only) or, with `units`, a number with `m`, `ft` or `'`/`"`.
fn parse_width(s: &str, units: bool) -> Option<f32> {
    let t = s.trim();
    let plain = t.parse::<f32>().ok().filter(|v| v.is_finite() && *v > 0.0);
    if plain.is_some() || !units {
        return plain;
    }
    let num_end = t
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(t.len());
    let (num, unit) = t.split_at(num_end);
    let v: f32 = num
        .parse()
        .ok()
        .filter(|v: &f32| v.is_finite() && *v > 0.0)?;
    match unit.trim() {
        "m" => Some(v),
        "ft" => Some(v * 0.3048),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn python_int_rules() {
        assert_eq!(parse_python_int(" 2 "), Some(2));
        assert_eq!(parse_python_int("+3"), Some(3));
        assert_eq!(parse_python_int("1_0"), Some(10));
        assert_eq!(parse_python_int("2.5"), None);
        assert_eq!(parse_python_int("2;3"), None);
        assert_eq!(parse_python_int(""), None);
    }

    #[test]
    fn width_with_units_only_when_asked() {
        assert_eq!(parse_width("7.5", false), Some(7.5));
        assert_eq!(parse_width("7 m", false), None);
        assert_eq!(parse_width("7 m", true), Some(7.0));
        assert_eq!(parse_width("10ft", true), Some(3.048));
        assert_eq!(parse_width("nan", true), None);
        assert_eq!(parse_width("-3", true), None);
    }
}
