//! Where the services are, and what the visitor chose to remember.
//!
//! `config.json` beside `index.html` names the services (the real ones by
//! default; a deployment or a test points them elsewhere). The visitor may
//! override the raster tile URL and the weights URL; those, and the
//! Mapillary token, live in `localStorage` only.

use serde::Deserialize;

/// `config.json`. Missing fields keep their defaults.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(default)]
pub struct Config {
    /// OSM raster tiles, `{z}/{x}/{y}`; empty for none.
    pub osm_tiles: String,
    /// Mapillary vector tiles root (`…/maps/vtp/mly1_public/2/{z}/{x}/{y}`).
    pub mapillary_tiles: String,
    /// Mapillary Graph API root.
    pub mapillary_graph: String,
    /// Overpass API root (`…/interpreter` is appended).
    pub overpass: String,
    /// Nominatim root (`…/search` is appended).
    pub nominatim: String,
    /// Mapper weights (safetensors or Lightning checkpoint); relative URLs
    /// are resolved against the page. The default is MIA's release on
    /// Hugging Face ([`MIA_WEIGHTS`]).
    pub weights: String,
    /// Seconds to wait before each new try when Overpass is busy (a 429
    /// or 504, which often arrive without CORS headers and so look like a
    /// network error): its operators ask for at least 30 s after a 429.
    pub overpass_retry_s: Vec<u32>,
}

/// MIA's released Mapper checkpoint on Hugging Face (repository
/// `mapitanywhere/mapper`, linked from MIA's README). The file path inside
/// the repository could not be checked from where this was written: it is
/// the one a third party's instructions download; a 404 says so and how to
/// set another URL (`config.json`'s `weights`, or the page's Settings).
pub const MIA_WEIGHTS: &str =
    "https://huggingface.co/mapitanywhere/mapper/resolve/main/weights/mapper-excl-ood/model.ckpt";

impl Default for Config {
    fn default() -> Self {
        Config {
            osm_tiles: "https://tile.openstreetmap.org/{z}/{x}/{y}.png".into(),
            mapillary_tiles: "https://tiles.mapillary.com".into(),
            mapillary_graph: "https://graph.mapillary.com".into(),
            overpass: "https://overpass-api.de/api".into(),
            nominatim: "https://nominatim.openstreetmap.org".into(),
            weights: MIA_WEIGHTS.into(),
            overpass_retry_s: vec![30, 60, 120],
        }
    }
}

impl Config {
    /// Parses `config.json`; an unreadable file is an error the page shows
    /// (the defaults are then used).
    pub fn parse(bytes: &[u8]) -> Result<Config, String> {
        serde_json::from_slice(bytes).map_err(|e| format!("config.json is not valid: {e}"))
    }
}

const TOKEN_KEY: &str = "mapit.mapillary-token";
const TILES_KEY: &str = "mapit.osm-tiles";
const WEIGHTS_KEY: &str = "mapit.weights-url";

fn storage() -> Option<web_sys::Storage> {
    web_sys::window()?.local_storage().ok().flatten()
}

fn get(key: &str) -> Option<String> {
    storage()?
        .get_item(key)
        .ok()
        .flatten()
        .filter(|s| !s.is_empty())
}

fn put(key: &str, value: Option<&str>) {
    if let Some(s) = storage() {
        let _ = match value {
            Some(v) => s.set_item(key, v),
            None => s.remove_item(key),
        };
    }
}

/// The remembered Mapillary token, if any.
pub fn stored_token() -> Option<String> {
    get(TOKEN_KEY)
}

/// Remembers (`Some`) or forgets (`None`) the token.
pub fn store_token(token: Option<&str>) {
    put(TOKEN_KEY, token)
}

/// The visitor's tile URL override.
pub fn stored_tiles() -> Option<String> {
    get(TILES_KEY)
}

pub fn store_tiles(url: Option<&str>) {
    put(TILES_KEY, url)
}

/// The visitor's weights URL override.
pub fn stored_weights() -> Option<String> {
    get(WEIGHTS_KEY)
}

pub fn store_weights(url: Option<&str>) {
    put(WEIGHTS_KEY, url)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn partial_config_keeps_defaults() {
        let c = Config::parse(br#"{"overpass": "http://127.0.0.1:9/overpass"}"#).unwrap();
        assert_eq!(c.overpass, "http://127.0.0.1:9/overpass");
        assert_eq!(c.mapillary_graph, Config::default().mapillary_graph);
        assert!(Config::parse(b"{oops").unwrap_err().contains("config.json"));
    }
}
