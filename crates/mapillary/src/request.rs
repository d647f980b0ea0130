//! HTTP requests described as data: the access [`Token`], the [`Request`] an
//! I/O layer sends, the service [`Endpoints`], and the coverage-tile request.
//!
//! The token travels **only** in the `Authorization: OAuth <token>` header,
//! never in a URL, so URLs can be logged, cached and shown (MIA put it in
//! every URL and logged it). [`Token`]'s `Debug`/`Display`
//! and [`Request`]'s `Debug` redact it.

use std::fmt;

use crate::tiles::Tile;

/// The token prefix MIA requires (`get_token` exits unless the token starts
/// with `"MLY"`); Mapillary client tokens look like `MLY|<app id>|<hex>`.
pub const TOKEN_PREFIX: &str = "MLY";

/// Why a token was refused before any request was made.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum TokenError {
    /// Empty (or only whitespace).
    #[error("the Mapillary access token is empty")]
    Empty,
    /// Does not start with [`TOKEN_PREFIX`].
    #[error("the Mapillary access token must start with \"MLY\" (got {len} characters starting {start:?})")]
    Prefix {
        /// The first characters (at most 3, never the secret part).
        start: String,
        /// Its length.
        len: usize,
    },
    /// Contains a character that cannot go in an HTTP header value
    /// (whitespace, control or non-ASCII): a pasted token with a line break.
    #[error("the Mapillary access token contains a forbidden character at position {position}")]
    Character {
        /// Byte offset of the character.
        position: usize,
    },
    /// Nothing after the prefix.
    #[error("the Mapillary access token is only the prefix \"MLY\"")]
    TooShort,
}

/// A validated Mapillary access token. Its `Debug` and `Display` show only
/// `MLY…` so it cannot leak into logs.
#[derive(Clone, PartialEq, Eq)]
pub struct Token(String);

impl Token {
    /// Validates a token: surrounding whitespace is trimmed (MIA strips the
    /// token file), then it must start with `MLY`, have more after it, and
    /// hold only visible ASCII (`!`..=`~`).
    pub fn new(raw: &str) -> Result<Self, TokenError> {
        let t = raw.trim();
        if t.is_empty() {
            return Err(TokenError::Empty);
        }
        if let Some(position) = t.bytes().position(|b| !(0x21..=0x7e).contains(&b)) {
            return Err(TokenError::Character { position });
        }
        if !t.starts_with(TOKEN_PREFIX) {
            return Err(TokenError::Prefix {
                start: t.chars().take(3).collect(),
                len: t.len(),
            });
        }
        if t.len() == TOKEN_PREFIX.len() {
            return Err(TokenError::TooShort);
        }
        Ok(Token(t.to_owned()))
    }

    /// The secret itself, for the one place that needs it: the header.
    pub fn expose(&self) -> &str {
        &self.0
    }

    /// The `Authorization` header value, `OAuth <token>`.
    pub fn authorization(&self) -> String {
        format!("OAuth {}", self.0)
    }
}

impl fmt::Debug for Token {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Token(MLY…redacted)")
    }
}

impl fmt::Display for Token {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "MLY…redacted")
    }
}

/// A bad request argument; each variant names it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RequestError {
    /// The base URL holds a query or fragment, or is not http(s).
    #[error("base URL {0:?} must be http(s)://host[:port][/path] without '?' or '#'")]
    BaseUrl(String),
    /// An id that is not a plain Graph id (letters, digits, `-`, `_`).
    #[error("{what} {id:?} is not a valid id (1–64 letters, digits, '-' or '_')")]
    Id {
        /// Which id (`image id`, `sequence id`, …).
        what: &'static str,
        /// The value given.
        id: String,
    },
    /// A parameter out of its documented range.
    #[error("parameter {name}: {message}")]
    Parameter {
        /// Parameter name as the API spells it.
        name: &'static str,
        /// What is wrong.
        message: String,
    },
}

