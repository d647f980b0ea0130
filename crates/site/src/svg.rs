//! Charts drawn as SVG text by the generator, so the site needs no charting
//! script and the charts show with JavaScript off.
//!
//! Two kinds: horizontal bar charts (class frequencies, yields, camera
//! models, capture years) and a plot of image positions, the map's
//! fallback when WebGL is not there. The plot bins positions into cells a
//! few pixels wide, so its size is bounded by its area, not by the number
//! of images (a city of a million images draws the same few hundred
//! kilobytes at most).

use std::collections::BTreeSet;
use std::fmt::Write;

use crate::escape::html;

/// One bar.
#[derive(Clone, Debug, PartialEq)]
pub struct Bar {
    /// Label left of the bar (any text; escaped here).
    pub label: String,
    /// Length of the bar, relative to the longest one.
    pub value: f64,
    /// The value as printed right of the bar.
    pub display: String,
    /// Fill colour, `#rrggbb`.
    pub color: String,
}

/// Geometry of bar charts, in CSS pixels.
const WIDTH: f64 = 640.0;
const LABEL_W: f64 = 170.0;
const VALUE_W: f64 = 90.0;
const ROW_H: f64 = 22.0;
const BAR_H: f64 = 14.0;
const TOP: f64 = 8.0;

/// The bar area's width: what a bar of the maximal value spans.
pub const BAR_AREA: f64 = WIDTH - LABEL_W - VALUE_W - 10.0;

/// Labels longer than this many characters are cut (with `…`) so they fit
/// the label column; the full text stays in the bar's tooltip.
const MAX_LABEL_CHARS: usize = 22;

/// A horizontal bar chart, as an `<svg>` element to place in HTML.
/// `title` is its accessible name. Bars keep their order; non-finite or
/// negative values draw as empty bars. With no bars it says "no data".
pub fn bar_chart(title: &str, bars: &[Bar]) -> String {
    let rows = bars.len().max(1);
    let height = TOP * 2.0 + rows as f64 * ROW_H;
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" class="chart" role="img" viewBox="0 0 {WIDTH} {height}" width="{WIDTH}" height="{height}"><title>{}</title>"#,
        html(title)
    );
    if bars.is_empty() {
        let _ = write!(
            s,
            r##"<text x="{LABEL_W}" y="{}" fill="#666">no data</text>"##,
            TOP + ROW_H * 0.7
        );
    }
    let max = bars
        .iter()
        .map(|b| b.value)
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max);
    for (i, b) in bars.iter().enumerate() {
        let y = TOP + i as f64 * ROW_H;
        let len = if max > 0.0 && b.value.is_finite() && b.value > 0.0 {
            // A non-zero value always shows at least a sliver.
            (b.value / max * BAR_AREA).max(1.0)
        } else {
            0.0
        };
        let label: String = if b.label.chars().count() > MAX_LABEL_CHARS {
            let mut t: String = b.label.chars().take(MAX_LABEL_CHARS - 1).collect();
            t.push('…');
            t
        } else {
            b.label.clone()
        };
        let ty = y + ROW_H * 0.68;
        let _ = write!(
            s,
            r#"<text x="{}" y="{ty:.1}" text-anchor="end">{}</text><rect x="{LABEL_W}" y="{:.1}" width="{len:.2}" height="{BAR_H}" fill="{}"><title>{}: {}</title></rect><text x="{:.2}" y="{ty:.1}">{}</text>"#,
            LABEL_W - 6.0,
            html(&label),
            y + (ROW_H - BAR_H) / 2.0,
            html(&b.color),
            html(&b.label),
            html(&b.display),
            LABEL_W + len + 5.0,
            html(&b.display),
        );
    }
    s.push_str("</svg>");
    s
}

