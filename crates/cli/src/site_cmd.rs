//! `mapit site`: the static dataset site for a dataset in MIA's layout.
//!
//! This module parses the arguments, finds the places and their samples
//! (`dump.json`, the metadata table, the split file), makes the pictures
//! and pages in parallel and reports. What is written, kept and removed is
//! `mapit-site`'s publishing policy (`mapit_site::publish`): pages are only
//! rewritten when their bytes change, pictures only when their sources are
//! newer, so a rerun over an unchanged dataset rewrites nothing and a
//! killed run resumes; files of an earlier run that the dataset no longer
//! produces are removed. It works on the disk through [`LocalDisk`], where
//! every write is atomic.
//!
//! A sample whose photo, mask or visibility mask is missing or unreadable
//! is reported (naming the file) and left out; the rest of the site is
//! still written, and the exit status is 1.

mod inputs;
mod local_disk;
mod place;

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::Args;
use mapit_core::BevClass;
use mapit_dataset::layout;
use mapit_dataset::Splits;
use mapit_site::dataset::UNASSIGNED;
use mapit_site::paginate::DEFAULT_PER_PAGE;
use mapit_site::publish::{Output, PictureSet, PlaceIndex, SitePages, SiteState};
use mapit_site::splits::order_splits;
use mapit_site::summary::{PlaceSummary, Summary};
use mapit_site::urls::APP_URL_IN_SITE;
use mapit_site::{SiteConfig, TileSource};

use crate::dataset_walk::{self, ReadSummary};
use crate::stats_cmd::{self, PlaceShare};
use crate::{fsio, verbosity::Verbosity};
use inputs::{link_to_dataset, place_fingerprint, reader_fingerprint, settings_fingerprint};
use local_disk::LocalDisk;
use place::{PlaceExtra, PlaceJob};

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
    /// wherever the site is hosted. Its `_headers` (COOP/COEP, for the
    /// model's threads) is also written at the site's root for `/app/*`,
    /// for hosts that read one; elsewhere the app's service worker adds them.
    #[arg(long, value_name = "DIR")]
    pub app: Option<PathBuf>,
    /// Where "open in the app" links go instead, relative to the site root
    /// unless absolute; `{id}` is replaced by the image id (e.g.
    /// `https://example.org/mapit/#image={id}`). Without it or `--app`,
    /// sample pages have no app link.
    #[arg(long, value_name = "URL")]
    pub app_url: Option<String>,
    /// Link the dataset's own photos and masks from the sample pages
    /// instead of copying them, for a site published with its dataset
    /// (`-o <dataset>/site`): the site then makes only a gallery-sized
    /// thumbnail and small mask pictures per sample. The links are
    /// relative: they resolve where the site and the dataset keep their
    /// places (the dataset folder published, or copied, with the site in
    /// it). Refused where no relative link can reach the dataset.
    #[arg(long)]
    pub link_dataset: bool,
    /// Look at every place's files again, as if no earlier run had
    /// recorded them: a file rewritten in place (which leaves its folder's
    /// time alone, unlike mapit's own writes) is then seen.
    #[arg(long)]
    pub rescan: bool,
    /// Make every picture again, even where it is newer than its sources.
    #[arg(long)]
    pub overwrite: bool,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
}

/// What a run adds up over places, for its report.
#[derive(Default)]
struct Totals {
    read: ReadSummary,
    unlisted: usize,
    samples: usize,
    new_pictures: usize,
    removed: usize,
    kept_places: usize,
    /// Places made again under new settings from their recorded statistics.
    restyled_places: usize,
}

