//! How the services behave, switchable while a stand-in runs
//! ([`crate::StandIn::set_modes`], `POST /_control/mode`): the choices the
//! real services make that a client must cope with. The options and the
//! shared state hold these, so they live apart from the code that acts on
//! them (`routes`, `hf`), which reads them from that state.

use crate::admission::AdmissionModes;

/// Behaviours the real services may have that a client must cope with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Modes {
    /// How the coverage tiles take the token.
    pub tile_auth: TileAuth,
    /// Whether the weights answer `Range` requests (206) or ignore the
    /// header and send the whole file (200).
    pub ranges: bool,
    /// How the services turn requests away (all off by default).
    pub admission: AdmissionModes,
    /// How Hugging Face's `resolve/` URLs answer: the file itself, or a
    /// redirect to a CDN on another origin (module `hf`).
    pub hf: HfMode,
}

impl Default for Modes {
    fn default() -> Self {
        Modes {
            tile_auth: TileAuth::Either,
            ranges: true,
            admission: AdmissionModes::default(),
            hf: HfMode::default(),
        }
    }
}

/// How the coverage tiles accept the token. Mapillary documents
/// `?access_token=` for tiles and the header for the Graph API; which of
/// the two the tile server takes in practice cannot be checked from here,
/// so a client must work with either ([`Modes::tile_auth`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TileAuth {
    /// The header or the query parameter (the default).
    Either,
    /// Only `Authorization: OAuth …`; a token in the URL is ignored.
    HeaderOnly,
    /// Only `?access_token=…`; the header is ignored, as by a server that
    /// never looks at it.
    QueryOnly,
}

impl TileAuth {
    /// Parses `either`, `header`, `query`.
    pub fn parse(s: &str) -> Option<TileAuth> {
        match s {
            "either" => Some(TileAuth::Either),
            "header" => Some(TileAuth::HeaderOnly),
            "query" => Some(TileAuth::QueryOnly),
            _ => None,
        }
    }
}

/// How the stand-in answers Hugging Face's `resolve/` URLs (module `hf`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum HfMode {
    /// The file at the resolve URL itself (200/206), no redirect.
    #[default]
    Direct,
    /// 302 to the CDN on another origin, which answers preflights.
    Redirect,
    /// 302 to the CDN, which refuses CORS preflights (403, no CORS).
    Strict,
}

impl HfMode {
    /// Parses `direct`, `redirect`, `strict`.
    pub fn parse(s: &str) -> Option<HfMode> {
        match s {
            "direct" => Some(HfMode::Direct),
            "redirect" => Some(HfMode::Redirect),
            "strict" => Some(HfMode::Strict),
            _ => None,
        }
    }
}
