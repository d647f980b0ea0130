//! `mapit eval`: IoU of predictions against a dataset's masks, with MIA's
//! metric definitions (spec `mapper-model.md` §4).
//!
//! Per class, predictions are thresholded at p > 0.5 and true positives,
//! false positives and false negatives are pooled over every pixel of every
//! sample in the observable area: the camera frustum where the visibility
//! mask, min–max normalised as MIA's loader does, is 0. Reported: per-class
//! IoU, their macro mean, the mean of road and sidewalk, and MIA's
//! `miou_observable` (pooled over classes).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::Args;
use mapit_core::metrics::{self, Scores, GRID};
use mapit_core::npy::{self, Dtype};
use mapit_core::BevClass;
use serde::Serialize;

use crate::{fsio, Verbosity};

/// Arguments of `mapit eval`.
#[derive(Args, Debug)]
pub struct EvalArgs {
    /// Directory of `<id>_prob.npy` and `<id>_valid.npy` (from `mapit predict`).
    #[arg(long)]
    pub pred: PathBuf,
    /// Dataset: a place directory with `semantic_masks/` and `flood_fill/`, or
    /// a directory of such places.
    #[arg(long)]
    pub gt: PathBuf,
    /// Where to write the JSON report (default: `<pred>/eval.json`).
    #[arg(long)]
    pub json: Option<PathBuf>,
}

const FULL: usize = mapit_core::mask::MASK_SIZE;

#[derive(Serialize)]
struct Report {
    samples: usize,
    missing_ground_truth: Vec<String>,
    observable_pixels: u64,
    iou: Vec<(String, f64)>,
    miou_macro: f64,
    miou_road_sidewalk: f64,
    miou_pooled: f64,
}

fn load(path: &Path, dtype: Dtype, shape: &[usize]) -> Result<Vec<u8>> {
    let a = npy::decode(&fsio::read(path)?).with_context(|| format!("{}", path.display()))?;
    if a.dtype != dtype || a.shape != shape {
        bail!(
            "{}: expected {:?} {:?}, found {:?} {:?}",
            path.display(),
            dtype,
            shape,
            a.dtype,
            a.shape
        );
    }
    Ok(a.data)
}

/// Every `semantic_masks/<id>.npy` under `gt` (one level of places deep).
fn index_ground_truth(gt: &Path) -> Result<HashMap<String, PathBuf>> {
    let mut places = vec![gt.to_path_buf()];
    for e in std::fs::read_dir(gt).with_context(|| format!("cannot read {}", gt.display()))? {
        let e = e?;
        if e.file_type()?.is_dir() {
            places.push(e.path());
        }
    }
    let mut out = HashMap::new();
    for place in places {
        let dir = place.join("semantic_masks");
        let Ok(rd) = std::fs::read_dir(&dir) else {
            continue;
        };
        for e in rd {
            let p = e?.path();
            if let Some(id) = p
                .file_name()
                .and_then(|n| n.to_str())
                .and_then(|n| n.strip_suffix(".npy"))
            {
                out.insert(id.to_string(), place.clone());
            }
        }
    }
    Ok(out)
}

pub fn run(args: EvalArgs, v: Verbosity) -> Result<bool> {
    let gt = index_ground_truth(&args.gt)?;
    let mut stems: Vec<String> = std::fs::read_dir(&args.pred)
        .with_context(|| format!("cannot read {}", args.pred.display()))?
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            e.file_name()
                .to_str()
                .and_then(|n| n.strip_suffix("_prob.npy"))
                .map(String::from)
        })
        .collect();
    stems.sort();
    if stems.is_empty() {
        bail!("no <id>_prob.npy files in {}", args.pred.display());
    }
    let mut scores = Scores::default();
    let mut missing = Vec::new();
    for id in &stems {
        let Some(place) = gt.get(id) else {
            missing.push(id.clone());
            continue;
        };
        let prob_bytes = load(
            &args.pred.join(format!("{id}_prob.npy")),
            Dtype::F32,
            &[6, GRID, GRID],
        )?;
        let prob: Vec<f32> = prob_bytes
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        let valid = load(
            &args.pred.join(format!("{id}_valid.npy")),
            Dtype::Bool,
            &[GRID, GRID],
        )?;
        let mask = load(
            &place.join("semantic_masks").join(format!("{id}.npy")),
            Dtype::Bool,
            &[FULL, FULL, 9],
        )?;
        let flood_path = place.join("flood_fill").join(format!("{id}.npy"));
        let flood = if flood_path.exists() {
            Some(load(&flood_path, Dtype::U8, &[FULL, FULL])?)
        } else {
            None
        };
        let valid: Vec<bool> = valid.iter().map(|&b| b != 0).collect();
        let mask = mapit_core::BevMask::from_bytes(mask).with_context(|| format!("{id}: mask"))?;
        scores.add(&prob, &metrics::observable(&valid, flood.as_deref()), &mask);
    }
    if scores.samples == 0 {
        bail!(
            "none of the {} predictions has a mask in {}",
            stems.len(),
            args.gt.display()
        );
    }
    let iou = scores.iou();
    let report = Report {
        samples: scores.samples,
        missing_ground_truth: missing,
        observable_pixels: scores.observable,
        iou: BevClass::MAPPER
            .iter()
            .zip(&iou)
            .map(|(c, v)| (c.name().to_string(), *v))
            .collect(),
        miou_macro: scores.miou_macro(),
        miou_road_sidewalk: scores.miou_road_sidewalk(),
        miou_pooled: scores.miou_pooled(),
    };
    println!("{:<22}{:>8}", "class", "IoU");
    for (name, v) in &report.iou {
        println!("{name:<22}{:>8.4}", v);
    }
    println!("{:<22}{:>8.4}", "mean (macro)", report.miou_macro);
    println!(
        "{:<22}{:>8.4}",
        "mean road+sidewalk", report.miou_road_sidewalk
    );
    println!("{:<22}{:>8.4}", "pooled (MIA)", report.miou_pooled);
    if !v.quiet {
        eprintln!(
            "{} samples, {} observable pixels{}",
            report.samples,
            report.observable_pixels,
            if report.missing_ground_truth.is_empty() {
                String::new()
            } else {
                format!(
                    ", {} predictions without ground truth",
                    report.missing_ground_truth.len()
                )
            }
        );
    }
    let json_path = args.json.unwrap_or_else(|| args.pred.join("eval.json"));
    fsio::write_atomic(
        &json_path,
        serde_json::to_string_pretty(&report)?.as_bytes(),
    )?;
    Ok(report.missing_ground_truth.is_empty())
}
