//! `mapit bev`: masks for a list of poses over one OSM file.

use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::LazyLock;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use mapit_bev::visibility::visibility_mask;
use mapit_bev::{BevRenderer, DrivingSide, Scratch, Style};
use mapit_core::mask::{MASK_SIZE, NUM_CLASSES};
use mapit_core::npy::{self, Dtype};
use mapit_core::{BevMask, Pose};
use mapit_dataset::layout::{mask_file, MaskFormat, MaskKind};
use rayon::prelude::*;

use crate::{fsio, poses, verbosity::Verbosity};

/// Arguments of `mapit bev`.
#[derive(Args, Debug)]
pub struct BevArgs {
    /// OSM data: OSM XML (API 0.6 or Overpass), Overpass JSON, or PBF.
    #[arg(long, value_name = "FILE")]
    pub osm: PathBuf,
    /// JSON array of {"id", "lat", "lon", "heading"} (degrees clockwise from north).
    #[arg(long, value_name = "FILE", required_unless_present = "bench")]
    pub poses: Option<PathBuf>,
    /// Output directory: semantic_masks/ID.npy, flood_fill/ID.npy, preview/ID.png.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Built-in style (`mapit`, `mia-2024`) or a style TOML file.
    #[arg(long, default_value = "mapit")]
    pub style: String,
    /// Infer sidewalks on roads whose tags do not say.
    #[arg(long)]
    pub infer_sidewalks: bool,
    /// Side traffic keeps to (for inferred sidewalks of one-way roads).
    #[arg(long, value_enum)]
    pub driving_side: Option<Side>,
    /// Also write a colour PNG with a legend per pose.
    #[arg(long)]
    pub preview: bool,
    /// Keep ways that cross the edge of an extract, with the nodes that are
    /// present (by default they are skipped and counted).
    #[arg(long)]
    pub keep_partial_ways: bool,
    /// Rasteriser: `coverage` (exact area, fast, the default) or `tiny-skia`
    /// (tiny-skia's supersampled fill, the reference).
    #[arg(long, value_enum, default_value = "coverage")]
    pub rasterizer: RasterizerArg,
    /// Render again even where all outputs exist.
    #[arg(long)]
    pub overwrite: bool,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Benchmark: render N poses spread over the data's roads (instead of
    /// --poses), write everything, and print load time and masks per second.
    #[arg(long, value_name = "N")]
    pub bench: Option<usize>,
}

/// Rasteriser on the command line.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum RasterizerArg {
    /// Exact-area coverage accumulation.
    Coverage,
    /// tiny-skia's anti-aliased fill.
    TinySkia,
}

/// Driving side on the command line.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum Side {
    /// Traffic keeps right.
    Right,
    /// Traffic keeps left.
    Left,
}

struct Outcome {
    written: bool,
}

