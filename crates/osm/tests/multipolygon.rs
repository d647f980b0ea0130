//! Multipolygon glue: the four join orientations, inner rings,
//! missing and ignored members, synthetic-id geometry, and real relations.

mod common;

use common::fixture;
use mapit_osm::{
    assemble_multipolygon, glue_ways, read_osm_xml, read_overpass_json, read_pbf, LatLon, OsmData,
    Tags, Way,
};

fn node_xml(id: i64) -> String {
    // Nodes on a small circle so every id has a distinct position.
    let a = id as f64;
    format!(
        r#"<node id="{id}" lat="{}" lon="{}"/>"#,
        52.0 + (a * 0.7).sin() * 0.001,
        13.0 + (a * 0.7).cos() * 0.001
    )
}

fn way_xml(id: i64, refs: &[i64]) -> String {
    let nds: String = refs.iter().map(|r| format!(r#"<nd ref="{r}"/>"#)).collect();
    format!(r#"<way id="{id}">{nds}</way>"#)
}

fn check_coords(data: &OsmData, ids: &[i64], coords: &[LatLon]) {
    assert_eq!(ids.len(), coords.len());
    for (id, c) in ids.iter().zip(coords) {
        assert_eq!(data.node(*id).unwrap().pos, *c, "node {id}");
    }
}

#[test]
fn open_chains_glue_in_all_four_orientations() {
    // Outer ring 1..8 split so that the glue meets, in order:
    // a−1==b0 (w2), a−1==b−1 (w3), a0==b0 (w4), a0==b−1 (w5, closing).
    let mut xml = String::from("<osm version=\"0.6\">");
    for id in 1..=13 {
        xml += &node_xml(id);
    }
    xml += &way_xml(1, &[1, 2, 3]);
    xml += &way_xml(2, &[3, 4]);
    xml += &way_xml(3, &[5, 4]);
    xml += &way_xml(4, &[1, 8]);
    xml += &way_xml(5, &[5, 6, 7, 8]);
    xml += &way_xml(6, &[11, 12, 13, 11]); // closed inner
    xml += &way_xml(7, &[2, 12]); // empty role: ignored
    xml += r#"<relation id="100">
        <member type="way" ref="1" role="outer"/>
        <member type="way" ref="2" role="outer"/>
        <member type="way" ref="3" role="outer"/>
        <member type="way" ref="4" role="outer"/>
        <member type="way" ref="5" role="outer"/>
        <member type="way" ref="6" role="inner"/>
        <member type="way" ref="999" role="outer"/>
        <member type="way" ref="7" role=""/>
        <member type="node" ref="1" role="label"/>
        <tag k="type" v="multipolygon"/><tag k="landuse" v="grass"/>
      </relation></osm>"#;
    let data = read_osm_xml(xml.as_bytes()).unwrap();
    let rel = data.relation(100).unwrap();
    let mp = assemble_multipolygon(&data, rel);
    assert_eq!(mp.missing_members, 1, "way 999 is not in the data");
    assert_eq!(mp.ignored_members, 2, "empty role and node member");
    assert_eq!(mp.outers.len(), 1);
    assert_eq!(mp.inners.len(), 1);
    let outer = &mp.outers[0];
    assert!(outer.closed);
    assert_eq!(outer.node_ids, vec![5, 6, 7, 8, 1, 2, 3, 4, 5]);
    check_coords(&data, &outer.node_ids, &outer.coords);
    let inner = &mp.inners[0];
    assert!(inner.closed);
    assert_eq!(inner.node_ids, vec![11, 12, 13, 11]);
    assert!(!mp.is_complete(), "a member is missing");
}

fn way(id: i64, ids: &[i64]) -> Way {
    Way {
        id,
        node_ids: ids.to_vec(),
        coords: ids.iter().map(|&i| LatLon::new(i as f64, 0.0)).collect(),
        tags: Tags::new(),
    }
}

#[test]
fn each_orientation_on_its_own() {
    let cases: [(&[i64], &[i64], &[i64]); 4] = [
        (&[1, 2], &[1, 3], &[3, 1, 2]), // a0 == b0: reverse(b[1:]) + a
        (&[1, 2], &[3, 1], &[3, 1, 2]), // a0 == b−1: b[:-1] + a
        (&[1, 2], &[3, 2], &[1, 2, 3]), // a−1 == b−1: a + reverse(b[:-1])
        (&[1, 2], &[2, 3], &[1, 2, 3]), // a−1 == b0: a + b[1:]
    ];
    for (a, b, want) in cases {
        let rings = glue_ways([&way(1, a), &way(2, b)]);
        assert_eq!(rings.len(), 1, "{a:?} + {b:?}");
        assert_eq!(rings[0].node_ids, want, "{a:?} + {b:?}");
        assert!(!rings[0].closed);
        let lat: Vec<f64> = rings[0].coords.iter().map(|c| c.lat).collect();
        let want_lat: Vec<f64> = want.iter().map(|&i| i as f64).collect();
        assert_eq!(lat, want_lat);
    }
    // Chains that never meet stay separate and open.
    let rings = glue_ways([&way(1, &[1, 2]), &way(2, &[3, 4])]);
    assert_eq!(rings.len(), 2);
    assert!(rings.iter().all(|r| !r.closed));
}

#[test]
fn synthetic_id_geometry_glues_by_coordinates() {
    // Overpass `out geom`: member ways exist only as geometry, two halves of
    // a square.
    let json = br#"{"elements":[{"type":"relation","id":5,"members":[
        {"type":"way","ref":1,"role":"outer","geometry":[
            {"lat":0,"lon":0},{"lat":0,"lon":1},{"lat":1,"lon":1}]},
        {"type":"way","ref":2,"role":"outer","geometry":[
            {"lat":0,"lon":0},{"lat":1,"lon":0},{"lat":1,"lon":1}]}],
        "tags":{"type":"multipolygon"}}]}"#;
    let data = read_overpass_json(json).unwrap();
    assert_eq!(data.stats.synthesized_ways, 2);
    let mp = assemble_multipolygon(&data, data.relation(5).unwrap());
    assert_eq!(mp.missing_members, 0);
    assert_eq!(mp.outers.len(), 1);
    assert!(mp.outers[0].closed);
    assert_eq!(mp.outers[0].coords.len(), 5);
    assert_eq!(mp.outers[0].coords[0], mp.outers[0].coords[4]);
}

