//! MIA's YAML: its curate configs (`mia/conf/*.yaml`, which MIA reads with
//! OmegaConf) and its filter pipelines (`mia/fpv/filter_pipelines/*.yaml`),
//! both parsed by [`crate::yaml`] and turned into the typed [`Config`] and
//! `mapit-mapillary`'s [`Pipeline`]. Every error names the line, column and
//! dotted key of the value at fault.

use std::path::{Path, PathBuf};

use mapit_mapillary::filters::{Arg, Filter, Pipeline};
use mapit_mapillary::tiles::Bbox;

use crate::config::Config;
use crate::error::ConfigError;
use crate::place::{Bound, PlaceSpec};
use crate::sections::PipelineSource;
use crate::stage::Stage;
use crate::yaml::{self, join, Node, Value, YamlError};

impl Config {
    /// Parses a MIA config (`mia/conf/*.yaml`).
    pub fn from_mia_yaml(text: &str, path: &Path) -> Result<Config, ConfigError> {
        let wrap = |error| ConfigError::Yaml {
            path: path.to_path_buf(),
            error,
        };
        let doc = yaml::parse(text).map_err(wrap)?;
        let config = read_config(&doc, path).map_err(wrap)?;
        config.validate()?;
        Ok(config)
    }
}

/// `is a string (expected a mapping)` at the node.
fn wrong(n: &Node, key: &str, expected: &str) -> YamlError {
    YamlError::at(
        n.pos,
        key,
        format!("is {} (expected {expected})", n.value.type_name()),
    )
}

/// A string; a number is taken as written (a city called `1984`).
fn text(n: &Node, key: &str) -> Result<String, YamlError> {
    match &n.value {
        Value::Str(s) => Ok(s.clone()),
        Value::Int(i) => Ok(i.to_string()),
        Value::Float(f) => Ok(f.to_string()),
        _ => Err(wrong(n, key, "a string")),
    }
}

fn entries<'a>(n: &'a Node, key: &str) -> Result<&'a [yaml::Entry], YamlError> {
    match &n.value {
        Value::Map(m) => Ok(m),
        _ => Err(wrong(n, key, "a mapping")),
    }
}

fn read_config(doc: &Node, path: &Path) -> Result<Config, YamlError> {
    entries(doc, "")?;
    let mut config = Config::new(Vec::new());
    config.path = path.to_path_buf();
    if let Some(d) = doc.get("dataset_dir") {
        config.dataset_dir = Some(PathBuf::from(text(d, "dataset_dir")?));
    }
    if let Some(fpv) = doc.get("fpv_options") {
        entries(fpv, "fpv_options")?;
        if let Some(p) = fpv.get("filter_pipeline_cfg") {
            let s = text(p, "fpv_options.filter_pipeline_cfg")?;
            config.filter_pipeline = resolve_mia_pipeline(&s, path);
        }
        if let Some(stages) = fpv.get("stages") {
            for e in entries(stages, "fpv_options.stages")? {
                let key = join("fpv_options.stages", &e.key);
                let on = match e.value.value {
                    Value::Bool(b) => b,
                    _ => return Err(wrong(&e.value, &key, "True or False")),
                };
                let stage = match e.key.as_str() {
                    "get_image_points_from_tiles" => Stage::Points,
                    "get_metadata" => Stage::Metadata,
                    "run_filter" => Stage::Filter,
                    "download_images" => Stage::Images,
                    "to_process_sequence" => Stage::Keyframes,
                    _ => {
                        return Err(YamlError::at(
                            e.key_pos,
                            &key,
                            "is not one of MIA's five stages",
                        ))
                    }
                };
                if !on {
                    config.disabled_stages.push(stage);
                }
            }
        }
    }
    let cities = match doc.get("cities") {
        Some(Node {
            value: Value::Seq(c),
            ..
        }) => c,
        Some(other) => return Err(wrong(other, "cities", "a list")),
        None => return Err(YamlError::at(doc.pos, "cities", "is missing")),
    };
    for (i, c) in cities.iter().enumerate() {
        let city = format!("cities[{i}]");
        entries(c, &city)?;
        let key = |k: &str| join(&city, k);
        let missing = |k: &str| YamlError::at(c.pos, &key(k), "is missing");
        let get = |k: &str| -> Result<Option<String>, YamlError> {
            match c.get(k) {
                None
                | Some(Node {
                    value: Value::Null, ..
                }) => Ok(None),
                Some(v) => text(v, &key(k)).map(Some),
            }
        };
        let name = get("name")?.ok_or_else(|| missing("name"))?;
        let bound = match get("bound_type")?.as_deref() {
            Some("auto_bbox") => Bound::AutoBbox,
            Some("auto_shape") => Bound::AutoShape,
            Some("custom_bbox") => {
                let node = c.get("custom_bbox").ok_or_else(|| missing("custom_bbox"))?;
                let s = text(node, &key("custom_bbox"))?;
                Bound::CustomBbox(
                    Bbox::parse(&s)
                        .map_err(|e| YamlError::at(node.pos, &key("custom_bbox"), e.to_string()))?,
                )
            }
            Some("custom_size") => {
                let v = c.get("custom_size").ok_or_else(|| missing("custom_size"))?;
                let side_km = match v.value {
                    Value::Int(i) => i as f64,
                    Value::Float(f) => f,
                    _ => return Err(wrong(v, &key("custom_size"), "km")),
                };
                Bound::CustomSize { side_km }
            }
            Some(other) => {
                let at = c.get("bound_type").map_or(c.pos, |n| n.pos);
                return Err(YamlError::at(
                    at,
                    &key("bound_type"),
                    format!("{other:?} is not auto_shape, auto_bbox, custom_size or custom_bbox"),
                ));
            }
            // MIA asserts `sequence_ids` and raises NotImplementedError.
            None => {
                return Err(YamlError::at(
                    c.pos,
                    &key("bound_type"),
                    "is missing (sequence-id input is not supported, as in MIA)",
                ))
            }
        };
        config.places.push(PlaceSpec {
            name,
            state: get("state")?.filter(|s| !s.is_empty()),
            country: get("country")?.filter(|s| !s.is_empty()),
            bound,
        });
    }
    Ok(config)
}

