//! One place's part of the site: its gallery pages and a page per sample
//! (per split, in capture order), its map points and its position plot.
//! A run makes the site a place at a time, so it holds one place's samples
//! at once; what the site-wide pages need of a place is its small
//! [`PlaceIndex`], which a later run can keep instead of the place.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::site_file::SiteFile;
use crate::dataset::Sample;
use crate::escape::slug;
use crate::mapdata::{place_points, MapPoint};
use crate::pages::{self, DatasetFiles, GalleryItem, SampleNav};
use crate::paginate::Pagination;
use crate::splits::{order_splits, split_color};
use crate::svg::{points_plot, PlotPoint};
use crate::urls::{
    gallery_path, plot_path, points_path, points_tile_path, points_tiles_dir, sample_path,
};
use crate::SiteConfig;

/// A sample as a plan takes it: the sample, and where the site links the
/// dataset, its files there.
#[derive(Clone, Copy, Debug)]
pub struct PlanSample<'a> {
    /// The sample.
    pub sample: &'a Sample,
    /// Its files in the dataset, for a site that links them
    /// ([`SiteConfig::dataset_url`]).
    pub files: Option<&'a DatasetFiles>,
}

/// What the site-wide pages (overview, map) need of a place.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PlaceIndex {
    /// The place's name.
    pub name: String,
    /// Samples per split, in display order; splits without samples are
    /// left out.
    pub splits: Vec<(String, usize)>,
    /// Samples with a position, which the map shows.
    pub positions: usize,
}

/// The samples of the place in one split, in display order.
struct Group<'a> {
    split: String,
    samples: Vec<PlanSample<'a>>,
    pagination: Pagination,
}

/// A run of consecutive job numbers that render the same kind of file.
#[derive(Clone, Copy, Debug)]
enum Part {
    /// The gallery pages of a group, one job a page.
    Galleries(usize),
    /// The sample pages of a group, one job a sample.
    Samples(usize),
    /// The map points and the plot, the last job.
    Data,
}

/// Every file of one place and what it is rendered from. The files are
/// numbered so the caller can render and write them in any order and in
/// parallel; the pages come first ([`PlacePlan::page_jobs`]), the map data
/// last.
pub struct PlacePlan<'a> {
    cfg: &'a SiteConfig,
    place: String,
    /// Every split name in colour order: the site's, then any other this
    /// place has.
    split_names: Vec<String>,
    /// By split in display order.
    groups: Vec<Group<'a>>,
    /// `(first job, part)`, by first job.
    parts: Vec<(usize, Part)>,
    jobs: usize,
}

