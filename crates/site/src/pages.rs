//! The HTML pages, as strings rendered from data.
//!
//! Every page shares one layout: a strict Content-Security-Policy (scripts
//! and styles from the site itself only, no inline script or `style`
//! attribute anywhere), a header with the site navigation, and a footer
//! with the licences and attribution the data requires. All links are
//! relative, so a site works wherever it is copied, `file://` included;
//! `root` below is the way back to the site root from a page (`../../`).
//!
//! Every string that comes from the data is escaped with
//! [`crate::escape::html`] where it is printed and passed through
//! [`crate::escape::slug`] where it names a file.

use std::collections::BTreeSet;
use std::fmt::Write;

use mapit_core::BevClass;
use mapit_stats::classes::MapperWeights;
use mapit_stats::histogram::Histogram;

use crate::assets::{class_swatch, MAPLIBRE_VERSION};
use crate::dataset::{format_utc, Sample, UNASSIGNED};
use crate::escape::{html, slug, url_component};
use crate::paginate::{NavItem, Pagination};
use crate::svg::{self, Bar};

/// Where a sample's "open in the app" link goes, relative to the site root,
/// with `{id}` replaced by the URL-encoded image id. The browser app is
/// meant to be published beside the site (`<host>/site/`, `<host>/app/`)
/// and to open the image named in its URL fragment. An absolute URL
/// (`https://…`) or a root-relative one (`/app/…`) is used as it is.
pub const APP_URL_TEMPLATE: &str = "../app/index.html#image={id}";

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
    /// See [`APP_URL_TEMPLATE`].
    pub app_url: String,
    /// Named in the footer (`mapit 0.1.0`).
    pub generator: String,
}

impl Default for SiteConfig {
    fn default() -> Self {
        SiteConfig {
            title: "mapit dataset".into(),
            per_page: crate::paginate::DEFAULT_PER_PAGE,
            tiles: Some(TileSource::osm()),
            app_url: APP_URL_TEMPLATE.into(),
            generator: format!("mapit {}", env!("CARGO_PKG_VERSION")),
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

/// The colour of a split on the map and in legends: MIA's three stages
/// get fixed colours, unlisted samples grey, others a colour by position.
pub fn split_color(name: &str, index: usize) -> &'static str {
    const OTHERS: [&str; 6] = [
        "#9467bd", "#d62728", "#17becf", "#bcbd22", "#e377c2", "#8c564b",
    ];
    match name {
        "train" => "#1f77b4",
        "val" => "#ff7f0e",
        "test" => "#2ca02c",
        UNASSIGNED => "#8c8c8c",
        _ => OTHERS[index % OTHERS.len()],
    }
}

/// Split names in display order: train, val, test, the others by name,
/// unassigned last.
pub fn order_splits<'a>(names: impl IntoIterator<Item = &'a str>) -> Vec<String> {
    let set: BTreeSet<&str> = names.into_iter().collect();
    let rank = |s: &str| match s {
        "train" => 0,
        "val" => 1,
        "test" => 2,
        UNASSIGNED => 4,
        _ => 3,
    };
    let mut v: Vec<&str> = set.into_iter().collect();
    v.sort_by(|a, b| rank(a).cmp(&rank(b)).then(a.cmp(b)));
    v.into_iter().map(str::to_string).collect()
}

/// The kinds of picture made per sample, and their file suffixes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageKind {
    /// Gallery thumbnail of the photo (JPEG).
    Thumb,
    /// The photo on the sample page (JPEG).
    Photo,
    /// The mask at 1 px per cell (PNG).
    Mask,
    /// The mask with legend, `mapit bev --preview`'s picture (PNG).
    Preview,
    /// The visibility mask (PNG).
    Visibility,
}

impl ImageKind {
    /// All kinds.
    pub const ALL: [ImageKind; 5] = [
        ImageKind::Thumb,
        ImageKind::Photo,
        ImageKind::Mask,
        ImageKind::Preview,
        ImageKind::Visibility,
    ];

    fn suffix(self) -> &'static str {
        match self {
            ImageKind::Thumb => "thumb.jpg",
            ImageKind::Photo => "photo.jpg",
            ImageKind::Mask => "mask.png",
            ImageKind::Preview => "preview.png",
            ImageKind::Visibility => "vis.png",
        }
    }
}

/// Path (from the site root) of gallery page `page` of a place's split.
pub fn gallery_path(place: &str, split: &str, page: usize) -> String {
    format!("gallery/{}/{}/{page}.html", slug(place), slug(split))
}

/// Path of a sample's page.
pub fn sample_path(place: &str, id: &str) -> String {
    format!("samples/{}/{}.html", slug(place), slug(id))
}

/// Path of one of a sample's pictures.
pub fn image_path(place: &str, id: &str, kind: ImageKind) -> String {
    format!("img/{}/{}.{}", slug(place), slug(id), kind.suffix())
}

/// Path of a place's map points script.
pub fn points_path(place: &str) -> String {
    format!("data/points-{}.js", slug(place))
}

/// Path of a place's static position plot.
pub fn plot_path(place: &str) -> String {
    format!("data/plot-{}.svg", slug(place))
}

/// Size of the static position plots, pixels.
pub const PLOT_SIZE: (f64, f64) = (480.0, 360.0);