/// The `n − 1` largest entries of `ranked` (already sorted by decreasing
/// count) and one "other (k)" entry summing the rest, or `ranked` itself if
/// it has at most `n` entries.
pub fn top_n(ranked: &[(&str, u64)], n: usize) -> Vec<(String, u64)> {
    if ranked.len() <= n || n == 0 {
        return ranked.iter().map(|(k, c)| (k.to_string(), *c)).collect();
    }
    let mut out: Vec<(String, u64)> = ranked[..n - 1]
        .iter()
        .map(|(k, c)| (k.to_string(), *c))
        .collect();
    let rest = &ranked[n - 1..];
    out.push((
        format!("other ({})", rest.len()),
        rest.iter().map(|(_, c)| c).sum(),
    ));
    out
}

/// One image position in a plot, with the index of its series (split).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlotPoint {
    /// Latitude, degrees.
    pub lat: f64,
    /// Longitude, degrees.
    pub lon: f64,
    /// Index into the series passed to [`points_plot`].
    pub series: usize,
}

/// Side of a plot cell in pixels: positions are binned to cells this size.
pub const CELL: f64 = 4.0;

/// Side of the square drawn per occupied cell: a little larger than the
/// cell, so a lone image is easy to see and a dense street draws solid.
pub const MARKER: f64 = 5.0;

/// Margin around the plotted area, pixels.
const MARGIN: f64 = 8.0;

/// Room kept free at the bottom for the scale bar, pixels.
const SCALE_ROOM: f64 = 16.0;

