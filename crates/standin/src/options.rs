//! What a stand-in is started with: where the fixtures are, the port, the
//! map and the synthetic scale, and the modes it starts in.

use std::path::PathBuf;

use crate::modes::Modes;

/// How to start a stand-in.
#[derive(Clone, Debug)]
pub struct Options {
    /// The shared fixtures folder.
    pub fixtures: PathBuf,
    /// Port on 127.0.0.1; 0 picks a free one.
    pub port: u16,
    /// The OSM fixture Overpass answers from, relative to `fixtures`.
    pub osm: String,
    /// Synthetic copies of the recorded sequence to add, each shifted 50 m
    /// further east with its own image and sequence ids (0: none). For
    /// measuring the engine at a scale the eight recorded images cannot
    /// give; the copies are not real data.
    pub replicas: usize,
    /// How far east each copy lies from the previous one, metres (50 by
    /// default; more spreads the copies over more z14 tiles).
    pub replica_step_m: f64,
    /// A folder served at Hugging Face-shaped paths,
    /// `/hf/{owner}/{repo}/resolve/{revision}/{path}` from
    /// `{weights}/{owner}/{repo}/{path}` (none: those paths answer 404).
    pub weights: Option<PathBuf>,
    /// How the services behave at start ([`crate::StandIn::set_modes`] and
    /// `POST /_control/mode?…` change it later).
    pub modes: Modes,
}

impl Options {
    /// Defaults for a fixtures folder: any free port, Neukölln as the map.
    pub fn new(fixtures: impl Into<PathBuf>) -> Options {
        Options {
            fixtures: fixtures.into(),
            port: 0,
            osm: "osm/overpass-xml/neukolln.osm".into(),
            replicas: 0,
            replica_step_m: 50.0,
            weights: None,
            modes: Modes::default(),
        }
    }
}
