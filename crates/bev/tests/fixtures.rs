//! The renderer on real OSM fixtures: behaviour a user can see in a mask.

mod common;

use common::{load, pose_on};
use mapit_bev::{BevRenderer, Style};
use mapit_core::{BevClass, LatLon, LocalFrame, Pose};

fn renderer(rel: &str, style: &str) -> BevRenderer {
    BevRenderer::new(&load(rel), Style::builtin(style).unwrap(), None).unwrap()
}

#[test]
fn a_residential_street_has_road_under_the_camera() {
    // Karl-Marx-Platz, Berlin-Neukölln (way 24669962, nodes 27554989 →
    // 8922440786, coordinates as written in the fixture).
    let pose = pose_on("kmp", (52.4733906, 13.4408274), (52.4734111, 13.4408805));
    for style in ["mapit", "mia-2024"] {
        let m = renderer("overpass-xml/neukolln.osm", style)
            .render(&pose)
            .unwrap();
        for (r, c) in [(112, 112), (111, 112), (112, 111), (108, 112)] {
            assert!(
                m.get(r, c, BevClass::Road),
                "{style}: no road at ({r}, {c})"
            );
        }
        assert!(
            m.count(BevClass::Building) > 0,
            "{style}: a city street has buildings nearby"
        );
    }
}

#[test]
fn sidewalk_both_draws_bands_on_both_sides() {
    // Lambeth Road, London (way 20139792: unclassified, sidewalk=both, no
    // width or lanes tag, so 8 m; nodes 212960541 → 5425497686).
    let a = (51.4983508, -0.1051749);
    let b = (51.4981432, -0.1055439);
    let pose = pose_on("lambeth", a, b);
    let mut data = load("overpass-xml/st_georges_cycletrack.osm");
    let with = BevRenderer::new(&data, Style::builtin("mapit").unwrap(), None)
        .unwrap()
        .render(&pose)
        .unwrap();
    // Road: 16 px + a 1 px border a side; band: 10 px beyond that.
    for row in [104, 108, 112, 116] {
        for col in [112 - 14, 112 + 14] {
            assert!(
                with.get(row, col, BevClass::Sidewalk),
                "no sidewalk at ({row}, {col})"
            );
            assert!(!with.get(row, col, BevClass::Road));
        }
        assert!(with.get(row, 112, BevClass::Road) && !with.get(row, 112, BevClass::Sidewalk));
    }
    // The same pose with the tag removed: no bands there.
    let way = data
        .ways
        .iter_mut()
        .find(|w| w.id == 20139792)
        .expect("way 20139792");
    way.tags.remove("sidewalk");
    let without = BevRenderer::new(&data, Style::builtin("mapit").unwrap(), None)
        .unwrap()
        .render(&pose)
        .unwrap();
    let band = |m: &mapit_core::BevMask| {
        (104..=116)
            .filter(|&r| m.get(r, 98, BevClass::Sidewalk) && m.get(r, 126, BevClass::Sidewalk))
            .count()
    };
    assert_eq!(band(&with), 13);
    assert!(band(&without) < 13, "bands stay without the tag");

    // mia-2024 draws both-side bands 5.5 m past the carriageway.
    let mia = renderer("overpass-xml/st_georges_cycletrack.osm", "mia-2024")
        .render(&pose)
        .unwrap();
    assert!(
        mia.get(110, 112 - 14, BevClass::Sidewalk) && mia.get(110, 112 + 14, BevClass::Sidewalk)
    );
}

