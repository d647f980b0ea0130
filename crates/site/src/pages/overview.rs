//! The overview (`index.html`): Table 1 of `mapit stats`, the places with
//! their curation yields, class frequencies and weights, the charts, and
//! the list of galleries.

use std::collections::BTreeSet;
use std::fmt::Write;

use mapit_core::BevClass;

use crate::assets::class_swatch;
use crate::charts::overview_charts;
use crate::config::SiteConfig;
use crate::escape::html;
use crate::layout::{fmt_count, fmt_num, layout, Section};
use crate::paginate::Pagination;
use crate::summary::{yield_entries, Summary};
use crate::urls::gallery_path;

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
