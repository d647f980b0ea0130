//! The map page (`map.html`): every image by split on MapLibre, with the
//! generator's SVG position plots as the fallback where it cannot start.

use std::fmt::Write;

use crate::config::SiteConfig;
use crate::escape::{html, slug};
use crate::layout::{fmt_count, layout, Section};
use crate::splits::split_color;
use crate::urls::{plot_path, points_path};

/// Size of the static position plots, pixels.
pub const PLOT_SIZE: (f64, f64) = (480.0, 360.0);

/// A place on the map page.
#[derive(Clone, Debug, PartialEq)]
pub struct MapPlace {
    /// Place name.
    pub name: String,
    /// Images with a position.
    pub count: usize,
}

/// The map page (`map.html`): MapLibre when it can start, the generator's
/// SVG plots when not. `splits` are the split names in legend order, with
/// their image counts.
pub fn map_page(cfg: &SiteConfig, places: &[MapPlace], splits: &[(String, usize)]) -> String {
    let colors: serde_json::Map<String, serde_json::Value> = splits
        .iter()
        .enumerate()
        .map(|(i, (n, _))| (n.clone(), split_color(n, i).into()))
        .collect();
    let mut b = String::new();
    b.push_str(
        r#"<h1>Map</h1>
<p id="map-status" role="status">The interactive map needs JavaScript and WebGL; below is a static plot of the positions.</p>
<ul class="legend" aria-label="Splits">"#,
    );
    // A split of the site's without images here keeps its place (and so
    // its colour) but takes no room in the legend.
    for (i, (n, c)) in splits.iter().enumerate().filter(|(_, (_, c))| *c > 0) {
        let _ = write!(
            b,
            r#"<li><span class="swatch sw-split-{i}"></span>{} ({})</li>"#,
            html(n),
            fmt_count(*c as u64)
        );
    }
    b.push_str(r#"</ul><div id="map-controls" class="map-controls" hidden>"#);
    if let Some(t) = &cfg.tiles {
        let host = t.origin().unwrap_or(&t.url);
        let _ = write!(
            b,
            r#"<label><input type="checkbox" id="osm-toggle"> Map tiles (loads tiles from {})</label>"#,
            html(host)
        );
    }
    b.push_str(r#"<button type="button" id="fit-all">All places</button>"#);
    for p in places {
        let _ = write!(
            b,
            r#"<button type="button" data-place="{}">{}</button>"#,
            html(&slug(&p.name)),
            html(&p.name)
        );
    }
    let (tiles, attribution) = match &cfg.tiles {
        Some(t) => (t.url.as_str(), t.attribution.as_str()),
        None => ("", ""),
    };
    let _ = write!(
        b,
        r#"</div>
<div id="map" class="map" hidden data-tiles="{}" data-tiles-attribution="{}" data-split-colors="{}"></div>
<div id="map-fallback"><div class="plots">"#,
        html(tiles),
        html(attribution),
        html(&serde_json::Value::Object(colors).to_string())
    );
    for p in places {
        let _ = write!(
            b,
            r#"<figure><img src="{}" alt="Positions of the images of {}" width="{}" height="{}"><figcaption>{} ({} images)</figcaption></figure>"#,
            html(&plot_path(&p.name)),
            html(&p.name),
            PLOT_SIZE.0,
            PLOT_SIZE.1,
            html(&p.name),
            fmt_count(p.count as u64)
        );
    }
    if places.is_empty() {
        b.push_str("<p>No image has a position.</p>");
    }
    b.push_str("</div></div>\n");
    let mut head = String::from(
        r#"<link rel="stylesheet" href="assets/vendor/maplibre-gl/maplibre-gl.css">
<script src="assets/vendor/maplibre-gl/maplibre-gl.js" defer></script>
"#,
    );
    for p in places {
        let _ = writeln!(
            head,
            r#"<script src="{}" defer></script>"#,
            html(&points_path(&p.name))
        );
    }
    head.push_str("<script src=\"assets/map.js\" defer></script>\n");
    layout(cfg, "map.html", "Map", Section::Map, &head, &b)
}
