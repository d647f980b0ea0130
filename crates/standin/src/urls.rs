//! Where each service lives under a stand-in's base URL, for the engine's
//! `--*-url` options (the paths `routes` answers).

/// The base URL of each service, for the engine's `--*-url` options.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ServiceUrls {
    /// Nominatim (`…/search`).
    pub nominatim: String,
    /// Mapillary tiles (`…/maps/vtp/mly1_public/2/{z}/{x}/{y}`).
    pub tiles: String,
    /// Mapillary Graph API.
    pub graph: String,
    /// Overpass API (`…/map`, `…/interpreter`).
    pub overpass: String,
    /// Hugging Face file URLs (`…/{owner}/{repo}/resolve/{revision}/{path}`).
    pub weights: String,
}

/// The service URLs under a base URL.
pub fn service_urls(base: &str) -> ServiceUrls {
    ServiceUrls {
        nominatim: format!("{base}/nominatim"),
        tiles: format!("{base}/tiles"),
        graph: format!("{base}/graph"),
        overpass: format!("{base}/overpass"),
        weights: format!("{base}/hf"),
    }
}
