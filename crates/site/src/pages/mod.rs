//! The site's four kinds of page, as strings rendered from data: the
//! overview, the map, the galleries and one page per sample. Each builds
//! its body and hands it to [`crate::layout`] for the shared frame; paths
//! come from [`crate::urls`].

mod gallery;
mod map;
mod overview;
mod sample;

pub use gallery::{gallery_page, GalleryItem};
pub use map::{map_page, MapPlace, PLOT_SIZE};
pub use overview::{overview_page, GalleryRef};
pub use sample::{linked_sample_page, sample_page, DatasetFiles, SampleNav};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::charts::overview_charts;
    use crate::config::{SiteConfig, TileSource, ATTRIBUTION_IMAGERY, ATTRIBUTION_MAP};
    use crate::dataset::{Metadata, Sample, View};
    use crate::escape::html;
    use crate::paginate::Pagination;
    use crate::summary::{PlaceSummary, Summary};
    use crate::urls::{image_path, ImageKind, APP_URL_IN_SITE};
    use mapit_core::BevClass;
    use mapit_stats::classes::MapperWeights;
    use mapit_stats::histogram::Histogram;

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
    fn sample_pages_link_the_app_only_where_there_is_one() {
        let s = hostile_sample();
        let without = sample_page(&cfg(), &s, &SampleNav::default());
        assert!(!without.contains("app-link"), "no app, no link");
        assert!(!without.contains("Open in the mapit app"));
        let with = sample_page(
            &SiteConfig {
                app_url: Some(APP_URL_IN_SITE.into()),
                ..cfg()
            },
            &s,
            &SampleNav::default(),
        );
        assert!(
            with.contains(r#"<a class="app-link" href="../../app/index.html#image=%3Cimg%20src%3Dx%20onerror%3Dalert%281%29%3E">"#),
            "{with}"
        );
        assert_no_injection(&with);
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
