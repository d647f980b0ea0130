//! Finding the samples of a dataset in MIA's layout on disk, for
//! `mapit stats`, `mapit site` and `mapit eval` alike.
//!
//! The names come from `mapit-dataset`; this module only looks at which
//! files exist. A mask may be `.npy` or `.npz` (MIA's BEV stage writes the
//! latter); where both exist the `.npy` is read, as it is what MIA's
//! trainer loads. Every command ends with a [`ReadSummary`]: how many
//! samples it read, in which format, and how many it skipped and why.

use std::collections::{BTreeMap, HashSet};
use std::fmt;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use mapit_dataset::dump::{parse_dump, View};
use mapit_dataset::layout::{self, MaskFormat, MaskKind, Place};
use serde::Serialize;

use crate::fsio;

/// The place folders of `dataset`: its sub-folders with a `dump.json`,
/// sorted by name.
pub fn places(dataset: &Path) -> Result<Vec<Place>> {
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(dataset)
        .with_context(|| format!("cannot read {}", dataset.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| Place::new(p.clone()).dump().is_file())
        .collect();
    dirs.sort();
    Ok(dirs.into_iter().map(Place::new).collect())
}

/// The mask file of image `id`, if there is one: `.npy` first.
pub fn find_mask(place: &Place, kind: MaskKind, id: &str) -> Option<(PathBuf, MaskFormat)> {
    MaskFormat::ALL
        .into_iter()
        .map(|f| (place.mask(kind, id, f), f))
        .find(|(p, _)| p.is_file())
}

/// One sample's files.
#[derive(Clone, Debug)]
pub struct SampleFiles {
    /// Its view of `dump.json`.
    pub view: View,
    /// `images/<view>.jpg`.
    pub image: PathBuf,
    /// The semantic mask and its format.
    pub mask: (PathBuf, MaskFormat),
    /// The visibility mask and its format, where there is one.
    pub flood: Option<(PathBuf, MaskFormat)>,
}

impl SampleFiles {
    /// How the sample's masks are stored, for the summary: `.npy`, `.npz`,
    /// or both when its two masks differ.
    pub fn format(&self) -> String {
        match &self.flood {
            Some((_, f)) if *f != self.mask.1 => format!("{}+{}", self.mask.1, f),
            _ => self.mask.1.to_string(),
        }
    }
}

/// A place's samples: the views of its `dump.json` whose photo and
/// semantic mask exist.
pub struct PlaceSamples {
    /// Its name (MIA's scene).
    pub name: String,
    /// The samples, sorted by sequence and view.
    pub samples: Vec<SampleFiles>,
}

/// Reads a place's `dump.json` and finds each view's files; views without
/// a photo or a semantic mask, and repeated image ids, go to `summary` as
/// skipped.
pub fn place_samples(place: &Place, summary: &mut ReadSummary) -> Result<PlaceSamples> {
    let name = place.name();
    let dump_path = place.dump();
    let views =
        parse_dump(&fsio::read(&dump_path)?).with_context(|| format!("{}", dump_path.display()))?;
    let mut seen = HashSet::new();
    let mut samples = Vec::new();
    for view in views {
        if !seen.insert(view.id.clone()) {
            summary.skip(
                "image listed twice in dump.json",
                format!(
                    "{name} {}: view {} repeats the image; the first is kept",
                    view.id, view.view
                ),
            );
            continue;
        }
        let image = place.image(&view.view);
        let mask = find_mask(place, MaskKind::Semantic, &view.id);
        if !image.is_file() {
            summary.skip(
                "no photo",
                format!("{name} {}: no {}", view.id, image.display()),
            );
            continue;
        }
        let Some(mask) = mask else {
            summary.skip(
                "no semantic mask",
                format!(
                    "{name} {}: no {} (nor .npz)",
                    view.id,
                    place
                        .mask(MaskKind::Semantic, &view.id, MaskFormat::Npy)
                        .display()
                ),
            );
            continue;
        };
        let flood = find_mask(place, MaskKind::Visibility, &view.id);
        samples.push(SampleFiles {
            view,
            image,
            mask,
            flood,
        });
    }
    Ok(PlaceSamples { name, samples })
}

/// The photo file names under a place's `images/` that `dump.json` does
/// not need, as image ids (for yields and checks).
pub fn image_ids_on_disk(place: &Place) -> Vec<String> {
    let Ok(rd) = std::fs::read_dir(place.images_dir()) else {
        return Vec::new();
    };
    rd.filter_map(|e| e.ok())
        .filter_map(|e| {
            e.file_name()
                .to_str()
                .and_then(layout::id_of_image_file)
                .map(str::to_owned)
        })
        .collect()
}

/// How many mask files of `kind` a place holds, in either format.
pub fn count_masks(place: &Place, kind: MaskKind) -> Option<usize> {
    let rd = std::fs::read_dir(place.mask_dir(kind)).ok()?;
    Some(
        rd.filter_map(|e| e.ok())
            .filter(|e| {
                e.file_name()
                    .to_str()
                    .is_some_and(|n| layout::parse_mask_file(n).is_some())
            })
            .count(),
    )
}

/// What a command read: samples by mask format, and samples skipped by
/// reason, with one line per skipped sample for the log.
#[derive(Clone, Debug, Default, Serialize)]
pub struct ReadSummary {
    /// Samples read, by format (`.npy`, `.npz`, `.npy+.npz`).
    pub read: BTreeMap<String, usize>,
    /// Samples skipped, by reason.
    pub skipped: BTreeMap<String, usize>,
    /// One line per skipped sample: which, and why.
    pub details: Vec<String>,
}

impl ReadSummary {
    /// Counts a sample read in `format`.
    pub fn read(&mut self, format: impl Into<String>) {
        *self.read.entry(format.into()).or_default() += 1;
    }

    /// Counts a sample skipped for `reason`; `detail` names it.
    pub fn skip(&mut self, reason: &str, detail: String) {
        *self.skipped.entry(reason.to_owned()).or_default() += 1;
        self.details.push(detail);
    }

    /// Samples read.
    pub fn read_count(&self) -> usize {
        self.read.values().sum()
    }

    /// Samples skipped.
    pub fn skipped_count(&self) -> usize {
        self.skipped.values().sum()
    }
}

fn list(m: &BTreeMap<String, usize>) -> String {
    m.iter()
        .map(|(k, v)| format!("{v} {k}"))
        .collect::<Vec<_>>()
        .join(", ")
}

impl fmt::Display for ReadSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "read {} samples", self.read_count())?;
        if !self.read.is_empty() {
            write!(f, " ({})", list(&self.read))?;
        }
        write!(f, ", skipped {}", self.skipped_count())?;
        if !self.skipped.is_empty() {
            write!(f, " ({})", list(&self.skipped))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_summary_line_says_what_was_read_and_skipped() {
        let mut s = ReadSummary::default();
        assert_eq!(s.to_string(), "read 0 samples, skipped 0");
        s.read(".npy");
        s.read(".npz");
        s.read(".npz");
        s.skip("no photo", "a 1: no a/images/1_undistorted.jpg".into());
        assert_eq!(
            s.to_string(),
            "read 3 samples (1 .npy, 2 .npz), skipped 1 (1 no photo)"
        );
        assert_eq!(s.details.len(), 1);
    }
}