impl Totals {
    /// Adds a place's record, printing again what it reported.
    fn add(&mut self, index: &PlaceIndex, extra: &PlaceExtra) {
        for m in &extra.messages {
            eprintln!("{m}");
        }
        for (k, n) in &extra.read {
            *self.read.read.entry(k.clone()).or_default() += n;
        }
        for (k, n) in &extra.skipped {
            *self.read.skipped.entry(k.clone()).or_default() += n;
        }
        self.unlisted += extra.unlisted;
        self.samples += index.splits.iter().map(|(_, n)| n).sum::<usize>();
    }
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
    // Checked before anything is written.
    let dataset_url = if args.link_dataset {
        Some(link_to_dataset(&args.dataset, &args.out, v)?)
    } else {
        None
    };
    let out = Output::claim(&LocalDisk, &args.out)?;
    // What a killed run was writing at the top of the site (the state file,
    // the overview): the site's own folders are swept as they are done.
    fsio::sweep_temporaries_in(&args.out)?;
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
        dataset_url,
    };
    let set = PictureSet::of(&cfg);
    let splits = load_splits(&args)?;
    let split_names = site_splits(splits.as_ref());

    // What the last run made, unless told to look again: places whose
    // inputs are unchanged are kept whole under the same settings; under
    // others, by the same build, they keep what was found in them (their
    // statistics: their masks are not read again) and get new pages.
    let reader = reader_fingerprint();
    let settings = settings_fingerprint(&cfg, &split_names, &reader);
    let last: Option<SiteState<PlaceExtra>> = out.load_state();
    let overwrite = args.overwrite || last.as_ref().is_some_and(|l| l.pictures != set);
    let last = last.filter(|_| !args.rescan && !overwrite);
    let mut state = SiteState::resume(last, settings, reader, set);

    let mut totals = Totals::default();
    let mut seen = Vec::new();
    for place in dataset_walk::places(&args.dataset)? {
        let name = place.name();
        let inputs = place_fingerprint(&place, splits.as_ref());
        let kept = state.places.get(&name).filter(|r| r.inputs == inputs);
        if let Some(rec) = kept {
            out.keep_place(&name);
            totals.add(&rec.index, &rec.extra);
            totals.kept_places += 1;
        } else {
            let known = state
                .take_earlier(&name, &inputs)
                .and_then(|r| r.extra.stats);
            totals.restyled_places += usize::from(known.is_some());
            let job = PlaceJob {
                out: &out,
                cfg: &cfg,
                set,
                split_names: &split_names,
                dataset: &args.dataset,
                overwrite,
                v,
            };
            let (rec, made) = job.publish(&place, splits.as_ref(), inputs, known)?;
            totals.add(&rec.index, &rec.extra);
            totals.new_pictures += made.new_pictures;
            totals.removed += made.removed;
            state.places.insert(name.clone(), rec);
            // Recorded as soon as it is done: a killed run resumes here.
            out.save_state(&state)?;
        }
        seen.push(name);
    }
    state.finish(&seen);
    if let Some(s) = &splits {
        if totals.unlisted > 0 && !v.quiet {
            eprintln!(
                "note: {} samples are not in the split file ({} stages: {}); shown as \"{UNASSIGNED}\"",
                totals.unlisted,
                s.stages.len(),
                s.stages.join(", ")
            );
        }
    }

    // The site-wide pages, from what each place left on record.
    let indexes: Vec<PlaceIndex> = state.places.values().map(|r| r.index.clone()).collect();
    let shares: Result<Vec<PlaceShare>, String> = state
        .places
        .values()
        .map(|r| {
            r.extra
                .stats
                .clone()
                .unwrap_or_else(|| Err("no statistics recorded".into()))
        })
        .collect();
    // Without the statistics the rest of the site is still worth having.
    let (summary, stats_error) = match shares {
        Ok(shares) => (
            Some(to_summary(&stats_cmd::combine(
                shares,
                Vec::new(),
                ReadSummary::default(),
            ))),
            None,
        ),
        Err(e) => {
            eprintln!("warning: statistics not computed: {e}");
            (None, Some(e))
        }
    };
    let skipped = totals.read.skipped_count();
    let pages = SitePages {
        cfg: &cfg,
        split_names: &split_names,
        places: &indexes,
        summary: summary.as_ref(),
        stats_error: stats_error.as_deref(),
        skipped,
    };
    let mut files = vec![pages.map(), pages.overview()];
    files.extend(pages.assets());
    for f in &files {
        out.put(&f.path, &f.bytes)?;
    }
    let pages_written = out.written();
    if let Some(app) = &args.app {
        if let Some(w) = out.copy_app(app)? {
            eprintln!("warning: {w}");
        }
    }
    totals.removed += out.remove_stale()?;
    out.save_state(&state)?;
    if !v.quiet {
        eprintln!(
            "site of {} samples in {} ({} with new pictures, {} pages rewritten, {} stale files removed, {} samples left out; {} of {} places unchanged, {} given new pages from their records)",
            totals.samples,
            args.out.display(),
            totals.new_pictures,
            pages_written,
            totals.removed,
            skipped,
            totals.kept_places,
            seen.len(),
            totals.restyled_places,
        );
        eprintln!("{}", totals.read);
        eprintln!("open {}", args.out.join("index.html").display());
    }
    Ok(skipped == 0)
}

/// The splits the site shows, in display order, known before any place is
/// read so that every place colours them alike: the split file's stages,
/// and the samples it does not list.
fn site_splits(splits: Option<&Splits>) -> Vec<String> {
    let stages = splits.map(|s| s.stages.as_slice()).unwrap_or_default();
    order_splits(
        stages
            .iter()
            .map(String::as_str)
            .chain(std::iter::once(UNASSIGNED)),
    )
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
