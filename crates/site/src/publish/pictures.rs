//! A sample's pictures, made only where they are missing or older than
//! their sources, so a rerun over an unchanged dataset decodes nothing and
//! a killed run resumes where it stopped. Everything is decoded before
//! anything is written, so a sample with one bad file gets no new pictures
//! and can be left out whole. Which pictures a sample has depends on
//! whether the site copies the dataset's photo or links it
//! ([`PictureSet`]).

use std::path::{Path, PathBuf};

use mapit_core::{BevMask, VisibilityMask};
use mapit_dataset::mask::{decode_semantic, decode_visibility};
use mapit_dataset::MaskFormat;
use serde::{Deserialize, Serialize};

use super::disk::Disk;
use super::error::PublishError;
use super::output::Output;
use crate::config::SiteConfig;
use crate::dataset::Sample;
use crate::images;
use crate::urls::{image_path, ImageKind};

/// Where a sample's pictures come from in the dataset.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SampleSources {
    /// The photo (JPEG).
    pub image: PathBuf,
    /// The semantic mask and how it is stored.
    pub mask: (PathBuf, MaskFormat),
    /// The visibility mask, where there is one (then
    /// [`Sample::has_visibility`] is set).
    pub flood: Option<(PathBuf, MaskFormat)>,
}

/// Which pictures the site makes of each sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PictureSet {
    /// A site published alone: the gallery thumbnail, the sample page's
    /// photo (the dataset's bytes where they fit the page), the mask, its
    /// preview with legend and the visibility mask.
    Copies,
    /// A site published beside its dataset, whose sample pages show the
    /// dataset's own photo ([`SiteConfig::dataset_url`]): a gallery-sized
    /// thumbnail and palette PNGs of the mask and the visibility mask,
    /// which the sample page shows too.
    ForLinks,
}

impl PictureSet {
    /// The pictures `cfg`'s pages show.
    pub fn of(cfg: &SiteConfig) -> PictureSet {
        if cfg.dataset_url.is_some() {
            PictureSet::ForLinks
        } else {
            PictureSet::Copies
        }
    }

    /// The pictures `sample` has on the site.
    pub fn kinds(self, sample: &Sample) -> impl Iterator<Item = ImageKind> + '_ {
        ImageKind::ALL.into_iter().filter(move |&k| match k {
            ImageKind::Photo | ImageKind::Preview => self == PictureSet::Copies,
            ImageKind::Visibility => sample.has_visibility,
            ImageKind::Thumb | ImageKind::Mask => true,
        })
    }
}

/// A sample's masks, decoded once for its pictures and for whatever else
/// the caller counts in them (the overview's class frequencies).
#[derive(Clone, Debug)]
pub struct Masks {
    /// The semantic mask.
    pub mask: BevMask,
    /// The visibility mask, where the dataset has one.
    pub visibility: Option<VisibilityMask>,
}

/// Whether `out` exists and is at least as new as every input that exists.
fn fresh(disk: &dyn Disk, out: &Path, inputs: &[&Path]) -> bool {
    let Some(o) = disk.modified(out) else {
        return false;
    };
    inputs
        .iter()
        .all(|i| disk.modified(i).is_none_or(|t| t <= o))
}

