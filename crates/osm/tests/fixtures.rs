//! Every real fixture loads, with counts checked against independent sources:
//! the fixture README, counts of element start tags in the raw XML, and
//! numbers computed outside this crate (Python's ElementTree / json for the
//! XML and JSON files, pyosmium/libosmium for the PBF files).

mod common;

use common::{count_occurrences, fixture, fixture_files, name};
use mapit_osm::{
    detect_format, read_any, read_osm_xml, read_overpass_json, read_pbf, read_pbf_with, Format,
    LatLon, MemberType, OsmData, ReadOptions,
};

fn ways_with(data: &OsmData, k: &str, v: Option<&str>) -> usize {
    data.ways
        .iter()
        .filter(|w| w.tags.get(k).is_some_and(|x| v.is_none_or(|v| v == x)))
        .count()
}

fn nodes_with(data: &OsmData, k: &str, v: &str) -> usize {
    data.nodes.iter().filter(|n| n.tags.is(k, v)).count()
}

fn assert_close(a: LatLon, b: LatLon) {
    assert!(
        (a.lat - b.lat).abs() <= 1e-7 && (a.lon - b.lon).abs() <= 1e-7,
        "{a:?} != {b:?}"
    );
}

/// Invariants every loaded data set must satisfy.
fn check_consistent(what: &str, data: &OsmData) {
    for w in &data.ways {
        assert_eq!(w.node_ids.len(), w.coords.len(), "{what}: way {}", w.id);
        assert!(
            w.coords.iter().all(LatLon::is_valid),
            "{what}: way {}",
            w.id
        );
        assert_eq!(data.way(w.id).map(|x| x.id), Some(w.id));
    }
    for n in &data.nodes {
        assert_eq!(data.node(n.id).map(|x| x.id), Some(n.id));
    }
    for r in &data.relations {
        assert_eq!(data.relation(r.id).map(|x| x.id), Some(r.id));
    }
    let has_geometry = !data.nodes.is_empty() || !data.ways.is_empty();
    assert_eq!(
        data.bbox().is_some(),
        has_geometry || data.bounds.is_some(),
        "{what}: bbox"
    );
}

#[test]
fn every_overpass_xml_fixture_loads_with_start_tag_counts() {
    for path in fixture_files("overpass-xml", ".osm") {
        let bytes = std::fs::read(&path).unwrap();
        let what = name(&path);
        assert_eq!(detect_format(&bytes), Some(Format::OsmXml), "{what}");
        let data = read_osm_xml(&bytes).unwrap_or_else(|e| panic!("{what}: {e}"));
        // Independent counts: element start tags in the raw text.
        let nodes = count_occurrences(&bytes, b"<node ");
        let ways = count_occurrences(&bytes, b"<way ");
        let rels = count_occurrences(&bytes, b"<relation ");
        assert_eq!(data.nodes.len(), nodes, "{what} nodes");
        assert_eq!(
            data.ways.len() + data.stats.ways_missing_nodes,
            ways,
            "{what} ways"
        );
        assert_eq!(data.relations.len(), rels, "{what} relations");
        assert!(nodes > 100 && ways > 10, "{what}: trivial fixture?");
        assert_eq!(data.stats.duplicate_ids, 0, "{what}");
        // ElementTree finds a dangling way only in neukolln.
        let expect_missing = if what == "neukolln.osm" {
            (1, 3)
        } else {
            (0, 0)
        };
        assert_eq!(
            (data.stats.ways_missing_nodes, data.stats.missing_node_refs),
            expect_missing,
            "{what}"
        );
        check_consistent(&what, &data);
        // read_any agrees.
        assert_eq!(read_any(&bytes).unwrap(), data, "{what}");
    }
}

#[test]
fn xml_fixture_facts_from_the_readme() {
    let d = read_osm_xml(&fixture("overpass-xml/roosevelt_cycletrack.osm")).unwrap();
    assert_eq!(ways_with(&d, "footway", Some("sidewalk")), 121);
    assert_eq!(ways_with(&d, "footway", Some("crossing")), 55);
    assert_eq!(ways_with(&d, "building", None), 229);

    let d = read_osm_xml(&fixture("overpass-xml/neukolln.osm")).unwrap();
    assert_eq!(ways_with(&d, "footway", Some("sidewalk")), 44);
    assert_eq!(ways_with(&d, "building", None), 126);
    assert_eq!(ways_with(&d, "amenity", Some("parking")), 23);
    // (4771, 700, 18) from ElementTree; one way is dropped for missing nodes.
    assert_eq!(
        (d.nodes.len(), d.ways.len(), d.relations.len()),
        (4771, 699, 18)
    );
    assert!(d.bounds.is_none(), "Overpass answers here have no <bounds>");

    let d = read_osm_xml(&fixture("overpass-xml/st_georges_cycletrack.osm")).unwrap();
    assert_eq!(ways_with(&d, "building", None), 123);

    let d = read_osm_xml(&fixture("overpass-xml/taipei.osm")).unwrap();
    assert_eq!(nodes_with(&d, "highway", "crossing"), 74);

    let d = read_osm_xml(&fixture("overpass-xml/tiny_loop.osm")).unwrap();
    assert_eq!(ways_with(&d, "building", None), 167);
}

