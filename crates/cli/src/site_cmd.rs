//! `mapit site`: the static dataset site for a dataset in MIA's layout.
//!
//! This module does the file walking: it finds the places, reads their
//! `dump.json`, metadata table and masks, makes the pictures in parallel,
//! and writes what `mapit-site` renders. Every write is atomic and pages
//! are only rewritten when their bytes change, pictures only when their
//! sources are newer, so a rerun over an unchanged dataset rewrites
//! nothing, and a killed run resumes. Files of an earlier run that the
//! dataset no longer produces (a sample gone, fewer pages) are removed, so
//! the output is the same as a fresh run's.
//!
//! A sample whose photo, mask or visibility mask is missing or unreadable
//! is reported (naming the file) and left out; the rest of the site is
//! still written, and the exit status is 1.

use std::collections::{BTreeMap, HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use anyhow::{bail, Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use mapit_core::BevClass;
use mapit_dataset::layout;
use mapit_dataset::mask::{decode_semantic, decode_visibility};
use mapit_dataset::tables::parse_metadata;
use mapit_dataset::{MaskFormat, Splits, TableFile};
use mapit_site::dataset::{Sample, UNASSIGNED};
use mapit_site::images;
use mapit_site::mapdata::{points_js, MapPoint};
use mapit_site::pages::{self, GalleryItem, GalleryRef, MapPlace, SampleNav};
use mapit_site::paginate::{Pagination, DEFAULT_PER_PAGE};
use mapit_site::splits::{order_splits, split_color};
use mapit_site::summary::{PlaceSummary, Summary};
use mapit_site::svg::{points_plot, PlotPoint};
use mapit_site::urls::{
    gallery_path, image_path, plot_path, points_path, sample_path, ImageKind, APP_DIR,
    APP_URL_IN_SITE,
};
use mapit_site::{SiteConfig, TileSource};
use rayon::prelude::*;

use crate::dataset_walk::{self, ReadSummary};
use crate::{fsio, stats_cmd, Verbosity};

/// Arguments of `mapit site`.
#[derive(Args, Debug)]
pub struct SiteArgs {
    /// The dataset directory (one sub-directory per place, MIA's layout).
    pub dataset: PathBuf,
    /// Where to write the site (created; an existing directory must be
    /// empty or an earlier `mapit site` output).
    #[arg(short, long, value_name = "DIR")]
    pub out: PathBuf,
    /// Split file `{stage: {scene: [ids]}}` (default: `<dataset>/splits.json`
    /// as `mapit curate` writes it, else every `<place>/split.json`; without
    /// any, every sample is "unassigned").
    #[arg(long, value_name = "FILE")]
    pub split: Option<PathBuf>,
    /// Samples per gallery page.
    #[arg(long, default_value_t = DEFAULT_PER_PAGE)]
    pub per_page: usize,
    /// Site title (default: the dataset directory's name).
    #[arg(long)]
    pub title: Option<String>,
    /// Leave the optional map tile layer out: the site then never contacts
    /// a tile server, and its Content-Security-Policy forbids it.
    #[arg(long)]
    pub no_tiles: bool,
    /// Raster tile URL template for the optional map layer.
    #[arg(long, default_value = "https://tile.openstreetmap.org/{z}/{x}/{y}.png")]
    pub tiles_url: String,
    /// The built browser app (trunk's `dist/` folder) to copy into the
    /// site's `app/`, so every sample page's "open in the app" link works
    /// wherever the site is hosted.
    #[arg(long, value_name = "DIR")]
    pub app: Option<PathBuf>,
    /// Where "open in the app" links go instead, relative to the site root
    /// unless absolute; `{id}` is replaced by the image id (e.g.
    /// `https://example.org/mapit/#image={id}`). Without it or `--app`,
    /// sample pages have no app link.
    #[arg(long, value_name = "URL")]
    pub app_url: Option<String>,
    /// Make every picture again, even where it is newer than its sources.
    #[arg(long)]
    pub overwrite: bool,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
}

/// Marks a directory as a `mapit site` output, so a rerun may clean it up
/// and a wrong `-o` never deletes someone's files.
const MARKER: &str = ".mapit-site";

/// The output directories whose files the site owns; anything in them that
/// this run did not produce is stale and removed.
const OWNED_DIRS: [&str; 6] = ["gallery", "samples", "img", "data", "assets", APP_DIR];

/// One sample and where its files are.
struct Item {
    sample: Sample,
    image: PathBuf,
    mask: (PathBuf, MaskFormat),
    flood: Option<(PathBuf, MaskFormat)>,
    /// How its masks are stored, for the summary.
    format: String,
}

/// Runs `mapit site`: `Ok(false)` when some samples were left out (each
/// reported), an error when the site cannot be written at all.
pub fn run(args: SiteArgs, v: Verbosity) -> Result<bool> {
    if let Some(n) = args.threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n.max(1))
            .build_global()
            .ok();
    }
    if !args.dataset.is_dir() {
        bail!("{} is not a directory", args.dataset.display());
    }
    if let Some(app) = &args.app {
        if !app.join("index.html").is_file() {
            bail!(
                "--app {}: no index.html there; give the folder trunk builds the app into (dist/)",
                app.display()
            );
        }
    }
    prepare_out(&args.out)?;
    let cfg = SiteConfig {
        title: args.title.clone().unwrap_or_else(|| {
            args.dataset
                .canonicalize()
                .ok()
                .and_then(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
                .unwrap_or_else(|| "mapit dataset".into())
        }),
        per_page: args.per_page.max(1),
        tiles: (!args.no_tiles).then(|| TileSource {
            url: args.tiles_url.clone(),
            attribution: TileSource::osm().attribution,
        }),
        app_url: args
            .app_url
            .clone()
            .or_else(|| args.app.as_ref().map(|_| APP_URL_IN_SITE.to_string())),
        generator: format!("mapit {}", env!("CARGO_PKG_VERSION")),
    };

    let splits = load_splits(&args)?;

    // The statistics of `mapit stats`; without them the rest of the site is
    // still worth having.
    let (summary, stats_error) = match stats_cmd::compute(&args.dataset) {
        Ok(s) => (Some(to_summary(&s)), None),
        Err(e) => {
            eprintln!("warning: statistics not computed: {e:#}");
            (None, Some(format!("{e:#}")))
        }
    };

    let mut read = ReadSummary::default();
    let mut items = collect(&args.dataset, splits.as_ref(), &mut read)?;
    for d in &read.details {
        eprintln!("error: {d}; sample left out");
    }
    if let Some(s) = &splits {
        let unlisted = items
            .iter()
            .filter(|i| i.sample.split == UNASSIGNED)
            .count();
        if unlisted > 0 && !v.quiet {
            eprintln!(
                "note: {unlisted} samples are not in the split file ({} stages: {}); shown as \"{UNASSIGNED}\"",
                s.stages.len(),
                s.stages.join(", ")
            );
        }
    }

    // Pictures, in parallel; a sample whose files do not read is dropped.
    let bar = progress(v, items.len() as u64, "samples");
    let written = AtomicUsize::new(0);
    let results: Vec<Result<()>> = items
        .par_iter()
        .map(|it| {
            let r = pictures(it, &args.out, args.overwrite);
            bar.inc(1);
            r.map(|w| {
                if w {
                    written.fetch_add(1, Ordering::Relaxed);
                }
            })
        })
        .collect();
    bar.finish_and_clear();
    let mut kept = Vec::with_capacity(items.len());
    for (it, r) in items.drain(..).zip(results) {
        match r {
            Ok(()) => {
                read.read(it.format);
                kept.push(it.sample)
            }
            Err(e) => {
                read.skip("unreadable", format!("{e:#}"));
                eprintln!(
                    "error: {} {}: {e:#}; sample left out",
                    it.sample.place, it.sample.view.id
                );
            }
        }
    }
    let skipped = read.skipped_count();
    let files = Files::new(&args.out);
    let pages_written = write_pages(
        &cfg,
        &kept,
        summary.as_ref(),
        stats_error.as_deref(),
        skipped,
        &files,
    )?;
    if let Some(app) = &args.app {
        copy_app(app, &files)?;
    }
    for s in &kept {
        for k in ImageKind::ALL {
            if k != ImageKind::Visibility || s.has_visibility {
                files.expect(image_path(&s.place, &s.view.id, k));
            }
        }
    }
    let removed = files.remove_stale()?;
    if !v.quiet {
        eprintln!(
            "site of {} samples in {} ({} with new pictures, {} pages rewritten, {} stale files removed, {} samples left out)",
            kept.len(),
            args.out.display(),
            written.load(Ordering::Relaxed),
            pages_written,
            removed,
            skipped
        );
        eprintln!("{read}");
        eprintln!("open {}", args.out.join("index.html").display());
    }
    Ok(skipped == 0)
}

/// The split file named on the command line, else the dataset's combined
/// `splits.json`, else the places' own `split.json` files merged.
fn load_splits(args: &SiteArgs) -> Result<Option<Splits>> {
    let read = |p: &Path| -> Result<Splits> {
        Splits::parse(&fsio::read(p)?).with_context(|| format!("{}", p.display()))
    };
    if let Some(p) = &args.split {
        return read(p).map(Some);
    }
    let combined = args.dataset.join(layout::SPLIT_FILE);
    if combined.is_file() {
        return read(&combined).map(Some);
    }
    let mut merged: Option<Splits> = None;
    let mut places: Vec<PathBuf> = std::fs::read_dir(&args.dataset)
        .with_context(|| format!("cannot read {}", args.dataset.display()))?
        .filter_map(|e| e.ok().map(|e| e.path().join(layout::PLACE_SPLIT_FILE)))
        .filter(|p| p.is_file())
        .collect();
    places.sort();
    for p in places {
        let s = read(&p)?;
        match &mut merged {
            Some(m) => m.merge(s),
            None => merged = Some(s),
        }
    }
    Ok(merged)
}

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

/// Creates the output directory, or checks that an existing one is empty or
/// an earlier site (whose stale files this run may then remove).
fn prepare_out(out: &Path) -> Result<()> {
    if out.exists() {
        let marker = out.join(MARKER);
        let empty = std::fs::read_dir(out)
            .with_context(|| format!("cannot read {}", out.display()))?
            .next()
            .is_none();
        if !empty && !marker.is_file() {
            bail!(
                "{} exists and is not a mapit site (no {MARKER} file): choose an empty or new directory",
                out.display()
            );
        }
    }
    fsio::create_dir(out)?;
    let marker = out.join(MARKER);
    if !marker.is_file() {
        fsio::write_atomic(&marker, b"Written by `mapit site`; files under gallery/, samples/, img/, data/, assets/ and app/ are replaced on every run.\n")?;
    }
    Ok(())
}

/// Finds every sample of every place: views of `dump.json` with their
/// photo and mask present. Missing files and unreadable `dump.json`s go to
/// `read` as skipped.
fn collect(dataset: &Path, splits: Option<&Splits>, read: &mut ReadSummary) -> Result<Vec<Item>> {
    let mut items = Vec::new();
    for place in dataset_walk::places(dataset)? {
        let found = match dataset_walk::place_samples(&place, read) {
            Ok(f) => f,
            Err(e) => {
                read.skip(
                    "unreadable dump.json",
                    format!("{e:#}; place {}", place.name()),
                );
                continue;
            }
        };
        let name = found.name;
        let meta_path = place.table(TableFile::ImageMetadataFilteredProcessed);
        let meta = if meta_path.is_file() {
            match fsio::read(&meta_path)
                .map_err(anyhow::Error::from)
                .and_then(|b| {
                    parse_metadata(&b).with_context(|| format!("{}", meta_path.display()))
                }) {
                Ok(m) => m,
                Err(e) => {
                    eprintln!("warning: {e:#}; place {name} shown without camera metadata");
                    HashMap::new()
                }
            }
        } else {
            HashMap::new()
        };
        for f in found.samples {
            let split = splits
                .and_then(|s| s.stage(&name, &f.view.id))
                .unwrap_or(UNASSIGNED)
                .to_string();
            let format = f.format();
            items.push(Item {
                sample: Sample {
                    place: name.clone(),
                    split,
                    meta: meta.get(&f.view.id).cloned(),
                    has_visibility: f.flood.is_some(),
                    view: f.view,
                },
                image: f.image,
                mask: f.mask,
                flood: f.flood,
                format,
            });
        }
    }
    Ok(items)
}

/// Whether `out` exists and is at least as new as every input that exists.
fn fresh(out: &Path, inputs: &[&Path]) -> bool {
    let mtime = |p: &Path| std::fs::metadata(p).and_then(|m| m.modified()).ok();
    let Some(o) = mtime(out) else { return false };
    inputs.iter().all(|i| mtime(i).is_none_or(|t| t <= o))
}

/// Makes a sample's pictures where they are missing or older than their
/// sources. Everything is decoded before anything is written, so a sample
/// with one bad file leaves no new pictures. Returns whether it wrote.
fn pictures(it: &Item, out: &Path, overwrite: bool) -> Result<bool> {
    let s = &it.sample;
    let path = |k| out.join(image_path(&s.place, &s.view.id, k));
    let photo_ok = !overwrite
        && fresh(&path(ImageKind::Thumb), &[&it.image])
        && fresh(&path(ImageKind::Photo), &[&it.image]);
    let mask_path = it.mask.0.as_path();
    let flood_path = it.flood.as_ref().map(|f| f.0.as_path());
    let sources: Vec<&Path> = [Some(mask_path), flood_path]
        .into_iter()
        .flatten()
        .collect();
    let mask_ok = !overwrite
        && [ImageKind::Mask, ImageKind::Preview]
            .iter()
            .all(|&k| fresh(&path(k), &sources))
        && flood_path.is_none_or(|f| fresh(&path(ImageKind::Visibility), &[f]));
    if photo_ok && mask_ok {
        return Ok(false);
    }
    let photos = if photo_ok {
        None
    } else {
        let bytes = fsio::read(&it.image)?;
        Some(
            images::photo_and_thumbnail(&bytes)
                .with_context(|| format!("{}", it.image.display()))?,
        )
    };
    let masks = if mask_ok {
        None
    } else {
        let (path, format) = &it.mask;
        let mask = decode_semantic(&fsio::read(path)?, *format)
            .with_context(|| format!("{}", path.display()))?;
        let vis = match &it.flood {
            Some((path, format)) => Some(
                decode_visibility(&fsio::read(path)?, *format)
                    .with_context(|| format!("{}", path.display()))?,
            ),
            None => None,
        };
        Some((mask, vis))
    };
    fsio::create_dir(
        path(ImageKind::Thumb)
            .parent()
            .expect("image paths have a directory"),
    )?;
    if let Some(p) = photos {
        fsio::write_atomic(&path(ImageKind::Thumb), &p.thumb)?;
        fsio::write_atomic(&path(ImageKind::Photo), &p.photo)?;
    }
    if let Some((mask, vis)) = masks {
        fsio::write_atomic(
            &path(ImageKind::Mask),
            &images::mask_png(&mask, vis.as_ref())?,
        )?;
        fsio::write_atomic(
            &path(ImageKind::Preview),
            &images::preview_png(&mask, vis.as_ref(), &s.view.id),
        )?;
        if let Some(v) = &vis {
            fsio::write_atomic(&path(ImageKind::Visibility), &images::visibility_png(v)?)?;
        }
    }
    Ok(true)
}

/// The files of this run, for writing only what changed and removing what
/// an earlier run left that this one did not produce. Shared by the
/// threads that write pages.
struct Files {
    root: PathBuf,
    expected: Mutex<HashSet<String>>,
    written: AtomicUsize,
}

impl Files {
    fn new(root: &Path) -> Files {
        Files {
            root: root.to_path_buf(),
            expected: Mutex::new(HashSet::new()),
            written: AtomicUsize::new(0),
        }
    }

    fn expect(&self, rel: String) {
        self.expected
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .insert(rel);
    }

    /// Writes `bytes` at `rel` unless the file already holds them (so a
    /// rerun leaves modification times, and caches, alone).
    fn put(&self, rel: &str, bytes: &[u8]) -> Result<()> {
        let p = self.root.join(rel);
        self.expect(rel.to_string());
        if std::fs::read(&p).is_ok_and(|old| old == bytes) {
            return Ok(());
        }
        fsio::create_dir(p.parent().expect("site paths have a directory"))?;
        fsio::write_atomic(&p, bytes)?;
        self.written.fetch_add(1, Ordering::Relaxed);
        Ok(())
    }

    /// Removes files under the owned directories that this run did not
    /// produce, then directories left empty. Returns how many files went.
    fn remove_stale(&self) -> Result<usize> {
        let expected = self.expected.lock().unwrap_or_else(|e| e.into_inner());
        let mut removed = 0;
        for d in OWNED_DIRS {
            let dir = self.root.join(d);
            if dir.is_dir() {
                removed += self.sweep(&dir, &expected)?;
                // Gone entirely when nothing is left (an app no longer
                // copied), as a fresh run would not make it.
                if std::fs::read_dir(&dir).is_ok_and(|mut r| r.next().is_none()) {
                    std::fs::remove_dir(&dir)
                        .with_context(|| format!("cannot remove {}", dir.display()))?;
                }
            }
        }
        Ok(removed)
    }

    fn sweep(&self, dir: &Path, expected: &HashSet<String>) -> Result<usize> {
        let mut removed = 0;
        for e in std::fs::read_dir(dir).with_context(|| format!("cannot read {}", dir.display()))? {
            let p = e?.path();
            if p.is_dir() {
                removed += self.sweep(&p, expected)?;
                if std::fs::read_dir(&p).is_ok_and(|mut r| r.next().is_none()) {
                    std::fs::remove_dir(&p)
                        .with_context(|| format!("cannot remove {}", p.display()))?;
                }
                continue;
            }
            let rel = p
                .strip_prefix(&self.root)
                .ok()
                .and_then(|r| r.to_str())
                .map(|r| r.replace(std::path::MAIN_SEPARATOR, "/"));
            if rel.is_some_and(|r| !expected.contains(&r)) {
                std::fs::remove_file(&p)
                    .with_context(|| format!("cannot remove {}", p.display()))?;
                removed += 1;
            }
        }
        Ok(removed)
    }
}

/// Copies the built app (every file under `dir`) into the site's
/// [`APP_DIR`], through [`Files::put`]: unchanged files are left alone and
/// files of an earlier app are swept with the rest. Directories reached
/// through a symbolic link are not walked (no loops).
fn copy_app(dir: &Path, files: &Files) -> Result<()> {
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).with_context(|| format!("cannot read {}", d.display()))? {
            let e = e.with_context(|| format!("cannot read {}", d.display()))?;
            let p = e.path();
            if e.file_type().is_ok_and(|t| t.is_dir()) {
                stack.push(p);
                continue;
            }
            let rel = p
                .strip_prefix(dir)
                .ok()
                .and_then(|r| r.to_str())
                .with_context(|| format!("{}: the app's file names must be UTF-8", p.display()))?
                .replace(std::path::MAIN_SEPARATOR, "/");
            files.put(&format!("{APP_DIR}/{rel}"), &fsio::read(&p)?)?;
        }
    }
    Ok(())
}

