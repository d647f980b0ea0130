//! Reader policy on small inline inputs: missing nodes, duplicates, element
//! order, Overpass `out geom` (XML and JSON), OSM API JSON, format sniffing.

use mapit_osm::{
    detect_format, is_synthetic_node_id, read_any, read_osm_xml, read_osm_xml_with,
    read_overpass_json, Bounds, Format, LatLon, MemberType, ReadOptions,
};

#[test]
fn way_with_missing_node_is_skipped_and_counted() {
    let xml = br#"<?xml version="1.0" encoding="UTF-8"?>
<osm version="0.6" generator="test">
  <node id="1" lat="52.0" lon="13.0"/>
  <node id="2" lat="52.1" lon="13.1"/>
  <node id="3" lat="52.2" lon="13.2"/>
  <way id="10"><nd ref="1"/><nd ref="2"/><nd ref="99"/><nd ref="98"/><tag k="highway" v="service"/></way>
  <way id="11"><nd ref="2"/><nd ref="3"/></way>
</osm>"#;
    let d = read_osm_xml(xml).unwrap();
    assert!(d.way(10).is_none());
    assert_eq!(d.ways.len(), 1);
    assert_eq!(d.stats.ways_missing_nodes, 1);
    assert_eq!(d.stats.missing_node_refs, 2);
    assert_eq!(
        d.way(11).unwrap().coords,
        vec![LatLon::new(52.1, 13.1), LatLon::new(52.2, 13.2)]
    );

    let kept = read_osm_xml_with(
        xml,
        &ReadOptions {
            keep_partial_ways: true,
        },
    )
    .unwrap();
    let w = kept.way(10).unwrap();
    assert_eq!(w.node_ids, vec![1, 2]);
    assert_eq!(w.coords.len(), 2);
    assert_eq!(kept.stats.partial_ways, 1);
    assert_eq!(kept.stats.ways_missing_nodes, 1);
}

#[test]
fn duplicates_keep_the_last_and_are_counted() {
    let xml = br#"<osm>
  <node id="1" lat="1" lon="1"><tag k="v" v="first"/></node>
  <node id="2" lat="2" lon="2"/>
  <node id="1" lat="5" lon="5"><tag k="v" v="second"/></node>
  <way id="7"><nd ref="1"/><nd ref="2"/></way>
  <way id="7"><nd ref="2"/><nd ref="1"/><tag k="last" v="yes"/></way>
</osm>"#;
    let d = read_osm_xml(xml).unwrap();
    assert_eq!(d.stats.duplicate_ids, 2);
    assert_eq!(d.nodes.len(), 2);
    let n = d.node(1).unwrap();
    assert_eq!(n.pos, LatLon::new(5.0, 5.0));
    assert_eq!(n.tags.get("v"), Some("second"));
    let w = d.way(7).unwrap();
    assert_eq!(w.node_ids, vec![2, 1]);
    assert_eq!(w.coords[1], LatLon::new(5.0, 5.0));
    assert_eq!(w.tags.get("last"), Some("yes"));
}

#[test]
fn nodes_after_ways_and_bounds() {
    let xml = br#"<osm version="0.6">
  <bounds minlat="52.0" minlon="13.0" maxlat="52.5" maxlon="13.5"/>
  <way id="1"><nd ref="2"/><nd ref="3"/><nd ref="4"/><nd ref="2"/></way>
  <node id="2" lat="52.1" lon="13.1"/><node id="3" lat="52.2" lon="13.1"/>
  <node id="4" lat="52.2" lon="13.2"/>
</osm>"#;
    let d = read_osm_xml(xml).unwrap();
    let w = d.way(1).unwrap();
    assert!(w.is_closed());
    assert_eq!(w.coords[2], LatLon::new(52.2, 13.2));
    let b = Bounds {
        min: LatLon::new(52.0, 13.0),
        max: LatLon::new(52.5, 13.5),
    };
    assert_eq!(d.bounds, Some(b));
    assert_eq!(d.bbox(), Some(b));
    // Without <bounds>, bbox is the extent.
    let d = read_osm_xml(&xml.replace_bounds()).unwrap();
    assert_eq!(d.bounds, None);
    assert_eq!(
        d.bbox(),
        Some(Bounds {
            min: LatLon::new(52.1, 13.1),
            max: LatLon::new(52.2, 13.2)
        })
    );
}

