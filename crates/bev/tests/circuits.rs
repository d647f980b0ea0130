//! Race circuits: `highway=raceway` (and running tracks, `leisure=track`)
//! in both shipped styles, on small hand-written OSM maps.
//!
//! `mia-2024` draws them as MIA does: terrain to their edge (8 m plus the
//! 1 px border a side, in the track's own class), never road, not even in
//! the connector discs where two track ways meet. `mapit` keeps that for a
//! dedicated track and makes a raceway open to public motor traffic — a
//! street that a street circuit runs on — a road (docs/styles.md).

use mapit_bev::{BevRenderer, Style};
use mapit_core::{BevClass, BevMask, Pose};

/// A circuit running north through (60.0, 25.0) as two ways meeting end to
/// end at the pose (so a connector is drawn there), both with `tags`, and a
/// service road 110 m east so the data has some extent.
fn circuit(tags: &[(&str, &str)], extra: &str) -> String {
    let t: String = tags
        .iter()
        .map(|(k, v)| format!(r#"<tag k="{k}" v="{v}"/>"#))
        .collect();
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

/// Columns set in `class` along `row`.
fn cols(m: &BevMask, row: usize, class: BevClass) -> Vec<usize> {
    (0..224).filter(|&c| m.get(row, c, class)).collect()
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
            let t = cols(&m, row, BevClass::Terrain);
            assert_eq!(t.len(), width_px, "{tags:?} row {row}: {t:?}");
            assert!(t.contains(&112), "{tags:?} row {row}: {t:?}");
        }
        assert_eq!(near_line(&m, BevClass::Road), 0, "{tags:?}: no road at all");
    }
    // A residential street beside it is still road with its road border:
    // 10 m + 1 px a side.
    let m = render(&circuit(&[("highway", "residential")], ""), "mia-2024", false);
    assert_eq!(cols(&m, 100, BevClass::Road).len(), 22);
    assert!(cols(&m, 100, BevClass::Terrain).is_empty());
}

#[test]
fn mia_2024_keeps_its_sidewalk_bands_around_raceways() {
    // MIA's inference gives raceways sidewalks (a bug `mia-2024` keeps): the
    // band replaces the border, and the carriageway stays terrain.
    let m = render(&circuit(&[("highway", "raceway")], ""), "mia-2024", true);
    assert!(!cols(&m, 100, BevClass::Sidewalk).is_empty());
    assert!(cols(&m, 100, BevClass::Terrain).contains(&112));
    assert_eq!(near_line(&m, BevClass::Road), 0);
}

#[test]
fn mapit_tells_a_street_circuit_from_a_dedicated_track() {
    // A dedicated track: terrain, no road, no sidewalk bands even with
    // inference on.
    for infer in [false, true] {
        let m = render(&circuit(&[("highway", "raceway")], ""), "mapit", infer);
        assert_eq!(cols(&m, 100, BevClass::Terrain).len(), 18, "infer {infer}");
        assert_eq!(near_line(&m, BevClass::Road), 0, "infer {infer}");
        assert_eq!(near_line(&m, BevClass::Sidewalk), 0, "infer {infer}");
    }
    // A raceway open to public motor traffic is a street of a street
    // circuit: an 8 m road with its 1 px border, no terrain.
    for public in [("access", "yes"), ("motor_vehicle", "yes"), ("motorcar", "designated")] {
        let m = render(&circuit(&[("highway", "raceway"), public], ""), "mapit", false);
        assert_eq!(cols(&m, 100, BevClass::Road).len(), 18, "{public:?}");
        assert_eq!(near_line(&m, BevClass::Terrain), 0, "{public:?}");
    }
    // ... with the sidewalks a street has.
    let m = render(
        &circuit(&[("highway", "raceway"), ("access", "yes"), ("sidewalk", "both")], ""),
        "mapit",
        false,
    );
    assert!(!cols(&m, 100, BevClass::Sidewalk).is_empty());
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
    let m = render(&circuit(&[("highway", "primary")], relation), "mapit", false);
    assert!(cols(&m, 100, BevClass::Road).contains(&112));
    assert_eq!(near_line(&m, BevClass::Terrain), 0);
}
