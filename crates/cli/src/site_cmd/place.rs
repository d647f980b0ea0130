//! One place of `mapit site`: its samples found and read, each sample's
//! masks decoded once for its pictures and the overview's class counts
//! (not at all where the place's counts are known from the last run and
//! its pictures are fresh),
//! its pages rendered and written in parallel, its folders swept, and the
//! record a later run keeps instead of reading the place again. One place's
//! samples are in memory at a time.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::Result;
use indicatif::{ProgressBar, ProgressStyle};
use mapit_dataset::layout::Place;
use mapit_dataset::Splits;
use mapit_site::dataset::{Sample, UNASSIGNED};
use mapit_site::pages::DatasetFiles;
use mapit_site::publish::{
    Output, PictureSet, PlacePlan, PlaceRecord, PlanSample, PublishError, SampleSources,
};
use mapit_site::SiteConfig;
use mapit_stats::classes::ClassStats;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::dataset_walk::{self, ReadSummary};
use crate::stats_cmd::{self, PlaceShare};
use crate::verbosity::Verbosity;

/// One sample and where its files are.
struct Item {
    sample: Sample,
    sources: SampleSources,
    /// How its masks are stored, for the summary.
    format: String,
}

/// What the site keeps of a place between runs besides what its pages
/// need: enough to make the overview and report again without reading the
/// place.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub(super) struct PlaceExtra {
    /// Its share of the statistics, or why they could not be computed.
    pub(super) stats: Option<Result<PlaceShare, String>>,
    /// Samples read, by mask format.
    pub(super) read: BTreeMap<String, usize>,
    /// Samples left out, by reason.
    pub(super) skipped: BTreeMap<String, usize>,
    /// Every warning and error it printed, to print again when it is kept.
    pub(super) messages: Vec<String>,
    /// Samples the split file does not list.
    pub(super) unlisted: usize,
}

/// What publishing one place needs of the run.
pub(super) struct PlaceJob<'a> {
    pub(super) out: &'a Output<'a>,
    pub(super) cfg: &'a SiteConfig,
    pub(super) set: PictureSet,
    pub(super) split_names: &'a [String],
    pub(super) dataset: &'a Path,
    pub(super) overwrite: bool,
    pub(super) v: Verbosity,
}

/// What publishing a place did, for the run's report.
pub(super) struct Made {
    pub(super) new_pictures: usize,
    pub(super) removed: usize,
}

