//! Styles: the tag → class rules, as data.
//!
//! Everything that decides *what* a piece of OSM becomes in a mask lives in a
//! TOML style file that a user can read and edit: exclusions, building rules,
//! road widths and border strokes, sidewalk inference, plain way and area
//! rules, connectors. The renderer only knows *how* to draw strokes and
//! fills. Two styles ship, embedded in the binary:
//!
//! - `mia-2024` reproduces MIA's published masks, quirks included;
//! - `mapit` (the default) keeps MIA's semantics and fixes its bugs; the
//!   deviations are listed at the top of `styles/mapit.toml` and in
//!   `docs/styles.md`.
//!
//! Widths are in mask pixels (0.5 m each) except road widths, which are in
//! metres as OSM's `width` tag is.

use std::collections::BTreeMap;

use mapit_core::BevClass;
use serde::de::{self, Deserializer};
use serde::Deserialize;
use thiserror::Error;

use crate::tags::TagView;

/// The `mia-2024` style file.
pub const MIA_2024_TOML: &str = include_str!("../styles/mia-2024.toml");
/// The `mapit` style file (the default).
pub const MAPIT_TOML: &str = include_str!("../styles/mapit.toml");

/// Why a style could not be loaded.
#[derive(Debug, Error)]
pub enum StyleError {
    /// The TOML is malformed or does not follow the schema; the message
    /// names the line and the field.
    #[error("style: {0}")]
    Parse(String),
    /// A value is out of range.
    #[error("style: {0}")]
    Invalid(String),
    /// No built-in style has this name.
    #[error("unknown style {0:?} (built in: mapit, mia-2024)")]
    Unknown(String),
    /// A style file could not be read, or is not a valid style.
    #[error("style file {path}: {message}")]
    File {
        /// The file as the user named it.
        path: String,
        /// What is wrong (the OS error, or the parser's message naming the
        /// line and field).
        message: String,
    },
}

/// Which side of the road traffic keeps to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DrivingSide {
    /// Traffic keeps right (most of the world).
    Right,
    /// Traffic keeps left (UK, Japan, Australia…).
    Left,
}

/// Where the camera sits in the 224×224 mask.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CameraPlacement {
    /// Exactly at the centre of pixel (112, 112), i.e. continuous image
    /// coordinates (112.5, 112.5): the origin of Mapper's BEV grid.
    Exact,
    /// Where MIA's UTM box, Web-Mercator canvas and two centre crops put it
    /// (within half a pixel of the centre, varying with the city).
    MiaCrop,
}

/// What to do with area rings that do not close (members missing from the
/// download, or open ways with a fill rule).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum OpenRings {
    /// Close them with a straight chord, as SVG does (MIA).
    Chord,
    /// Leave them out of fills.
    Drop,
}

/// Stroke end caps.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Cap {
    /// Flat, ending at the vertex (SVG's default).
    #[default]
    Butt,
    /// A half disc.
    Round,
    /// A half square.
    Square,
}

/// Stroke joins.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Join {
    /// Sharp corners up to the miter limit (SVG's default).
    #[default]
    Miter,
    /// Rounded corners.
    Round,
    /// Cut corners.
    Bevel,
}

/// A value pattern of a tag condition.
#[derive(Clone, Debug, PartialEq)]
pub enum ValuePattern {
    /// The key is present, whatever its value (`"*"`).
    Present,
    /// The value equals this string.
    Exact(String),
    /// The value is one of these strings.
    OneOf(Vec<String>),
}

impl<'de> Deserialize<'de> for ValuePattern {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Raw {
            One(String),
            Many(Vec<String>),
        }
        Ok(match Raw::deserialize(d)? {
            Raw::One(s) if s == "*" => ValuePattern::Present,
            Raw::One(s) => ValuePattern::Exact(s),
            Raw::Many(v) if v.is_empty() => {
                return Err(de::Error::custom("an empty list of values matches nothing"))
            }
            Raw::Many(v) => ValuePattern::OneOf(v),
        })
    }
}

/// A conjunction of tag conditions: every key must match its pattern.
/// The empty table matches everything.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(transparent)]
pub struct TagMatch(pub BTreeMap<String, ValuePattern>);

impl TagMatch {
    /// Whether `tags` satisfy every condition.
    pub fn matches(&self, tags: &impl TagView) -> bool {
        self.0.iter().all(|(k, p)| match (tags.get(k), p) {
            (None, _) => false,
            (Some(_), ValuePattern::Present) => true,
            (Some(v), ValuePattern::Exact(e)) => v == e,
            (Some(v), ValuePattern::OneOf(list)) => list.iter().any(|e| e == v),
        })
    }
}