/// MIA resolves `filter_pipeline_cfg` against the working directory of a
/// checkout. Try that, then the config's folder and the checkout root above
/// `mia/conf/`; a MIA pipeline that is not on disk falls back to the
/// built-in copy of the same name.
fn resolve_mia_pipeline(s: &str, config_path: &Path) -> PipelineSource {
    let given = PathBuf::from(s);
    let dir = config_path.parent().unwrap_or_else(|| Path::new("."));
    let candidates = [
        given.clone(),
        dir.join(&given),
        dir.join("../..").join(&given),
    ];
    if let Some(found) = candidates.iter().find(|p| p.is_file()) {
        return PipelineSource::File(found.clone());
    }
    match given.file_stem().and_then(|n| n.to_str()) {
        Some(n @ ("mia" | "mia_rural")) => PipelineSource::Builtin(n.to_owned()),
        _ => PipelineSource::File(given),
    }
}

/// Reads a MIA filter-pipeline file as MIA's `FilterPipeline.load_from_yaml`
/// does: `filter_pipeline: {name, sequential?, verbose?, filters: [{function:
/// {name?, kwargs…}}]}`; other top-level keys are ignored, as MIA passes only
/// those on.
pub fn pipeline_from_yaml(text: &str) -> Result<Pipeline, YamlError> {
    let doc = yaml::parse(text)?;
    let root = doc.get("filter_pipeline").ok_or_else(|| {
        YamlError::at(
            doc.pos,
            "filter_pipeline",
            "no top-level `filter_pipeline` mapping",
        )
    })?;
    let mut pipeline = Pipeline {
        name: String::new(),
        sequential: true,
        filters: Vec::new(),
    };
    for e in entries(root, "filter_pipeline")? {
        let key = join("filter_pipeline", &e.key);
        match (e.key.as_str(), &e.value.value) {
            ("name", Value::Str(s)) => pipeline.name = s.clone(),
            ("sequential", Value::Bool(b)) => pipeline.sequential = *b,
            ("verbose", Value::Bool(_)) | ("filters", Value::Null) => {}
            ("filters", Value::Seq(items)) => {
                for (i, item) in items.iter().enumerate() {
                    pipeline.filters.push(filter(item, &format!("{key}[{i}]"))?);
                }
            }
            ("name", _) => return Err(wrong(&e.value, &key, "a string")),
            ("sequential" | "verbose", _) => return Err(wrong(&e.value, &key, "True or False")),
            ("filters", _) => return Err(wrong(&e.value, &key, "a list")),
            _ => {}
        }
    }
    Ok(pipeline)
}

/// One `- function_name: {kwargs}` item.
fn filter(item: &Node, key: &str) -> Result<Filter, YamlError> {
    let calls = match &item.value {
        Value::Map(m) => m,
        _ => return Err(wrong(item, key, "`- function_name: {…}`")),
    };
    let [call] = calls.as_slice() else {
        return Err(YamlError::at(
            item.pos,
            key,
            format!("must have exactly one function name, found {}", calls.len()),
        ));
    };
    let fkey = join(key, &call.key);
    let args: &[yaml::Entry] = match &call.value.value {
        Value::Map(a) => a,
        Value::Null => &[],
        _ => return Err(wrong(&call.value, &fkey, "a mapping of arguments")),
    };
    let typed: Vec<(String, Arg)> = args
        .iter()
        .map(|e| (e.key.clone(), arg(&e.value)))
        .collect();
    Filter::from_call(&call.key, &typed).map_err(|e| {
        let at = e
            .key
            .as_deref()
            .and_then(|k| args.iter().find(|a| a.key == k))
            .map_or(call.key_pos, |a| a.key_pos);
        let key = e.key.as_deref().map_or(fkey.clone(), |k| join(&fkey, k));
        YamlError::at(at, &key, e.message)
    })
}