impl<'a> PlacePlan<'a> {
    /// The files of `place` for `samples` (all of that place). Splits are
    /// shown, and coloured, in the order of `split_names` (the site's, so
    /// colours agree across places); a split missing from it goes after.
    pub fn new(
        cfg: &'a SiteConfig,
        split_names: &[String],
        place: &str,
        samples: impl IntoIterator<Item = PlanSample<'a>>,
    ) -> PlacePlan<'a> {
        let mut by_split: BTreeMap<&'a str, Vec<PlanSample<'a>>> = BTreeMap::new();
        for s in samples {
            by_split.entry(s.sample.split.as_str()).or_default().push(s);
        }
        let mut names = split_names.to_vec();
        names.extend(order_splits(
            by_split
                .keys()
                .copied()
                .filter(|k| !split_names.iter().any(|n| n == k)),
        ));
        let mut groups = Vec::new();
        for split in &names {
            if let Some(mut list) = by_split.remove(split.as_str()) {
                list.sort_by_key(|s| {
                    (
                        s.sample.capture_time_ms().unwrap_or(i64::MAX),
                        s.sample.view.id.as_str(),
                    )
                });
                groups.push(Group {
                    split: split.clone(),
                    pagination: Pagination::new(list.len(), cfg.per_page),
                    samples: list,
                });
            }
        }
        let mut parts = Vec::new();
        let mut jobs = 0;
        for (i, g) in groups.iter().enumerate() {
            parts.push((jobs, Part::Galleries(i)));
            jobs += g.pagination.pages();
            parts.push((jobs, Part::Samples(i)));
            jobs += g.samples.len();
        }
        parts.push((jobs, Part::Data));
        jobs += 1;
        PlacePlan {
            cfg,
            place: place.to_string(),
            split_names: names,
            groups,
            parts,
            jobs,
        }
    }

    /// How many jobs make the place: render each of `0..jobs()`.
    pub fn jobs(&self) -> usize {
        self.jobs
    }

    /// The jobs that make pages, `0..page_jobs()`; the one after them
    /// makes the map data.
    pub fn page_jobs(&self) -> usize {
        self.jobs - 1
    }

    /// What the site-wide pages need of the place.
    pub fn index(&self) -> PlaceIndex {
        PlaceIndex {
            name: self.place.clone(),
            splits: self
                .groups
                .iter()
                .map(|g| (g.split.clone(), g.samples.len()))
                .collect(),
            positions: self
                .groups
                .iter()
                .flat_map(|g| &g.samples)
                .filter(|s| s.sample.view.lat.is_some() && s.sample.view.lon.is_some())
                .count(),
        }
    }

    /// The files of job `job` (a job may make none, one or several).
    ///
    /// # Panics
    /// When `job` is not below [`PlacePlan::jobs`].
    pub fn render(&self, job: usize) -> Vec<SiteFile> {
        assert!(job < self.jobs, "job {job} of {}", self.jobs);
        let at = self.parts.partition_point(|(first, _)| *first <= job) - 1;
        let (first, part) = self.parts[at];
        let i = job - first;
        let file = |path: String, text: String| SiteFile {
            path,
            bytes: text.into_bytes(),
        };
        match part {
            Part::Galleries(g) => {
                let g = &self.groups[g];
                let page = i + 1;
                let items: Vec<GalleryItem> = g.samples[g.pagination.range(page)]
                    .iter()
                    .map(|s| GalleryItem::of(s.sample))
                    .collect();
                let html = pages::gallery_page(
                    self.cfg,
                    &self.place,
                    &g.split,
                    &g.pagination,
                    page,
                    &items,
                );
                vec![file(gallery_path(&self.place, &g.split, page), html)]
            }
            Part::Samples(g) => {
                let g = &self.groups[g];
                let nav = SampleNav {
                    prev: i
                        .checked_sub(1)
                        .map(|j| g.samples[j].sample.view.id.clone()),
                    next: g.samples.get(i + 1).map(|s| s.sample.view.id.clone()),
                    gallery_page: g.pagination.page_of(i),
                };
                let PlanSample { sample: s, files } = g.samples[i];
                let html = match files {
                    Some(f) => pages::linked_sample_page(self.cfg, s, &nav, f),
                    None => pages::sample_page(self.cfg, s, &nav),
                };
                vec![file(sample_path(&self.place, &s.view.id), html)]
            }
            Part::Data => self.data_files(),
        }
    }

    /// The map points of the place's samples that have a position, by
    /// split in display order.
    fn points(&self) -> Vec<MapPoint> {
        self.groups
            .iter()
            .flat_map(|g| {
                let split = self
                    .split_names
                    .iter()
                    .position(|n| *n == g.split)
                    .expect("every group's split is named");
                g.samples.iter().filter_map(move |s| {
                    let v = &s.sample.view;
                    let (lat, lon) = (v.lat?, v.lon?);
                    Some(MapPoint {
                        id_slug: slug(&v.id),
                        split,
                        lat,
                        lon,
                    })
                })
            })
            .collect()
    }

    /// The points script, its tiles and the static plot; nothing for a
    /// place without positions.
    fn data_files(&self) -> Vec<SiteFile> {
        let pts = self.points();
        if pts.is_empty() {
            return Vec::new();
        }
        let series: Vec<(&str, &str)> = self
            .split_names
            .iter()
            .enumerate()
            .map(|(i, n)| (n.as_str(), split_color(n, i)))
            .collect();
        let place = &self.place;
        let points = place_points(
            place,
            &slug(place),
            &self.split_names,
            &pts,
            &format!("{}/", points_tiles_dir(place)),
        );
        let plot: Vec<PlotPoint> = pts
            .iter()
            .map(|p| PlotPoint {
                lat: p.lat,
                lon: p.lon,
                series: p.split,
            })
            .collect();
        let svg = points_plot(
            &format!("Positions of the images of {place}"),
            &plot,
            &series,
            pages::PLOT_SIZE.0,
            pages::PLOT_SIZE.1,
        );
        let mut files = vec![
            SiteFile {
                path: points_path(place),
                bytes: points.script.into_bytes(),
            },
            SiteFile {
                path: plot_path(place),
                bytes: svg.into_bytes(),
            },
        ];
        files.extend(points.tiles.into_iter().enumerate().map(|(n, t)| SiteFile {
            path: points_tile_path(place, n),
            bytes: t.into_bytes(),
        }));
        files
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::View;

    fn sample(split: &str, id: &str, t: i64) -> Sample {
        Sample {
            place: "p".into(),
            split: split.into(),
            view: View {
                id: id.into(),
                capture_time_ms: Some(t),
                lat: Some(60.0 + t as f64 * 1e-4),
                lon: Some(24.0),
                ..View::default()
            },
            ..Sample::default()
        }
    }

    #[test]
    fn a_place_links_the_dataset_where_it_has_its_files() {
        let cfg = SiteConfig {
            dataset_url: Some("../".into()),
            ..SiteConfig::default()
        };
        let samples = [sample("val", "2", 2), sample("train", "1", 1)];
        let files = DatasetFiles {
            photo: "p/images/1_undistorted.jpg".into(),
            mask: "p/semantic_masks/1.npy".into(),
            visibility: None,
        };
        let splits = ["train".to_string(), "val".to_string()];
        let plan = PlacePlan::new(
            &cfg,
            &splits,
            "p",
            [
                PlanSample {
                    sample: &samples[0],
                    files: None,
                },
                PlanSample {
                    sample: &samples[1],
                    files: Some(&files),
                },
            ],
        );
        assert_eq!(plan.page_jobs(), 4);
        let paths: Vec<String> = (0..plan.jobs())
            .flat_map(|j| plan.render(j))
            .map(|f| f.path)
            .collect();
        assert_eq!(
            paths,
            [
                "gallery/p/train/1.html",
                "samples/p/1.html",
                "gallery/p/val/1.html",
                "samples/p/2.html",
                "data/points-p.js",
                "data/plot-p.svg"
            ]
        );
        let page = String::from_utf8(plan.render(1).remove(0).bytes).unwrap();
        assert!(
            page.contains(r#"src="../../../p/images/1_undistorted.jpg""#),
            "{page}"
        );
        assert!(page.contains(r#"href="../../../p/semantic_masks/1.npy""#));
        assert!(page.contains(r#"src="../../img/p/1.mask.png""#));
        assert!(!page.contains("photo.jpg") && !page.contains("preview.png"));
        assert_eq!(
            plan.index(),
            PlaceIndex {
                name: "p".into(),
                splits: vec![("train".into(), 1), ("val".into(), 1)],
                positions: 2,
            }
        );
    }
}
