//! The services the stand-in plays, by name: what faults are queued for
//! and requests are counted by, in the API and over `/_control/`.

/// The services, for fault injection and request counts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Service {
    /// Nominatim search.
    Nominatim,
    /// Mapillary vector tiles.
    Tiles,
    /// Mapillary Graph API.
    Graph,
    /// Image bytes.
    Cdn,
    /// Overpass API.
    Overpass,
    /// Model weights at Hugging Face-shaped paths.
    Weights,
}

impl Service {
    /// Parses `nominatim`, `tiles`, `graph`, `cdn`, `overpass`, `weights`.
    pub fn parse(s: &str) -> Option<Service> {
        Some(match s {
            "nominatim" => Service::Nominatim,
            "tiles" => Service::Tiles,
            "graph" => Service::Graph,
            "cdn" => Service::Cdn,
            "overpass" => Service::Overpass,
            "weights" => Service::Weights,
            _ => return None,
        })
    }
}