trait ReplaceBounds {
    fn replace_bounds(&self) -> Vec<u8>;
}
impl ReplaceBounds for [u8] {
    fn replace_bounds(&self) -> Vec<u8> {
        let s = String::from_utf8_lossy(self);
        let start = s.find("<bounds").unwrap();
        let end = start + s[start..].find("/>").unwrap() + 2;
        format!("{}{}", &s[..start], &s[end..]).into_bytes()
    }
}

#[test]
fn overpass_json_out_geom() {
    // `out geom`: ways carry ids and geometry, no node elements; one relation
    // member way is absent and only has member geometry; per-element bounds.
    let json = br#"{
  "version": 0.6, "generator": "Overpass API",
  "elements": [
    {"type":"way","id":1,"bounds":{"minlat":0,"minlon":0,"maxlat":1,"maxlon":1},
     "nodes":[10,11,12,10],
     "geometry":[{"lat":0,"lon":0},{"lat":0,"lon":1},{"lat":1,"lon":1},{"lat":0,"lon":0}],
     "tags":{"building":"yes"}},
    {"type":"way","id":2,"geometry":[{"lat":2,"lon":2},{"lat":2,"lon":3},{"lat":3,"lon":3},{"lat":2,"lon":2}]},
    {"type":"relation","id":3,"members":[
      {"type":"way","ref":1,"role":"outer","geometry":[{"lat":0,"lon":0},{"lat":0,"lon":1}]},
      {"type":"way","ref":4,"role":"inner","geometry":[{"lat":0.2,"lon":0.2},null,{"lat":0.3,"lon":0.3}]},
      {"type":"node","ref":10,"role":"label","lat":0,"lon":0}],
     "tags":{"type":"multipolygon"}},
    {"type":"area","id":3600000001,"tags":{"name":"x"}}
  ]}"#;
    let d = read_overpass_json(json).unwrap();
    assert!(d.nodes.is_empty());
    let w1 = d.way(1).unwrap();
    assert_eq!(w1.node_ids, vec![10, 11, 12, 10]);
    assert_eq!(w1.coords[1], LatLon::new(0.0, 1.0));
    assert!(w1.is_closed());
    // Geometry only: synthetic ids, closed by coordinates.
    let w2 = d.way(2).unwrap();
    assert!(w2.node_ids.iter().all(|&i| is_synthetic_node_id(i)));
    assert!(w2.has_synthetic_ids());
    assert_ne!(w2.node_ids[0], w2.node_ids[3]);
    assert!(w2.is_closed());
    // Member way 4 synthesized from member geometry (null point dropped);
    // way 1 exists, so its member geometry is not used.
    let w4 = d.way(4).unwrap();
    assert_eq!(
        w4.coords,
        vec![LatLon::new(0.2, 0.2), LatLon::new(0.3, 0.3)]
    );
    assert!(w4.tags.is_empty());
    assert_eq!(d.stats.synthesized_ways, 1);
    assert_eq!(d.stats.skipped_elements, 1, "the area element");
    // Synthetic ids are unique across ways.
    let mut all: Vec<i64> = d
        .ways
        .iter()
        .flat_map(|w| w.node_ids.clone())
        .filter(|&i| is_synthetic_node_id(i))
        .collect();
    let n = all.len();
    all.sort();
    all.dedup();
    assert_eq!(all.len(), n);
    let r = d.relation(3).unwrap();
    assert_eq!(r.members.len(), 3);
    assert_eq!(r.members[2].kind, MemberType::Node);
}

