//! mapit's own config format, TOML (docs/curate.md): a serde schema that
//! refuses unknown keys, converted into the typed [`Config`].

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use mapit_mapillary::keyframes::Metric;
use mapit_mapillary::tiles::Bbox;
use serde::Deserialize;

use crate::config::Config;
use crate::error::ConfigError;
use crate::pipeline::builtin_pipeline;
use crate::place::{Bound, PlaceSpec};
use crate::sections::{OverpassMode, PipelineSource};
use crate::service::Service;

impl Config {
    /// Parses mapit's TOML format.
    pub fn from_toml(text: &str, path: &Path) -> Result<Config, ConfigError> {
        let raw: RawConfig = ::toml::from_str(text).map_err(|e| ConfigError::Toml {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        raw.into_config(path)
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawConfig {
    dataset_dir: Option<PathBuf>,
    filter_pipeline: Option<String>,
    user_agent: Option<String>,
    #[serde(default)]
    places: Vec<RawPlace>,
    services: Option<RawServices>,
    limits: Option<RawLimits>,
    points: Option<RawPoints>,
    metadata: Option<RawMetadata>,
    keyframes: Option<RawKeyframes>,
    images: Option<RawImages>,
    bev: Option<RawBev>,
    split: Option<RawSplit>,
    shards: Option<u32>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPlace {
    name: String,
    state: Option<String>,
    country: Option<String>,
    /// `auto_bbox` (default), `auto_shape`, `custom_bbox`, `custom_size`.
    bound: Option<String>,
    bbox: Option<[f64; 4]>,
    size_km: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawServices {
    nominatim_url: Option<String>,
    mapillary_tiles_url: Option<String>,
    mapillary_graph_url: Option<String>,
    overpass_url: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLimits {
    concurrency: Option<usize>,
    timeout_s: Option<f64>,
    overpass_timeout_s: Option<f64>,
    max_attempts: Option<u32>,
    backoff_base_ms: Option<u64>,
    backoff_max_ms: Option<u64>,
    seed: Option<u64>,
    rates: Option<BTreeMap<String, f64>>,
    windows_s: Option<BTreeMap<String, f64>>,
    max_waits: Option<u32>,
    tiles_per_day: Option<u64>,
    state_dir: Option<PathBuf>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPoints {
    drop_panoramas: Option<bool>,
    push_down_filters: Option<bool>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMetadata {
    max_cell_area_deg2: Option<f64>,
    search_limit: Option<u32>,
    max_depth: Option<u32>,
    presplit_points: Option<usize>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawKeyframes {
    min_dist_m: Option<f64>,
    metric: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawImages {
    max_size: Option<u32>,
    quality: Option<u8>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBev {
    style: Option<String>,
    overpass_mode: Option<String>,
    margin_m: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSplit {
    fractions: Option<[f64; 3]>,
    block_m: Option<f64>,
    buffer_m: Option<f64>,
    seed: Option<u64>,
}

impl RawConfig {
    fn into_config(self, path: &Path) -> Result<Config, ConfigError> {
        let bad = |key: String, message: String| ConfigError::Value {
            path: path.to_path_buf(),
            key,
            message,
        };
        let mut places = Vec::new();
        for (i, p) in self.places.into_iter().enumerate() {
            let bound = match p.bound.as_deref().unwrap_or(if p.bbox.is_some() {
                "custom_bbox"
            } else if p.size_km.is_some() {
                "custom_size"
            } else {
                "auto_bbox"
            }) {
                "auto_bbox" => Bound::AutoBbox,
                "auto_shape" => Bound::AutoShape,
                "custom_bbox" => {
                    let [w, s, e, n] = p.bbox.ok_or_else(|| {
                        bad(
                            format!("places[{i}].bbox"),
                            "is needed for custom_bbox ([W, S, E, N])".into(),
                        )
                    })?;
                    Bound::CustomBbox(
                        Bbox::new(w, s, e, n)
                            .map_err(|e| bad(format!("places[{i}].bbox"), e.to_string()))?,
                    )
                }
                "custom_size" => Bound::CustomSize {
                    side_km: p.size_km.ok_or_else(|| {
                        bad(
                            format!("places[{i}].size_km"),
                            "is needed for custom_size".into(),
                        )
                    })?,
                },
                other => {
                    return Err(bad(
                        format!("places[{i}].bound"),
                        format!(
                            "{other:?} is not auto_bbox, auto_shape, custom_bbox or custom_size"
                        ),
                    ))
                }
            };
            places.push(PlaceSpec {
                name: p.name,
                state: p.state.filter(|s| !s.is_empty()),
                country: p.country.filter(|s| !s.is_empty()),
                bound,
            });
        }
        let mut c = Config::new(places);
        c.path = path.to_path_buf();
        c.dataset_dir = self.dataset_dir;
        c.user_agent = self.user_agent;
        if let Some(p) = self.filter_pipeline {
            c.filter_pipeline = if builtin_pipeline(&p).is_some() {
                PipelineSource::Builtin(p)
            } else {
                let pp = PathBuf::from(&p);
                // Relative to the config file, so a config travels with its pipeline.
                PipelineSource::File(if pp.is_relative() {
                    path.parent().unwrap_or_else(|| Path::new(".")).join(pp)
                } else {
                    pp
                })
            };
        }
        if let Some(s) = self.services {
            let d = &mut c.services;
            for (slot, v) in [
                (&mut d.nominatim, s.nominatim_url),
                (&mut d.tiles, s.mapillary_tiles_url),
                (&mut d.graph, s.mapillary_graph_url),
                (&mut d.overpass, s.overpass_url),
            ] {
                if let Some(v) = v {
                    *slot = v;
                }
            }
        }
        if let Some(l) = self.limits {
            let d = &mut c.limits;
            d.concurrency = l.concurrency.unwrap_or(d.concurrency);
            d.timeout_s = l.timeout_s.unwrap_or(d.timeout_s);
            d.overpass_timeout_s = l.overpass_timeout_s.unwrap_or(d.overpass_timeout_s);
            d.max_attempts = l.max_attempts.unwrap_or(d.max_attempts);
            d.backoff_base_ms = l.backoff_base_ms.unwrap_or(d.backoff_base_ms);
            d.backoff_max_ms = l.backoff_max_ms.unwrap_or(d.backoff_max_ms);
            d.seed = l.seed.unwrap_or(d.seed);
            d.max_waits = l.max_waits.unwrap_or(d.max_waits);
            d.tiles_per_day = l.tiles_per_day.unwrap_or(d.tiles_per_day);
            d.state_dir = l.state_dir.or(d.state_dir.take());
            let service = |table: &str, k: &str| {
                Service::ALL
                    .into_iter()
                    .find(|s| s.name() == k)
                    .ok_or_else(|| {
                        bad(
                            format!("limits.{table}.{k}"),
                            "is not nominatim, tiles, graph, cdn or overpass".into(),
                        )
                    })
            };
            for (k, v) in l.rates.unwrap_or_default() {
                d.rates.insert(service("rates", &k)?, v);
            }
            for (k, v) in l.windows_s.unwrap_or_default() {
                d.windows_s.insert(service("windows_s", &k)?, v);
            }
        }
        if let Some(p) = self.points {
            c.points.drop_panoramas = p.drop_panoramas.unwrap_or(c.points.drop_panoramas);
            c.points.push_down_filters = p.push_down_filters.unwrap_or(c.points.push_down_filters);
        }
        if let Some(m) = self.metadata {
            let d = &mut c.metadata;
            d.max_cell_area_deg2 = m.max_cell_area_deg2.unwrap_or(d.max_cell_area_deg2);
            d.search_limit = m.search_limit.unwrap_or(d.search_limit);
            d.max_depth = m.max_depth.unwrap_or(d.max_depth);
            d.presplit_points = m.presplit_points.unwrap_or(d.presplit_points);
        }
        if let Some(k) = self.keyframes {
            c.keyframes.min_dist_m = k.min_dist_m.unwrap_or(c.keyframes.min_dist_m);
            if let Some(m) = k.metric {
                c.keyframes.metric = match m.as_str() {
                    "horizontal" => Metric::Horizontal,
                    "3d" => Metric::Euclidean3d,
                    other => {
                        return Err(bad(
                            "keyframes.metric".into(),
                            format!("{other:?} is not horizontal or 3d"),
                        ))
                    }
                };
            }
        }
        if let Some(i) = self.images {
            c.images.max_size = i.max_size.unwrap_or(c.images.max_size);
            c.images.quality = i.quality.unwrap_or(c.images.quality);
        }
        if let Some(b) = self.bev {
            c.bev.style = b.style.unwrap_or(c.bev.style);
            c.bev.margin_m = b.margin_m.unwrap_or(c.bev.margin_m);
            if let Some(m) = b.overpass_mode {
                c.bev.overpass_mode = match m.as_str() {
                    "interpreter" => OverpassMode::Interpreter,
                    "map" => OverpassMode::Map,
                    other => {
                        return Err(bad(
                            "bev.overpass_mode".into(),
                            format!("{other:?} is not interpreter or map"),
                        ))
                    }
                };
            }
        }
        c.shards = self.shards;
        if let Some(s) = self.split {
            let d = &mut c.split;
            d.fractions = s.fractions.unwrap_or(d.fractions);
            d.block_m = s.block_m.unwrap_or(d.block_m);
            d.buffer_m = s.buffer_m.unwrap_or(d.buffer_m);
            d.seed = s.seed.unwrap_or(d.seed);
        }
        c.validate()?;
        Ok(c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn toml_with_every_section() {
        let text = r#"
filter_pipeline = "mia_rural"
[[places]]
name = "Grand Junction"
state = "Colorado"
[[places]]
name = "Frick Park"
bbox = [-79.9102, 40.4277, -79.9011, 40.4343]
[[places]]
name = "Greensburg"
size_km = 5
[limits]
concurrency = 2
rates = { graph = 5.0 }
[keyframes]
metric = "3d"
[bev]
style = "mia-2024"
overpass_mode = "map"
"#;
        let c = Config::from_toml(text, Path::new("x.toml")).unwrap();
        assert_eq!(c.places.len(), 3);
        assert_eq!(c.places[0].bound, Bound::AutoBbox);
        assert!(matches!(c.places[1].bound, Bound::CustomBbox(b) if b.west == -79.9102));
        assert_eq!(c.places[2].bound, Bound::CustomSize { side_km: 5.0 });
        assert_eq!(c.limits.concurrency, 2);
        assert_eq!(c.limits.rates[&Service::Graph], 5.0);
        assert_eq!(c.limits.rates[&Service::Nominatim], 1.0);
        assert_eq!(c.keyframes.metric, Metric::Euclidean3d);
        assert_eq!(c.bev.overpass_mode, OverpassMode::Map);
        assert_eq!(c.pipeline().unwrap().filters.len(), 6);
        assert_eq!(c.places[0].dir_name(), "grand_junction");
    }

    #[test]
    fn toml_errors_name_the_key() {
        let e = Config::from_toml(
            "[[places]]\nname = \"a\"\nbound = \"custom_bbox\"\n",
            Path::new("c.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("c.toml") && e.contains("places[0].bbox"), "{e}");
        let e = Config::from_toml(
            "[[places]]\nname = \"a\"\ncolour = 1\n",
            Path::new("c.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("colour"), "{e}");
        let e = Config::from_toml(
            "[[places]]\nname=\"A b\"\n[[places]]\nname=\"a B\"\n",
            Path::new("c.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("same folder"), "{e}");
        assert!(Config::from_toml("", Path::new("c.toml")).is_err());
    }

    #[test]
    fn a_split_share_of_zero_is_refused_up_front() {
        let text = "[[places]]\nname = \"a\"\n[split]\nfractions = [0.9, 0.1, 0.0]\n";
        let e = Config::from_toml(text, Path::new("c.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("split.fractions") && e.contains("positive"),
            "{e}"
        );
        let ok = "[[places]]\nname = \"a\"\n[split]\nfractions = [0.8, 0.1, 0.1]\n";
        assert!(Config::from_toml(ok, Path::new("c.toml")).is_ok());
    }
}