/// A condition with exceptions: `when` matches and no `except` entry does.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Condition {
    /// Tags that must all match.
    #[serde(default)]
    pub when: TagMatch,
    /// At least one of these must match, if any are given.
    #[serde(default)]
    pub any: Vec<TagMatch>,
    /// If any of these matches, the rule does not apply.
    #[serde(default)]
    pub except: Vec<TagMatch>,
}

impl Condition {
    /// Whether the condition holds for `tags`.
    pub fn holds(&self, tags: &impl TagView) -> bool {
        self.when.matches(tags)
            && (self.any.is_empty() || self.any.iter().any(|m| m.matches(tags)))
            && !self.except.iter().any(|m| m.matches(tags))
    }
}

/// Elements removed before anything else.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Exclude {
    /// An element matching any of these is not drawn at all.
    #[serde(default)]
    pub any: Vec<TagMatch>,
    /// Drop elements with any negative value in `level` (`-1`, `0;-1`).
    #[serde(default)]
    pub negative_level: bool,
}

/// How areas are read.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Areas {
    /// Rings that do not close.
    pub open_rings: OpenRings,
    /// Relation `type`s assembled into areas.
    pub relation_types: Vec<String>,
}

/// Buildings: drawn from the presence of a key, whatever the other rules say.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Buildings {
    /// Elements with this key are buildings.
    pub key: String,
    /// Except these.
    #[serde(default)]
    pub except: Vec<TagMatch>,
    /// Width of the outline drawn around the fill, px.
    pub outline_px: f32,
}

/// One stroke drawn along a road way, under the carriageway.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BorderStroke {
    /// Class painted.
    pub class: ClassName,
    /// Added to the carriageway's width in px (so `2` is a 1 px rim a side).
    pub add_px: f32,
    /// Offset of the stroke's centre line from the way, px; positive is to
    /// the right of the way's direction.
    #[serde(default)]
    pub offset_px: f32,
}

/// A road border rule: the first whose condition holds decides the strokes
/// under the carriageway. Conditions see the road's tags with `sidewalk`
/// replaced by the inferred value when inference is on.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BorderRule {
    /// When it applies.
    #[serde(flatten)]
    pub condition: Condition,
    /// What to draw; empty draws nothing.
    pub strokes: Vec<BorderStroke>,
}

/// A road rule: the first whose condition holds makes a way a road, and no
/// way rule applies to it any more.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoadRule {
    /// When it applies.
    #[serde(flatten)]
    pub condition: Condition,
    /// Carriageway width in metres when no tag says otherwise.
    pub width_m: f32,
    /// Class of the carriageway; absent paints no carriageway (MIA draws some
    /// road-matched ways in white).
    #[serde(default)]
    pub class: Option<ClassName>,
    /// Whether sidewalk tags and sidewalk inference apply to this road.
    #[serde(default = "yes")]
    pub sidewalks: bool,
}

fn yes() -> bool {
    true
}

/// How road widths are read from tags.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoadWidths {
    /// Metres per lane when `lanes` is an integer.
    pub lane_width_m: f32,
    /// Whether `lanes × lane_width_m` replaces the default width.
    pub lanes_override: bool,
    /// Whether a numeric `width` tag replaces the width.
    pub width_tag: bool,
    /// Whether `width` values with a unit (`7 m`, `7m`) are understood.
    pub width_units: bool,
    /// Pixels per metre for road widths (2 at 0.5 m/px).
    pub px_per_m: f32,
    /// Keys that make a closed road-matched way an area, filled as well.
    #[serde(default)]
    pub area_keys: Vec<String>,
}

/// Discs drawn at nodes shared by road ways, so butt caps meet cleanly.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Connectors {
    /// Whether to draw them.
    pub enabled: bool,
    /// Fewest road ways that must share a node.
    pub min_ways: usize,
    /// Most road ways sharing a node (0: no limit). MIA draws connectors only
    /// where exactly two meet.
    pub max_ways: usize,
    /// Added to the carriageway radius of the border disc, px.
    pub border_px: f32,
}