impl Output<'_> {
    /// Reads and decodes `sources`' masks, naming the file that fails.
    pub fn read_masks(&self, sources: &SampleSources) -> Result<Masks, PublishError> {
        let (path, format) = &sources.mask;
        let mask =
            decode_semantic(&self.read(path)?, *format).map_err(|source| PublishError::Mask {
                path: path.clone(),
                source,
            })?;
        let visibility = match &sources.flood {
            Some((path, format)) => Some(decode_visibility(&self.read(path)?, *format).map_err(
                |source| PublishError::Mask {
                    path: path.clone(),
                    source,
                },
            )?),
            None => None,
        };
        Ok(Masks { mask, visibility })
    }

    /// Makes `sample`'s pictures of `set` from `sources`, where they are
    /// missing or older than their sources (all of them with `overwrite`);
    /// `masks`, where the caller has decoded them already, spare decoding
    /// them again. Returns whether it wrote any.
    pub fn pictures_of(
        &self,
        sample: &Sample,
        sources: &SampleSources,
        set: PictureSet,
        masks: Option<&Masks>,
        overwrite: bool,
    ) -> Result<bool, PublishError> {
        let path = |k| {
            self.root()
                .join(image_path(&sample.place, &sample.view.id, k))
        };
        let copies = set == PictureSet::Copies;
        let fresh = |k, inputs: &[&Path]| !overwrite && fresh(self.disk, &path(k), inputs);
        let photo_ok = fresh(ImageKind::Thumb, &[&sources.image])
            && (!copies || fresh(ImageKind::Photo, &[&sources.image]));
        let mask_path = sources.mask.0.as_path();
        let flood_path = sources.flood.as_ref().map(|f| f.0.as_path());
        let mask_inputs: Vec<&Path> = [Some(mask_path), flood_path]
            .into_iter()
            .flatten()
            .collect();
        let mask_ok = fresh(ImageKind::Mask, &mask_inputs)
            && (!copies || fresh(ImageKind::Preview, &mask_inputs))
            && flood_path.is_none_or(|f| fresh(ImageKind::Visibility, &[f]));
        if photo_ok && mask_ok {
            return Ok(false);
        }
        let photo_error = |source| PublishError::Photo {
            path: sources.image.clone(),
            source,
        };
        // The thumbnail, and the page's photo where the site copies it.
        let photos = if photo_ok {
            None
        } else {
            let bytes = self.read(&sources.image)?;
            Some(if copies {
                let set = images::photo_and_thumbnail(&bytes).map_err(photo_error)?;
                (set.thumb, Some(set.photo))
            } else {
                (images::thumbnail(&bytes).map_err(photo_error)?, None)
            })
        };
        let read;
        let masks = match (mask_ok, masks) {
            (true, _) => None,
            (false, Some(m)) => Some(m),
            (false, None) => {
                read = self.read_masks(sources)?;
                Some(&read)
            }
        };
        self.create_dir(
            path(ImageKind::Thumb)
                .parent()
                .expect("image paths have a directory"),
        )?;
        if let Some((thumb, photo)) = photos {
            self.write(&path(ImageKind::Thumb), &thumb)?;
            if let Some(photo) = photo {
                self.write(&path(ImageKind::Photo), &photo)?;
            }
        }
        if let Some(Masks { mask, visibility }) = masks {
            let vis = visibility.as_ref();
            let picture = |k: ImageKind, made: Result<Vec<u8>, crate::SiteError>| {
                made.map_err(|source| PublishError::Picture {
                    path: path(k),
                    source,
                })
            };
            let (mask_png, vis_png) = if copies {
                (images::mask_png(mask, vis), vis.map(images::visibility_png))
            } else {
                (
                    images::mask_png_indexed(mask, vis),
                    vis.map(images::visibility_png_indexed),
                )
            };
            self.write(&path(ImageKind::Mask), &picture(ImageKind::Mask, mask_png)?)?;
            if copies {
                self.write(
                    &path(ImageKind::Preview),
                    &images::preview_png(mask, vis, &sample.view.id),
                )?;
            }
            if let Some(v) = vis_png {
                self.write(
                    &path(ImageKind::Visibility),
                    &picture(ImageKind::Visibility, v)?,
                )?;
            }
        }
        Ok(true)
    }

    /// Records `sample`'s pictures of `set` as produced by this run, so
    /// the sweep keeps them; only for samples that are on the site.
    pub fn expect_pictures_of(&self, sample: &Sample, set: PictureSet) {
        for k in set.kinds(sample) {
            self.expect(image_path(&sample.place, &sample.view.id, k));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::mem_disk::MemDisk;
    use super::*;
    use crate::dataset::View;
    use mapit_core::mask::{MASK_SIZE, NUM_CLASSES};
    use mapit_core::npy::{encode, Dtype};
    use mapit_core::BevMask;
    use mapit_photo::Rgb8Image;

    fn sample(id: &str) -> Sample {
        Sample {
            place: "p".into(),
            view: View {
                id: id.into(),
                ..View::default()
            },
            ..Sample::default()
        }
    }

    fn sources(disk: &MemDisk, id: &str, photo: &[u8]) -> SampleSources {
        let src = SampleSources {
            image: PathBuf::from(format!("/data/p/images/{id}_undistorted.jpg")),
            mask: (
                PathBuf::from(format!("/data/p/semantic_masks/{id}.npy")),
                MaskFormat::Npy,
            ),
            flood: None,
        };
        disk.add(&src.image, photo);
        let mask = BevMask::new();
        let shape = [MASK_SIZE, MASK_SIZE, NUM_CLASSES];
        disk.add(&src.mask.0, &encode(Dtype::Bool, &shape, mask.as_bytes()));
        src
    }

    #[test]
    fn pictures_are_made_once_and_again_only_where_a_source_is_newer() {
        let disk = MemDisk::default();
        let img = Rgb8Image::new(64, 48, [90, 120, 30].repeat(64 * 48)).unwrap();
        let jpeg = images::encode_jpeg(&img, 90).unwrap();
        let src = sources(&disk, "1", &jpeg);
        let s = sample("1");
        let out = Output::claim(&disk, Path::new("/site")).unwrap();
        let at = |k| disk.modified(&Path::new("/site").join(image_path("p", "1", k)));
        assert!(out
            .pictures_of(&s, &src, PictureSet::Copies, None, false)
            .unwrap());
        for k in PictureSet::Copies.kinds(&s) {
            assert!(at(k).is_some(), "{k:?}");
        }
        assert_eq!(at(ImageKind::Visibility), None);
        assert!(
            !out.pictures_of(&s, &src, PictureSet::Copies, None, false)
                .unwrap(),
            "all fresh"
        );
        let (thumb, mask) = (at(ImageKind::Thumb), at(ImageKind::Mask));
        let bytes = disk.read(&src.mask.0).unwrap();
        disk.add(&src.mask.0, &bytes);
        assert!(out
            .pictures_of(&s, &src, PictureSet::Copies, None, false)
            .unwrap());
        assert_eq!(
            at(ImageKind::Thumb),
            thumb,
            "the photo is older than its pictures"
        );
        assert!(at(ImageKind::Mask) > mask);
        let mask = at(ImageKind::Mask);
        assert!(out
            .pictures_of(&s, &src, PictureSet::Copies, None, true)
            .unwrap());
        assert!(at(ImageKind::Thumb) > thumb && at(ImageKind::Mask) > mask);
    }

    #[test]
    fn a_sample_with_a_bad_file_gets_no_pictures() {
        let disk = MemDisk::default();
        let src = sources(&disk, "2", b"\xFF\xD8 not a JPEG");
        let out = Output::claim(&disk, Path::new("/site")).unwrap();
        let e = out
            .pictures_of(&sample("2"), &src, PictureSet::Copies, None, false)
            .unwrap_err();
        assert!(
            matches!(&e, PublishError::Photo { path, .. } if *path == src.image),
            "{e:?}"
        );
        assert!(!disk.dirs().contains(Path::new("/site/img/p")));
    }
}
