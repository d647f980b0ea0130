//! What the two shipped styles do differently, on small hand-made maps:
//! each test is one deviation listed in docs/styles.md.

use mapit_bev::{BevRenderer, Style};
use mapit_core::{BevClass, BevMask, Pose};

/// `<tag>` elements for `tags`.
fn tag_xml(tags: &[(&str, &str)]) -> String {
    tags.iter()
        .map(|(k, v)| format!(r#"<tag k="{k}" v="{v}"/>"#))
        .collect()
}

/// A way running north–south through (60.0, 25.0) with `tags`, plus a
/// second parallel street 40 m east so the data has some extent.
fn street(tags: &[(&str, &str)]) -> String {
    let t = tag_xml(tags);
    format!(
        r#"<osm version="0.6">
        <node id="1" lat="59.999" lon="25.0"/><node id="2" lat="60.001" lon="25.0"/>
        <node id="3" lat="59.999" lon="25.002"/><node id="4" lat="60.001" lon="25.002"/>
        <way id="10"><nd ref="1"/><nd ref="2"/>{t}</way>
        <way id="11"><nd ref="3"/><nd ref="4"/><tag k="highway" v="service"/></way>
        </osm>"#
    )
}

fn render(xml: &str, style: &str, infer: bool) -> BevMask {
    let data = mapit_osm::read_osm_xml(xml.as_bytes()).unwrap();
    let style = Style::builtin(style).unwrap();
    let mut opts = style.options;
    opts.infer_sidewalks = infer;
    let r = BevRenderer::new(&data, style, Some(opts)).unwrap();
    r.render(&Pose {
        id: "p".into(),
        lat: 60.0,
        lon: 25.0,
        heading: 0.0,
    })
    .unwrap()
}

/// Columns set in `class` along row 100 (12 m ahead).
fn cols(m: &BevMask, class: BevClass) -> Vec<usize> {
    cols_at(m, 100, class)
}

/// Columns set in `class` along `row`.
fn cols_at(m: &BevMask, row: usize, class: BevClass) -> Vec<usize> {
    (0..224).filter(|&c| m.get(row, c, class)).collect()
}

#[test]
fn primary_link_is_a_road_only_in_mapit() {
    let xml = street(&[("highway", "primary_link")]);
    assert!(cols(&render(&xml, "mia-2024", false), BevClass::Road).is_empty());
    assert!(cols(&render(&xml, "mapit", false), BevClass::Road).contains(&112));
}

#[test]
fn walls_paint_road_only_in_mia() {
    let xml = street(&[("barrier", "wall")]);
    assert!(!cols(&render(&xml, "mia-2024", false), BevClass::Road).is_empty());
    assert!(cols(&render(&xml, "mapit", false), BevClass::Road).is_empty());
}

#[test]
fn tunnels_vanish_in_both() {
    let xml = street(&[("highway", "residential"), ("tunnel", "yes")]);
    for s in ["mia-2024", "mapit"] {
        assert!(
            cols(&render(&xml, s, false), BevClass::Road).is_empty(),
            "{s}"
        );
    }
}

#[test]
fn residential_width_and_border() {
    // 10 m = 20 px carriageway + 1 px border a side; anti-aliasing touches
    // one more pixel only where an edge is not on the pixel grid.
    let xml = street(&[("highway", "residential")]);
    let road = cols(&render(&xml, "mapit", false), BevClass::Road);
    assert_eq!((road[0], *road.last().unwrap()), (101, 123), "{road:?}");
    // lanes × 3.7 m replaces the default: 2 lanes = 7.4 m = 14.8 px + 2,
    // centred on 112.5: edges at 104.1 and 120.9, so pixels 104..=120.
    let xml = street(&[("highway", "residential"), ("lanes", "2")]);
    let road = cols(&render(&xml, "mapit", false), BevClass::Road);
    assert_eq!((road[0], road.len()), (104, 17), "{road:?}");
}

#[test]
fn sidewalk_no_leaves_a_rim_only_in_mia() {
    let xml = street(&[("highway", "residential"), ("sidewalk", "no")]);
    let mia = render(&xml, "mia-2024", false);
    let side = cols(&mia, BevClass::Sidewalk);
    assert!(!side.is_empty() && side.len() <= 4, "mia rim: {side:?}");
    let mapit = render(&xml, "mapit", false);
    assert!(cols(&mapit, BevClass::Sidewalk).is_empty());
    assert_eq!(cols(&mapit, BevClass::Road).len(), 23);
}

#[test]
fn one_sided_bands_are_8m_in_mia_and_5m_in_mapit() {
    let xml = street(&[("highway", "residential"), ("sidewalk", "right")]);
    // Looking north, the right of a north-bound way is east (+columns).
    let mia = cols(&render(&xml, "mia-2024", false), BevClass::Sidewalk);
    let mapit = cols(&render(&xml, "mapit", false), BevClass::Sidewalk);
    assert!(mia.iter().all(|&c| c > 112) && mapit.iter().all(|&c| c > 112));
    // Carriageway edge at 122.5; mia's band reaches 16 px past it, mapit's 11.
    assert!((15..=17).contains(&(mia.len())), "{mia:?}");
    assert!((9..=11).contains(&(mapit.len())), "{mapit:?}");
}

#[test]
fn inference_overrides_explicit_no_only_in_mia() {
    let xml = street(&[("highway", "residential"), ("sidewalk", "separate")]);
    let mia = cols(&render(&xml, "mia-2024", true), BevClass::Sidewalk);
    assert!(
        mia.iter().any(|&c| c < 100) && mia.iter().any(|&c| c > 124),
        "mia re-infers both: {mia:?}"
    );
    assert!(cols(&render(&xml, "mapit", true), BevClass::Sidewalk).is_empty());
    // Without any sidewalk tag both infer bands on both sides of a street.
    let xml = street(&[("highway", "residential")]);
    for s in ["mia-2024", "mapit"] {
        let side = cols(&render(&xml, s, true), BevClass::Sidewalk);
        assert!(
            side.iter().any(|&c| c < 100) && side.iter().any(|&c| c > 124),
            "{s}: {side:?}"
        );
    }
}

#[test]
fn running_tracks_get_bands_only_in_mia() {
    let xml = street(&[("leisure", "track")]);
    assert!(!cols(&render(&xml, "mia-2024", true), BevClass::Sidewalk).is_empty());
    assert!(cols(&render(&xml, "mapit", true), BevClass::Sidewalk).is_empty());
    assert!(!cols(&render(&xml, "mapit", true), BevClass::Terrain).is_empty());
}

#[test]
fn crossings_and_footways() {
    let xml = street(&[("highway", "footway"), ("footway", "crossing")]);
    for s in ["mia-2024", "mapit"] {
        let m = render(&xml, s, false);
        // 5 px crossing stroke; the footway also paints sidewalk.
        let c = cols(&m, BevClass::Crossing);
        assert!((5..=6).contains(&c.len()) && c.contains(&112), "{s}: {c:?}");
        assert!(cols(&m, BevClass::Sidewalk).contains(&112));
    }
}

#[test]
fn a_style_file_can_change_a_width() {
    let text = mapit_bev::style::MAPIT_TOML.replace(
        "when = { highway = \"residential\" }\nwidth_m = 10",
        "when = { highway = \"residential\" }\nwidth_m = 4",
    );
    let style = Style::from_toml(&text).unwrap();
    let data = mapit_osm::read_osm_xml(street(&[("highway", "residential")]).as_bytes()).unwrap();
    let r = BevRenderer::new(&data, style, None).unwrap();
    let m = r
        .render(&Pose {
            id: "p".into(),
            lat: 60.0,
            lon: 25.0,
            heading: 0.0,
        })
        .unwrap();
    assert_eq!(cols(&m, BevClass::Road).len(), 11);
}

// --- race circuits: `highway=raceway` and running tracks (`leisure=track`).
// `mia-2024` draws them as MIA does: terrain to their edge (8 m plus the 1 px
// border a side, in the track's own class), never road, not even in the
// connector discs where two track ways meet. `mapit` keeps that for a
// dedicated track and makes a raceway open to public motor traffic, a street
// that a street circuit runs on, a road.

/// A circuit running north through (60.0, 25.0) as two ways meeting end to
/// end at the pose (so a connector is drawn there), both with `tags`, and a
/// service road 110 m east so the data has some extent.
fn circuit(tags: &[(&str, &str)], extra: &str) -> String {
    let t = tag_xml(tags);
    format!(
        r#"<osm version="0.6">
        <node id="1" lat="59.999" lon="25.0"/><node id="2" lat="60.0" lon="25.0"/>
        <node id="3" lat="60.001" lon="25.0"/>
        <node id="4" lat="59.999" lon="25.002"/><node id="5" lat="60.001" lon="25.002"/>
        <way id="10"><nd ref="1"/><nd ref="2"/>{t}</way>
        <way id="11"><nd ref="2"/><nd ref="3"/>{t}</way>
        <way id="12"><nd ref="4"/><nd ref="5"/><tag k="highway" v="service"/></way>
        {extra}
        </osm>"#
    )
}

/// Pixels of `class` within 20 px of the circuit's centre line (column 112).
fn near_line(m: &BevMask, class: BevClass) -> usize {
    (0..224)
        .flat_map(|r| (92..=132).map(move |c| (r, c)))
        .filter(|&(r, c)| m.get(r, c, class))
        .count()
}

#[test]
fn raceways_and_running_tracks_are_terrain_in_mia_2024() {
    for (tags, width_px) in [
        (&[("highway", "raceway")][..], 18),
        (&[("highway", "raceway"), ("sport", "motor")][..], 18),
        (&[("leisure", "track")][..], 14),
    ] {
        let m = render(&circuit(tags, ""), "mia-2024", false);
        // 12 m ahead, and on the joint at the camera (the connector disc).
        for row in [100, 112] {
            let t = cols_at(&m, row, BevClass::Terrain);
            assert_eq!(t.len(), width_px, "{tags:?} row {row}: {t:?}");
            assert!(t.contains(&112), "{tags:?} row {row}: {t:?}");
        }
        assert_eq!(near_line(&m, BevClass::Road), 0, "{tags:?}: no road at all");
    }
    // A residential street beside it is still road with its road border:
    // 10 m + 1 px a side.
    let m = render(
        &circuit(&[("highway", "residential")], ""),
        "mia-2024",
        false,
    );
    assert_eq!(cols(&m, BevClass::Road).len(), 22);
    assert!(cols(&m, BevClass::Terrain).is_empty());
}

#[test]
fn mia_2024_keeps_its_sidewalk_bands_around_raceways() {
    // MIA's inference gives raceways sidewalks (a bug `mia-2024` keeps): the
    // band replaces the border, and the carriageway stays terrain.
    let m = render(&circuit(&[("highway", "raceway")], ""), "mia-2024", true);
    assert!(!cols(&m, BevClass::Sidewalk).is_empty());
    assert!(cols(&m, BevClass::Terrain).contains(&112));
    assert_eq!(near_line(&m, BevClass::Road), 0);
}

#[test]
fn mapit_tells_a_street_circuit_from_a_dedicated_track() {
    // A dedicated track: terrain, no road, no sidewalk bands even with
    // inference on.
    for infer in [false, true] {
        let m = render(&circuit(&[("highway", "raceway")], ""), "mapit", infer);
        // 18 px centred on the middle of pixel 112 (`mapit`'s exact camera):
        // edges at 103.5 and 121.5, so 19 pixels touched.
        assert_eq!(cols(&m, BevClass::Terrain).len(), 19, "infer {infer}");
        assert_eq!(near_line(&m, BevClass::Road), 0, "infer {infer}");
        assert_eq!(near_line(&m, BevClass::Sidewalk), 0, "infer {infer}");
    }
    // A raceway open to public motor traffic is a street of a street
    // circuit: an 8 m road with its 1 px border, no terrain.
    for public in [
        ("access", "yes"),
        ("motor_vehicle", "yes"),
        ("motorcar", "designated"),
    ] {
        let m = render(
            &circuit(&[("highway", "raceway"), public], ""),
            "mapit",
            false,
        );
        assert_eq!(cols(&m, BevClass::Road).len(), 19, "{public:?}");
        assert_eq!(near_line(&m, BevClass::Terrain), 0, "{public:?}");
    }
    // ... with the sidewalks a street has.
    let m = render(
        &circuit(
            &[
                ("highway", "raceway"),
                ("access", "yes"),
                ("sidewalk", "both"),
            ],
            "",
        ),
        "mapit",
        false,
    );
    assert!(!cols(&m, BevClass::Sidewalk).is_empty());
    // Private access keeps it a track.
    let m = render(
        &circuit(&[("highway", "raceway"), ("access", "private")], ""),
        "mapit",
        false,
    );
    assert_eq!(near_line(&m, BevClass::Road), 0);
    // Streets a circuit runs on keep their own highway value (the circuit
    // is a `type=circuit` relation, which draws nothing): roads.
    let relation = r#"<relation id="20"><member type="way" ref="10" role=""/>
        <member type="way" ref="11" role=""/><tag k="type" v="circuit"/>
        <tag k="sport" v="motor"/></relation>"#;
    let m = render(
        &circuit(&[("highway", "primary")], relation),
        "mapit",
        false,
    );
    assert!(cols(&m, BevClass::Road).contains(&112));
    assert_eq!(near_line(&m, BevClass::Terrain), 0);
}