/// What a sidewalk inference rule concludes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Inferred {
    /// Keep the tags as they are.
    Keep,
    /// No sidewalk.
    None,
    /// Sidewalks on both sides.
    Both,
    /// Sidewalk on the left.
    Left,
    /// Sidewalk on the right.
    Right,
    /// On the side traffic keeps to.
    DrivingSide,
    /// From `sidewalk:left` / `sidewalk:right`.
    FromSides,
}

/// A sidewalk inference rule; the first whose condition holds decides.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InferenceRule {
    /// When it applies.
    #[serde(flatten)]
    pub condition: Condition,
    /// The conclusion.
    pub result: Inferred,
}

/// Sidewalk inference settings.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SidewalkInference {
    /// With [`Inferred::FromSides`], whether a missing `sidewalk:left` or
    /// `sidewalk:right` counts as a sidewalk (MIA: yes).
    pub missing_side_is_sidewalk: bool,
    /// The rules, in order.
    pub rules: Vec<InferenceRule>,
}

/// A plain way or area rule. Every rule that matches draws.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WayRule {
    /// When it applies.
    #[serde(flatten)]
    pub condition: Condition,
    /// Class painted.
    pub class: ClassName,
    /// Fill the geometry.
    #[serde(default)]
    pub fill: bool,
    /// Stroke it with this width, px.
    #[serde(default)]
    pub stroke_px: Option<f32>,
    /// Stroke caps.
    #[serde(default)]
    pub cap: Cap,
    /// Stroke joins.
    #[serde(default)]
    pub join: Join,
    /// Dash pattern, px (on, off, …).
    #[serde(default)]
    pub dash: Option<Vec<f32>>,
}

/// A class name as written in a style file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ClassName(pub BevClass);

impl<'de> Deserialize<'de> for ClassName {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        BevClass::from_name(&s).map(ClassName).ok_or_else(|| {
            de::Error::custom(format!(
                "unknown class {s:?} (classes: road, crossing, sidewalk, park, building, water, terrain, parking, train)"
            ))
        })
    }
}

/// Rendering options a user may change per run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Options {
    /// Side traffic keeps to, for one-way roads' inferred sidewalks.
    pub driving_side: DrivingSide,
    /// Whether to infer sidewalks on roads whose tags do not say.
    pub infer_sidewalks: bool,
}

/// A complete style.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Style {
    /// Short name (`mapit`, `mia-2024`).
    pub name: String,
    /// One line saying what the style is for.
    pub description: String,
    /// Default options.
    pub options: Options,
    /// Camera placement in the mask.
    pub camera: CameraPlacement,
    /// Seed of the visibility mask's random source.
    pub visibility_seed: u64,
    /// Elements removed first.
    pub exclude: Exclude,
    /// How areas are read.
    pub areas: Areas,
    /// Buildings.
    pub buildings: Buildings,
    /// Road width settings.
    pub road_widths: RoadWidths,
    /// Road rules, first match wins.
    pub roads: Vec<RoadRule>,
    /// Border rules, first match wins.
    pub road_borders: Vec<BorderRule>,
    /// Connector discs.
    pub connectors: Connectors,
    /// Sidewalk inference.
    pub sidewalk_inference: SidewalkInference,
    /// Way and area rules, all matches draw.
    pub ways: Vec<WayRule>,
    /// Erase a class where another is set: `[["sidewalk", "road"]]` clears
    /// sidewalk pixels that are road.
    #[serde(default)]
    pub subtract: Vec<[ClassName; 2]>,
}

impl Style {
    /// Parses a style file.
    pub fn from_toml(text: &str) -> Result<Style, StyleError> {
        let style: Style = toml::from_str(text).map_err(|e| StyleError::Parse(e.to_string()))?;
        style.validate()?;
        Ok(style)
    }

    /// The style a user names (`--style`, `[bev] style`): a built-in name,
    /// or else a style file, read by `read_file` (this crate does no I/O;
    /// the CLI and the engine pass `std::fs::read_to_string`). A name that
    /// is no file, has no `.toml` ending and no folder in it is taken for a
    /// misspelt built-in.
    pub fn load(
        spec: &str,
        read_file: impl FnOnce(&str) -> std::io::Result<String>,
    ) -> Result<Style, StyleError> {
        if matches!(spec, "mapit" | "mia-2024" | "mia") {
            return Style::builtin(spec);
        }
        let file = |message: String| StyleError::File {
            path: spec.to_owned(),
            message,
        };
        match read_file(spec) {
            Ok(text) => Style::from_toml(&text).map_err(|e| match e {
                StyleError::Parse(m) | StyleError::Invalid(m) => file(m),
                other => file(other.to_string()),
            }),
            Err(e)
                if e.kind() == std::io::ErrorKind::NotFound
                    && !spec.ends_with(".toml")
                    && !spec.contains(['/', '\\']) =>
            {
                Err(StyleError::Unknown(spec.to_owned()))
            }
            Err(e) => Err(file(e.to_string())),
        }
    }