/// Multipolygons whose outer/inner members are all present give closed
/// rings. Expected numbers come from an independent Python glue over
/// ElementTree (XML) and pyosmium (PBF).
fn check_real(data: &OsmData, what: &str, complete: usize, rings: usize, ignored: usize) {
    let (mut n_complete, mut n_rings, mut n_ignored) = (0, 0, 0);
    for rel in &data.relations {
        if rel.tags.get("type") != Some("multipolygon") {
            continue;
        }
        let mp = assemble_multipolygon(data, rel);
        n_ignored += mp.ignored_members;
        if mp.missing_members > 0 {
            continue;
        }
        n_complete += 1;
        n_rings += mp.outers.len() + mp.inners.len();
        assert!(
            !mp.outers.is_empty(),
            "{what}: relation {} has no outer",
            rel.id
        );
        for r in mp.outers.iter().chain(&mp.inners) {
            assert!(r.closed, "{what}: relation {} has an open ring", rel.id);
            assert_eq!(r.node_ids.first(), r.node_ids.last());
            assert!(r.node_ids.len() >= 4, "{what}: relation {}", rel.id);
        }
        assert!(mp.is_complete());
    }
    assert_eq!(
        (n_complete, n_rings, n_ignored),
        (complete, rings, ignored),
        "{what}"
    );
}

#[test]
fn real_multipolygons_with_all_members_close() {
    for (file, complete, rings, ignored) in [
        ("borough_sausage_links", 1, 2, 0),
        ("bristol_sausage_links", 1, 1, 0),
        ("neukolln", 3, 9, 0),
        ("roosevelt_cycletrack", 1, 3, 0),
        ("st_georges_cycletrack", 6, 12, 2),
        ("tempe_light_rail", 1, 3, 0),
        ("tiny_loop", 0, 0, 0),
    ] {
        let data = read_osm_xml(&fixture(&format!("overpass-xml/{file}.osm"))).unwrap();
        check_real(&data, file, complete, rings, ignored);
    }
    let data = read_pbf(&fixture("pbf/helsinki.osm.pbf")).unwrap();
    let mps = data
        .relations
        .iter()
        .filter(|r| r.tags.is("type", "multipolygon"))
        .count();
    assert_eq!(mps, 110);
    check_real(&data, "helsinki", 98, 239, 1);
}

#[test]
fn incomplete_real_multipolygon_yields_open_or_missing() {
    // tiny_loop's only multipolygon lacks members in the download.
    let data = read_osm_xml(&fixture("overpass-xml/tiny_loop.osm")).unwrap();
    let rel = data
        .relations
        .iter()
        .find(|r| r.tags.is("type", "multipolygon"))
        .unwrap();
    let mp = assemble_multipolygon(&data, rel);
    assert!(mp.missing_members > 0);
    assert!(!mp.is_complete());
}