fn arg(n: &Node) -> Arg {
    match &n.value {
        Value::Null => Arg::Null,
        Value::Bool(b) => Arg::Bool(*b),
        Value::Int(i) => Arg::Int(*i),
        Value::Float(f) => Arg::Float(*f),
        Value::Str(s) => Arg::Str(s.clone()),
        Value::Seq(items) => Arg::List(items.iter().map(arg).collect()),
        Value::Map(_) => Arg::Other("a mapping"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// MIA's `mia/conf/example.yaml` layout (block style).
    const MIA_STYLE: &str = include_str!("../tests/mia_conf/example.yaml");

    #[test]
    fn mia_yaml_configs_are_read_as_they_are() {
        let c = Config::from_mia_yaml(MIA_STYLE, Path::new("mia/conf/example.yaml")).unwrap();
        assert_eq!(
            c.dataset_dir.as_deref(),
            Some(Path::new("datasets/new_locations"))
        );
        // No MIA checkout here: the path falls back to the built-in copy.
        assert_eq!(c.filter_pipeline, PipelineSource::Builtin("mia".into()));
        assert_eq!(c.disabled_stages, [Stage::Images]);
        let names: Vec<&str> = c.places.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(
            names,
            ["Mount Oliver", "Greensburg", "Frick Park", "Pittsburgh"]
        );
        assert_eq!(c.places[0].bound, Bound::AutoShape);
        assert_eq!(c.places[0].state.as_deref(), Some("Pennsylvania"));
        assert_eq!(c.places[1].bound, Bound::CustomSize { side_km: 5.0 });
        assert_eq!(c.places[1].country, None);
        assert!(matches!(c.places[2].bound, Bound::CustomBbox(b) if b.north == 40.4343));
        assert_eq!(c.places[3].bound, Bound::AutoBbox);
        let e = Config::from_mia_yaml("cities:\n  - name: \"X\"\n", Path::new("m.yaml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 2, column 5: cities[0].bound_type"), "{e}");
    }

    /// The same meaning in flow style with an anchor (the file says how).
    const MIA_STYLE_FLOW: &str = include_str!("../tests/mia_conf/example_flow.yaml");

    #[test]
    fn flow_mappings_and_anchors_give_the_block_forms_config() {
        let path = Path::new("mia/conf/example.yaml");
        let block = Config::from_mia_yaml(MIA_STYLE, path).unwrap();
        let flow = Config::from_mia_yaml(MIA_STYLE_FLOW, path).unwrap();
        assert_eq!(flow, block);
    }

    #[test]
    fn mia_config_errors_name_line_column_and_key() {
        for (text, want) in [
            (
                "fpv_options:\n  stages: {get_metadata: maybe}\ncities: []\n",
                "m.yaml: line 2, column 26: fpv_options.stages.get_metadata: is a string (expected True or False)",
            ),
            (
                "cities:\n  - name: X\n    bound_type: custom_size\n    custom_size: five\n",
                "m.yaml: line 4, column 18: cities[0].custom_size: is a string (expected km)",
            ),
            (
                "cities:\n  - {name: X, bound_type: auto_box}\n",
                "m.yaml: line 2, column 27: cities[0].bound_type: \"auto_box\" is not auto_shape, auto_bbox, custom_size or custom_bbox",
            ),
            (
                "cities:\n  - {name: X, bound_type: auto_bbox]\n",
                "m.yaml: line 2, column ",
            ),
        ] {
            let e = Config::from_mia_yaml(text, Path::new("m.yaml")).unwrap_err();
            let shown = e.to_string();
            assert!(shown.starts_with(want), "{text:?}:\n{shown}\nwanted {want}");
            // Said once: the message is not also chained as a cause.
            assert!(std::error::Error::source(&e).is_none(), "{shown}");
        }
    }

    #[test]
    fn pipeline_errors_name_line_column_and_key() {
        let text = "filter_pipeline:\n  name: x\n  filters:\n    - angle_discrip_filter: {thresh: 20, less: 1}\n";
        let e = pipeline_from_yaml(text).unwrap_err().to_string();
        assert_eq!(
            e,
            "line 4, column 42: filter_pipeline.filters[0].angle_discrip_filter.less: unexpected argument `less`"
        );
        let text = "filter_pipeline:\n  filters:\n    - date_filter:\n";
        let e = pipeline_from_yaml(text).unwrap_err().to_string();
        assert!(
            e.starts_with("line 3, column 7: filter_pipeline.filters[0].date_filter: needs"),
            "{e}"
        );
    }
}