    /// A built-in style by name: `mapit` or `mia-2024`.
    pub fn builtin(name: &str) -> Result<Style, StyleError> {
        match name {
            "mapit" => Style::from_toml(MAPIT_TOML),
            "mia-2024" | "mia" => Style::from_toml(MIA_2024_TOML),
            other => Err(StyleError::Unknown(other.to_string())),
        }
    }

    fn validate(&self) -> Result<(), StyleError> {
        let bad = |what: String| Err(StyleError::Invalid(what));
        for r in &self.roads {
            if !(r.width_m.is_finite() && r.width_m > 0.0) {
                return bad(format!("road width {} must be positive", r.width_m));
            }
        }
        for w in &self.ways {
            if !w.fill && w.stroke_px.is_none() {
                return bad(format!(
                    "way rule for {:?} neither fills nor strokes",
                    w.condition.when.0.keys().collect::<Vec<_>>()
                ));
            }
            if let Some(px) = w.stroke_px {
                if !(px.is_finite() && px > 0.0) {
                    return bad(format!("stroke width {px} must be positive"));
                }
            }
            if let Some(d) = &w.dash {
                if d.len() < 2
                    || d.len() % 2 != 0
                    || d.iter().any(|v| !(v.is_finite() && *v >= 0.0))
                {
                    return bad(format!(
                        "dash {d:?} needs an even number of non-negative lengths"
                    ));
                }
            }
        }
        if self.road_widths.px_per_m <= 0.0 || self.road_widths.lane_width_m <= 0.0 {
            return bad("road_widths must be positive".into());
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tags::tags;

    #[test]
    fn a_named_style_is_built_in_or_a_file() {
        let no_file = |_: &str| -> std::io::Result<String> {
            Err(std::io::Error::from(std::io::ErrorKind::NotFound))
        };
        assert_eq!(Style::load("mia-2024", no_file).unwrap().name, "mia-2024");
        assert!(matches!(
            Style::load("mia2024", no_file),
            Err(StyleError::Unknown(_))
        ));
        let e = Style::load("styles/mine.toml", no_file)
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("style file styles/mine.toml: "), "{e}");
        let mine = MAPIT_TOML.replace("name = \"mapit\"", "name = \"mine\"");
        let read = |p: &str| {
            assert_eq!(p, "mine");
            Ok(mine.clone())
        };
        assert_eq!(Style::load("mine", read).unwrap().name, "mine");
        let e = Style::load("bad.toml", |_| Ok("name = 1".to_string()))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("style file bad.toml: "), "{e}");
    }

    #[test]
    fn both_builtin_styles_load() {
        let mia = Style::builtin("mia-2024").unwrap();
        let mapit = Style::builtin("mapit").unwrap();
        assert_eq!(mia.camera, CameraPlacement::MiaCrop);
        assert_eq!(mapit.camera, CameraPlacement::Exact);
        assert!(!mia.options.infer_sidewalks);
        assert!(matches!(
            Style::builtin("nope"),
            Err(StyleError::Unknown(_))
        ));
    }

    #[test]
    fn conditions_follow_the_documented_patterns() {
        let c: Condition = toml::from_str(
            r#"when = { highway = ["footway", "path"], surface = "*" }
               except = [{ area = "yes" }]"#,
        )
        .unwrap();
        assert!(c.holds(&tags(&[("highway", "path"), ("surface", "gravel")])));
        assert!(!c.holds(&tags(&[("highway", "path")])));
        assert!(!c.holds(&tags(&[("highway", "road"), ("surface", "x")])));
        assert!(!c.holds(&tags(&[
            ("highway", "path"),
            ("surface", "x"),
            ("area", "yes")
        ])));
    }

    #[test]
    fn style_errors_name_the_problem() {
        let broken = MAPIT_TOML.replace("class = \"road\"", "class = \"roads\"");
        let e = Style::from_toml(&broken).unwrap_err().to_string();
        assert!(e.contains("unknown class \"roads\""), "{e}");
        assert!(e.contains("line"), "{e}");
    }
}