#[test]
fn overpass_xml_out_geom() {
    let xml = br#"<osm version="0.6" generator="Overpass API">
  <way id="1"><bounds minlat="0" minlon="0" maxlat="1" maxlon="1"/>
    <nd ref="10" lat="0" lon="0"/><nd ref="11" lat="0" lon="1"/><nd ref="10" lat="0" lon="0"/>
    <tag k="barrier" v="fence"/></way>
  <relation id="3">
    <member type="way" ref="4" role="outer">
      <nd lat="5" lon="5"/><nd lat="5" lon="6"/><nd lat="6" lon="6"/><nd lat="5" lon="5"/>
    </member>
    <tag k="type" v="multipolygon"/>
  </relation>
</osm>"#;
    let d = read_osm_xml(xml).unwrap();
    assert!(d.bounds.is_none(), "a way's <bounds> is not the document's");
    let w = d.way(1).unwrap();
    assert_eq!(w.node_ids, vec![10, 11, 10]);
    assert_eq!(w.coords[1], LatLon::new(0.0, 1.0));
    let w4 = d.way(4).unwrap();
    assert!(w4.is_closed());
    assert_eq!(w4.coords.len(), 4);
    let mp = mapit_osm::assemble_multipolygon(&d, d.relation(3).unwrap());
    assert_eq!(mp.outers.len(), 1);
    assert!(mp.outers[0].closed);
}

#[test]
fn osm_api_map_json() {
    // OSM API 0.6 map.json: string version, top-level bounds.
    let json = br#"{"version":"0.6","generator":"OpenStreetMap server","copyright":"OpenStreetMap and contributors",
 "bounds":{"minlat":51.5,"minlon":-0.1,"maxlat":51.6,"maxlon":0.0},
 "elements":[
  {"type":"node","id":1,"lat":51.55,"lon":-0.05,"timestamp":"2020-01-01T00:00:00Z","version":3,"changeset":1,"user":"u","uid":1},
  {"type":"node","id":2,"lat":51.56,"lon":-0.04,"tags":{"amenity":"bench"}},
  {"type":"way","id":3,"nodes":[1,2],"tags":{"highway":"footway","footway":"sidewalk"}}]}"#;
    let d = read_any(json).unwrap();
    assert_eq!(d.bounds.unwrap().min, LatLon::new(51.5, -0.1));
    assert_eq!(d.node(2).unwrap().tags.get("amenity"), Some("bench"));
    assert_eq!(d.way(3).unwrap().coords[0], LatLon::new(51.55, -0.05));
}

#[test]
fn json_empty_answer_is_empty_data() {
    let d = read_overpass_json(br#"{"version":0.6,"elements":[]}"#).unwrap();
    assert!(d.is_empty());
    assert!(d.bbox().is_none());
}

#[test]
fn format_sniffing() {
    assert_eq!(detect_format(b"  \n<osm/>"), Some(Format::OsmXml));
    assert_eq!(detect_format(b"\xEF\xBB\xBF<?xml?>"), Some(Format::OsmXml));
    assert_eq!(
        detect_format(b"\t{\"elements\":[]}"),
        Some(Format::OverpassJson)
    );
    assert_eq!(
        detect_format(b"\x00\x00\x00\x0e\x0a\x09OSMHeader\x18\x7c"),
        Some(Format::Pbf)
    );
    assert_eq!(
        detect_format(b"\x00\x00\x00\x0e\x0a\x07OSMData\x18\x7c"),
        None
    );
    assert_eq!(detect_format(b""), None);
    assert_eq!(detect_format(b"PK\x03\x04"), None);
    // A BOM before JSON is accepted by the reader too.
    let d =
        read_any(b"\xEF\xBB\xBF{\"elements\":[{\"type\":\"node\",\"id\":1,\"lat\":1,\"lon\":1}]}")
            .unwrap();
    assert_eq!(d.nodes.len(), 1);
}

#[test]
fn xml_tags_relations_and_escapes() {
    let xml = br#"<osm>
  <node id="-5" lat="-33.5" lon="151.25"><tag k="name" v="A &amp; B &lt;C&gt; &quot;D&quot; &#233;&#x263A;"/></node>
  <relation id="8"><member type="node" ref="-5" role="stop&amp;go"/><tag k="type" v="route"/></relation>
</osm>"#;
    let d = read_osm_xml(xml).unwrap();
    assert_eq!(
        d.node(-5).unwrap().tags.get("name"),
        Some("A & B <C> \"D\" \u{e9}\u{263a}")
    );
    let r = d.relation(8).unwrap();
    assert_eq!(r.members[0].role, "stop&go");
    assert_eq!(r.members[0].ref_id, -5);
}
