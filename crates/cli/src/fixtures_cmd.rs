//! `mapit fixtures serve`: the local stand-in of every web service, as a
//! process, for the browser app's end-to-end test and for trying `mapit
//! curate` offline. It is test tooling, so it is only in builds with the
//! `fixtures` feature (`cargo build -p mapit-cli --features fixtures`); the
//! shipped binary does not link the stand-in.

use clap::Subcommand;

/// `mapit fixtures …`
#[derive(Subcommand, Debug)]
pub enum FixturesCmd {
    /// Serve Nominatim, Mapillary (tiles, Graph API, images) and Overpass on
    /// 127.0.0.1 from a fixtures folder, until killed. Faults can be queued
    /// with `POST /_control/fault?service=graph&kind=429&times=2`.
    Serve {
        /// The fixtures folder (the repository keeps one in tests/fixtures).
        #[arg(long)]
        dir: std::path::PathBuf,
        /// Port (0: any free one).
        #[arg(long, default_value_t = 8765)]
        port: u16,
        /// The OSM fixture Overpass answers from, relative to --dir.
        #[arg(long, default_value = "osm/overpass-xml/neukolln.osm")]
        osm: String,
        /// Add N synthetic copies of the recorded sequence, each
        /// --replica-step-m further east (for scale tests; not real data).
        #[arg(long, default_value_t = 0)]
        replicas: usize,
        /// Metres between synthetic copies (more spreads them over more
        /// z14 tiles).
        #[arg(long, default_value_t = 50.0)]
        replica_step_m: f64,
        /// A folder served at Hugging Face-shaped paths:
        /// `/hf/{owner}/{repo}/resolve/{rev}/{path}` from
        /// `DIR/{owner}/{repo}/{path}`, with HTTP Range support.
        #[arg(long, value_name = "DIR")]
        weights: Option<std::path::PathBuf>,
        /// How coverage tiles take the token: `either` the header or
        /// `?access_token=`, only the `header`, or only the `query`.
        #[arg(long, default_value = "either", value_parser = ["either", "header", "query"])]
        tile_auth: String,
        /// Ignore `Range` headers on the weights and send whole files (200).
        #[arg(long)]
        no_ranges: bool,
        /// Also write a `mapit curate` config for the stand-in's place to
        /// FILE once serving: its URLs, MIA's rural pipeline (the recorded
        /// entities carry no camera make) and split blocks small enough for
        /// its few sequences. Add tables such as `[limits]` after it, and
        /// top-level keys before it.
        #[arg(long, value_name = "FILE")]
        curate_config: Option<std::path::PathBuf>,
    },
}

pub fn run(cmd: FixturesCmd) -> anyhow::Result<bool> {
    let FixturesCmd::Serve {
        dir,
        port,
        osm,
        replicas,
        replica_step_m,
        weights,
        tile_auth,
        no_ranges,
        curate_config,
    } = cmd;
    let options = mapit_standin::Options {
        fixtures: dir.clone(),
        port,
        osm,
        replicas,
        replica_step_m,
        weights,
        modes: mapit_standin::Modes {
            tile_auth: mapit_standin::TileAuth::parse(&tile_auth).ok_or_else(|| {
                anyhow::anyhow!("--tile-auth {tile_auth}: either, header or query")
            })?,
            ranges: !no_ranges,
            ..mapit_standin::Modes::default()
        },
    };
    let s = mapit_standin::StandIn::start(options)
        .map_err(|e| anyhow::anyhow!("cannot serve fixtures from {}: {e}", dir.display()))?;
    let u = s.urls();
    println!("serving {} on {}", dir.display(), s.base_url());
    println!("  --nominatim-url {}", u.nominatim);
    println!("  --mapillary-tiles-url {}", u.tiles);
    println!("  --mapillary-graph-url {}", u.graph);
    println!("  --overpass-url {}", u.overpass);
    println!("  weights under {}/OWNER/REPO/resolve/main/PATH", u.weights);
    if let Some(path) = curate_config {
        let text = format!(
            "filter_pipeline = \"mia_rural\"\n[[places]]\nname = \"Grand Junction\"\n\
             [services]\nnominatim_url = \"{}\"\nmapillary_tiles_url = \"{}\"\n\
             mapillary_graph_url = \"{}\"\noverpass_url = \"{}\"\n\
             [split]\nblock_m = 60.0\nbuffer_m = 0.0\n",
            u.nominatim, u.tiles, u.graph, u.overpass
        );
        mapit_fsio::write_atomic(&path, text.as_bytes())?;
        println!("  curate config in {}", path.display());
    }
    s.wait();
    Ok(true)
}