impl PlaceJob<'_> {
    /// Makes one place's pictures and pages, sweeps its folders and
    /// returns its record: the samples of one place in memory at a time.
    /// `known`: its statistics as the last run found them in the same
    /// inputs, which are then not counted again.
    pub(super) fn publish(
        &self,
        place: &Place,
        splits: Option<&Splits>,
        inputs: String,
        known: Option<Result<PlaceShare, String>>,
    ) -> Result<(PlaceRecord<PlaceExtra>, Made)> {
        let out = self.out;
        let name = place.name();
        let mut extra = PlaceExtra::default();
        let mut read = ReadSummary::default();
        // Printed with the place's record, now and on reruns that keep it.
        let say = |extra: &mut PlaceExtra, m: String| extra.messages.push(m);
        let found = match dataset_walk::place_samples(place, &mut read) {
            Ok(f) => Some(f),
            Err(e) => {
                extra.stats = Some(Err(format!("{e:#}")));
                read.skip("unreadable dump.json", format!("{e:#}; place {name}"));
                None
            }
        };
        for d in &read.details {
            say(&mut extra, format!("error: {d}; sample left out"));
        }
        let Some(found) = found else {
            (extra.read, extra.skipped) = (read.read, read.skipped);
            let plan = PlacePlan::new(self.cfg, self.split_names, &name, []);
            let removed = out.finish_place(&name)?;
            let rec = PlaceRecord {
                inputs,
                index: plan.index(),
                extra,
            };
            return Ok((
                rec,
                Made {
                    new_pictures: 0,
                    removed,
                },
            ));
        };
        let meta = match stats_cmd::place_metadata(place) {
            Ok(m) => m,
            Err(e) => {
                say(
                    &mut extra,
                    format!("warning: {e:#}; place {name} shown without camera metadata"),
                );
                extra.stats = Some(Err(format!("{e:#}")));
                None
            }
        };
        // Counted here unless known (or not computable).
        let mut share = match (&extra.stats, known) {
            // Already failed (the metadata).
            (Some(_), _) => None,
            (None, Some(k)) => {
                extra.stats = Some(k);
                None
            }
            (None, None) => match stats_cmd::place_share(place, &found, meta.as_ref()) {
                Ok(s) => Some(s),
                Err(e) => {
                    extra.stats = Some(Err(format!("{e:#}")));
                    None
                }
            },
        };
        let items: Vec<Item> = found
            .samples
            .into_iter()
            .map(|f| {
                let split = splits
                    .and_then(|s| s.stage(&name, &f.view.id))
                    .unwrap_or(UNASSIGNED)
                    .to_string();
                let format = f.format();
                Item {
                    sample: Sample {
                        place: name.clone(),
                        split,
                        meta: meta.as_ref().and_then(|m| m.get(&f.view.id).cloned()),
                        has_visibility: f.flood.is_some(),
                        view: f.view,
                    },
                    sources: SampleSources {
                        image: f.image,
                        mask: f.mask,
                        flood: f.flood,
                    },
                    format,
                }
            })
            .collect();
        extra.unlisted = if splits.is_some() {
            items
                .iter()
                .filter(|i| i.sample.split == UNASSIGNED)
                .count()
        } else {
            0
        };

        // Pictures, in parallel, each sample's masks decoded once for its
        // pictures and the class counts; a sample whose files do not read
        // is dropped. Without counts to make, masks are read only for
        // pictures that are not fresh.
        let counting = share.is_some();
        let bar = progress(self.v, items.len() as u64, &format!("samples of {name}"));
        let results: Vec<(Result<bool, PublishError>, Option<ClassStats>)> = items
            .par_iter()
            .map(|it| {
                let masks = counting.then(|| out.read_masks(&it.sources)).transpose();
                let counts = masks.as_ref().ok().and_then(Option::as_ref).map(|m| {
                    let mut c = ClassStats::default();
                    stats_cmd::count_classes(
                        &mut c,
                        &it.sample.view,
                        &m.mask,
                        m.visibility.as_ref(),
                    );
                    c
                });
                let r = masks.and_then(|m| {
                    out.pictures_of(
                        &it.sample,
                        &it.sources,
                        self.set,
                        m.as_ref(),
                        self.overwrite,
                    )
                });
                bar.inc(1);
                (r, counts)
            })
            .collect();
        bar.finish_and_clear();
        let mut kept = Vec::with_capacity(items.len());
        let mut new_pictures = 0;
        for (it, (r, counts)) in items.into_iter().zip(results) {
            if let (Some(share), Some(c)) = (&mut share, counts) {
                share.class_counts.merge(&c);
            }
            match r {
                Ok(wrote) => {
                    new_pictures += usize::from(wrote);
                    kept.push(it);
                }
                Err(e) => {
                    let e = anyhow::Error::from(e);
                    read.skip("unreadable", format!("{e:#}"));
                    say(
                        &mut extra,
                        format!(
                            "error: {} {}: {e:#}; sample left out",
                            it.sample.place, it.sample.view.id
                        ),
                    );
                }
            }
        }
        if extra.stats.is_none() {
            extra.stats = share.map(Ok);
        }
        // The read summary counts what the site shows, by format.
        let mut shown = BTreeMap::new();
        for it in &kept {
            *shown.entry(it.format.clone()).or_default() += 1;
        }
        (extra.read, extra.skipped) = (shown, read.skipped);

        let files: Vec<Option<DatasetFiles>> = kept
            .iter()
            .map(|it| (self.set == PictureSet::ForLinks).then(|| self.dataset_files(&it.sources)))
            .collect();
        let plan = PlacePlan::new(
            self.cfg,
            self.split_names,
            &name,
            kept.iter().zip(&files).map(|(it, f)| PlanSample {
                sample: &it.sample,
                files: f.as_ref(),
            }),
        );
        // Rendered and written in parallel, job by job: a city of 200,000
        // samples makes as many pages.
        (0..plan.jobs()).into_par_iter().try_for_each(|job| {
            plan.render(job)
                .iter()
                .try_for_each(|f| out.put(&f.path, &f.bytes))
        })?;
        for it in &kept {
            out.expect_pictures_of(&it.sample, self.set);
        }
        let removed = out.finish_place(&name)?;
        let rec = PlaceRecord {
            inputs,
            index: plan.index(),
            extra,
        };
        Ok((
            rec,
            Made {
                new_pictures,
                removed,
            },
        ))
    }

    /// A sample's files as paths inside the dataset, for the links.
    fn dataset_files(&self, sources: &SampleSources) -> DatasetFiles {
        let rel = |p: &Path| {
            p.strip_prefix(self.dataset)
                .unwrap_or(p)
                .components()
                .map(|c| c.as_os_str().to_string_lossy().into_owned())
                .collect::<Vec<_>>()
                .join("/")
        };
        DatasetFiles {
            photo: rel(&sources.image),
            mask: rel(&sources.mask.0),
            visibility: sources.flood.as_ref().map(|f| rel(&f.0)),
        }
    }
}

/// A bar of `n` steps, hidden with `-q`.
fn progress(v: Verbosity, n: u64, what: &str) -> ProgressBar {
    let bar = if v.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(n)
    };
    bar.set_style(
        ProgressStyle::with_template(&format!(
            "{{spinner}} {{bar:40}} {{pos}}/{{len}} {what}  eta {{eta}}"
        ))
        .expect("valid template"),
    );
    bar
}