#[test]
fn heading_90_is_heading_0_rotated() {
    let data = load("overpass-xml/neukolln.osm");
    let r = BevRenderer::new(&data, Style::builtin("mapit").unwrap(), None).unwrap();
    let p0 = Pose {
        id: "h0".into(),
        lat: 52.47339,
        lon: 13.44083,
        heading: 0.0,
    };
    let p90 = Pose {
        heading: 90.0,
        id: "h90".into(),
        ..p0.clone()
    };
    let (m0, m90) = (r.render(&p0).unwrap(), r.render(&p90).unwrap());
    // The camera is at the centre of pixel (112, 112): looking east turns
    // offset (dr, dc) of the north-up mask into (−dc, dr).
    let (mut set, mut differ) = (0, 0);
    for class in BevClass::ALL {
        for r0 in 0..224i32 {
            for c0 in 0..224i32 {
                let (dr, dc) = (r0 - 112, c0 - 112);
                let (r1, c1) = (112 - dc, 112 + dr);
                if !(0..224).contains(&r1) || !(0..224).contains(&c1) {
                    continue;
                }
                let a = m0.get(r0 as usize, c0 as usize, class);
                let b = m90.get(r1 as usize, c1 as usize, class);
                set += a as usize;
                differ += (a != b) as usize;
            }
        }
    }
    assert!(
        set > 10_000,
        "a city mask has plenty of classes set ({set})"
    );
    // Only anti-aliasing at edges may differ.
    assert!(
        (differ as f64) < 0.01 * set as f64,
        "{differ} of {set} pixels differ"
    );
}

/// Point-in-polygon by ray crossing, in a local metric frame.
fn inside(p: [f64; 2], ring: &[[f64; 2]]) -> bool {
    let mut c = false;
    for i in 0..ring.len() {
        let (a, b) = (ring[i], ring[(i + 1) % ring.len()]);
        if (a[1] > p[1]) != (b[1] > p[1])
            && p[0] < a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0])
        {
            c = !c;
        }
    }
    c
}

fn dist_to_ring(p: [f64; 2], ring: &[[f64; 2]]) -> f64 {
    (0..ring.len())
        .map(|i| {
            let (a, b) = (ring[i], ring[(i + 1) % ring.len()]);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let t = (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / (dx * dx + dy * dy).max(1e-12))
                .clamp(0.0, 1.0);
            ((p[0] - a[0] - t * dx).powi(2) + (p[1] - a[1] - t * dy).powi(2)).sqrt()
        })
        .fold(f64::INFINITY, f64::min)
}

/// Mask pixel (r, c) centre → metres (east, north) from a north-up camera.
fn pixel_to_local(r: usize, c: usize) -> [f64; 2] {
    [
        ((c as f64 + 0.5) - 112.5) * 0.5,
        (112.5 - (r as f64 + 0.5)) * 0.5,
    ]
}

#[test]
fn building_pixels_fall_inside_building_polygons() {
    let data = load("overpass-xml/tiny_loop.osm");
    let r = BevRenderer::new(&data, Style::builtin("mapit").unwrap(), None).unwrap();
    // Centre the pose on a building's first vertex so the mask is busy.
    let b0 = data
        .ways
        .iter()
        .find(|w| w.tags.contains_key("building"))
        .unwrap();
    let pose = Pose {
        id: "b".into(),
        lat: b0.coords[0].lat,
        lon: b0.coords[0].lon,
        heading: 0.0,
    };
    let frame = LocalFrame::new(LatLon::new(pose.lat, pose.lon));
    let rings: Vec<Vec<[f64; 2]>> = data
        .ways
        .iter()
        .filter(|w| w.tags.contains_key("building") && w.is_closed())
        .map(|w| {
            w.coords
                .iter()
                .map(|c| frame.to_local(LatLon::new(c.lat, c.lon)))
                .collect()
        })
        .collect();
    let m = r.render(&pose).unwrap();
    let (mut n, mut far) = (0, 0);
    for row in 0..224 {
        for col in 0..224 {
            if !m.get(row, col, BevClass::Building) {
                continue;
            }
            n += 1;
            let p = pixel_to_local(row, col);
            // Inside, or within the 1 px outline plus anti-alias fringe
            // (a pixel centre is at most 0.71 px from a touched edge).
            let ok = rings
                .iter()
                .any(|ring| inside(p, ring) || dist_to_ring(p, ring) < 1.25);
            far += !ok as usize;
        }
    }
    assert!(n > 500, "only {n} building pixels");
    assert_eq!(
        far, 0,
        "{far} of {n} building pixels are away from every building"
    );
}

