//! `mapit stats`: the paper's Table 1 row and appendix tables for a dataset
//! in MIA's layout (`<dataset>/<place>/{dump.json, semantic_masks/,
//! flood_fill/, images/, image_metadata_filtered_processed.parquet}`; the
//! names are `mapit-dataset`'s, the walk is [`crate::dataset_walk`]'s).

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;
use mapit_core::{BevClass, BevMask, LatLon, LocalFrame, VisibilityMask};
use mapit_dataset::dump::{python_json_to_json, View};
use mapit_dataset::layout::{curate, MaskKind, Place, TableFile};
use mapit_dataset::mask;
use mapit_dataset::tables::{parse_metadata, Metadata};
use mapit_stats::classes::{ClassStats, MapperWeights};
use mapit_stats::coverage::union_area;
use mapit_stats::histogram::Histogram;
use serde::{Deserialize, Serialize};

use crate::dataset_walk::{self, PlaceSamples, ReadSummary, SampleFiles};
use crate::{fsio, verbosity::Verbosity};

/// MIA's coverage radius around every image, metres.
pub const COVERAGE_RADIUS_M: f64 = 112.0;

/// Arguments of `mapit stats`.
#[derive(Args, Debug)]
pub struct StatsArgs {
    /// The dataset directory (one sub-directory per place).
    pub dataset: PathBuf,
    /// Where to write the JSON (default: `<dataset>/stats.json`).
    #[arg(long)]
    pub json: Option<PathBuf>,
}

/// Everything `mapit stats` reports.
#[derive(Serialize, Debug)]
pub struct DatasetStats {
    /// Table 1: number of places.
    pub locations: usize,
    /// Table 1: km² within 112 m of an image (union of discs).
    pub area_km2: f64,
    /// Table 1: FPV/BEV pairs (an undistorted image with a semantic mask).
    pub pairs: usize,
    /// Table 1: distinct camera models (make + model), where known.
    pub camera_models: usize,
    /// Camera types (perspective, fisheye, spherical), the nearest thing to
    /// capture platforms Mapillary's metadata gives.
    pub camera_types: Histogram,
    /// Per place.
    pub places: Vec<PlaceStats>,
    /// Class pixel frequencies over the observable area, MIA channel order.
    pub class_frequency: BTreeMap<String, f64>,
    /// Class weights implied by the frequencies.
    pub class_weights: MapperWeights,
    /// Raw class counts.
    pub class_counts: ClassStats,
    /// Images per camera model.
    pub camera_model_histogram: Histogram,
    /// Images per capture year.
    pub capture_year_histogram: Histogram,
    /// Samples left out of the class counts, with the reason (an unreadable
    /// mask or visibility mask).
    pub skipped: Vec<String>,
    /// Samples read, by mask format, and views skipped, by reason (no
    /// photo, no mask, an unreadable mask).
    pub read: ReadSummary,
}

/// One place's numbers.
#[derive(Serialize, Deserialize, Debug, Clone, Default)]
pub struct PlaceStats {
    /// Directory name.
    pub name: String,
    /// FPV/BEV pairs.
    pub pairs: usize,
    /// km² within 112 m of an image.
    pub area_km2: f64,
    /// Curation yields: `yields.json` when present, else gathered from the
    /// files `mapit curate` leaves (stage → count, numbered in order).
    pub yields: Option<serde_json::Value>,
}

fn read_json(p: &Path) -> Result<serde_json::Value> {
    let bytes = fsio::read(p)?;
    // MIA's dump.json may carry Python's bare NaN/Infinity tokens.
    let bytes = python_json_to_json(&bytes);
    serde_json::from_slice(&bytes).with_context(|| format!("{} is not valid JSON", p.display()))
}

fn year_of_ms(ms: i64) -> i64 {
    mapit_core::time::civil_from_days(ms.div_euclid(86_400_000)).0
}

/// A sample's semantic and visibility masks, in whichever format each is.
fn load_masks(s: &SampleFiles) -> Result<(BevMask, Option<VisibilityMask>)> {
    let (path, format) = &s.mask;
    let mask = mask::decode_semantic(&fsio::read(path)?, *format)
        .with_context(|| format!("{}", path.display()))?;
    let flood = match &s.flood {
        Some((path, format)) => Some(
            mask::decode_visibility(&fsio::read(path)?, *format)
                .with_context(|| format!("{}", path.display()))?,
        ),
        None => None,
    };
    Ok((mask, flood))
}

/// One place's share of the statistics: everything [`compute`] adds up
/// over places, so a caller that keeps the shares (`mapit site`, between
/// runs) can combine them without reading a place again.
#[derive(Serialize, Deserialize, Debug, Clone, Default)]
pub struct PlaceShare {
    /// The place's row.
    pub place: PlaceStats,
    /// Class counts of the masks read ([`count_classes`]).
    pub class_counts: ClassStats,
    /// Images per camera model (metadata table rows).
    pub camera_models: Histogram,
    /// Images per camera type (metadata table rows).
    pub camera_types: Histogram,
    /// Images per capture year.
    pub capture_years: Histogram,
}