pub fn run(args: BevArgs, v: Verbosity) -> Result<bool> {
    if let Some(n) = args.threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n.max(1))
            .build_global()
            .ok();
    }
    let threads = rayon::current_num_threads();
    let style = Style::load(&args.style, |p| std::fs::read_to_string(p))?;
    let mut options = style.options;
    if args.infer_sidewalks {
        options.infer_sidewalks = true;
    }
    if let Some(side) = args.driving_side {
        options.driving_side = match side {
            Side::Right => DrivingSide::Right,
            Side::Left => DrivingSide::Left,
        };
    }

    let t_load = Instant::now();
    let bytes = fsio::read(&args.osm)?;
    let t_parse = Instant::now();
    let read_options = mapit_osm::ReadOptions {
        keep_partial_ways: args.keep_partial_ways,
    };
    let data = mapit_osm::read_any_with(&bytes, &read_options)
        .with_context(|| format!("{}", args.osm.display()))?;
    let parse_s = t_parse.elapsed().as_secs_f64();
    let t_scene = Instant::now();
    let mut renderer = BevRenderer::new(&data, style, Some(options))
        .with_context(|| format!("{}", args.osm.display()))?;
    renderer.set_rasterizer(match args.rasterizer {
        RasterizerArg::Coverage => mapit_bev::Rasterizer::Coverage,
        RasterizerArg::TinySkia => mapit_bev::Rasterizer::TinySkia,
    });
    let scene_s = t_scene.elapsed().as_secs_f64();
    let load_s = t_load.elapsed().as_secs_f64();
    let stats = &renderer.scene().stats;
    let st = &data.stats;
    let dropped = st.ways_missing_nodes.saturating_sub(st.partial_ways);
    if dropped > 0 && !v.quiet {
        let hint = if args.keep_partial_ways {
            "fewer than two of their nodes are in the data"
        } else {
            "they reference missing nodes; see --keep-partial-ways"
        };
        eprintln!(
            "warning: {}: skipped {dropped} ways: {hint}",
            args.osm.display()
        );
    }
    if st.partial_ways > 0 && v.verbose > 0 {
        eprintln!(
            "{}: kept {} ways that cross the extract's edge, clipped to their present nodes",
            args.osm.display(),
            st.partial_ways
        );
    }
    if v.verbose > 0 {
        eprintln!(
            "{}: {} nodes, {} ways, {} relations; style {}: {} shapes, {:?}",
            args.osm.display(),
            data.nodes.len(),
            data.ways.len(),
            data.relations.len(),
            renderer.style().name,
            renderer.scene().shapes.len(),
            stats
        );
    }

    let (poses, bad) = match (&args.poses, args.bench) {
        (_, Some(n)) => (poses::on_roads(&data, n), Vec::new()),
        (Some(p), None) => {
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("cannot read {}", p.display()))?;
            poses::parse(&text, &p.display().to_string())?
        }
        (None, None) => bail!("give --poses or --bench"),
    };
    drop(data);
    for b in &bad {
        eprintln!(
            "error: pose #{}{}: {}",
            b.index,
            b.id.as_deref()
                .map(|id| format!(" ({id})"))
                .unwrap_or_default(),
            b.reason
        );
    }

    let dirs = [
        args.out.join(MaskKind::Semantic.dir()),
        args.out.join(MaskKind::Visibility.dir()),
        args.out.join("preview"),
    ];
    fsio::create_dir(&dirs[0])?;
    fsio::create_dir(&dirs[1])?;
    if args.preview {
        fsio::create_dir(&dirs[2])?;
    }

    let bar = if v.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(poses.len() as u64)
    };
    bar.set_style(
        ProgressStyle::with_template("{spinner} {bar:40} {pos}/{len} masks  {per_sec}  eta {eta}")
            .expect("valid template"),
    );
    let (t_render, t_flood, t_write) = (AtomicU64::new(0), AtomicU64::new(0), AtomicU64::new(0));
    let seed = renderer.style().visibility_seed;
    let t_run = Instant::now();
    let results: Vec<(String, Result<Outcome>)> = poses
        .par_iter()
        .map_init(
            || (Scratch::default(), BevMask::new()),
            |(scratch, mask), pose| {
                let r = render_one(
                    &renderer,
                    pose,
                    scratch,
                    mask,
                    &dirs,
                    &args,
                    seed,
                    [&t_render, &t_flood, &t_write],
                );
                bar.inc(1);
                (pose.id.clone(), r)
            },
        )
        .collect();
    let run_s = t_run.elapsed().as_secs_f64();
    bar.finish_and_clear();

    let mut failed = bad.len();
    let mut written = 0;
    for (id, r) in &results {
        match r {
            Ok(o) => written += o.written as usize,
            Err(e) => {
                failed += 1;
                eprintln!("error: pose {id}: {e:#}");
            }
        }
    }
    let skipped = results.len() - written - (failed - bad.len());
    if !v.quiet {
        eprintln!(
            "{} masks written, {} already there, {} failed, in {:.2} s ({} threads) to {}",
            written,
            skipped,
            failed,
            run_s,
            threads,
            args.out.display()
        );
    }
    if args.bench.is_some() {
        let ns = |a: &AtomicU64| a.load(Ordering::Relaxed) as f64 / 1e9;
        let n = written.max(1) as f64;
        println!(
            "mapit bev --bench: {} poses over {}",
            poses.len(),
            args.osm.display()
        );
        println!("  style                {}", renderer.style().name);
        println!(
            "  city load            {:.1} ms (parse {:.1} ms, style+index {:.1} ms), {} shapes",
            load_s * 1e3,
            parse_s * 1e3,
            scene_s * 1e3,
            renderer.scene().shapes.len()
        );
        println!(
            "  wall time            {:.3} s on {} threads",
            run_s, threads
        );
        println!("  masks/s              {:.0}", n / run_s);
        println!("  masks/s per core     {:.0}", n / run_s / threads as f64);
        println!(
            "  CPU per mask         {:.3} ms = render {:.3} + visibility {:.3} + encode/write {:.3}",
            (ns(&t_render) + ns(&t_flood) + ns(&t_write)) / n * 1e3,
            ns(&t_render) / n * 1e3,
            ns(&t_flood) / n * 1e3,
            ns(&t_write) / n * 1e3
        );
    }
    Ok(failed == 0)
}

/// The `.npy` headers of every mask file: the same bytes for every pose.
static SEMANTIC_HEADER: LazyLock<Vec<u8>> =
    LazyLock::new(|| npy::header(Dtype::Bool, &[MASK_SIZE, MASK_SIZE, NUM_CLASSES]));
static FLOOD_HEADER: LazyLock<Vec<u8>> =
    LazyLock::new(|| npy::header(Dtype::U8, &[MASK_SIZE, MASK_SIZE]));

#[allow(clippy::too_many_arguments)]
fn render_one(
    renderer: &BevRenderer,
    pose: &Pose,
    scratch: &mut Scratch,
    mask: &mut BevMask,
    dirs: &[PathBuf; 3],
    args: &BevArgs,
    seed: u64,
    timers: [&AtomicU64; 3],
) -> Result<Outcome> {
    let sem = dirs[0].join(mask_file(&pose.id, MaskFormat::Npy));
    let flood = dirs[1].join(mask_file(&pose.id, MaskFormat::Npy));
    let preview = dirs[2].join(format!("{}.png", pose.id));
    if !args.overwrite && sem.exists() && flood.exists() && (!args.preview || preview.exists()) {
        return Ok(Outcome { written: false });
    }
    let t0 = Instant::now();
    renderer.render_into(pose, scratch, mask)?;
    let t1 = Instant::now();
    let vis = visibility_mask(mask, seed);
    let t2 = Instant::now();
    fsio::write_atomic_parts(&sem, &[&SEMANTIC_HEADER, mask.as_bytes()])?;
    fsio::write_atomic_parts(&flood, &[&FLOOD_HEADER, &vis.data])?;
    if args.preview {
        let title = format!("{} {}", renderer.style().name, pose.id);
        fsio::write_atomic(
            &preview,
            &mapit_bev::preview::preview_png(mask, Some(&vis), &title),
        )?;
    }
    let t3 = Instant::now();
    let add =
        |a: &AtomicU64, d: std::time::Duration| a.fetch_add(d.as_nanos() as u64, Ordering::Relaxed);
    add(timers[0], t1 - t0);
    add(timers[1], t2 - t1);
    add(timers[2], t3 - t2);
    Ok(Outcome { written: true })
}
