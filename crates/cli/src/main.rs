//! `mapit`: the command-line data engine.
//!
//! Each subcommand lives in its own module and owns its I/O; the libraries
//! it calls (`mapit-osm`, `mapit-bev`, `mapit-core`) never touch the file
//! system or the network. `curate` hands its I/O to `mapit-engine`, the
//! one library that does.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

use verbosity::Verbosity;

mod bev_cmd;
mod curate_cmd;
mod dataset_walk;
mod demo;
mod download;
mod eval;
#[cfg(feature = "fixtures")]
mod fixtures_cmd;
// Atomic writes and file reads that name the file; their errors convert into
// `anyhow` at each `?`.
use mapit_fsio as fsio;
mod image_io;
mod poses;
mod predict;
mod site_cmd;
mod stats_cmd;
mod verbosity;
mod weights_cmd;
mod weights_file;

/// Bird's-eye-view map data from OpenStreetMap and street photos.
#[derive(Parser, Debug)]
#[command(name = "mapit", version, about, long_about = None, propagate_version = true)]
struct Cli {
    /// Print less: no progress bars, only errors.
    #[arg(short, long, global = true)]
    quiet: bool,
    /// Print more detail (repeat for even more).
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    verbose: u8,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Render BEV semantic masks and visibility masks for poses over OSM data.
    Bev(bev_cmd::BevArgs),
    /// Turn a list of places into a MIA-compatible FPV/BEV dataset
    /// (Nominatim, Mapillary, Overpass; resumable, see docs/curate.md).
    Curate(curate_cmd::CurateArgs),
    /// Render previews for sample poses over the bundled Helsinki extract.
    Demo(demo::DemoArgs),
    /// Predict a BEV map from one photo with MIA's Mapper model.
    Predict(predict::PredictArgs),
    /// Per-class IoU of predictions against a dataset's masks.
    Eval(eval::EvalArgs),
    /// Dataset statistics: the paper's Table 1 row, yields, class frequencies.
    Stats(stats_cmd::StatsArgs),
    /// Write the static dataset site: overview, map, galleries, a page per sample.
    Site(site_cmd::SiteArgs),
    /// Convert or inspect model weights.
    #[command(subcommand)]
    Weights(weights_cmd::WeightsCmd),
    /// Local stand-ins for the web services, answering from fixtures
    /// (only in builds with the `fixtures` feature: tests and demos).
    #[cfg(feature = "fixtures")]
    #[command(subcommand)]
    Fixtures(fixtures_cmd::FixturesCmd),
    /// Print a built-in style file, to read or to copy and edit.
    Style {
        /// `mapit` or `mia-2024`.
        #[arg(default_value = "mapit")]
        name: String,
    },
}

fn print_style(name: &str) -> anyhow::Result<bool> {
    let text = match name {
        "mapit" => mapit_bev::style::MAPIT_TOML,
        "mia-2024" | "mia" => mapit_bev::style::MIA_2024_TOML,
        other => anyhow::bail!("unknown style {other:?} (built in: mapit, mia-2024)"),
    };
    print!("{text}");
    Ok(true)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let v = Verbosity {
        quiet: cli.quiet,
        verbose: cli.verbose,
    };
    let result = match cli.command {
        Command::Bev(args) => bev_cmd::run(args, v),
        Command::Curate(args) => curate_cmd::run(args, v),
        Command::Demo(args) => demo::run(args, v),
        Command::Predict(args) => predict::run(args, v),
        Command::Eval(args) => eval::run(args, v),
        Command::Stats(args) => stats_cmd::run(args, v),
        Command::Site(args) => site_cmd::run(args, v),
        Command::Weights(cmd) => weights_cmd::run(cmd, v),
        #[cfg(feature = "fixtures")]
        Command::Fixtures(cmd) => fixtures_cmd::run(cmd),
        Command::Style { name } => print_style(&name),
    };
    match result {
        Ok(true) => ExitCode::SUCCESS,
        // Ran to the end, but some items failed (already reported).
        Ok(false) => ExitCode::from(1),
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}
