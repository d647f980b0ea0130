//! What every page of a site shares: the site's settings ([`SiteConfig`]),
//! the optional tile layer, the attribution the data's licences require,
//! and the Content-Security-Policy derived from them.

use std::fmt::Write;

/// The attribution lines every page carries (fixtures/README.md and the
/// data licences require them wherever imagery or map data is shown).
pub const ATTRIBUTION_IMAGERY: &str = "Imagery © Mapillary contributors (CC BY-SA 4.0)";
/// See [`ATTRIBUTION_IMAGERY`].
pub const ATTRIBUTION_MAP: &str = "Map data © OpenStreetMap contributors (ODbL)";

/// A raster tile layer the map can show under the points.
#[derive(Clone, Debug, PartialEq)]
pub struct TileSource {
    /// URL template with `{z}`, `{x}`, `{y}`.
    pub url: String,
    /// Attribution shown on the map while the layer is on.
    pub attribution: String,
}

impl TileSource {
    /// OpenStreetMap's standard tiles.
    pub fn osm() -> TileSource {
        TileSource {
            url: "https://tile.openstreetmap.org/{z}/{x}/{y}.png".into(),
            attribution: "© OpenStreetMap contributors".into(),
        }
    }

    /// `scheme://host[:port]` of the template, for the CSP; `None` if the
    /// URL is not absolute http(s).
    pub fn origin(&self) -> Option<&str> {
        let rest = self
            .url
            .strip_prefix("https://")
            .or_else(|| self.url.strip_prefix("http://"))?;
        let host_len = rest.find(['/', '?', '#']).unwrap_or(rest.len());
        let scheme_len = self.url.len() - rest.len();
        let origin = &self.url[..scheme_len + host_len];
        // A host made of URL-safe characters only: anything else could
        // break out of the CSP's source list.
        let host = &rest[..host_len];
        (!host.is_empty()
            && host
                .bytes()
                .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'.' | b'-' | b':')))
        .then_some(origin)
    }
}

/// What every page needs to know about the site.
#[derive(Clone, Debug, PartialEq)]
pub struct SiteConfig {
    /// The site's title (the dataset's name).
    pub title: String,
    /// Samples per gallery page.
    pub per_page: usize,
    /// The optional tile layer of the map; `None` makes a site that never
    /// contacts a tile server (and whose CSP says so).
    pub tiles: Option<TileSource>,
    /// Where a sample's "open in the app" link goes, with `{id}` replaced
    /// by the URL-encoded image id: relative to the site root (the app
    /// copied into the site, [`crate::urls::APP_URL_IN_SITE`]) unless
    /// absolute (`https://…`) or root-relative (`/app/…`). `None`: sample
    /// pages have no such link, since nothing says where an app is.
    pub app_url: Option<String>,
    /// Named in the footer (`mapit 0.1.0`).
    pub generator: String,
    /// Where the dataset's own files are, as a URL from the site root
    /// ending in `/` (`../` for a site at `<dataset>/site/`): sample pages
    /// then show the dataset's photo and link its masks, and the site makes
    /// only the small pictures pages need (`mapit site --link-dataset`).
    /// `None`: the site carries copies and works published alone.
    pub dataset_url: Option<String>,
}

impl Default for SiteConfig {
    fn default() -> Self {
        SiteConfig {
            title: "mapit dataset".into(),
            per_page: crate::paginate::DEFAULT_PER_PAGE,
            tiles: Some(TileSource::osm()),
            app_url: None,
            generator: format!("mapit {}", env!("CARGO_PKG_VERSION")),
            dataset_url: None,
        }
    }
}

/// The Content-Security-Policy of a page. Only the map page may start a
/// worker (MapLibre's, from a `blob:` URL) and fetch tiles.
pub fn csp(cfg: &SiteConfig, map_page: bool) -> String {
    let tiles = cfg.tiles.as_ref().and_then(TileSource::origin);
    let mut s = String::from(
        "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' data:",
    );
    if map_page {
        s.push_str(" blob:");
        if let Some(t) = tiles {
            let _ = write!(s, " {t}");
        }
        s.push_str("; connect-src 'self'");
        if let Some(t) = tiles {
            let _ = write!(s, " {t}");
        }
        s.push_str("; worker-src blob:; child-src blob:");
    }
    s.push_str("; base-uri 'none'; form-action 'none'");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csp_allows_tiles_and_workers_on_the_map_page_only() {
        let mut c = SiteConfig {
            tiles: None,
            ..SiteConfig::default()
        };
        assert_eq!(
            csp(&c, false),
            "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' data:; base-uri 'none'; form-action 'none'"
        );
        assert!(!csp(&c, true).contains("tile.openstreetmap.org"));
        c.tiles = Some(TileSource::osm());
        let m = csp(&c, true);
        assert!(
            m.contains("img-src 'self' data: blob: https://tile.openstreetmap.org;"),
            "{m}"
        );
        assert!(m.contains("connect-src 'self' https://tile.openstreetmap.org;"));
        assert!(m.contains("worker-src blob:"));
        assert!(!csp(&c, false).contains("tile"));
        // A template that is not a plain http(s) origin adds nothing.
        c.tiles = Some(TileSource {
            url: "https://evil; script-src *;/{z}".into(),
            attribution: String::new(),
        });
        assert!(!csp(&c, true).contains("evil"));
        assert_eq!(
            TileSource {
                url: "http://localhost:8080/t/{z}/{x}/{y}.png".into(),
                attribution: String::new()
            }
            .origin(),
            Some("http://localhost:8080")
        );
    }
}
