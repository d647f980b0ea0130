//! The overview's charts: the [`Summary`] turned into bar charts (drawn
//! by [`crate::svg`]), each an inline `<svg>` in a `<figure>`.

use mapit_core::BevClass;

use crate::escape::html;
use crate::layout::{fmt_count, fmt_num};
use crate::summary::{yield_entries, Summary};
use crate::svg::{self, Bar};

/// The colour of bars that stand for no class.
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
