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

/// Mapper's grid inside the 224×224 mask: rows 12..112, columns 62..162.
const ROW0: usize = 12;
const COL0: usize = 62;
const GRID: usize = 100;
const FULL: usize = 224;

#[derive(Default, Clone, Copy, Serialize)]
struct Counts {
    tp: u64,
    fp: u64,
    fn_: u64,
}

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
    let mut counts = [Counts::default(); 6];
    let (mut samples, mut observable, mut missing) = (0, 0u64, Vec::new());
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
        // MIA's loader: crop, then (m − min) / (max − min + 1e-6); observable
        // where that is 0.
        let crop = |r: usize, c: usize| (ROW0 + r) * FULL + COL0 + c;
        let conf: Vec<f64> = match &flood {
            Some(f) => {
                let vals: Vec<f64> = (0..GRID * GRID)
                    .map(|i| f[crop(i / GRID, i % GRID)] as f64)
                    .collect();
                let (lo, hi) = vals
                    .iter()
                    .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
                vals.iter().map(|x| (x - lo) / (hi - lo + 1e-6)).collect()
            }
            None => vec![0.0; GRID * GRID],
        };
        samples += 1;
        for i in 0..GRID * GRID {
            if valid[i] == 0 || conf[i] != 0.0 {
                continue;
            }
            observable += 1;
            let full = crop(i / GRID, i % GRID);
            for (k, class) in BevClass::MAPPER.iter().enumerate() {
                let y = mask[full * 9 + class.channel()] != 0;
                let p = prob[k * GRID * GRID + i] > 0.5;
                let c = &mut counts[k];
                match (p, y) {
                    (true, true) => c.tp += 1,
                    (true, false) => c.fp += 1,
                    (false, true) => c.fn_ += 1,
                    (false, false) => {}
                }
            }
        }
    }
    if samples == 0 {
        bail!(
            "none of the {} predictions has a mask in {}",
            stems.len(),
            args.gt.display()
        );
    }
    let iou: Vec<f64> = counts
        .iter()
        .map(|c| c.tp as f64 / ((c.tp + c.fp + c.fn_) as f64 + 1e-6))
        .collect();
    let (tp, all): (u64, u64) = counts
        .iter()
        .fold((0, 0), |(a, b), c| (a + c.tp, b + c.tp + c.fp + c.fn_));
    let report = Report {
        samples,
        missing_ground_truth: missing,
        observable_pixels: observable,
        iou: BevClass::MAPPER
            .iter()
            .zip(&iou)
            .map(|(c, v)| (c.name().to_string(), *v))
            .collect(),
        miou_macro: iou.iter().sum::<f64>() / 6.0,
        miou_road_sidewalk: (iou[0] + iou[2]) / 2.0,
        miou_pooled: if all > 0 { tp as f64 / all as f64 } else { 0.0 },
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
