//! What `mapit site` decides from before reading any place: the digests
//! that tell whether a place, or every page, must be made again, and
//! where the pages of a site that links its dataset find it.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use mapit_dataset::layout::{curate, MaskKind, Place};
use mapit_dataset::{Splits, TableFile};
use mapit_site::publish::Fingerprint;
use mapit_site::urls::dataset_link;
use mapit_site::SiteConfig;

use super::local_disk::LocalDisk;
use crate::verbosity::Verbosity;

/// The relative URL from the site's root to the dataset's, for
/// `--link-dataset`, checked before anything is written. Refused where the
/// two share no folder but the file system's root, which no published
/// site reaches; a site outside the dataset gets a note naming the folder
/// to publish with both inside.
pub(super) fn link_to_dataset(dataset: &Path, out: &Path, v: Verbosity) -> Result<String> {
    let (d, o) = (resolve(dataset)?, resolve(out)?);
    let link = dataset_link(&o, &d).with_context(|| {
        format!(
            "--link-dataset: write the site inside the dataset (-o {}/site) or beside it, or leave --link-dataset out to copy the pictures",
            d.display()
        )
    })?;
    if !link.inside && !v.quiet {
        eprintln!(
            "note: sample pages link the dataset's files through {}: they resolve where {} is published (or copied) whole, the site and the dataset keeping their places in it",
            link.url,
            link.shared.display()
        );
    }
    Ok(link.url)
}

/// `path` made absolute with every link resolved, for a `path` that may
/// not exist yet: its nearest existing ancestor resolved, the rest added.
fn resolve(path: &Path) -> Result<PathBuf> {
    let abs =
        std::path::absolute(path).with_context(|| format!("cannot resolve {}", path.display()))?;
    let mut rest = Vec::new();
    let mut at = abs.as_path();
    loop {
        if let Ok(real) = at.canonicalize() {
            return Ok(rest.iter().rev().fold(real, |p, n| p.join(n)));
        }
        match (at.parent(), at.file_name()) {
            (Some(parent), Some(name)) => {
                rest.push(name.to_owned());
                at = parent;
            }
            _ => bail!("cannot resolve {}", path.display()),
        }
    }
}

/// A digest of the build of mapit that runs (by its executable's size and
/// time): what it found in a place (its statistics) is kept while neither
/// it nor the place's inputs change, and its pages may differ from
/// another build's.
pub(super) fn reader_fingerprint() -> String {
    let mut f = Fingerprint::default();
    if let Ok(exe) = std::env::current_exe() {
        f.file(&LocalDisk, &exe);
    }
    f.finish()
}

/// A digest of everything every page depends on: the settings, the splits
/// and the build of mapit that renders them (`reader`: a rebuilt binary
/// makes every place again).
pub(super) fn settings_fingerprint(
    cfg: &SiteConfig,
    split_names: &[String],
    reader: &str,
) -> String {
    let mut f = Fingerprint::default();
    f.text(&format!("{cfg:?}"))
        .text(&split_names.join("\n"))
        .text(reader);
    f.finish()
}

/// A digest of a place's inputs: its tables and records by size and time,
/// its folders of photos and masks by time (which every file added,
/// removed or renamed into them changes: mapit writes every file that
/// way), and its lines of the split file.
pub(super) fn place_fingerprint(place: &Place, splits: Option<&Splits>) -> String {
    let mut f = Fingerprint::default();
    let disk = &LocalDisk;
    f.file(disk, &place.dump())
        .file(disk, &place.images_dir())
        .file(disk, &place.mask_dir(MaskKind::Semantic))
        .file(disk, &place.mask_dir(MaskKind::Visibility));
    for t in [
        TableFile::ImageMetadataFilteredProcessed,
        TableFile::ImagePoints,
        TableFile::ImageMetadata,
    ] {
        f.file(disk, &place.table(t));
    }
    for name in [
        curate::YIELDS_FILE,
        curate::FILTER_REPORT_FILE,
        curate::KEYFRAMES_FILE,
    ] {
        f.file(disk, &place.file(name));
    }
    if let Some(s) = splits {
        let name = place.name();
        for stage in &s.stages {
            f.text(stage);
            for id in s.ids(stage, &name).unwrap_or_default() {
                f.text(id);
            }
        }
    }
    f.finish()
}
