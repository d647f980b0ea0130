//! What the site of a set of samples consists of, all at once: every
//! place's files ([`PlacePlan`]), then the site-wide ones ([`SitePages`]).
//! The files are numbered so the caller can render and write them in any
//! order and in parallel; each is rendered from the plan alone. This holds
//! every sample; `mapit site` makes a place at a time with the same two
//! parts, so its memory stays one place's.

use std::collections::BTreeMap;

use super::place::{PlaceIndex, PlacePlan, PlanSample};
use super::site_file::SiteFile;
use super::site_pages::SitePages;
use crate::dataset::Sample;
use crate::splits::order_splits;
use crate::summary::Summary;
use crate::SiteConfig;

/// A run of consecutive job numbers that render the same kind of file.
#[derive(Clone, Copy, Debug)]
enum Part {
    /// The pages of a place, one job a page.
    Pages(usize),
    /// The map points and plot of a place, one job a place.
    Data,
    /// The map page.
    Map,
    /// The overview page.
    Overview,
    /// The stylesheet, scripts and vendored files, one job for all.
    Assets,
}

/// Every page of a site and what it is rendered from.
pub struct SitePlan<'a> {
    cfg: &'a SiteConfig,
    summary: Option<&'a Summary>,
    stats_error: Option<&'a str>,
    skipped: usize,
    split_names: Vec<String>,
    /// By place name.
    places: Vec<PlacePlan<'a>>,
    indexes: Vec<PlaceIndex>,
    /// `(first job, part)`, by first job.
    parts: Vec<(usize, Part)>,
    jobs: usize,
}

impl<'a> SitePlan<'a> {
    /// The site of `samples`; `summary` (or why there is none,
    /// `stats_error`) and the count of samples left out go on the
    /// overview.
    pub fn new(
        cfg: &'a SiteConfig,
        samples: &'a [Sample],
        summary: Option<&'a Summary>,
        stats_error: Option<&'a str>,
        skipped: usize,
    ) -> SitePlan<'a> {
        let split_names = order_splits(samples.iter().map(|s| s.split.as_str()));
        let mut by_place: BTreeMap<&str, Vec<PlanSample<'a>>> = BTreeMap::new();
        for s in samples {
            by_place
                .entry(s.place.as_str())
                .or_default()
                .push(PlanSample {
                    sample: s,
                    files: None,
                });
        }
        let places: Vec<PlacePlan<'a>> = by_place
            .into_iter()
            .map(|(place, list)| PlacePlan::new(cfg, &split_names, place, list))
            .collect();
        let indexes = places.iter().map(PlacePlan::index).collect();
        let mut parts = Vec::new();
        let mut jobs = 0;
        let mut part = |part: Part, n: usize| {
            parts.push((jobs, part));
            jobs += n;
        };
        for (i, p) in places.iter().enumerate() {
            part(Part::Pages(i), p.page_jobs());
        }
        part(Part::Data, places.len());
        part(Part::Map, 1);
        part(Part::Overview, 1);
        part(Part::Assets, 1);
        SitePlan {
            cfg,
            summary,
            stats_error,
            skipped,
            split_names,
            places,
            indexes,
            parts,
            jobs,
        }
    }

    /// How many jobs make the site: render each of `0..jobs()`.
    pub fn jobs(&self) -> usize {
        self.jobs
    }

    fn site_pages(&self) -> SitePages<'_> {
        SitePages {
            cfg: self.cfg,
            split_names: &self.split_names,
            places: &self.indexes,
            summary: self.summary,
            stats_error: self.stats_error,
            skipped: self.skipped,
        }
    }

    /// The files of job `job` (a job may make none, one or several).
    ///
    /// # Panics
    /// When `job` is not below [`SitePlan::jobs`].
    pub fn render(&self, job: usize) -> Vec<SiteFile> {
        assert!(job < self.jobs, "job {job} of {}", self.jobs);
        let at = self.parts.partition_point(|(first, _)| *first <= job) - 1;
        let (first, part) = self.parts[at];
        let i = job - first;
        match part {
            Part::Pages(p) => self.places[p].render(i),
            Part::Data => {
                let p = &self.places[i];
                p.render(p.page_jobs())
            }
            Part::Map => vec![self.site_pages().map()],
            Part::Overview => vec![self.site_pages().overview()],
            Part::Assets => self.site_pages().assets(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::assets::static_files;
    use crate::dataset::View;

    fn sample(place: &str, split: &str, id: &str, t: i64, at: Option<(f64, f64)>) -> Sample {
        Sample {
            place: place.into(),
            split: split.into(),
            view: View {
                id: id.into(),
                capture_time_ms: Some(t),
                lat: at.map(|a| a.0),
                lon: at.map(|a| a.1),
                ..View::default()
            },
            ..Sample::default()
        }
    }

    #[test]
    fn every_file_once_in_display_order() {
        let cfg = SiteConfig {
            per_page: 2,
            ..SiteConfig::default()
        };
        let samples = [
            sample("b", "train", "3", 30, Some((60.0, 24.0))),
            sample("b", "train", "1", 10, Some((60.0, 24.1))),
            sample("b", "train", "2", 20, None),
            sample("b", "val", "4", 0, None),
            sample("a", "unassigned", "5", 0, None),
        ];
        let plan = SitePlan::new(&cfg, &samples, None, Some("no statistics"), 1);
        let files: Vec<SiteFile> = (0..plan.jobs()).flat_map(|j| plan.render(j)).collect();
        let paths: Vec<&str> = files.iter().map(|f| f.path.as_str()).collect();
        let mut want = vec![
            "gallery/a/unassigned/1.html",
            "samples/a/5.html",
            "gallery/b/train/1.html",
            "gallery/b/train/2.html",
            "samples/b/1.html",
            "samples/b/2.html",
            "samples/b/3.html",
            "gallery/b/val/1.html",
            "samples/b/4.html",
            // Place a has no positions: no points, no plot.
            "data/points-b.js",
            "data/plot-b.svg",
            "map.html",
            "index.html",
        ];
        let assets = static_files(&plan.split_names);
        want.extend(assets.iter().map(|(p, _)| *p));
        assert_eq!(paths, want);
        // Sample pages link their neighbours in capture order.
        let page_2 = String::from_utf8(files[5].bytes.clone()).unwrap();
        assert!(
            page_2.contains(r#"<a rel="prev" href="1.html">"#),
            "{page_2}"
        );
        assert!(
            page_2.contains(r#"<a rel="next" href="3.html">"#),
            "{page_2}"
        );
    }
}
