//! The site's static files, embedded in the binary so that `mapit site`
//! needs nothing but itself: the stylesheet (with the palette classes
//! generated from [`BevClass::color`](mapit_core::BevClass::color)), the map script, and MapLibre GL JS
//! as vendored from npm in `static/vendor/maplibre-gl/` (no CDN: a site
//! must load from `file://` and from hosts that block third parties).

use mapit_core::BevClass;

use crate::splits::split_color;

/// The vendored MapLibre GL JS version (see `static/vendor/maplibre-gl/README.md`).
pub const MAPLIBRE_VERSION: &str = "5.24.1";

/// `dist/maplibre-gl.js` of the npm package.
pub const MAPLIBRE_JS: &[u8] = include_bytes!("../../../static/vendor/maplibre-gl/maplibre-gl.js");
/// `dist/maplibre-gl.css` of the npm package.
pub const MAPLIBRE_CSS: &[u8] =
    include_bytes!("../../../static/vendor/maplibre-gl/maplibre-gl.css");
/// The package's licence (BSD-3-Clause), shipped beside it.
pub const MAPLIBRE_LICENSE: &[u8] =
    include_bytes!("../../../static/vendor/maplibre-gl/LICENSE.txt");

/// The hand-written part of the stylesheet.
const SITE_CSS: &str = include_str!("../assets/site.css");
/// The map page's script.
pub const MAP_JS: &str = include_str!("../assets/map.js");

/// CSS class of the colour swatch of a mask class (`sw-road`, …).
pub fn class_swatch(c: BevClass) -> String {
    format!("sw-{}", c.name())
}

/// The stylesheet: the hand-written `site.css` plus one swatch class per mask class (from
/// the palette) and per split in `splits`. Pages cannot colour swatches
/// with `style` attributes, which the Content-Security-Policy forbids.
pub fn site_css(splits: &[String]) -> String {
    let mut s = String::from(SITE_CSS);
    s.push_str("\n/* Generated: BevClass::color and the split colours. */\n");
    for c in BevClass::ALL {
        s.push_str(&format!(
            ".{} {{ background: {}; }}\n",
            class_swatch(c),
            c.hex()
        ));
    }
    // Empty ground hidden from the camera, as the mask pictures shade it.
    s.push_str(".sw-hidden { background: #cacaca; }\n");
    for (i, name) in splits.iter().enumerate() {
        s.push_str(&format!(
            ".sw-split-{i} {{ background: {}; }}\n",
            split_color(name, i)
        ));
    }
    s
}

/// The site's icon: a street between buildings in the mask palette, with
/// the camera wedge of the previews. Browsers ask for an icon on every
/// site; without one, each visit logs a failed request.
pub fn favicon_svg() -> String {
    let c = |k: BevClass| k.hex();
    format!(
        r##"<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 16 16"><rect width="16" height="16" fill="{t}"/><rect width="5" height="7" fill="{b}"/><rect x="11" y="2" width="5" height="9" fill="{b}"/><rect x="5" width="1.5" height="16" fill="{s}"/><rect x="9.5" width="1.5" height="16" fill="{s}"/><rect x="6.5" width="3" height="16" fill="{r}"/><path d="M8 9l-2.5 6h5z" fill="#dc143c"/></svg>"##,
        t = c(BevClass::Terrain),
        b = c(BevClass::Building),
        s = c(BevClass::Sidewalk),
        r = c(BevClass::Road)
    )
}

/// Every static file of a site, as (path relative to the site root, bytes).
pub fn static_files(splits: &[String]) -> Vec<(&'static str, Vec<u8>)> {
    vec![
        ("assets/favicon.svg", favicon_svg().into_bytes()),
        ("assets/site.css", site_css(splits).into_bytes()),
        ("assets/map.js", MAP_JS.as_bytes().to_vec()),
        (
            "assets/vendor/maplibre-gl/maplibre-gl.js",
            MAPLIBRE_JS.to_vec(),
        ),
        (
            "assets/vendor/maplibre-gl/maplibre-gl.css",
            MAPLIBRE_CSS.to_vec(),
        ),
        (
            "assets/vendor/maplibre-gl/LICENSE.txt",
            MAPLIBRE_LICENSE.to_vec(),
        ),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vendored_maplibre_is_the_real_thing() {
        let head = std::str::from_utf8(&MAPLIBRE_JS[..200]).unwrap();
        assert!(head.contains("MapLibre GL JS"), "{head}");
        assert!(head.contains(MAPLIBRE_VERSION));
        assert!(MAPLIBRE_JS.len() > 500_000);
        assert!(std::str::from_utf8(MAPLIBRE_LICENSE)
            .unwrap()
            .contains("MapLibre contributors"));
        assert!(std::str::from_utf8(MAPLIBRE_CSS)
            .unwrap()
            .contains(".maplibregl-map"));
    }

    #[test]
    fn css_has_a_swatch_per_class_in_the_palette() {
        let css = site_css(&["train".into(), "val".into()]);
        assert!(css.contains(".sw-road { background: #44444c; }"));
        for c in BevClass::ALL {
            assert!(css.contains(&format!(".sw-{} {{ background: {}; }}", c.name(), c.hex())));
        }
        assert!(css.contains(".sw-split-0 {") && css.contains(".sw-split-1 {"));
    }
}
