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
