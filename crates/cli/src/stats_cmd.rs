//! `mapit stats`: the paper's Table 1 row and appendix tables for a dataset
//! in MIA's layout (`<dataset>/<place>/{dump.json, semantic_masks/,
//! flood_fill/, images/, image_metadata_filtered_processed.parquet}`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;
use mapit_core::mask::{MASK_SIZE, NUM_CLASSES};
use mapit_core::npy::{self, Dtype};
use mapit_core::{BevClass, BevMask, LatLon, LocalFrame, VisibilityMask};
use mapit_stats::classes::{ClassStats, MapperWeights};
use mapit_stats::coverage::union_area;
use mapit_stats::histogram::Histogram;
use serde::Serialize;

use crate::{fsio, Verbosity};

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
}

/// One place's numbers.
#[derive(Serialize, Debug)]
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
    let bytes = mapit_site::dataset::python_json_to_json(&bytes);
    serde_json::from_slice(&bytes).with_context(|| format!("{} is not valid JSON", p.display()))
}

fn year_of_ms(ms: i64) -> i64 {
    // Civil year from days since 1970-01-01 (proleptic Gregorian).
    let days = ms.div_euclid(86_400_000);
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let month = mp + if mp < 10 { 3 } else { -9 };
    yoe + era * 400 + (month <= 2) as i64
}

fn load_mask(p: &Path) -> Result<BevMask> {
    let a = npy::decode(&fsio::read(p)?).with_context(|| format!("{}", p.display()))?;
    anyhow::ensure!(
        a.dtype == Dtype::Bool && a.shape == [MASK_SIZE, MASK_SIZE, NUM_CLASSES],
        "{}: expected bool (224, 224, 9)",
        p.display()
    );
    BevMask::from_bytes(a.data).with_context(|| format!("{}", p.display()))
}

fn load_flood(p: &Path) -> Result<Option<VisibilityMask>> {
    if !p.exists() {
        return Ok(None);
    }
    let a = npy::decode(&fsio::read(p)?).with_context(|| format!("{}", p.display()))?;
    anyhow::ensure!(
        a.dtype == Dtype::U8 && a.shape == [MASK_SIZE, MASK_SIZE],
        "{}: expected uint8 (224, 224)",
        p.display()
    );
    Ok(Some(VisibilityMask { data: a.data }))
}

/// Reads a dataset and computes its statistics.
pub fn compute(dataset: &Path) -> Result<DatasetStats> {
    let mut places = Vec::new();
    let mut class_counts = ClassStats::default();
    let mut skipped = Vec::new();
    let (mut models, mut years, mut types) = (
        Histogram::default(),
        Histogram::default(),
        Histogram::default(),
    );
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(dataset)
        .with_context(|| format!("cannot read {}", dataset.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("dump.json").is_file())
        .collect();
    dirs.sort();
    for dir in &dirs {
        let name = dir
            .file_name()
            .and_then(|n| n.to_str())
            .unwrap_or("?")
            .to_string();
        let dump = read_json(&dir.join("dump.json"))?;
        let mut positions = Vec::new();
        let mut pairs = 0;
        for seq in dump.as_object().into_iter().flat_map(|m| m.values()) {
            let cameras = &seq["cameras"];
            for (view, v) in seq["views"].as_object().into_iter().flatten() {
                let id = view.split('_').next().unwrap_or(view);
                let mask_path = dir.join("semantic_masks").join(format!("{id}.npy"));
                let image_path = dir.join("images").join(format!("{view}.jpg"));
                if !mask_path.is_file() || !image_path.is_file() {
                    continue;
                }
                pairs += 1;
                if let (Some(lat), Some(lon)) = (v["latlong"][0].as_f64(), v["latlong"][1].as_f64())
                {
                    positions.push(LatLon::new(lat, lon));
                }
                if let Some(ms) = v["capture_time"].as_i64() {
                    years.add(year_of_ms(ms).to_string());
                }
                let cam = &cameras[view.as_str()]["params"];
                let half_fov = match (cam[0].as_f64(), cam[2].as_f64()) {
                    (Some(fx), Some(cx)) if fx > 0.0 => Some(cx / fx),
                    _ => None,
                };
                let flood_path = dir.join("flood_fill").join(format!("{id}.npy"));
                match load_mask(&mask_path).and_then(|m| Ok((m, load_flood(&flood_path)?))) {
                    Ok((mask, flood)) => class_counts.add(&mask, flood.as_ref(), half_fov),
                    Err(e) => skipped.push(format!("{name}/{id}: {e:#}")),
                }
            }
        }
        // Camera models and types from the metadata table, when present.
        let meta = dir.join("image_metadata_filtered_processed.parquet");
        if meta.is_file() {
            let t = mapit_table::Table::from_parquet(&fsio::read(&meta)?)
                .with_context(|| format!("{}", meta.display()))?;
            let col = |n: &str| t.utf8(n).ok();
            if let (Some(make), Some(model)) = (col("make"), col("model")) {
                for (a, b) in make.iter().zip(model) {
                    if a.is_some() || b.is_some() {
                        models.add(
                            format!(
                                "{} {}",
                                a.as_deref().unwrap_or(""),
                                b.as_deref().unwrap_or("")
                            )
                            .trim()
                            .to_string(),
                        );
                    }
                }
            }
            if let Some(ct) = col("camera_type") {
                ct.iter().flatten().for_each(|c| types.add(c.clone()));
            }
        }
        let area_km2 = place_area_km2(&positions);
        let yields_path = dir.join("yields.json");
        let yields = if yields_path.is_file() {
            Some(read_json(&yields_path)?)
        } else {
            curation_yields(dir)
        };
        places.push(PlaceStats {
            name,
            pairs,
            area_km2,
            yields,
        });
    }
    let freq = class_counts.pixel_frequency();
    Ok(DatasetStats {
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
    })
}

/// The yield of every curation stage of a place `mapit curate` made, from
/// the files it leaves: image points, metadata, each filter (its
/// `filter_report.json`), keyframes, images and masks. Keys are numbered in
/// stage order. `None` when none of those files exists.
fn curation_yields(dir: &Path) -> Option<serde_json::Value> {
    let mut y = serde_json::Map::new();
    let rows = |name: &str| -> Option<usize> {
        let bytes = std::fs::read(dir.join(name)).ok()?;
        Some(mapit_table::Table::from_parquet(&bytes).ok()?.num_rows())
    };
    let count = |sub: &str, suffix: &str| -> Option<usize> {
        let n = std::fs::read_dir(dir.join(sub))
            .ok()?
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_str().is_some_and(|n| n.ends_with(suffix)));
        Some(n.count())
    };
    if let Some(n) = rows("image_points.parquet") {
        y.insert("1 image points".into(), n.into());
    }
    if let Some(n) = rows("image_metadata.parquet") {
        y.insert("2 metadata".into(), n.into());
    }
    if let Ok(report) = read_json(&dir.join("filter_report.json")) {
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
    if let Ok(k) = read_json(&dir.join("keyframes.json")) {
        let n: usize = k["sequences"]
            .as_object()
            .into_iter()
            .flatten()
            .map(|(_, v)| v.as_array().map_or(0, |a| a.len()))
            .sum();
        y.insert("4 keyframes".into(), n.into());
    }
    if let Some(n) = count("images", "_undistorted.jpg") {
        y.insert("5 images".into(), n.into());
    }
    if let Some(n) = count("semantic_masks", ".npy") {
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
    for sk in &s.skipped {
        eprintln!("warning: left out of the class counts: {sk}");
    }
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