/// A place's metadata table, where it has one.
pub fn place_metadata(place: &Place) -> Result<Option<HashMap<String, Metadata>>> {
    let meta = place.table(TableFile::ImageMetadataFilteredProcessed);
    if !meta.is_file() {
        return Ok(None);
    }
    let rows =
        parse_metadata(&fsio::read(&meta)?).with_context(|| format!("{}", meta.display()))?;
    Ok(Some(rows))
}

/// A place's share of the statistics from its samples and tables (`meta`:
/// its [`place_metadata`]), all but the class counts, which the caller
/// adds per mask with [`count_classes`].
pub fn place_share(
    place: &Place,
    found: &PlaceSamples,
    meta: Option<&HashMap<String, Metadata>>,
) -> Result<PlaceShare> {
    let mut share = PlaceShare::default();
    let mut positions = Vec::new();
    for s in &found.samples {
        let v = &s.view;
        if let (Some(lat), Some(lon)) = (v.lat, v.lon) {
            positions.push(LatLon::new(lat, lon));
        }
        if let Some(ms) = v.capture_time_ms {
            share.capture_years.add(year_of_ms(ms).to_string());
        }
    }
    // Camera models and types from the metadata table, when present.
    for m in meta.into_iter().flat_map(HashMap::values) {
        if m.make.is_some() || m.model.is_some() {
            share.camera_models.add(
                format!(
                    "{} {}",
                    m.make.as_deref().unwrap_or(""),
                    m.model.as_deref().unwrap_or("")
                )
                .trim()
                .to_string(),
            );
        }
        if let Some(c) = &m.camera_type {
            share.camera_types.add(c.clone());
        }
    }
    let yields_path = place.file(curate::YIELDS_FILE);
    let yields = if yields_path.is_file() {
        Some(read_json(&yields_path)?)
    } else {
        curation_yields(place)
    };
    share.place = PlaceStats {
        name: found.name.clone(),
        pairs: found.samples.len(),
        area_km2: place_area_km2(&positions),
        yields,
    };
    Ok(share)
}

/// Adds a sample's masks to class counts, within its camera's field of
/// view where `dump.json` gives the intrinsics.
pub fn count_classes(
    counts: &mut ClassStats,
    view: &View,
    mask: &BevMask,
    flood: Option<&VisibilityMask>,
) {
    let half_fov = view
        .camera
        .as_ref()
        .and_then(|c| match c.params.as_slice() {
            [fx, _, cx, ..] if *fx > 0.0 => Some(cx / fx),
            _ => None,
        });
    counts.add(mask, flood, half_fov);
}

/// The dataset's statistics from its places' shares; `skipped` and `read`
/// say what was left out of the class counts, and what was read.
pub fn combine(shares: Vec<PlaceShare>, skipped: Vec<String>, read: ReadSummary) -> DatasetStats {
    let mut class_counts = ClassStats::default();
    let (mut models, mut years, mut types) = (
        Histogram::default(),
        Histogram::default(),
        Histogram::default(),
    );
    let mut places = Vec::with_capacity(shares.len());
    for s in shares {
        class_counts.merge(&s.class_counts);
        for (h, part) in [
            (&mut models, s.camera_models),
            (&mut years, s.capture_years),
            (&mut types, s.camera_types),
        ] {
            for (k, n) in part.0 {
                *h.0.entry(k).or_default() += n;
            }
        }
        places.push(s.place);
    }
    let freq = class_counts.pixel_frequency();
    DatasetStats {
        locations: places.len(),
        area_km2: places.iter().map(|p| p.area_km2).sum(),
        pairs: places.iter().map(|p| p.pairs).sum(),
        camera_models: models.distinct(),
        camera_types: types,
        class_frequency: BevClass::ALL
            .iter()
            .map(|c| (c.name().to_string(), freq[c.channel()]))
            .collect(),
        class_weights: class_counts.mapper_weights(),
        class_counts,
        places,
        camera_model_histogram: models,
        capture_year_histogram: years,
        skipped,
        read,
    }
}

/// Reads a dataset and computes its statistics.
pub fn compute(dataset: &Path) -> Result<DatasetStats> {
    let mut shares = Vec::new();
    let mut skipped = Vec::new();
    let mut read = ReadSummary::default();
    for place in dataset_walk::places(dataset)? {
        let found = dataset_walk::place_samples(&place, &mut read)?;
        let meta = place_metadata(&place)?;
        let mut share = place_share(&place, &found, meta.as_ref())?;
        for s in &found.samples {
            match load_masks(s) {
                Ok((mask, flood)) => {
                    read.read(s.format());
                    count_classes(&mut share.class_counts, &s.view, &mask, flood.as_ref())
                }
                Err(e) => {
                    let (name, id) = (&found.name, &s.view.id);
                    read.skip("unreadable mask", format!("{name} {id}: {e:#}"));
                    skipped.push(format!("{name}/{id}: {e:#}"));
                }
            }
        }
        shares.push(share);
    }
    Ok(combine(shares, skipped, read))
}