/// One GET request, as data. The I/O layer sends `GET {url()}` with
/// `headers`; nothing here touches the network.
#[derive(Clone, PartialEq, Eq)]
pub struct Request {
    /// Scheme, host and optional path prefix, without a trailing `/`
    /// (`https://graph.mapillary.com`, or a local test server).
    pub base_url: String,
    /// Path and query, starting with `/`: `/123?fields=id,geometry`.
    pub url_path_and_query: String,
    /// Header name/value pairs; `Authorization` carries the token.
    pub headers: Vec<(String, String)>,
}

impl Request {
    fn new(base: &str, path_and_query: String, token: &Token) -> Result<Self, RequestError> {
        Ok(Request {
            base_url: check_base(base)?,
            url_path_and_query: path_and_query,
            headers: vec![("Authorization".to_owned(), token.authorization())],
        })
    }

    /// The full URL (it never contains the token).
    pub fn url(&self) -> String {
        format!("{}{}", self.base_url, self.url_path_and_query)
    }

    /// A header value by case-insensitive name.
    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(k, _)| k.eq_ignore_ascii_case(name))
            .map(|(_, v)| v.as_str())
    }
}

impl fmt::Debug for Request {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let headers: Vec<(&str, &str)> = self
            .headers
            .iter()
            .map(|(k, v)| {
                let v = if k.eq_ignore_ascii_case("authorization") {
                    "OAuth MLY…redacted"
                } else {
                    v.as_str()
                };
                (k.as_str(), v)
            })
            .collect();
        f.debug_struct("Request")
            .field("url", &self.url())
            .field("headers", &headers)
            .finish()
    }
}

/// Where the services live; a test server replaces both.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Endpoints {
    /// Graph API root.
    pub graph: String,
    /// Vector tiles root.
    pub tiles: String,
}

impl Default for Endpoints {
    fn default() -> Self {
        Endpoints {
            graph: "https://graph.mapillary.com".into(),
            tiles: "https://tiles.mapillary.com".into(),
        }
    }
}

fn check_base(base: &str) -> Result<String, RequestError> {
    let b = base.trim_end_matches('/');
    let ok_scheme = b.starts_with("http://") || b.starts_with("https://");
    let host_len = b.split("://").nth(1).map_or(0, str::len);
    if !ok_scheme || host_len == 0 || b.contains(['?', '#']) || b.bytes().any(|c| c <= b' ') {
        return Err(RequestError::BaseUrl(base.to_owned()));
    }
    Ok(b.to_owned())
}

/// Checks a Graph id (image, sequence, organisation): 1–64 of
/// `[A-Za-z0-9_-]`, so it can go in a path or query unescaped.
pub(crate) fn check_id(what: &'static str, id: &str) -> Result<(), RequestError> {
    let ok = (1..=64).contains(&id.len())
        && id
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_');
    if ok {
        Ok(())
    } else {
        Err(RequestError::Id {
            what,
            id: id.to_owned(),
        })
    }
}

use mapit_core::url::encode_query_value;

/// Builds `path?k=v&…` from pairs whose values are encoded here.
pub(crate) fn path_with_query(path: &str, params: &[(&str, String)]) -> String {
    let mut s = path.to_owned();
    for (i, (k, v)) in params.iter().enumerate() {
        s.push(if i == 0 { '?' } else { '&' });
        s.push_str(k);
        s.push('=');
        s.push_str(&encode_query_value(v));
    }
    s
}

/// The coverage tile set with original (GPS) positions, as MIA fetches it.
pub const COVERAGE_TILESET: &str = "mly1_public";

/// `GET {tiles}/maps/vtp/mly1_public/2/{z}/{x}/{y}`, the coverage tile MIA
/// fetches (z = 14 for the `image` layer).
///
/// Mapillary's documentation prefers `?access_token=` for tiles and says
/// the header form "works for the Entity API calls"; this crate still sends
/// the header only (see the module doc). Whether tiles.mapillary.com accepts
/// it has to be confirmed against the live service by the I/O layer.
pub fn coverage_tile(
    endpoints: &Endpoints,
    token: &Token,
    tile: Tile,
) -> Result<Request, RequestError> {
    Request::new(
        &endpoints.tiles,
        format!(
            "/maps/vtp/{COVERAGE_TILESET}/2/{}/{}/{}",
            tile.z, tile.x, tile.y
        ),
        token,
    )
}

