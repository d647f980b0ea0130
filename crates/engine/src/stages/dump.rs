//! The finalize step's part of stage 6: `dump.json` and
//! `image_metadata_filtered_processed.parquet`, put together from the
//! records of the downloaded keyframes, and the photos and records of
//! images that are no longer keyframes removed.
//!
//! `mapit-dataset` owns both formats ([`mapit_dataset::dump`],
//! [`mapit_dataset::tables`]); this module does the I/O.

use std::collections::BTreeSet;

use mapit_dataset::dump::DumpBuilder;
use mapit_dataset::layout::{self, curate};
use mapit_dataset::{tables, TableFile};
use mapit_mapillary::graph::ImageEntity;

use super::filter::load_filtered;
use super::images::load_views;
use super::keyframes::Keyframes;
use crate::config::PlaceSpec;
use crate::ctx::Ctx;
use crate::error::EngineError;
use crate::state::PlaceDir;

/// Writes `dump.json` and `image_metadata_filtered_processed.parquet` for
/// the keyframes `kf` (the dataset's), and removes images and records that
/// are not (or no longer) keyframes.
pub(crate) fn write_dump(
    ctx: &Ctx<'_>,
    dir: &PlaceDir,
    spec: &PlaceSpec,
    kf: &Keyframes,
) -> Result<(), EngineError> {
    let wanted: BTreeSet<&str> = kf.ids();
    for name in ctx.list_files(&dir.images())? {
        let id = layout::id_of_image_file(&name).unwrap_or(&name);
        if !wanted.contains(id) {
            ctx.remove(&dir.images().join(&name))?;
        }
    }
    for name in ctx.list_files(&dir.view_records())? {
        let id = curate::id_of_view_record_file(&name).unwrap_or(&name);
        if !wanted.contains(id) {
            ctx.remove(&dir.view_records().join(&name))?;
        }
    }
    let views = load_views(ctx, dir, kf)?;
    let mut dump = DumpBuilder::new();
    let mut processed = BTreeSet::new();
    for (seq, records) in &views {
        dump.sequence(seq, records.iter().map(|r| (&r.view, &r.camera)));
        processed.extend(records.iter().map(|r| r.id.clone()));
    }
    ctx.write(&dir.dump(), &dump.to_bytes())?;
    let filtered = load_filtered(dir, spec)?;
    let rows: Vec<ImageEntity> = filtered
        .into_iter()
        .filter(|e| processed.contains(&e.id))
        .collect();
    let table = tables::image_metadata(&rows, true).map_err(|e| EngineError::Data {
        path: dir.table(TableFile::ImageMetadataFilteredProcessed),
        message: e.to_string(),
    })?;
    ctx.write(
        &dir.table(TableFile::ImageMetadataFilteredProcessed),
        &table.to_parquet(),
    )?;
    Ok(())
}