/// The yield of every curation stage of a place `mapit curate` made, from
/// the files it leaves: image points, metadata, each filter (its
/// `filter_report.json`), keyframes, images and masks. Keys are numbered in
/// stage order. `None` when none of those files exists.
fn curation_yields(place: &Place) -> Option<serde_json::Value> {
    let mut y = serde_json::Map::new();
    let rows = |table: TableFile| -> Option<usize> {
        let bytes = std::fs::read(place.table(table)).ok()?;
        mapit_table::Table::parquet_num_rows(&bytes).ok()
    };
    if let Some(n) = rows(TableFile::ImagePoints) {
        y.insert("1 image points".into(), n.into());
    }
    if let Some(n) = rows(TableFile::ImageMetadata) {
        y.insert("2 metadata".into(), n.into());
    }
    if let Ok(report) = read_json(&place.file(curate::FILTER_REPORT_FILE)) {
        for (i, st) in report["stages"]
            .as_array()
            .into_iter()
            .flatten()
            .enumerate()
        {
            if let (Some(name), Some(kept)) = (st["filter"].as_str(), st["kept"].as_u64()) {
                y.insert(format!("3.{} {name}", i + 1), kept.into());
            }
        }
    }
    if let Ok(k) = read_json(&place.file(curate::KEYFRAMES_FILE)) {
        let n: usize = k["sequences"]
            .as_object()
            .into_iter()
            .flatten()
            .map(|(_, v)| v.as_array().map_or(0, |a| a.len()))
            .sum();
        y.insert("4 keyframes".into(), n.into());
    }
    if place.images_dir().is_dir() {
        let n = dataset_walk::image_ids_on_disk(place).len();
        y.insert("5 images".into(), n.into());
    }
    if let Some(n) = dataset_walk::count_masks(place, MaskKind::Semantic) {
        y.insert("6 BEV masks".into(), n.into());
    }
    (!y.is_empty()).then_some(serde_json::Value::Object(y))
}

/// km² within [`COVERAGE_RADIUS_M`] of any position, in a tangent plane at
/// the positions' centre (a city is small enough for it to be exact to far
/// better than a part in a thousand).
pub fn place_area_km2(positions: &[LatLon]) -> f64 {
    if positions.is_empty() {
        return 0.0;
    }
    let n = positions.len() as f64;
    let c = LatLon::new(
        positions.iter().map(|p| p.lat).sum::<f64>() / n,
        positions.iter().map(|p| p.lon).sum::<f64>() / n,
    );
    let f = LocalFrame::new(c);
    let pts: Vec<[f64; 2]> = positions.iter().map(|p| f.to_local(*p)).collect();
    union_area(&pts, COVERAGE_RADIUS_M) / 1e6
}

pub fn run(args: StatsArgs, v: Verbosity) -> Result<bool> {
    let s = compute(&args.dataset)?;
    println!("Table 1 — {}", args.dataset.display());
    println!("  locations       {}", s.locations);
    println!("  area (km²)      {:.3}", s.area_km2);
    println!("  FPV/BEV pairs   {}", s.pairs);
    println!("  camera models   {}", s.camera_models);
    println!(
        "  camera types    {}",
        s.camera_types
            .ranked()
            .iter()
            .map(|(k, c)| format!("{k} {c}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    println!("\nper place");
    for p in &s.places {
        println!(
            "  {:<24} {:>7} pairs {:>9.3} km²",
            p.name, p.pairs, p.area_km2
        );
    }
    println!("\nclass frequency over the observable area / weights (inverse frequency, presence)");
    for (i, c) in BevClass::MAPPER.iter().enumerate() {
        println!(
            "  {:<10} {:>8.4}   {:>8.3} {:>8.3}",
            c.name(),
            s.class_frequency[c.name()],
            s.class_weights.inverse_frequency[i],
            s.class_weights.presence[i]
        );
    }
    if v.verbose > 0 {
        println!("\ncamera models");
        for (k, c) in s.camera_model_histogram.ranked() {
            println!("  {k:<32} {c}");
        }
        println!("\ncapture years");
        for (k, c) in &s.capture_year_histogram.0 {
            println!("  {k} {c}");
        }
    }
    for sk in &s.read.details {
        eprintln!("warning: skipped {sk}");
    }
    println!("\n{}", s.read);
    let json = args.json.unwrap_or_else(|| args.dataset.join("stats.json"));
    fsio::write_atomic(&json, serde_json::to_string_pretty(&s)?.as_bytes())?;
    if !v.quiet {
        eprintln!("wrote {}", json.display());
    }
    Ok(true)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn civil_years() {
        assert_eq!(year_of_ms(0), 1970);
        assert_eq!(year_of_ms(1_563_721_048_460), 2019); // 2019-07-21
        assert_eq!(year_of_ms(951_782_400_000), 2000); // 2000-02-29
        assert_eq!(year_of_ms(-1), 1969);
        assert_eq!(year_of_ms(1_704_067_199_999), 2023); // 2023-12-31T23:59:59.999
    }
}
