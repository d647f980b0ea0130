//! The filter pipeline a config names: one of the built-in MIA pipelines
//! or a MIA filter YAML file, loaded into `mapit-mapillary`'s typed
//! filters.

use mapit_mapillary::filters::Pipeline;

use crate::config::Config;
use crate::error::ConfigError;
use crate::mia_yaml::pipeline_from_yaml;
use crate::sections::PipelineSource;

/// MIA's shipped filter pipeline (`mia/fpv/filter_pipelines/mia.yaml`),
/// written out in mapit's own file with MIA's filters and values.
pub const MIA_PIPELINE_YAML: &str = include_str!("../pipelines/mia.yaml");
/// MIA's rural pipeline: the same without the camera-model filter.
pub const MIA_RURAL_PIPELINE_YAML: &str = include_str!("../pipelines/mia_rural.yaml");

impl Config {
    /// Loads the filter pipeline.
    pub fn pipeline(&self) -> Result<Pipeline, ConfigError> {
        let (name, text) = match &self.filter_pipeline {
            PipelineSource::Builtin(n) => (
                n.clone(),
                builtin_pipeline(n)
                    .ok_or_else(|| ConfigError::Pipeline {
                        source_name: n.clone(),
                        message: "unknown built-in pipeline (built in: mia, mia_rural)".into(),
                    })?
                    .to_owned(),
            ),
            PipelineSource::File(p) => (
                p.display().to_string(),
                std::fs::read_to_string(p).map_err(|e| ConfigError::Pipeline {
                    source_name: p.display().to_string(),
                    message: e.to_string(),
                })?,
            ),
        };
        pipeline_from_yaml(&text).map_err(|e| ConfigError::Pipeline {
            source_name: name,
            message: e.to_string(),
        })
    }
}

/// The built-in pipeline YAML called `name`.
pub fn builtin_pipeline(name: &str) -> Option<&'static str> {
    match name {
        "mia" => Some(MIA_PIPELINE_YAML),
        "mia_rural" => Some(MIA_RURAL_PIPELINE_YAML),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_pipelines_are_mias() {
        use mapit_mapillary::filters::FilterFn;
        let mut c = Config::new(vec![]);
        let mia = c.pipeline().unwrap();
        assert_eq!(mia.name, "mia");
        assert_eq!(mia.filters.len(), 7);
        match &mia.filters[2].function {
            FilterFn::ValueInList { list, exclude, .. } => {
                assert_eq!(list.len(), 20);
                assert!(!exclude);
            }
            other => panic!("{other:?}"),
        }
        c.filter_pipeline = PipelineSource::Builtin("mia_rural".into());
        let rural = c.pipeline().unwrap();
        assert_eq!(rural.filters.len(), 6);
        assert!(rural
            .filters
            .iter()
            .all(|f| f.name.as_deref() != Some("camera_model_filter")));
    }

    #[test]
    fn the_shipped_mia_yaml_is_the_pipeline_the_app_judges_with() {
        // The browser app carries no YAML reader and builds MIA's pipeline
        // in code; it must be this file, filter for filter.
        assert_eq!(
            pipeline_from_yaml(MIA_PIPELINE_YAML).unwrap(),
            mapit_mapillary::filters::mia_pipeline()
        );
    }
}
