//! No page of the site of a million-pair dataset exceeds 2 MB: the pages
//! are rendered from a synthetic index (nothing is written), the worst
//! cases made deliberately long (ids of 20 digits, place and split names
//! that escape to several times their length, hundreds of camera models).

use mapit_core::BevClass;
use mapit_site::dataset::{Camera, Metadata, Sample, View};
use mapit_site::images::THUMB_MAX_BYTES;
use mapit_site::pages::{
    gallery_page, map_page, overview_page, sample_page, GalleryItem, GalleryRef, MapPlace,
    SampleNav,
};
use mapit_site::paginate::{Pagination, DEFAULT_PER_PAGE, NAV_RADIUS};
use mapit_site::summary::{PlaceSummary, Summary};
use mapit_site::SiteConfig;
use mapit_stats::classes::MapperWeights;
use mapit_stats::histogram::Histogram;

const LIMIT: usize = 2_000_000;
const PAIRS: usize = 1_000_000;

/// A place name of 64 characters, a third of which HTML-escape to 5.
fn long_name(i: usize) -> String {
    format!("{i:04}-<&>-{}", "ä&<".repeat(18))
}

fn id(i: usize) -> String {
    format!("{:020}", 10_000_000_000_000_000_000u64 + i as u64 * 7919)
}

#[test]
fn gallery_pages_of_a_million_pairs() {
    let cfg = SiteConfig::default();
    let p = Pagination::new(PAIRS, DEFAULT_PER_PAGE);
    assert_eq!(p.pages(), PAIRS.div_ceil(48));
    let place = long_name(1);
    let split = "validation-<&>-holdout";
    let mut largest = 0;
    let mut checked = 0;
    // The first pages, every 997th, and the last ones: all the shapes the
    // navigation takes.
    let pages: Vec<usize> = (1..=NAV_RADIUS + 3)
        .chain((1..p.pages()).step_by(997))
        .chain(p.pages() - NAV_RADIUS - 2..=p.pages())
        .collect();
    for page in pages {
        let items: Vec<GalleryItem> = p
            .range(page)
            .map(|i| GalleryItem {
                id: id(i),
                captured: Some(1_625_000_000_000),
            })
            .collect();
        let html = gallery_page(&cfg, &place, split, &p, page, &items);
        assert!(html.len() < LIMIT, "page {page}: {} bytes", html.len());
        // The page and every picture on it: 48 thumbnails at their cap, and
        // 48 mask pictures at 8 KB (the largest of the end-to-end test's
        // real masks is 5.5 KB): a bad case, the typical page is ~1.2 MB.
        let pictures = items.len() * THUMB_MAX_BYTES + items.len() * 8_000;
        largest = largest.max(html.len());
        assert!(
            html.len() + pictures < LIMIT,
            "page {page} with pictures: {} bytes",
            html.len() + pictures
        );
        checked += 1;
    }
    assert!(checked > 20);
    // The navigation does not grow with the page count.
    assert!(largest < 100_000, "largest gallery page {largest} bytes");
    eprintln!("largest gallery page of a million pairs: {largest} bytes of HTML");
}

#[test]
fn overview_sample_and_map_pages_of_a_huge_dataset() {
    // With the app link, the longer sample page.
    let cfg = SiteConfig {
        app_url: Some(mapit_site::urls::APP_URL_IN_SITE.into()),
        ..SiteConfig::default()
    };
    // 100 places × 4 splits sharing a million pairs.
    let galleries: Vec<GalleryRef> = (0..100)
        .flat_map(|i| {
            ["train", "val", "test", "unassigned"].map(|s| GalleryRef {
                place: long_name(i),
                split: s.into(),
                count: PAIRS / 400,
            })
        })
        .collect();
    let mut models = Histogram::default();
    for m in 0..800 {
        for _ in 0..(m % 7 + 1) {
            models.add(format!("Make <{m}> & Model \"{m}\""));
        }
    }
    let mut years = Histogram::default();
    for y in 2000..2030 {
        years.add(y.to_string());
    }
    let summary = Summary {
        locations: 100,
        area_km2: 12_345.678,
        pairs: PAIRS,
        camera_models: 800,
        camera_types: models.clone(),
        places: (0..100)
            .map(|i| PlaceSummary {
                name: long_name(i),
                pairs: PAIRS / 100,
                area_km2: 123.4,
                yields: Some(serde_json::json!({"image_points": 900_000, "metadata": 800_000, "filtered": 300_000, "keyframes": 20_000, "pairs": 10_000})),
            })
            .collect(),
        class_frequency: [0.3, 0.02, 0.2, 0.01, 0.2, 0.01, 0.1, 0.05, 0.01],
        weights: MapperWeights {
            classes: BevClass::MAPPER.iter().map(|c| c.name().into()).collect(),
            inverse_frequency: vec![1.0; 6],
            presence: vec![1.0; 6],
        },
        camera_model_histogram: models,
        capture_year_histogram: years,
    };
    let overview = overview_page(&cfg, Some(&summary), None, &galleries, 12_345);
    assert!(overview.len() < LIMIT, "overview: {} bytes", overview.len());
    // Camera models are folded into the 15 largest bars, not 800.
    assert!(overview.contains("other (786)"), "camera models folded");

    let map = map_page(
        &cfg,
        &(0..100)
            .map(|i| MapPlace {
                name: long_name(i),
                count: PAIRS / 100,
            })
            .collect::<Vec<_>>(),
        &[
            ("train".into(), 800_000),
            ("val".into(), 100_000),
            ("test".into(), 100_000),
        ],
    );
    assert!(map.len() < LIMIT, "map page: {} bytes", map.len());

    let long = "x<&>\"'".repeat(2_000);
    let sample = Sample {
        place: long_name(7),
        split: "train".into(),
        view: View {
            sequence: long.clone(),
            view: format!("{}_undistorted", id(5)),
            id: id(5),
            lat: Some(60.0),
            lon: Some(25.0),
            camera: Some(Camera {
                model: Some(long.clone()),
                width: Some(512),
                height: Some(384),
                params: vec![1.0; 4],
            }),
            ..View::default()
        },
        meta: Some(Metadata {
            make: Some(long.clone()),
            model: Some(long.clone()),
            creator: Some(long),
            ..Metadata::default()
        }),
        has_visibility: true,
    };
    let page = sample_page(
        &cfg,
        &sample,
        &SampleNav {
            prev: Some(id(4)),
            next: Some(id(6)),
            gallery_page: 20_000,
        },
    );
    assert!(page.len() < LIMIT, "sample page: {} bytes", page.len());
    eprintln!(
        "overview {} bytes, map page {} bytes, sample page with 12 KB fields {} bytes",
        overview.len(),
        map.len(),
        page.len()
    );
}