#[test]
fn xml_entities_in_tag_values_are_decoded() {
    let d = read_osm_xml(&fixture("overpass-xml/neukolln.osm")).unwrap();
    let values: Vec<&str> = d
        .nodes
        .iter()
        .flat_map(|n| n.tags.iter())
        .chain(d.ways.iter().flat_map(|w| w.tags.iter()))
        .chain(d.relations.iter().flat_map(|r| r.tags.iter()))
        .map(|(_, v)| v)
        .collect();
    for want in [
        "Toner & Tinte",
        "\"nach Vereinbarung\"",
        "U7: U Rudow => S+U Rathaus Spandau",
        "https://fahrinfo.vbb.de/bin/stboard.exe/dn?start=yes&input=900078253",
        "Shisha, Tabak, Kohle, Zubehör / Einzel- & Großhandel",
    ] {
        assert!(values.contains(&want), "missing tag value {want:?}");
    }
    assert!(!values
        .iter()
        .any(|v| v.contains("&amp;") || v.contains("&quot;")));

    // Character references (&#x09;&#x0a;) survive as tab and newline.
    let d = read_osm_xml(&fixture("overpass-xml/st_georges_cycletrack.osm")).unwrap();
    let inscription = d
        .nodes
        .iter()
        .map(|n| &n.tags)
        .chain(d.ways.iter().map(|w| &w.tags))
        .find_map(|t| {
            t.get("inscription")
                .filter(|v| v.starts_with("George Myers"))
        })
        .expect("George Myers inscription");
    assert_eq!(
        inscription,
        "George Myers (1803\u{2013}1875)\t\nMaster Builder \nlived here 1842\u{2013}1853"
    );
}

#[test]
fn overpass_json_fixture_loads() {
    let bytes = fixture("overpass-json/sf_ferry_mapquery.json");
    assert_eq!(detect_format(&bytes), Some(Format::OverpassJson));
    let d = read_overpass_json(&bytes).unwrap();
    // Python json: 409 nodes, 24 ways, 2 relations; no dangling refs.
    assert_eq!(
        (d.nodes.len(), d.ways.len(), d.relations.len()),
        (409, 24, 2)
    );
    assert_eq!(d.stats.ways_missing_nodes, 0);
    let r = d.relation(9596727).expect("relation 9596727");
    assert_eq!(r.members.len(), 11);
    assert_eq!(
        r.tags.get("via"),
        Some("San Francisco Pier 52;San Francisco Pier 1\u{bd}")
    );
    assert_eq!(r.tags.get("disused:route"), Some("ferry"));
    check_consistent("sf_ferry", &d);
    assert_eq!(read_any(&bytes).unwrap(), d);
}

#[test]
fn overpass_edge_fixtures_load() {
    for path in fixture_files("overpass-edge", "") {
        let what = name(&path);
        if what.starts_with("remark-runtime-error") {
            continue;
        }
        let bytes = std::fs::read(&path).unwrap();
        let d = read_any(&bytes).unwrap_or_else(|e| panic!("{what}: {e}"));
        assert!(!d.is_empty(), "{what}");
        check_consistent(&what, &d);
    }
    let d = read_osm_xml(&fixture("overpass-edge/way-02.xml")).unwrap();
    assert_eq!((d.nodes.len(), d.ways.len()), (6, 1));
    let w = d.way(317146077).unwrap();
    assert!(w.is_closed());
    assert_eq!(w.node_ids.len(), 7);
    assert_eq!(w.coords[0], LatLon::new(50.7495516, 7.1756125));
    assert_eq!(w.tags.get("building"), Some("yes"));

    let d = read_overpass_json(&fixture("overpass-edge/relation-01.json")).unwrap();
    let r = d.relation(2046898).unwrap();
    assert_eq!(r.members.len(), 5);
    assert_eq!(r.members[4].kind, MemberType::Way);
    assert_eq!(r.members[4].ref_id, 4893348);
    assert_eq!(r.members[4].role, "");
    assert_eq!(r.members[0].role, "platform");
    assert_eq!(r.tags.get("route"), Some("bus"));
}