pub(crate) fn graph_request(
    endpoints: &Endpoints,
    token: &Token,
    path_and_query: String,
) -> Result<Request, RequestError> {
    Request::new(&endpoints.graph, path_and_query, token)
}

#[cfg(test)]
mod tests {
    use super::*;

    const TOK: &str = "MLY|4142433049200173|72206abe5035850d6743b23a49c41333";

    #[test]
    fn token_validation() {
        let t = Token::new(&format!("  {TOK}\n")).unwrap();
        assert_eq!(t.expose(), TOK);
        assert_eq!(Token::new(""), Err(TokenError::Empty));
        assert_eq!(Token::new(" \n"), Err(TokenError::Empty));
        assert_eq!(
            Token::new("mapillary_key"),
            Err(TokenError::Prefix {
                start: "map".into(),
                len: 13
            })
        );
        assert_eq!(Token::new("MLY"), Err(TokenError::TooShort));
        assert_eq!(
            Token::new("MLY|1|ab\ncd"),
            Err(TokenError::Character { position: 8 })
        );
        assert!(Token::new("MLY|1|ab cd").is_err());
        assert!(Token::new("MLY|1|é").is_err());
    }

    #[test]
    fn token_never_printed() {
        let t = Token::new(TOK).unwrap();
        for s in [format!("{t}"), format!("{t:?}"), format!("{t:#?}")] {
            assert!(!s.contains("4142433049200173"), "{s}");
            assert!(!s.contains("72206abe"), "{s}");
        }
        let r = coverage_tile(
            &Endpoints::default(),
            &t,
            Tile::new(4555, 6176, 14).unwrap(),
        )
        .unwrap();
        let dbg = format!("{r:?}");
        assert!(!dbg.contains("72206abe"), "{dbg}");
        assert!(!r.url().contains("72206abe"));
        assert!(!r.url().contains("access_token"));
        assert_eq!(
            r.header("authorization"),
            Some(format!("OAuth {TOK}").as_str())
        );
    }

    #[test]
    fn tile_url_matches_the_spec() {
        // MIA's own result: https://tiles.mapillary.com/maps/vtp/mly1_public/2/14/4555/6176 (+ token, here a header).
        let t = Token::new(TOK).unwrap();
        let r = coverage_tile(
            &Endpoints::default(),
            &t,
            Tile::new(4555, 6176, 14).unwrap(),
        )
        .unwrap();
        assert_eq!(
            r.url(),
            "https://tiles.mapillary.com/maps/vtp/mly1_public/2/14/4555/6176"
        );
        let local = Endpoints {
            graph: "http://127.0.0.1:8080/".into(),
            tiles: "http://127.0.0.1:8080/tiles".into(),
        };
        let r = coverage_tile(&local, &t, Tile::new(1, 2, 3).unwrap()).unwrap();
        assert_eq!(
            r.url(),
            "http://127.0.0.1:8080/tiles/maps/vtp/mly1_public/2/3/1/2"
        );
        for bad in [
            "ftp://x",
            "https://",
            "http://h/?a=1",
            "http://h/#f",
            "graph.mapillary.com",
        ] {
            let e = Endpoints {
                tiles: bad.into(),
                ..Endpoints::default()
            };
            assert!(
                matches!(
                    coverage_tile(&e, &t, Tile::new(0, 0, 0).unwrap()),
                    Err(RequestError::BaseUrl(_))
                ),
                "{bad}"
            );
        }
    }

    #[test]
    fn ids_are_checked() {
        assert!(check_id("image id", "123").is_ok());
        assert!(check_id("image id", "QztYSJSr-EanBuImZ1ClSw").is_ok());
        assert!(check_id("image id", "../x").is_err());
        assert!(check_id("image id", "").is_err());
    }
}