#[test]
fn multipolygon_holes_stay_empty() {
    let data = load("pbf/helsinki.osm.pbf");
    let r = BevRenderer::new(&data, Style::builtin("mapit").unwrap(), None).unwrap();
    let buildings: Vec<Vec<mapit_osm::LatLon>> = data
        .ways
        .iter()
        .filter(|w| w.tags.contains_key("building") && w.is_closed())
        .map(|w| w.coords.clone())
        .collect();
    let mut checked = 0;
    for rel in &data.relations {
        if rel.tags.get("type") != Some("multipolygon") || !rel.tags.contains_key("building") {
            continue;
        }
        let mp = mapit_osm::assemble_multipolygon(&data, rel);
        for inner in mp.inners.iter().filter(|r| r.closed && r.coords.len() >= 4) {
            // The courtyard's vertex mean, checked in a frame around it.
            let n = inner.coords.len() as f64 - 1.0;
            let c = LatLon::new(
                inner.coords[..inner.coords.len() - 1]
                    .iter()
                    .map(|p| p.lat)
                    .sum::<f64>()
                    / n,
                inner.coords[..inner.coords.len() - 1]
                    .iter()
                    .map(|p| p.lon)
                    .sum::<f64>()
                    / n,
            );
            let f = LocalFrame::new(c);
            let to = |ring: &[mapit_osm::LatLon]| -> Vec<[f64; 2]> {
                ring.iter()
                    .map(|p| f.to_local(LatLon::new(p.lat, p.lon)))
                    .collect()
            };
            let hole = to(&inner.coords);
            // Only courtyards whose centre is inside them, 2 m from their
            // walls, and under no other building.
            if !inside([0.0, 0.0], &hole) || dist_to_ring([0.0, 0.0], &hole) < 2.0 {
                continue;
            }
            if buildings.iter().any(|b| inside([0.0, 0.0], &to(b))) {
                continue;
            }
            // Some relations list building parts inside the courtyard as
            // further outers: there the courtyard is rightly filled.
            let outers_around = mp
                .outers
                .iter()
                .filter(|o| inside([0.0, 0.0], &to(&o.coords)))
                .count();
            if outers_around != 1 {
                continue;
            }
            let pose = Pose {
                id: format!("r{}", rel.id),
                lat: c.lat,
                lon: c.lon,
                heading: 0.0,
            };
            let m = r.render(&pose).unwrap();
            assert!(
                !m.get(112, 112, BevClass::Building),
                "courtyard of relation {} is filled",
                rel.id
            );
            // And the building around it is drawn.
            assert!(m.count(BevClass::Building) > 200, "relation {}", rel.id);
            checked += 1;
        }
    }
    assert!(checked >= 3, "only {checked} courtyards found to check");
}

#[test]
fn poses_outside_the_data_are_errors_not_empty_masks() {
    let r = renderer("overpass-xml/tiny_loop.osm", "mapit");
    let far = Pose {
        id: "far".into(),
        lat: 10.0,
        lon: 10.0,
        heading: 0.0,
    };
    let e = r.render(&far).unwrap_err().to_string();
    assert!(e.contains("far") && e.contains("outside"), "{e}");
}