/// The way back to the site root from a page at `path`.
pub fn root_of(path: &str) -> String {
    "../".repeat(path.matches('/').count())
}

/// `1234567` as `1,234,567`.
pub fn fmt_count(n: u64) -> String {
    let s = n.to_string();
    let mut out = String::with_capacity(s.len() + s.len() / 3);
    for (i, ch) in s.chars().enumerate() {
        if i > 0 && (s.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(ch);
    }
    out
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Section {
    Overview,
    Map,
    Galleries,
}

/// The page around `body`: head with CSP, header, footer.
fn layout(
    cfg: &SiteConfig,
    path: &str,
    title: &str,
    active: Section,
    head: &str,
    body: &str,
) -> String {
    let root = root_of(path);
    let current = |s: Section| {
        if s == active {
            r#" aria-current="page""#
        } else {
            ""
        }
    };
    let map_page = active == Section::Map;
    let mut s = String::with_capacity(body.len() + 2048);
    let _ = write!(
        s,
        r#"<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<meta http-equiv="Content-Security-Policy" content="{csp}">
<title>{title} · {site}</title>
<link rel="icon" href="{root}assets/favicon.svg" type="image/svg+xml">
<link rel="stylesheet" href="{root}assets/site.css">
{head}</head>
<body>
<header class="top"><a class="brand" href="{root}index.html">{site}</a>
<nav><a href="{root}index.html"{c_over}>Overview</a><a href="{root}map.html"{c_map}>Map</a><a href="{root}index.html#galleries"{c_gal}>Galleries</a></nav></header>
<main>
{body}
</main>
<footer>
<p>Imagery © Mapillary contributors (<a href="https://creativecommons.org/licenses/by-sa/4.0/">CC BY-SA 4.0</a>) · Map data © <a href="https://www.openstreetmap.org/copyright">OpenStreetMap contributors</a> (ODbL)</p>
<p>BEV masks rendered from OpenStreetMap data. Generated by {generator}.{maplibre}</p>
</footer>
</body>
</html>
"#,
        csp = html(&csp(cfg, map_page)),
        title = html(title),
        site = html(&cfg.title),
        c_over = current(Section::Overview),
        c_map = current(Section::Map),
        c_gal = current(Section::Galleries),
        generator = html(&cfg.generator),
        maplibre = if map_page {
            format!(
                r#" Map drawn with MapLibre GL JS {MAPLIBRE_VERSION} (BSD-3-Clause, <a href="{root}assets/vendor/maplibre-gl/LICENSE.txt">licence</a>)."#
            )
        } else {
            String::new()
        },
    );
    s
}

fn class_legend() -> String {
    let mut s = String::from(r#"<ul class="legend" aria-label="Mask classes">"#);
    for c in BevClass::PAINT_ORDER.iter().rev() {
        let _ = write!(
            s,
            r#"<li><span class="swatch {}"></span>{}</li>"#,
            class_swatch(*c),
            c.name()
        );
    }
    s.push_str(
        r#"<li><span class="swatch sw-hidden"></span>shaded: hidden from the camera</li></ul>"#,
    );
    s
}

/// One place and split's gallery, as listed on the overview.
#[derive(Clone, Debug, PartialEq)]
pub struct GalleryRef {
    /// Place name.
    pub place: String,
    /// Split name.
    pub split: String,
    /// Samples in it.
    pub count: usize,
}

/// One place's numbers, as `mapit stats` reports them.
#[derive(Clone, Debug, PartialEq)]
pub struct PlaceSummary {
    /// Place name.
    pub name: String,
    /// FPV/BEV pairs.
    pub pairs: usize,
    /// km² within 112 m of an image.
    pub area_km2: f64,
    /// The engine's `yields.json`, if any.
    pub yields: Option<serde_json::Value>,
}

/// The dataset statistics the overview shows: what `mapit stats`
/// computes (`stats_cmd::DatasetStats` in the CLI), in the site's terms.
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    /// Table 1: places.
    pub locations: usize,
    /// Table 1: km² within 112 m of an image.
    pub area_km2: f64,
    /// Table 1: FPV/BEV pairs.
    pub pairs: usize,
    /// Table 1: distinct camera models.
    pub camera_models: usize,
    /// Images per camera type.
    pub camera_types: Histogram,
    /// Per place.
    pub places: Vec<PlaceSummary>,
    /// Pixel frequency of each class over the observable area, MIA's
    /// channel order.
    pub class_frequency: [f64; 9],
    /// Mapper's class weights.
    pub weights: MapperWeights,
    /// Images per camera model.
    pub camera_model_histogram: Histogram,
    /// Images per capture year.
    pub capture_year_histogram: Histogram,
}

/// The numeric entries of a yields value (an object of stage → count), in
/// decreasing order, which for a funnel is stage order.
fn yield_entries(v: &serde_json::Value) -> Vec<(String, f64)> {
    let mut out: Vec<(String, f64)> = v
        .as_object()
        .into_iter()
        .flatten()
        .filter_map(|(k, v)| v.as_f64().map(|x| (k.clone(), x)))
        .collect();
    out.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
    out
}

fn fmt_num(x: f64) -> String {
    if x.fract() == 0.0 && x.abs() < 1e15 {
        fmt_count(x.abs() as u64).to_string() + if x < 0.0 { " (negative)" } else { "" }
    } else {
        format!("{x:.3}")
    }
}

const NEUTRAL: &str = "#5b7db1";

fn figure(svg: String, caption: &str) -> String {
    format!(
        "<figure>{svg}<figcaption>{}</figcaption></figure>",
        html(caption)
    )
}

/// The overview charts, each an inline `<svg>` in a `<figure>`.
pub fn overview_charts(s: &Summary) -> Vec<String> {
    let mut out = Vec::new();
    let freq: Vec<Bar> = BevClass::ALL
        .iter()
        .map(|c| Bar {
            label: c.name().into(),
            value: s.class_frequency[c.channel()],
            display: format!("{:.1} %", 100.0 * s.class_frequency[c.channel()]),
            color: c.hex(),
        })
        .collect();
    out.push(figure(
        svg::bar_chart("Class pixel frequency", &freq),
        "Class frequency: share of the observable pixels (Mapper's 50 m window, visible, in the field of view) where each class is set.",
    ));
    let pairs: Vec<Bar> = s
        .places
        .iter()
        .map(|p| Bar {
            label: p.name.clone(),
            value: p.pairs as f64,
            display: fmt_count(p.pairs as u64),
            color: NEUTRAL.into(),
        })
        .collect();
    out.push(figure(
        svg::bar_chart("FPV/BEV pairs per place", &pairs),
        "Yield: FPV/BEV pairs per place.",
    ));
    for p in &s.places {
        let Some(y) = &p.yields else { continue };
        let bars: Vec<Bar> = yield_entries(y)
            .into_iter()
            .map(|(k, v)| Bar {
                label: k,
                value: v,
                display: fmt_num(v),
                color: NEUTRAL.into(),
            })
            .collect();
        if !bars.is_empty() {
            out.push(figure(
                svg::bar_chart(&format!("Curation yields, {}", p.name), &bars),
                &format!("Curation yields of {} (yields.json).", p.name),
            ));
        }
    }
    let bars = |h: &[(String, u64)], color: &str| -> Vec<Bar> {
        h.iter()
            .map(|(k, c)| Bar {
                label: if k.is_empty() {
                    "(unknown)".into()
                } else {
                    k.clone()
                },
                value: *c as f64,
                display: fmt_count(*c),
                color: color.into(),
            })
            .collect()
    };
    let models = svg::top_n(&s.camera_model_histogram.ranked(), 15);
    out.push(figure(
        svg::bar_chart("Images per camera model", &bars(&models, "#8a6fb0")),
        "Camera models (make and model), the 14 most frequent and the rest.",
    ));
    let types = svg::top_n(&s.camera_types.ranked(), 15);
    out.push(figure(
        svg::bar_chart("Images per camera type", &bars(&types, "#b07a4f")),
        "Camera types.",
    ));
    let years: Vec<(String, u64)> = s
        .capture_year_histogram
        .0
        .iter()
        .map(|(k, c)| (k.clone(), *c))
        .collect();
    out.push(figure(
        svg::bar_chart("Images per capture year", &bars(&years, "#6f9a55")),
        "Capture years (UTC).",
    ));
    out
}

/// The overview (`index.html`): Table 1, per-place yields, class
/// frequencies and weights, charts, and the list of galleries.
/// `stats_error` explains a missing `summary`; `skipped` counts samples
/// left out for unreadable files.
pub fn overview_page(
    cfg: &SiteConfig,
    summary: Option<&Summary>,
    stats_error: Option<&str>,
    galleries: &[GalleryRef],
    skipped: usize,
) -> String {
    let mut b = String::new();
    let total: usize = galleries.iter().map(|g| g.count).sum();
    let places: BTreeSet<&str> = galleries.iter().map(|g| g.place.as_str()).collect();
    let _ = write!(
        b,
        r##"<h1>{}</h1>
<p class="lead">{} FPV/BEV pairs in {} places. <a href="map.html">Map of all images</a> · <a href="#galleries">galleries</a>.</p>
"##,
        html(&cfg.title),
        fmt_count(total as u64),
        places.len()
    );
    if skipped > 0 {
        let _ = write!(
            b,
            r#"<p class="notice">{} sample{} left out because a file could not be read (the generator's output names each one).</p>"#,
            fmt_count(skipped as u64),
            if skipped == 1 { "" } else { "s" }
        );
    }
    match summary {
        None => {
            let _ = write!(
                b,
                r#"<p class="notice">Statistics unavailable: {}</p>"#,
                html(stats_error.unwrap_or("not computed"))
            );
        }
        Some(s) => overview_stats(&mut b, s),
    }
    b.push_str(r#"<h2 id="galleries">Galleries</h2>"#);
    if galleries.is_empty() {
        b.push_str("<p>No FPV/BEV pairs found.</p>");
    } else {
        b.push_str(r#"<table><thead><tr><th>Place</th><th>Split</th><th class="num">Pairs</th><th class="num">Pages</th></tr></thead><tbody>"#);
        for g in galleries {
            let p = Pagination::new(g.count, cfg.per_page);
            let _ = write!(
                b,
                r#"<tr><td>{}</td><td><a href="{}">{}</a></td><td class="num">{}</td><td class="num">{}</td></tr>"#,
                html(&g.place),
                html(&gallery_path(&g.place, &g.split, 1)),
                html(&g.split),
                fmt_count(g.count as u64),
                fmt_count(p.pages() as u64)
            );
        }
        b.push_str("</tbody></table>");
    }
    layout(cfg, "index.html", "Overview", Section::Overview, "", &b)
}

fn overview_stats(b: &mut String, s: &Summary) {
    let types: Vec<String> = s
        .camera_types
        .ranked()
        .iter()
        .map(|(k, c)| format!("{} {}", html(k), fmt_count(*c)))
        .collect();
    let _ = write!(
        b,
        r#"<h2>Table 1</h2>
<table><thead><tr><th class="num">Locations</th><th class="num">Area (km²)</th><th class="num">FPV/BEV pairs</th><th class="num">Camera models</th><th>Camera types</th></tr></thead>
<tbody><tr><td class="num">{}</td><td class="num">{:.3}</td><td class="num">{}</td><td class="num">{}</td><td>{}</td></tr></tbody></table>
<p class="lead">Area: the union of discs of 112 m around every image, as MIA counts it.</p>
"#,
        fmt_count(s.locations as u64),
        s.area_km2,
        fmt_count(s.pairs as u64),
        fmt_count(s.camera_models as u64),
        if types.is_empty() {
            "—".into()
        } else {
            types.join(", ")
        }
    );
    // Yields columns: the union of every place's numeric entries.
    let mut keys: Vec<String> = Vec::new();
    for p in &s.places {
        for (k, _) in p.yields.as_ref().map(yield_entries).unwrap_or_default() {
            if !keys.contains(&k) {
                keys.push(k);
            }
        }
    }
    b.push_str(r#"<h2>Places</h2><table><thead><tr><th>Place</th><th class="num">Pairs</th><th class="num">Area (km²)</th>"#);
    for k in &keys {
        let _ = write!(b, r#"<th class="num">{}</th>"#, html(k));
    }
    b.push_str("</tr></thead><tbody>");
    for p in &s.places {
        let _ = write!(
            b,
            r#"<tr><td>{}</td><td class="num">{}</td><td class="num">{:.3}</td>"#,
            html(&p.name),
            fmt_count(p.pairs as u64),
            p.area_km2
        );
        let y = p.yields.as_ref().map(yield_entries).unwrap_or_default();
        for k in &keys {
            match y.iter().find(|(n, _)| n == k) {
                Some((_, v)) => {
                    let _ = write!(b, r#"<td class="num">{}</td>"#, fmt_num(*v));
                }
                None => b.push_str(r#"<td class="num">—</td>"#),
            }
        }
        b.push_str("</tr>");
    }
    b.push_str("</tbody></table>");
    b.push_str(
        r#"<h2>Classes</h2><table><thead><tr><th>Class</th><th class="num">Pixel frequency</th><th class="num">Weight (inverse frequency)</th><th class="num">Weight (1 / presence)</th></tr></thead><tbody>"#,
    );
    for c in BevClass::ALL {
        let mi = BevClass::MAPPER.iter().position(|m| *m == c);
        let w = |v: &[f64]| match mi.and_then(|i| v.get(i)) {
            Some(x) => format!("{x:.3}"),
            None => "— (not predicted)".into(),
        };
        let _ = write!(
            b,
            r#"<tr><td><span class="swatch {}"></span>{}</td><td class="num">{:.4}</td><td class="num">{}</td><td class="num">{}</td></tr>"#,
            class_swatch(c),
            c.name(),
            s.class_frequency[c.channel()],
            w(&s.weights.inverse_frequency),
            w(&s.weights.presence)
        );
    }
    b.push_str("</tbody></table>");
    b.push_str(r#"<h2>Charts</h2><div class="charts">"#);
    for c in overview_charts(s) {
        b.push_str(&c);
    }
    b.push_str("</div>");
}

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
    for (i, (n, c)) in splits.iter().enumerate() {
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

/// What a gallery card shows of a sample.
#[derive(Clone, Debug, PartialEq)]
pub struct GalleryItem {
    /// Image id.
    pub id: String,
    /// Capture time, ms since the epoch.
    pub captured: Option<i64>,
}

impl GalleryItem {
    /// The card of a sample.
    pub fn of(s: &Sample) -> GalleryItem {
        GalleryItem {
            id: s.view.id.clone(),
            captured: s.capture_time_ms(),
        }
    }
}

fn pager(b: &mut String, p: &Pagination, page: usize, href: impl Fn(usize) -> String) {
    b.push_str(r#"<nav class="pager" aria-label="Pages">"#);
    if page > 1 {
        let _ = write!(
            b,
            r#"<a rel="prev" href="{}">‹ previous</a>"#,
            html(&href(page - 1))
        );
    } else {
        b.push_str(r#"<span class="off">‹ previous</span>"#);
    }
    for item in p.nav(page) {
        match item {
            NavItem::Page(n) if n == page => {
                let _ = write!(
                    b,
                    r#"<span class="current" aria-current="page">{}</span>"#,
                    fmt_count(n as u64)
                );
            }
            NavItem::Page(n) => {
                let _ = write!(
                    b,
                    r#"<a href="{}">{}</a>"#,
                    html(&href(n)),
                    fmt_count(n as u64)
                );
            }
            NavItem::Gap => b.push_str(r#"<span class="gap">…</span>"#),
        }
    }
    if page < p.pages() {
        let _ = write!(
            b,
            r#"<a rel="next" href="{}">next ›</a>"#,
            html(&href(page + 1))
        );
    } else {
        b.push_str(r#"<span class="off">next ›</span>"#);
    }
    b.push_str("</nav>");
}

/// Gallery page `page` of a place's split; `items` are that page's
/// samples (the caller slices them with [`Pagination::range`]).
pub fn gallery_page(
    cfg: &SiteConfig,
    place: &str,
    split: &str,
    pagination: &Pagination,
    page: usize,
    items: &[GalleryItem],
) -> String {
    let path = gallery_path(place, split, page);
    let root = root_of(&path);
    let mut b = String::new();
    let _ = write!(
        b,
        r#"<nav class="crumbs"><a href="{root}index.html#galleries">Galleries</a> › {} › {}</nav>
<h1>{} · {}</h1>
<p class="lead">{} pairs · page {} of {}. Each card: the photo, and its BEV mask (56 m × 56 m ahead of the camera, camera at the bottom centre).</p>
"#,
        html(place),
        html(split),
        html(place),
        html(split),
        fmt_count(pagination.total as u64),
        fmt_count(page as u64),
        fmt_count(pagination.pages() as u64)
    );
    b.push_str(&class_legend());
    let href = |n: usize| format!("{n}.html");
    pager(&mut b, pagination, page, href);
    b.push_str(r#"<ul class="grid">"#);
    for it in items {
        let id = html(&it.id);
        let date = it
            .captured
            .map(|t| format_utc(t)[..10].to_string())
            .unwrap_or_default();
        let _ = write!(
            b,
            r#"<li><a class="pair" href="{root}{}"><img class="photo" src="{root}{}" alt="Photo {id}" loading="lazy"><img class="mask" src="{root}{}" alt="BEV mask {id}" loading="lazy"></a><span class="cap">{id}{}{}</span></li>"#,
            html(&sample_path(place, &it.id)),
            html(&image_path(place, &it.id, ImageKind::Thumb)),
            html(&image_path(place, &it.id, ImageKind::Mask)),
            if date.is_empty() { "" } else { " · " },
            date
        );
    }
    b.push_str("</ul>");
    if items.is_empty() {
        b.push_str("<p>No pairs on this page.</p>");
    }
    pager(&mut b, pagination, page, href);
    layout(
        cfg,
        &path,
        &format!("{place} · {split} · page {page}"),
        Section::Galleries,
        "",
        &b,
    )
}

/// Where a sample page links to besides itself.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SampleNav {
    /// Previous sample of the same place and split.
    pub prev: Option<String>,
    /// Next sample of the same place and split.
    pub next: Option<String>,
    /// The gallery page listing it.
    pub gallery_page: usize,
}

/// The app link of an image: [`SiteConfig::app_url`] with the id filled
/// in, made relative to the page unless it is absolute.
pub fn app_link(cfg: &SiteConfig, root: &str, id: &str) -> String {
    let url = cfg.app_url.replace("{id}", &url_component(id));
    if url.contains("://") || url.starts_with('/') {
        url
    } else {
        format!("{root}{url}")
    }
}

fn fmt_opt(x: Option<f64>, decimals: usize) -> String {
    x.map(|v| format!("{v:.decimals$}"))
        .unwrap_or_else(|| "—".into())
}

/// A sample's page: the photo, the mask, the visibility mask, metadata and
/// links (Mapillary, the app, neighbours, its gallery page).
pub fn sample_page(cfg: &SiteConfig, s: &Sample, nav: &SampleNav) -> String {
    let id = &s.view.id;
    let path = sample_path(&s.place, id);
    let root = root_of(&path);
    let e = html(id);
    let mut b = String::new();
    let _ = write!(
        b,
        r#"<nav class="crumbs"><a href="{root}index.html#galleries">Galleries</a> › <a href="{root}{}">{} · {} · page {}</a> › {e}</nav>
<h1>Image {e}</h1>
<p class="lead"><a href="https://www.mapillary.com/app/?pKey={}">View on Mapillary</a> · <a class="app-link" href="{}">Open in the mapit app</a></p>
<div class="pairs">
<figure><img class="photo" src="{root}{}" alt="Photo {e}"><figcaption>The undistorted photo (FPV).</figcaption></figure>
<figure><img class="preview" src="{root}{}" alt="BEV mask {e} with legend"><figcaption>The BEV mask; Mapper's 50 m × 50 m window outlined, hidden cells shaded.</figcaption></figure>
"#,
        html(&gallery_path(&s.place, &s.split, nav.gallery_page.max(1))),
        html(&s.place),
        html(&s.split),
        nav.gallery_page.max(1),
        html(&url_component(id)),
        html(&app_link(cfg, &root, id)),
        html(&image_path(&s.place, id, ImageKind::Photo)),
        html(&image_path(&s.place, id, ImageKind::Preview)),
    );
    if s.has_visibility {
        let _ = writeln!(
            b,
            r#"<figure><img class="vis" src="{root}{}" alt="Visibility mask {e}"><figcaption>Visibility: white seen by the camera, grey hidden behind buildings.</figcaption></figure>"#,
            html(&image_path(&s.place, id, ImageKind::Visibility))
        );
    } else {
        b.push_str(
            "<figure><figcaption>No visibility mask in the dataset.</figcaption></figure>\n",
        );
    }
    b.push_str("</div>\n<h2>Metadata</h2>\n<table class=\"meta\"><tbody>\n");
    let mut row = |k: &str, v: String| {
        let _ = writeln!(b, "<tr><th>{}</th><td>{}</td></tr>", html(k), v);
    };
    let v = &s.view;
    let m = s.meta.clone().unwrap_or_default();
    row("Image id", e.to_string());
    row("Place", html(&s.place).into_owned());
    row("Split", html(&s.split).into_owned());
    row("Sequence", html(&v.sequence).into_owned());
    row(
        "Captured",
        s.capture_time_ms()
            .map(format_utc)
            .unwrap_or_else(|| "—".into()),
    );
    row(
        "Position (lat, lon)",
        match (v.lat, v.lon) {
            (Some(la), Some(lo)) => format!(
                r#"{la:.6}, {lo:.6} (<a href="https://www.openstreetmap.org/?mlat={la:.6}&amp;mlon={lo:.6}#map=19/{la:.6}/{lo:.6}">OpenStreetMap</a>)"#
            ),
            _ => "—".into(),
        },
    );
    row(
        "Heading (SfM, ° from north)",
        fmt_opt(m.computed_compass_angle, 1),
    );
    row("Compass (EXIF, °)", fmt_opt(v.compass_angle, 1));
    row(
        "Roll, pitch, yaw (°)",
        v.roll_pitch_yaw
            .map(|[r, p, y]| format!("{r:.2}, {p:.2}, {y:.2}"))
            .unwrap_or_else(|| "—".into()),
    );
    row(
        "Camera centre, local ENU (m)",
        v.t_c2w
            .map(|[x, y, z]| format!("{x:.2}, {y:.2}, {z:.2}"))
            .unwrap_or_else(|| "—".into()),
    );
    row(
        "GPS (lat, lon, alt)",
        v.gps_position
            .as_ref()
            .map(|g| {
                g.iter()
                    .map(|x| format!("{x:.6}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            })
            .unwrap_or_else(|| "—".into()),
    );
    let cam = v.camera.clone().unwrap_or_default();
    row(
        "Camera model (dump.json)",
        format!(
            "{}{}",
            html(cam.model.as_deref().unwrap_or("—")),
            match (cam.width, cam.height) {
                (Some(w), Some(h)) => format!(", {w} × {h} px"),
                _ => String::new(),
            }
        ),
    );
    row(
        "Intrinsics (fx, fy, cx, cy)",
        if cam.params.is_empty() {
            "—".into()
        } else {
            cam.params
                .iter()
                .map(|x| format!("{x:.2}"))
                .collect::<Vec<_>>()
                .join(", ")
        },
    );
    let make_model = format!(
        "{} {}",
        m.make.as_deref().unwrap_or(""),
        m.model.as_deref().unwrap_or("")
    );
    row(
        "Make and model",
        if make_model.trim().is_empty() {
            "—".into()
        } else {
            html(make_model.trim()).into_owned()
        },
    );
    row(
        "Camera type",
        html(m.camera_type.as_deref().unwrap_or("—")).into_owned(),
    );
    row(
        "Original size",
        m.original_size
            .map(|(w, h)| format!("{w} × {h} px"))
            .unwrap_or_else(|| "—".into()),
    );
    row(
        "Uploaded by",
        html(m.creator.as_deref().unwrap_or("—")).into_owned(),
    );
    row("Quality score", fmt_opt(m.quality_score, 2));
    b.push_str("</tbody></table>\n");
    b.push_str(r#"<nav class="pager" aria-label="Neighbours">"#);
    match &nav.prev {
        Some(p) => {
            let _ = write!(
                b,
                r#"<a rel="prev" href="{}.html">‹ {}</a>"#,
                html(&slug(p)),
                html(p)
            );
        }
        None => b.push_str(r#"<span class="off">‹ first</span>"#),
    }
    match &nav.next {
        Some(n) => {
            let _ = write!(
                b,
                r#"<a rel="next" href="{}.html">{} ›</a>"#,
                html(&slug(n)),
                html(n)
            );
        }
        None => b.push_str(r#"<span class="off">last ›</span>"#),
    }
    b.push_str("</nav>");
    layout(
        cfg,
        &path,
        &format!("Image {id}"),
        Section::Galleries,
        "",
        &b,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::{Metadata, View};

    fn cfg() -> SiteConfig {
        SiteConfig {
            title: "Test & <data>".into(),
            tiles: None,
            ..SiteConfig::default()
        }
    }

    fn hostile_sample() -> Sample {
        Sample {
            place: "a&b <place>".into(),
            split: "tr\"ain".into(),
            view: View {
                sequence: "<seq>".into(),
                view: "<img src=x onerror=alert(1)>_undistorted".into(),
                id: "<img src=x onerror=alert(1)>".into(),
                lat: Some(60.0),
                lon: Some(24.0),
                ..View::default()
            },
            meta: Some(Metadata {
                make: Some("<script>alert(1)</script>".into()),
                model: Some("\"quoted\" & 'single'".into()),
                creator: Some("</td></tr><tr><td class=x>".into()),
                ..Metadata::default()
            }),
            has_visibility: true,
        }
    }

    /// No text from the data appears unescaped; the only tags are the
    /// generator's own.
    fn assert_no_injection(page: &str) {
        for bad in [
            "<script>alert",
            "<img src=x",
            "onerror=alert(1)>",
            "<td class=x>",
            "<place>",
            "<seq>",
            "\"quoted\"",
        ] {
            assert!(!page.contains(bad), "unescaped {bad:?} in page");
        }
    }

    #[test]
    fn sample_pages_escape_everything_from_the_data() {
        let s = hostile_sample();
        let p = sample_page(
            &cfg(),
            &s,
            &SampleNav {
                prev: Some("<p>".into()),
                next: None,
                gallery_page: 2,
            },
        );
        assert_no_injection(&p);
        assert!(p.contains("&lt;script&gt;alert(1)&lt;/script&gt;"));
        assert!(p.contains("&quot;quoted&quot; &amp; &#39;single&#39;"));
        // Links are built from slugs and URL-encoded ids.
        assert!(p.contains(
            "https://www.mapillary.com/app/?pKey=%3Cimg%20src%3Dx%20onerror%3Dalert%281%29%3E"
        ));
        assert!(p.contains(&format!(
            "../../{}",
            html(&image_path(&s.place, &s.view.id, ImageKind::Photo))
        )));
        assert!(p.contains(r#"href="~3Cp~3E.html""#));
        assert!(!p.contains(" style="), "the CSP forbids style attributes");
        assert!(!p.contains("<script"), "no script on sample pages");
    }

    #[test]
    fn every_page_has_csp_footer_and_attribution() {
        let s = hostile_sample();
        let c = cfg();
        let pages = [
            overview_page(
                &c,
                None,
                Some("<boom>"),
                &[GalleryRef {
                    place: s.place.clone(),
                    split: s.split.clone(),
                    count: 1,
                }],
                0,
            ),
            map_page(
                &c,
                &[MapPlace {
                    name: s.place.clone(),
                    count: 1,
                }],
                &[(s.split.clone(), 1)],
            ),
            gallery_page(
                &c,
                &s.place,
                &s.split,
                &Pagination::new(1, 48),
                1,
                &[GalleryItem::of(&s)],
            ),
            sample_page(&c, &s, &SampleNav::default()),
        ];
        for p in &pages {
            assert!(p.starts_with("<!DOCTYPE html>"));
            assert!(p.contains(r#"<meta http-equiv="Content-Security-Policy" content="default-src &#39;none&#39;; script-src &#39;self&#39;;"#));
            // The attribution lines, read as text (tags removed).
            let text = strip_tags(p);
            assert!(text.contains(ATTRIBUTION_IMAGERY), "{text}");
            assert!(text.contains(ATTRIBUTION_MAP));
            assert_no_injection(p);
            assert!(!p.contains(" style="));
            // Scripts only by src, never inline.
            for (i, _) in p.match_indices("<script") {
                assert!(p[i..].starts_with("<script src="), "inline script at {i}");
            }
            assert!(p.contains("Test &amp; &lt;data&gt;"));
        }
        assert!(pages[0].contains("Statistics unavailable: &lt;boom&gt;"));
    }

    fn strip_tags(s: &str) -> String {
        let mut out = String::new();
        let mut in_tag = false;
        for ch in s.chars() {
            match ch {
                '<' => in_tag = true,
                '>' => in_tag = false,
                c if !in_tag => out.push(c),
                _ => {}
            }
        }
        out
    }

    #[test]
    fn csp_allows_tiles_and_workers_on_the_map_page_only() {
        let mut c = cfg();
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

    #[test]
    fn paths_and_relative_roots() {
        assert_eq!(
            gallery_path("new_york", "train", 3),
            "gallery/new_york/train/3.html"
        );
        assert_eq!(sample_path("lund", "123"), "samples/lund/123.html");
        assert_eq!(
            image_path("lund", "123", ImageKind::Thumb),
            "img/lund/123.thumb.jpg"
        );
        assert_eq!(
            sample_path("../..", "../x"),
            "samples/~2E.~2F../~2E.~2Fx.html"
        );
        assert_eq!(root_of("index.html"), "");
        assert_eq!(root_of("samples/lund/1.html"), "../../");
        assert_eq!(root_of("gallery/a/b/1.html"), "../../../");
        let c = cfg();
        assert_eq!(
            app_link(&c, "../../", "12 3"),
            "../../../app/index.html#image=12%203"
        );
        let abs = SiteConfig {
            app_url: "https://app.example/#image={id}".into(),
            ..cfg()
        };
        assert_eq!(
            app_link(&abs, "../../", "1"),
            "https://app.example/#image=1"
        );
    }

    #[test]
    fn counts_and_split_order() {
        assert_eq!(fmt_count(0), "0");
        assert_eq!(fmt_count(999), "999");
        assert_eq!(fmt_count(1000), "1,000");
        assert_eq!(fmt_count(1_234_567), "1,234,567");
        assert_eq!(
            order_splits(["zeta", UNASSIGNED, "test", "train", "alpha", "val", "train"]),
            vec!["train", "val", "test", "alpha", "zeta", UNASSIGNED]
        );
        assert_ne!(split_color("train", 0), split_color("val", 1));
    }

    #[test]
    fn gallery_pages_link_neighbours_and_samples() {
        let c = cfg();
        let items: Vec<GalleryItem> = (0..48)
            .map(|i| GalleryItem {
                id: format!("{}", 1000 + i),
                captured: Some(1_625_000_000_000),
            })
            .collect();
        let p = Pagination::new(1000, 48);
        let page = gallery_page(&c, "lund", "train", &p, 2, &items);
        assert!(page.contains(r#"<a rel="prev" href="1.html">"#));
        assert!(page.contains(r#"<a rel="next" href="3.html">"#));
        assert!(
            page.contains(r#"href="21.html""#),
            "the last page is linked"
        );
        assert_eq!(page.matches("<li><a class=\"pair\"").count(), 48);
        assert!(page.contains(r#"href="../../../samples/lund/1000.html""#));
        assert!(page.contains(r#"src="../../../img/lund/1000.thumb.jpg""#));
        assert!(page.contains(r#"src="../../../img/lund/1000.mask.png""#));
        assert!(page.contains("2021-06-29"));
        let first = gallery_page(&c, "lund", "train", &p, 1, &items);
        assert!(first.contains(r#"<span class="off">‹ previous</span>"#));
    }

    fn summary() -> Summary {
        let mut models = Histogram::default();
        for (k, n) in [("Apple <iPhone>", 5), ("GoPro Max", 2)] {
            for _ in 0..n {
                models.add(k);
            }
        }
        let mut years = Histogram::default();
        years.add("2019");
        years.add("2021");
        Summary {
            locations: 2,
            area_km2: 1.2345,
            pairs: 7,
            camera_models: 2,
            camera_types: Histogram::default(),
            places: vec![
                PlaceSummary {
                    name: "lund".into(),
                    pairs: 5,
                    area_km2: 1.0,
                    yields: Some(serde_json::json!({"points": 100, "kept": 5, "note": "text"})),
                },
                PlaceSummary {
                    name: "<b>".into(),
                    pairs: 2,
                    area_km2: 0.2345,
                    yields: None,
                },
            ],
            class_frequency: [0.5, 0.01, 0.2, 0.0, 0.15, 0.0, 0.05, 0.02, 0.0],
            weights: MapperWeights {
                classes: BevClass::MAPPER.iter().map(|c| c.name().into()).collect(),
                inverse_frequency: vec![1.0, 50.0, 2.5, 3.333, 10.0, 25.0],
                presence: vec![1.0, 4.35, 1.2, 1.1, 6.7, 7.56],
            },
            camera_model_histogram: models,
            capture_year_histogram: years,
        }
    }

    #[test]
    fn overview_shows_table_one_yields_classes_and_charts() {
        let s = summary();
        let p = overview_page(
            &cfg(),
            Some(&s),
            None,
            &[GalleryRef {
                place: "lund".into(),
                split: "train".into(),
                count: 5,
            }],
            3,
        );
        assert!(
            p.contains(r#"<td class="num">1.234</td>"#)
                || p.contains(r#"<td class="num">1.235</td>"#)
        );
        assert!(
            p.contains(r#"<th class="num">points</th>"#)
                && p.contains(r#"<th class="num">kept</th>"#)
        );
        assert!(!p.contains(">note<"), "non-numeric yields are not columns");
        assert!(p.contains(r#"<td class="num">100</td>"#));
        assert!(p.contains("<td>&lt;b&gt;</td>"));
        assert!(p.contains("4.350") && p.contains("— (not predicted)"));
        assert!(p.contains("Apple &lt;iPhone&gt;"));
        assert!(p.contains("3 samples left out"));
        assert!(p.contains(r#"href="gallery/lund/train/1.html""#));
        // Charts: class frequency, pairs per place, lund's yields, models, types, years.
        assert_eq!(overview_charts(&s).len(), 6);
        assert_eq!(p.matches("<svg").count(), 6);
        // Class bars use the palette.
        assert!(p.contains(&format!(r#"fill="{}""#, BevClass::Building.hex())));
        assert_no_injection(&p);
    }

    #[test]
    fn map_page_loads_scripts_by_src_and_passes_colours_as_data() {
        let mut c = cfg();
        c.tiles = Some(TileSource::osm());
        let p = map_page(
            &c,
            &[
                MapPlace {
                    name: "lund".into(),
                    count: 3,
                },
                MapPlace {
                    name: "a b".into(),
                    count: 1,
                },
            ],
            &[("train".into(), 3), ("val".into(), 1)],
        );
        assert!(p.contains(r#"<script src="data/points-lund.js" defer>"#));
        assert!(p.contains(r#"<script src="data/points-a~20b.js" defer>"#));
        assert!(p.contains(r#"<img src="data/plot-lund.svg""#));
        assert!(p.contains(r#"data-split-colors="{&quot;train&quot;:&quot;#1f77b4&quot;,&quot;val&quot;:&quot;#ff7f0e&quot;}""#));
        assert!(p.contains(r#"data-tiles="https://tile.openstreetmap.org/{z}/{x}/{y}.png""#));
        assert!(p.contains(r#"id="osm-toggle""#));
        let head_end = p.find("</head>").unwrap();
        assert!(p[..head_end].contains("assets/map.js"));
        let no_tiles = map_page(&cfg(), &[], &[]);
        assert!(!no_tiles.contains("osm-toggle"));
        assert!(no_tiles.contains(r#"data-tiles="""#));
    }
}