/// A standalone SVG document plotting `points` in an equirectangular
/// projection scaled by cos(latitude) (true shape at city scale), fitted
/// into `width × height` pixels with north up. Each series (`(name,
/// colour)`) is one `<path>` of filled cells; later series are drawn over
/// earlier ones. Points with non-finite coordinates or an unknown series
/// are left out.
pub fn points_plot(
    title: &str,
    points: &[PlotPoint],
    series: &[(&str, &str)],
    width: f64,
    height: f64,
) -> String {
    let ok: Vec<&PlotPoint> = points
        .iter()
        .filter(|p| p.lat.is_finite() && p.lon.is_finite() && p.series < series.len())
        .collect();
    let mut s = String::new();
    let _ = write!(
        s,
        r##"<svg xmlns="http://www.w3.org/2000/svg" role="img" viewBox="0 0 {width} {height}" width="{width}" height="{height}"><title>{}</title><rect width="{width}" height="{height}" fill="#f4f3ef"/>"##,
        html(title)
    );
    if ok.is_empty() {
        let _ = write!(
            s,
            r##"<text x="{}" y="{}" text-anchor="middle" fill="#666">no positions</text></svg>"##,
            width / 2.0,
            height / 2.0
        );
        return s;
    }
    let (mut lat0, mut lat1, mut lon0, mut lon1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for p in &ok {
        lat0 = lat0.min(p.lat);
        lat1 = lat1.max(p.lat);
        lon0 = lon0.min(p.lon);
        lon1 = lon1.max(p.lon);
    }
    let k = ((lat0 + lat1) / 2.0).to_radians().cos().max(0.01);
    // A lone point (or a line) still gets a ~200 m wide frame.
    let min_extent = 0.002;
    let (ex, ey) = (
        ((lon1 - lon0) * k).max(min_extent),
        (lat1 - lat0).max(min_extent),
    );
    let (cx, cy) = ((lon0 + lon1) / 2.0, (lat0 + lat1) / 2.0);
    let (aw, ah) = (
        width - 2.0 * MARGIN - CELL,
        height - 2.0 * MARGIN - CELL - SCALE_ROOM,
    );
    let scale = (aw / ex).min(ah / ey);
    let mut cells: Vec<BTreeSet<(u32, u32)>> = vec![BTreeSet::new(); series.len()];
    for p in ok {
        let x = width / 2.0 + (p.lon - cx) * k * scale;
        let y = (height - SCALE_ROOM) / 2.0 - (p.lat - cy) * scale;
        let (ix, iy) = ((x / CELL).floor(), (y / CELL).floor());
        cells[p.series].insert((ix.max(0.0) as u32, iy.max(0.0) as u32));
    }
    let off = (MARKER - CELL) / 2.0;
    for ((_, color), set) in series.iter().zip(&cells) {
        if set.is_empty() {
            continue;
        }
        let _ = write!(s, r#"<path fill="{}" d=""#, html(color));
        for (ix, iy) in set {
            let _ = write!(
                s,
                "M{} {}h{MARKER}v{MARKER}h-{MARKER}z",
                *ix as f64 * CELL - off,
                *iy as f64 * CELL - off
            );
        }
        s.push_str(r#""/>"#);
    }
    scale_bar(&mut s, scale, height);
    s.push_str("</svg>");
    s
}

/// Metres per degree of latitude (mean; the plot is a city wide, where
/// this is good to half a per cent).
const M_PER_DEG: f64 = 111_320.0;

/// A scale bar in the bottom left corner: the longest of 1-2-5 × 10ⁿ
/// metres that fits in a quarter of the width. `px_per_deg` is the plot's
/// scale along a meridian.
fn scale_bar(s: &mut String, px_per_deg: f64, height: f64) {
    let px_per_m = px_per_deg / M_PER_DEG;
    let max_px = 120.0;
    let mut best = None;
    for exp in 0..7 {
        for m in [1.0, 2.0, 5.0] {
            let metres = m * 10f64.powi(exp);
            if metres * px_per_m <= max_px {
                best = Some(metres);
            }
        }
    }
    let Some(metres) = best else { return };
    let (len, y) = (metres * px_per_m, height - MARGIN);
    let label = if metres >= 1000.0 {
        format!("{} km", metres / 1000.0)
    } else {
        format!("{metres} m")
    };
    let _ = write!(
        s,
        r##"<path d="M{MARGIN} {:.1}v4h{len:.1}v-4" fill="none" stroke="#333" stroke-width="1.5"/><text x="{:.1}" y="{:.1}" font-size="11" font-family="sans-serif" fill="#333">{label}</text>"##,
        y - 4.0,
        MARGIN + len + 4.0,
        y,
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Parses `svg` as XML (it must be well-formed) and returns each
    /// element's name and attributes, in document order.
    fn elements(svg: &str) -> Vec<(String, Vec<(String, String)>)> {
        use quick_xml::events::Event;
        let mut r = quick_xml::Reader::from_str(svg);
        let mut out = Vec::new();
        loop {
            match r.read_event().expect("well-formed SVG") {
                Event::Start(e) | Event::Empty(e) => {
                    let attrs = e
                        .attributes()
                        .map(|a| {
                            let a = a.expect("well-formed attribute");
                            (
                                a.key.into_inner().to_string(),
                                a.normalized_value(quick_xml::XmlVersion::Implicit1_0)
                                    .unwrap()
                                    .into_owned(),
                            )
                        })
                        .collect();
                    out.push((e.name().into_inner().to_string(), attrs));
                }
                Event::Eof => break,
                _ => {}
            }
        }
        out
    }

    fn attr<'a>(attrs: &'a [(String, String)], k: &str) -> &'a str {
        &attrs.iter().find(|(a, _)| a == k).unwrap().1
    }

    fn bar(label: &str, value: f64) -> Bar {
        Bar {
            label: label.into(),
            value,
            display: format!("{value}"),
            color: "#123456".into(),
        }
    }

    #[test]
    fn bar_lengths_are_proportional_and_labels_escaped() {
        let svg = bar_chart(
            "Camera <models> & more",
            &[
                bar("a", 10.0),
                bar("<b>&", 5.0),
                bar("c", 0.0),
                bar("d", f64::NAN),
            ],
        );
        let els = elements(&svg);
        let rects: Vec<f64> = els
            .iter()
            .filter(|(n, a)| n == "rect" && a.iter().any(|(k, _)| k == "fill"))
            .map(|(_, a)| attr(a, "width").parse().unwrap())
            .collect();
        assert_eq!(rects.len(), 4);
        assert!((rects[0] - BAR_AREA).abs() < 0.01, "{rects:?}");
        assert!((rects[1] - BAR_AREA / 2.0).abs() < 0.01);
        assert_eq!(rects[2], 0.0);
        assert_eq!(rects[3], 0.0);
        assert!(!svg.contains("<b>"));
        assert!(svg.contains("&lt;b&gt;&amp;"));
        assert!(svg.contains("Camera &lt;models&gt; &amp; more"));
        // The SVG's declared height holds every row.
        let root = &els[0].1;
        let h: f64 = attr(root, "height").parse().unwrap();
        assert!(h >= 4.0 * ROW_H);
    }

    #[test]
    fn tiny_values_still_show_and_empty_charts_say_so() {
        let svg = bar_chart("t", &[bar("big", 1e9), bar("tiny", 1.0)]);
        let widths: Vec<f64> = elements(&svg)
            .iter()
            .filter(|(n, _)| n == "rect")
            .map(|(_, a)| attr(a, "width").parse().unwrap())
            .collect();
        assert!(widths[1] >= 1.0);
        let empty = bar_chart("t", &[]);
        elements(&empty);
        assert!(empty.contains("no data"));
    }

    #[test]
    fn long_labels_are_cut_but_kept_in_the_tooltip() {
        let long = "Manufacturer With A Very Long Name Model 12345";
        let svg = bar_chart("t", &[bar(long, 1.0)]);
        elements(&svg);
        assert!(svg.contains(&format!("<title>{long}: 1</title>")));
        assert!(svg.contains('…'));
    }

    #[test]
    fn top_n_folds_the_tail() {
        let ranked = [("a", 5), ("b", 4), ("c", 3), ("d", 2)];
        assert_eq!(
            top_n(&ranked, 3),
            vec![("a".into(), 5), ("b".into(), 4), ("other (2)".into(), 5)]
        );
        assert_eq!(top_n(&ranked, 4).len(), 4);
        assert_eq!(top_n(&ranked, 10).len(), 4);
    }

    /// The cells a path draws, as (x, y) of their top-left corners.
    fn path_cells(d: &str) -> Vec<(f64, f64)> {
        d.split('M')
            .filter(|p| !p.is_empty())
            .map(|p| {
                let mut it = p.split(['h', ' ']);
                (
                    it.next().unwrap().parse().unwrap(),
                    it.next().unwrap().parse().unwrap(),
                )
            })
            .collect()
    }

    #[test]
    fn plot_puts_points_inside_with_north_up() {
        let pts = [
            PlotPoint {
                lat: 60.17,
                lon: 24.94,
                series: 0,
            },
            PlotPoint {
                lat: 60.18,
                lon: 24.94,
                series: 1,
            }, // north of the first
            PlotPoint {
                lat: 60.17,
                lon: 24.96,
                series: 1,
            }, // east of the first
            PlotPoint {
                lat: f64::NAN,
                lon: 24.9,
                series: 0,
            },
            PlotPoint {
                lat: 60.0,
                lon: 24.9,
                series: 7,
            },
        ];
        let svg = points_plot(
            "Hel<sinki>",
            &pts,
            &[("train", "#111111"), ("val", "#222222")],
            400.0,
            300.0,
        );
        let els = elements(&svg);
        let paths: Vec<&Vec<(String, String)>> = els
            .iter()
            .filter(|(n, a)| n == "path" && a.iter().any(|(k, v)| k == "fill" && v != "none"))
            .map(|(_, a)| a)
            .collect();
        assert_eq!(paths.len(), 2);
        let a = path_cells(attr(paths[0], "d"));
        let b = path_cells(attr(paths[1], "d"));
        assert_eq!(a.len(), 1);
        assert_eq!(b.len(), 2);
        for &(x, y) in a.iter().chain(&b) {
            assert!((0.0..=400.0 - MARKER).contains(&x) && (0.0..=300.0 - MARKER).contains(&y));
        }
        let (first, north, east) = (
            a[0],
            b.iter().find(|c| c.0 == a[0].0).unwrap(),
            b.iter().find(|c| c.1 == a[0].1).unwrap(),
        );
        assert!(north.1 < first.1, "north is up");
        assert!(east.0 > first.0, "east is right");
        // 0.01° of latitude is 1.11 km, 0.02° of longitude at 60° N 1.11 km too:
        // the projection keeps shape.
        let (dy, dx) = (first.1 - north.1, east.0 - first.0);
        assert!((dx - dy).abs() <= CELL + 1e-9, "dx {dx} dy {dy}");
        assert!(svg.contains("Hel&lt;sinki&gt;"));
    }

    #[test]
    fn plot_size_is_bounded_by_its_area() {
        // A million positions in a 5 km square: the SVG holds at most one
        // cell per pixel cell and series.
        let mut x: u64 = 12345;
        let mut rnd = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x % 1_000_000) as f64 / 1_000_000.0
        };
        let pts: Vec<PlotPoint> = (0..1_000_000)
            .map(|i| PlotPoint {
                lat: 60.15 + 0.045 * rnd(),
                lon: 24.9 + 0.09 * rnd(),
                series: i % 3,
            })
            .collect();
        let svg = points_plot(
            "big",
            &pts,
            &[("train", "#1"), ("val", "#2"), ("test", "#3")],
            480.0,
            360.0,
        );
        let max_cells = (480.0 / CELL) * (360.0 / CELL) * 3.0;
        let drawn = svg.matches('M').count() as f64 - 1.0; // less the scale bar
        assert!(drawn <= max_cells, "{drawn} > {max_cells}");
        assert!(svg.len() < 2_000_000, "{} bytes", svg.len());
    }

    #[test]
    fn scale_bar_measures_the_plot() {
        // Two points 0.01° of latitude (1113 m) apart, fitted into the
        // plot's height: the bar's length in pixels over its label in
        // metres is the plot's pixels per metre.
        let pts = [
            PlotPoint {
                lat: 60.17,
                lon: 24.94,
                series: 0,
            },
            PlotPoint {
                lat: 60.18,
                lon: 24.94,
                series: 0,
            },
        ];
        let svg = points_plot("x", &pts, &[("all", "#000000")], 400.0, 300.0);
        let els = elements(&svg);
        let bar = els
            .iter()
            .find(|(n, a)| n == "path" && attr(a, "fill") == "none")
            .map(|(_, a)| attr(a, "d"))
            .unwrap();
        let len: f64 = bar
            .split('h')
            .nth(1)
            .unwrap()
            .split('v')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        let label_at = svg.rfind("</text>").unwrap();
        let label = &svg[svg[..label_at].rfind('>').unwrap() + 1..label_at];
        let metres: f64 = if let Some(km) = label.strip_suffix(" km") {
            km.parse::<f64>().unwrap() * 1000.0
        } else {
            label.strip_suffix(" m").unwrap().parse().unwrap()
        };
        let plot_px_per_m = (300.0 - 2.0 * MARGIN - CELL - SCALE_ROOM) / 1113.2;
        assert!(
            (len / metres - plot_px_per_m).abs() < 0.01 * plot_px_per_m,
            "{len} px for {label}"
        );
        assert!((24.0..=120.0).contains(&len));
    }

    #[test]
    fn plot_of_nothing_or_one_point() {
        let svg = points_plot("x", &[], &[("all", "#000000")], 200.0, 100.0);
        elements(&svg);
        assert!(svg.contains("no positions"));
        let one = points_plot(
            "x",
            &[PlotPoint {
                lat: 0.0,
                lon: 0.0,
                series: 0,
            }],
            &[("all", "#000000")],
            200.0,
            100.0,
        );
        let cells = path_cells(attr(
            elements(&one)
                .iter()
                .find(|(n, a)| n == "path" && attr(a, "fill") != "none")
                .map(|(_, a)| a)
                .unwrap(),
            "d",
        ));
        assert_eq!(cells.len(), 1);
        // It is drawn in the middle (of the part above the scale bar).
        assert!(
            (cells[0].0 + MARKER / 2.0 - 100.0).abs() <= CELL
                && (cells[0].1 + MARKER / 2.0 - (100.0 - SCALE_ROOM) / 2.0).abs() <= CELL
        );
    }
}