#[test]
fn xml_and_json_edge_fixtures_agree() {
    for case in ["relation-01", "way-02"] {
        let x = read_osm_xml(&fixture(&format!("overpass-edge/{case}.xml"))).unwrap();
        let j = read_overpass_json(&fixture(&format!("overpass-edge/{case}.json"))).unwrap();
        assert_eq!(x, j, "{case}: XML and JSON differ");
    }
}

#[test]
fn helsinki_pbf_matches_readme_and_libosmium() {
    let bytes = fixture("pbf/helsinki.osm.pbf");
    assert_eq!(detect_format(&bytes), Some(Format::Pbf));
    let d = read_pbf(&bytes).unwrap();
    // README: 24,260 nodes, 5,130 ways, 620 relations.
    assert_eq!(d.nodes.len(), 24_260);
    assert_eq!(d.relations.len(), 620);
    // libosmium: 421 of the 5,130 ways reference 4,525 nodes outside the extract.
    assert_eq!(d.stats.ways_missing_nodes, 421);
    assert_eq!(d.stats.missing_node_refs, 4_525);
    assert_eq!(d.ways.len() + d.stats.ways_missing_nodes, 5_130);
    assert_eq!(d.stats.duplicate_ids, 0);
    // Header bbox, as libosmium reads it (to its 1e-7° precision).
    let b = d.bounds.expect("header bbox");
    assert_close(b.min, LatLon::new(60.164155, 24.9351762));
    assert_close(b.max, LatLon::new(60.179113, 24.9534145));
    // README: 620 crossing nodes.
    assert_eq!(nodes_with(&d, "highway", "crossing"), 620);
    // libosmium: 8,106 tagged nodes and 84,049 relation members.
    assert_eq!(d.nodes.iter().filter(|n| !n.tags.is_empty()).count(), 8_106);
    assert_eq!(
        d.relations.iter().map(|r| r.members.len()).sum::<usize>(),
        84_049
    );
    check_consistent("helsinki", &d);

    // libosmium, complete ways only: 385 buildings.
    assert_eq!(ways_with(&d, "building", None), 385);

    // With partial ways kept, every way with at least 2 nodes in the extract
    // is there. The README counts (212 sidewalks, 184 crossings) include ways
    // with fewer than 2 nodes inside; libosmium gives these numbers for ways
    // with at least 2 nodes present.
    let opts = ReadOptions {
        keep_partial_ways: true,
    };
    let full = read_pbf_with(&bytes, &opts).unwrap();
    assert_eq!(full.ways.len(), 5_020);
    assert_eq!(full.stats.partial_ways, 311);
    assert_eq!(ways_with(&full, "footway", Some("sidewalk")), 200);
    assert_eq!(ways_with(&full, "footway", Some("crossing")), 179);
    assert_eq!(ways_with(&full, "amenity", Some("parking")), 30); // README: 30
    assert_eq!(ways_with(&full, "building", None), 428);
    check_consistent("helsinki partial", &full);
}

#[test]
fn kotka_pbf_loads() {
    let d = read_any(&fixture("pbf/kotka.osm.pbf")).unwrap();
    // libosmium: 14,222 nodes, 2,653 ways (133 dangling, 1,419 refs), 5 relations.
    assert_eq!(d.nodes.len(), 14_222);
    assert_eq!(d.relations.len(), 5);
    assert_eq!(d.ways.len() + d.stats.ways_missing_nodes, 2_653);
    assert_eq!(
        (d.stats.ways_missing_nodes, d.stats.missing_node_refs),
        (133, 1_419)
    );
    let full = read_pbf_with(
        &fixture("pbf/kotka.osm.pbf"),
        &ReadOptions {
            keep_partial_ways: true,
        },
    )
    .unwrap();
    // README: 2,219 buildings and no sidewalks; libosmium: 2,215 of those
    // buildings have at least 2 nodes in the extract.
    assert_eq!(full.ways.len(), 2_636);
    assert_eq!(ways_with(&full, "building", None), 2_215);
    assert_eq!(ways_with(&full, "footway", Some("sidewalk")), 0);
    let b = d.bounds.unwrap();
    assert_close(b.min, LatLon::new(60.52, 26.9299999));
    assert_close(b.max, LatLon::new(60.5399999, 26.9699999));
    check_consistent("kotka", &d);
}

#[test]
fn every_pbf_fixture_loads() {
    for path in fixture_files("pbf", ".pbf") {
        let d = read_pbf(&std::fs::read(&path).unwrap()).unwrap();
        assert!(
            d.nodes.len() > 1000 && d.ways.len() > 1000,
            "{}",
            name(&path)
        );
    }
}
