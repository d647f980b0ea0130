//! The site-wide files: the overview, the map page and the static assets,
//! made from each place's [`PlaceIndex`] and the statistics, so a run
//! renders them without holding any place's samples, and a rerun without
//! reading the places it leaves as they were.

use super::place::PlaceIndex;
use super::site_file::SiteFile;
use crate::assets::static_files;
use crate::pages::{self, GalleryRef, MapPlace};
use crate::summary::Summary;
use crate::SiteConfig;

/// What the site-wide files are made from.
pub struct SitePages<'a> {
    /// The site's settings.
    pub cfg: &'a SiteConfig,
    /// Every split name in display and colour order.
    pub split_names: &'a [String],
    /// The places, in any order (they are shown by name).
    pub places: &'a [PlaceIndex],
    /// The statistics of the overview.
    pub summary: Option<&'a Summary>,
    /// Why there are none, where `summary` is `None`.
    pub stats_error: Option<&'a str>,
    /// Samples left out, for the overview's notice.
    pub skipped: usize,
}

impl SitePages<'_> {
    fn by_name(&self) -> Vec<&PlaceIndex> {
        let mut v: Vec<&PlaceIndex> = self.places.iter().collect();
        v.sort_by(|a, b| a.name.cmp(&b.name));
        v
    }

    /// `map.html`: the places with positions and the count of each split.
    pub fn map(&self) -> SiteFile {
        let places: Vec<MapPlace> = self
            .by_name()
            .into_iter()
            .filter(|p| p.positions > 0)
            .map(|p| MapPlace {
                name: p.name.clone(),
                count: p.positions,
            })
            .collect();
        let split_counts: Vec<(String, usize)> = self
            .split_names
            .iter()
            .map(|n| {
                let count = self
                    .places
                    .iter()
                    .flat_map(|p| &p.splits)
                    .filter(|(s, _)| s == n)
                    .map(|(_, c)| c)
                    .sum();
                (n.clone(), count)
            })
            .collect();
        SiteFile {
            path: "map.html".into(),
            bytes: pages::map_page(self.cfg, &places, &split_counts).into_bytes(),
        }
    }

    /// `index.html`: the statistics and every gallery.
    pub fn overview(&self) -> SiteFile {
        let refs: Vec<GalleryRef> = self
            .by_name()
            .into_iter()
            .flat_map(|p| {
                p.splits.iter().map(|(split, count)| GalleryRef {
                    place: p.name.clone(),
                    split: split.clone(),
                    count: *count,
                })
            })
            .collect();
        let html = pages::overview_page(
            self.cfg,
            self.summary,
            self.stats_error,
            &refs,
            self.skipped,
        );
        SiteFile {
            path: "index.html".into(),
            bytes: html.into_bytes(),
        }
    }

    /// The stylesheet, scripts and vendored files.
    pub fn assets(&self) -> Vec<SiteFile> {
        static_files(self.split_names)
            .into_iter()
            .map(|(path, bytes)| SiteFile {
                path: path.to_string(),
                bytes,
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;

    use super::*;
    use crate::dataset::{Sample, View};
    use crate::publish::place::{PlacePlan, PlanSample};
    use crate::splits::order_splits;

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
        // The whole site as `mapit site` makes it: each place's plan (the
        // places by name), then the site-wide files from their indexes.
        let split_names = order_splits(samples.iter().map(|s| s.split.as_str()));
        let mut by_place: BTreeMap<&str, Vec<PlanSample>> = BTreeMap::new();
        for s in &samples {
            by_place.entry(&s.place).or_default().push(PlanSample {
                sample: s,
                files: None,
            });
        }
        let places: Vec<PlacePlan> = by_place
            .into_iter()
            .map(|(place, list)| PlacePlan::new(&cfg, &split_names, place, list))
            .collect();
        let indexes: Vec<PlaceIndex> = places.iter().map(PlacePlan::index).collect();
        let site = SitePages {
            cfg: &cfg,
            split_names: &split_names,
            places: &indexes,
            summary: None,
            stats_error: Some("no statistics"),
            skipped: 1,
        };
        let mut files: Vec<SiteFile> = places
            .iter()
            .flat_map(|p| (0..p.page_jobs()).flat_map(|j| p.render(j)))
            .collect();
        files.extend(places.iter().flat_map(|p| p.render(p.page_jobs())));
        files.extend([site.map(), site.overview()]);
        files.extend(site.assets());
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
        let assets = static_files(&split_names);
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