/// Samples grouped by place and split, in display order: by capture time,
/// then id.
fn groups(samples: &[Sample]) -> BTreeMap<(String, String), Vec<&Sample>> {
    let mut g: BTreeMap<(String, String), Vec<&Sample>> = BTreeMap::new();
    for s in samples {
        g.entry((s.place.clone(), s.split.clone()))
            .or_default()
            .push(s);
    }
    for v in g.values_mut() {
        v.sort_by(|a, b| {
            (a.capture_time_ms().unwrap_or(i64::MAX), &a.view.id)
                .cmp(&(b.capture_time_ms().unwrap_or(i64::MAX), &b.view.id))
        });
    }
    g
}

fn write_pages(
    cfg: &SiteConfig,
    samples: &[Sample],
    summary: Option<&Summary>,
    stats_error: Option<&str>,
    skipped: usize,
    files: &Files,
) -> Result<usize> {
    let split_names = order_splits(samples.iter().map(|s| s.split.as_str()));
    let groups = groups(samples);
    let mut gallery_refs = Vec::new();
    // Places in name order, and within each its splits in display order.
    let places: Vec<String> = {
        let mut p: Vec<String> = samples.iter().map(|s| s.place.clone()).collect();
        p.sort();
        p.dedup();
        p
    };
    for place in &places {
        for split in &split_names {
            let Some(list) = groups.get(&(place.clone(), split.clone())) else {
                continue;
            };
            gallery_refs.push(GalleryRef {
                place: place.clone(),
                split: split.clone(),
                count: list.len(),
            });
            let p = Pagination::new(list.len(), cfg.per_page);
            // Rendered and written in parallel, one page at a time: a
            // million samples make a million sample pages.
            (1..=p.pages()).into_par_iter().try_for_each(|page| {
                let items: Vec<GalleryItem> = list[p.range(page)]
                    .iter()
                    .map(|s| GalleryItem::of(s))
                    .collect();
                let html = pages::gallery_page(cfg, place, split, &p, page, &items);
                files.put(&gallery_path(place, split, page), html.as_bytes())
            })?;
            (0..list.len()).into_par_iter().try_for_each(|i| {
                let nav = SampleNav {
                    prev: i.checked_sub(1).map(|j| list[j].view.id.clone()),
                    next: list.get(i + 1).map(|s| s.view.id.clone()),
                    gallery_page: p.page_of(i),
                };
                let html = pages::sample_page(cfg, list[i], &nav);
                files.put(&sample_path(place, &list[i].view.id), html.as_bytes())
            })?;
        }
    }
    // The map: points and a static plot per place.
    let split_index: HashMap<&str, usize> = split_names
        .iter()
        .enumerate()
        .map(|(i, n)| (n.as_str(), i))
        .collect();
    let series: Vec<(&str, &str)> = split_names
        .iter()
        .enumerate()
        .map(|(i, n)| (n.as_str(), split_color(n, i)))
        .collect();
    let mut map_places = Vec::new();
    for place in &places {
        let mut pts: Vec<MapPoint> = Vec::new();
        for split in &split_names {
            for s in groups
                .get(&(place.clone(), split.clone()))
                .into_iter()
                .flatten()
            {
                if let (Some(lat), Some(lon)) = (s.view.lat, s.view.lon) {
                    pts.push(MapPoint {
                        id_slug: mapit_site::escape::slug(&s.view.id),
                        split: split_index[s.split.as_str()],
                        lat,
                        lon,
                    });
                }
            }
        }
        if pts.is_empty() {
            continue;
        }
        let js = points_js(place, &mapit_site::escape::slug(place), &split_names, &pts);
        files.put(&points_path(place), js.as_bytes())?;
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
        files.put(&plot_path(place), svg.as_bytes())?;
        map_places.push(MapPlace {
            name: place.clone(),
            count: pts.len(),
        });
    }
    let split_counts: Vec<(String, usize)> = split_names
        .iter()
        .map(|n| (n.clone(), samples.iter().filter(|s| &s.split == n).count()))
        .collect();
    files.put(
        "map.html",
        pages::map_page(cfg, &map_places, &split_counts).as_bytes(),
    )?;
    files.put(
        "index.html",
        pages::overview_page(cfg, summary, stats_error, &gallery_refs, skipped).as_bytes(),
    )?;
    for (path, bytes) in mapit_site::assets::static_files(&split_names) {
        files.put(path, &bytes)?;
    }
    Ok(files.written.load(Ordering::Relaxed))
}

/// `mapit stats`' numbers in the site's terms.
fn to_summary(s: &stats_cmd::DatasetStats) -> Summary {
    Summary {
        locations: s.locations,
        area_km2: s.area_km2,
        pairs: s.pairs,
        camera_models: s.camera_models,
        camera_types: s.camera_types.clone(),
        places: s
            .places
            .iter()
            .map(|p| PlaceSummary {
                name: p.name.clone(),
                pairs: p.pairs,
                area_km2: p.area_km2,
                yields: p.yields.clone(),
            })
            .collect(),
        class_frequency: BevClass::ALL
            .map(|c| s.class_frequency.get(c.name()).copied().unwrap_or(0.0)),
        weights: s.class_weights.clone(),
        camera_model_histogram: s.camera_model_histogram.clone(),
        capture_year_histogram: s.capture_year_histogram.clone(),
    }
}
