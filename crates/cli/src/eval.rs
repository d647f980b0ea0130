//! `mapit eval`: IoU of predictions against a dataset's masks, with MIA's
//! metric definitions.
//!
//! Per class, predictions are thresholded at p > 0.5 and true positives,
//! false positives and false negatives are pooled over every pixel of every
//! sample in the observable area: the camera frustum where the visibility
//! mask, min–max normalised as MIA's loader does, is 0. Reported: per-class
//! IoU, their macro mean, the mean of road and sidewalk, and MIA's
//! `miou_observable` (pooled over classes).
//!
//! Ground truth is read in MIA's layout (`mapit-dataset`): a mask may be
//! `.npy` or `.npz`. A prediction whose ground truth is missing or does not
//! read is skipped and reported, never scored.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::Args;
use mapit_core::metrics::{self, Scores, GRID};
use mapit_core::npy::{self, Dtype};
use mapit_core::BevClass;
use mapit_dataset::layout::{self, MaskFormat, MaskKind, Place};
use mapit_dataset::mask;
use serde::Serialize;

use crate::dataset_walk::{find_mask, ReadSummary};
use crate::{fsio, verbosity::Verbosity};

/// Arguments of `mapit eval`.
#[derive(Args, Debug)]
pub struct EvalArgs {
    /// Directory of `<id>_prob.npy` and `<id>_valid.npy` (from `mapit predict`).
    #[arg(long)]
    pub pred: PathBuf,
    /// Dataset: a place directory with `semantic_masks/` and `flood_fill/`
    /// (`.npy` or `.npz` masks), or a directory of such places.
    #[arg(long)]
    pub gt: PathBuf,
    /// Where to write the JSON report (default: `<pred>/eval.json`).
    #[arg(long)]
    pub json: Option<PathBuf>,
}

#[derive(Serialize)]
struct Report {
    samples: usize,
    /// Samples scored, by ground-truth format; skipped, by reason.
    read: ReadSummary,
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

/// Every semantic mask (`semantic_masks/<id>.npy` or `.npz`) under `gt`,
/// one level of places deep: image id → its place and mask format.
fn index_ground_truth(gt: &Path) -> Result<HashMap<String, (Place, MaskFormat)>> {
    let mut places = vec![gt.to_path_buf()];
    for e in std::fs::read_dir(gt).with_context(|| format!("cannot read {}", gt.display()))? {
        let e = e?;
        if e.file_type()?.is_dir() {
            places.push(e.path());
        }
    }
    let mut out = HashMap::new();
    for place in places.into_iter().map(Place::new) {
        let Ok(rd) = std::fs::read_dir(place.mask_dir(MaskKind::Semantic)) else {
            continue;
        };
        for e in rd {
            let name = e?.file_name();
            if let Some((id, format)) = name.to_str().and_then(layout::parse_mask_file) {
                // `.npy` wins where both exist, as everywhere else.
                let slot = out.entry(id.to_string()).or_insert((place.clone(), format));
                if format < slot.1 {
                    *slot = (place.clone(), format);
                }
            }
        }
    }
    Ok(out)
}

/// One prediction and its ground truth, ready to score.
struct Pair {
    prob: Vec<f32>,
    valid: Vec<bool>,
    mask: mapit_core::BevMask,
    flood: Option<Vec<u8>>,
    format: String,
}

fn read_pair(pred: &Path, id: &str, place: &Place, format: MaskFormat) -> Result<Pair> {
    let prob_bytes = load(
        &pred.join(format!("{id}_prob.npy")),
        Dtype::F32,
        &[6, GRID, GRID],
    )?;
    let prob: Vec<f32> = prob_bytes
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    let valid = load(
        &pred.join(format!("{id}_valid.npy")),
        Dtype::Bool,
        &[GRID, GRID],
    )?;
    let mask_path = place.mask(MaskKind::Semantic, id, format);
    let mask = mask::decode_semantic(&fsio::read(&mask_path)?, format)
        .with_context(|| format!("{}", mask_path.display()))?;
    let (flood, flood_format) = match find_mask(place, MaskKind::Visibility, id) {
        Some((path, f)) => {
            let v = mask::decode_visibility(&fsio::read(&path)?, f)
                .with_context(|| format!("{}", path.display()))?;
            (Some(v.data), Some(f))
        }
        None => (None, None),
    };
    Ok(Pair {
        prob,
        valid: valid.iter().map(|&b| b != 0).collect(),
        mask,
        flood,
        format: match flood_format {
            Some(f) if f != format => format!("{format}+{f}"),
            _ => format.to_string(),
        },
    })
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
    let mut read = ReadSummary::default();
    for id in &stems {
        let Some((place, format)) = gt.get(id) else {
            read.skip(
                "no ground truth",
                format!(
                    "{id}: no {}/{id}.npy or .npz under {}",
                    MaskKind::Semantic.dir(),
                    args.gt.display()
                ),
            );
            missing.push(id.clone());
            continue;
        };
        match read_pair(&args.pred, id, place, *format) {
            Ok(p) => {
                scores.add(
                    &p.prob,
                    &metrics::observable(&p.valid, p.flood.as_deref()),
                    &p.mask,
                );
                read.read(p.format);
            }
            Err(e) => read.skip("unreadable", format!("{id}: {e:#}")),
        }
    }
    if scores.samples == 0 {
        bail!(
            "none of the {} predictions could be scored against {} ({read})",
            stems.len(),
            args.gt.display()
        );
    }
    let iou = scores.iou();
    let report = Report {
        samples: scores.samples,
        read,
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
    for d in &report.read.details {
        eprintln!("warning: skipped {d}");
    }
    if !v.quiet {
        eprintln!(
            "{}; {} observable pixels",
            report.read, report.observable_pixels
        );
    }
    let json_path = args.json.unwrap_or_else(|| args.pred.join("eval.json"));
    fsio::write_atomic(
        &json_path,
        serde_json::to_string_pretty(&report)?.as_bytes(),
    )?;
    Ok(report.read.skipped_count() == 0)
}
