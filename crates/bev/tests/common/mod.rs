//! Helpers shared by the renderer's integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

use mapit_core::Pose;

/// The repository's fixtures folder.
pub fn fixtures() -> PathBuf {
    mapit_fixtures::dir()
}

pub fn load(rel: &str) -> mapit_osm::OsmData {
    let path = fixtures().join("osm").join(rel);
    let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    mapit_osm::read_any(&bytes).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Initial bearing from a to b, degrees clockwise from north (spherical;
/// ample for segments of a few metres).
pub fn bearing(a: (f64, f64), b: (f64, f64)) -> f64 {
    let (la, lb) = (a.0.to_radians(), b.0.to_radians());
    let dl = (b.1 - a.1).to_radians();
    let y = dl.sin() * lb.cos();
    let x = la.cos() * lb.sin() - la.sin() * lb.cos() * dl.cos();
    y.atan2(x).to_degrees().rem_euclid(360.0)
}

/// A pose at the middle of segment a→b, looking along it.
pub fn pose_on(id: &str, a: (f64, f64), b: (f64, f64)) -> Pose {
    Pose {
        id: id.into(),
        lat: (a.0 + b.0) / 2.0,
        lon: (a.1 + b.1) / 2.0,
        heading: bearing(a, b),
    }
}
