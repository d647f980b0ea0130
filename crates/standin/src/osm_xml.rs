//! Writing OSM XML (API 0.6 `/map` shape) for the Overpass stand-in.

use std::collections::HashSet;
use std::fmt::Write;

use mapit_osm::{MemberType, OsmData};

fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&apos;"),
            '\n' => o.push_str("&#10;"),
            '\t' => o.push_str("&#9;"),
            c => o.push(c),
        }
    }
    o
}

fn tags(out: &mut String, t: &mapit_osm::Tags) {
    for (k, v) in t.iter() {
        let _ = writeln!(out, r#"    <tag k="{}" v="{}"/>"#, esc(k), esc(v));
    }
}

/// What OSM API 0.6 `/map?bbox=` returns: nodes in the box, ways with a
/// node in it (with all their nodes), relations with a member among those
/// (not completed: members outside stay missing, as with the real API).
pub(crate) fn map_call(data: &OsmData, w: f64, s: f64, e: f64, n: f64) -> String {
    let inside = |lat: f64, lon: f64| lat >= s && lat <= n && lon >= w && lon <= e;
    let mut node_ids: HashSet<i64> = data
        .nodes
        .iter()
        .filter(|nd| inside(nd.pos.lat, nd.pos.lon))
        .map(|nd| nd.id)
        .collect();
    let ways: Vec<&mapit_osm::Way> = data
        .ways
        .iter()
        .filter(|wy| wy.coords.iter().any(|c| inside(c.lat, c.lon)))
        .collect();
    for wy in &ways {
        node_ids.extend(wy.node_ids.iter().copied());
    }
    let way_ids: HashSet<i64> = ways.iter().map(|w| w.id).collect();
    let rels: Vec<&mapit_osm::Relation> = data
        .relations
        .iter()
        .filter(|r| {
            r.members.iter().any(|m| match m.kind {
                MemberType::Node => node_ids.contains(&m.ref_id),
                MemberType::Way => way_ids.contains(&m.ref_id),
                MemberType::Relation => false,
            })
        })
        .collect();

    let mut out = String::with_capacity(1 << 16);
    out.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    out.push_str("<osm version=\"0.6\" generator=\"mapit stand-in\">\n");
    let _ = writeln!(
        out,
        r#"  <bounds minlat="{s:.7}" minlon="{w:.7}" maxlat="{n:.7}" maxlon="{e:.7}"/>"#
    );
    // Nodes of ways may be absent from `data.nodes` when a reader kept
    // geometry only; write them from the ways' coordinates.
    let mut written = HashSet::new();
    for nd in data.nodes.iter().filter(|nd| node_ids.contains(&nd.id)) {
        written.insert(nd.id);
        if nd.tags.is_empty() {
            let _ = writeln!(
                out,
                r#"  <node id="{}" lat="{:.7}" lon="{:.7}"/>"#,
                nd.id, nd.pos.lat, nd.pos.lon
            );
        } else {
            let _ = writeln!(
                out,
                r#"  <node id="{}" lat="{:.7}" lon="{:.7}">"#,
                nd.id, nd.pos.lat, nd.pos.lon
            );
            tags(&mut out, &nd.tags);
            out.push_str("  </node>\n");
        }
    }
    for wy in &ways {
        for (id, c) in wy.node_ids.iter().zip(&wy.coords) {
            if written.insert(*id) {
                let _ = writeln!(
                    out,
                    r#"  <node id="{id}" lat="{:.7}" lon="{:.7}"/>"#,
                    c.lat, c.lon
                );
            }
        }
    }
    for wy in &ways {
        let _ = writeln!(out, r#"  <way id="{}">"#, wy.id);
        for id in &wy.node_ids {
            let _ = writeln!(out, r#"    <nd ref="{id}"/>"#);
        }
        tags(&mut out, &wy.tags);
        out.push_str("  </way>\n");
    }
    for r in &rels {
        let _ = writeln!(out, r#"  <relation id="{}">"#, r.id);
        for m in &r.members {
            let kind = match m.kind {
                MemberType::Node => "node",
                MemberType::Way => "way",
                MemberType::Relation => "relation",
            };
            let _ = writeln!(
                out,
                r#"    <member type="{kind}" ref="{}" role="{}"/>"#,
                m.ref_id,
                esc(&m.role)
            );
        }
        tags(&mut out, &r.tags);
        out.push_str("  </relation>\n");
    }
    out.push_str("</osm>\n");
    out
}