#[test]
fn every_osm_fixture_renders_with_both_styles() {
    for rel in [
        "overpass-xml/borough_sausage_links.osm",
        "overpass-xml/bristol_sausage_links.osm",
        "overpass-xml/degenerate_bug.osm",
        "overpass-xml/kingsway_junction.osm",
        "overpass-xml/perth_peanut_roundabout.osm",
        "overpass-xml/roosevelt_cycletrack.osm",
        "overpass-xml/taipei.osm",
        "overpass-xml/tempe_light_rail.osm",
        "overpass-json/sf_ferry_mapquery.json",
        "pbf/kotka.osm.pbf",
    ] {
        let data = load(rel);
        // On the middle vertex of the first street (the data's extent can
        // reach far beyond the neighbourhood through relation members).
        let street = data
            .ways
            .iter()
            .find(|w| w.tags.contains_key("highway"))
            .unwrap();
        let mid = street.coords[street.coords.len() / 2];
        let pose = Pose {
            id: "c".into(),
            lat: mid.lat,
            lon: mid.lon,
            heading: 30.0,
        };
        for style in ["mapit", "mia-2024"] {
            let r = BevRenderer::new(&data, Style::builtin(style).unwrap(), None).unwrap();
            let m = r.render(&pose).unwrap();
            let total: usize = BevClass::ALL.iter().map(|c| m.count(*c)).sum();
            assert!(total > 0, "{rel} {style}: empty mask at the data's centre");
        }
    }
}

#[test]
fn fast_coverage_agrees_with_tiny_skia() {
    // The default rasteriser against tiny-skia's anti-aliased fill, on 40
    // poses in central Helsinki, both styles: they may only differ on
    // pixels a shape barely grazes.
    let data = load("pbf/helsinki.osm.pbf");
    let streets: Vec<_> = data
        .ways
        .iter()
        .filter(|w| {
            w.tags
                .get("highway")
                .is_some_and(|h| h == "residential" || h == "secondary")
        })
        .take(40)
        .collect();
    for style in ["mapit", "mia-2024"] {
        let fast = BevRenderer::new(&data, Style::builtin(style).unwrap(), None).unwrap();
        let mut reference = BevRenderer::new(&data, Style::builtin(style).unwrap(), None).unwrap();
        reference.set_rasterizer(mapit_bev::Rasterizer::TinySkia);
        let (mut set, mut extra, mut missing, mut inner) = (0usize, 0usize, 0usize, 0usize);
        for (i, w) in streets.iter().enumerate() {
            let (a, b) = (w.coords[0], w.coords[1]);
            let pose = pose_on(&format!("p{i}"), (a.lat, a.lon), (b.lat, b.lon));
            let (m1, m2) = (
                fast.render(&pose).unwrap(),
                reference.render(&pose).unwrap(),
            );
            for class in BevClass::ALL {
                for r in 0..224 {
                    for c in 0..224 {
                        let (x, y) = (m1.get(r, c, class), m2.get(r, c, class));
                        set += y as usize;
                        if x == y {
                            continue;
                        }
                        if x {
                            extra += 1
                        } else {
                            missing += 1
                        }
                        // A difference must sit on an edge of the reference
                        // mask: some 8-neighbour has the other value.
                        let on_edge = (r.saturating_sub(1)..=(r + 1).min(223)).any(|rr| {
                            (c.saturating_sub(1)..=(c + 1).min(223))
                                .any(|cc| m2.get(rr, cc, class) != y)
                        });
                        // Pixels the fast path adds may also be lone
                        // grazes (an edge 0.2 % into a pixel row, which 4
                        // sub-scanlines step over); pixels it drops may not.
                        if !on_edge && !x {
                            panic!(
                                "{style} pose {i}: {class} at ({r}, {c}) lost away from any edge"
                            );
                        }
                        inner += !on_edge as usize;
                    }
                }
            }
        }
        let differ = extra + missing;
        assert!(set > 100_000, "{style}: {set}");
        assert!(
            inner * 1000 < set,
            "{style}: {inner} pixels added away from any edge"
        );
        // Exact area coverage sees slight touches that 4× supersampling
        // misses, so the fast path mostly adds fringe pixels.
        assert!(
            (differ as f64) < 0.02 * set as f64,
            "{style}: {differ} of {set} pixels differ"
        );
        eprintln!("{style}: {extra} extra and {missing} missing of {set} set pixels");
    }
}
