//! Stage 4: MIA's filter pipeline over the metadata, with its yield table.
//!
//! The pipeline is MIA's YAML as it is (built-in `mia`/`mia_rural`, or a
//! file). One stage is appended (`mapit_mapillary::pair::curate_pipeline`,
//! which the browser app uses too): `processing_fields_filter`, which drops
//! the images that stages 5–6 cannot use (no SfM rotation, altitude,
//! position or camera parameters) — in MIA one such image made its whole
//! sequence fail. It shows as its own line in the table.
//!
//! Outputs: `image_metadata_filtered.parquet` (even when empty, as MIA),
//! `cache/filtered.json` (for the next stages), and the yield table
//! printed and saved as `filter_report.txt` and `filter_report.json`.

use mapit_config::stage::Stage;
use mapit_dataset::{tables, TableFile};
use mapit_mapillary::graph::ImageEntity;
use serde_json::json;

use super::metadata::load_entities;
use crate::config::PlaceSpec;
use crate::ctx::Ctx;
use crate::error::EngineError;
use crate::state::{read_json, to_json, PlaceDir};

/// Runs stage 4; returns its summary line.
pub(crate) fn run(ctx: &Ctx<'_>, dir: &PlaceDir, spec: &PlaceSpec) -> Result<String, EngineError> {
    let entities = load_entities(dir, spec)?;
    ctx.progress
        .begin(&spec.name, Stage::Filter, entities.len() as u64);
    let pipeline = mapit_mapillary::pair::curate_pipeline(ctx.config.pipeline()?);
    let (kept, report) = pipeline.apply(&entities);
    let filtered: Vec<ImageEntity> = kept.iter().map(|&i| entities[i].clone()).collect();
    ctx.progress.advance(entities.len() as u64);
    let text = format!("{report}\n");
    ctx.note(&format!(
        "{}: yield of the filter pipeline\n{}",
        spec.name,
        text.trim_end()
    ));
    let stages: Vec<_> = report
        .stages
        .iter()
        .map(|s| json!({"filter": s.filter, "input": s.input, "kept": s.kept}))
        .collect();
    let json_report = json!({
        "pipeline": report.pipeline,
        "input": report.input,
        "kept": report.kept,
        "stopped_early": report.stopped_early,
        "stages": stages,
    });
    ctx.write(&dir.path("filter_report.txt"), text.as_bytes())?;
    ctx.write(
        &dir.path(mapit_dataset::layout::curate::FILTER_REPORT_FILE),
        &to_json(&json_report),
    )?;
    ctx.write(&dir.cache("filtered.json"), &to_json(&filtered))?;
    let table = tables::image_metadata(&filtered, true).map_err(|e| EngineError::Data {
        path: dir.table(TableFile::ImageMetadataFiltered),
        message: e.to_string(),
    })?;
    ctx.write(
        &dir.table(TableFile::ImageMetadataFiltered),
        &table.to_parquet(),
    )?;
    Ok(format!(
        "filter: pipeline {:?} kept {}/{} images",
        report.pipeline, report.kept, report.input
    ))
}

/// The entities stage 4 kept.
pub(crate) fn load_filtered(
    dir: &PlaceDir,
    spec: &PlaceSpec,
) -> Result<Vec<ImageEntity>, EngineError> {
    let path = dir.cache("filtered.json");
    if !path.exists() {
        return Err(EngineError::Place {
            place: spec.name.clone(),
            message: "cache/filtered.json is missing: run stage 4 (filter) first".into(),
        });
    }
    read_json(&path)
}
