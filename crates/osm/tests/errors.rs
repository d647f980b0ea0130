//! Bad input gives typed errors that say where, never panics: Overpass
//! runtime-error remarks, truncated fixtures, garbage and random bytes.

mod common;

use common::{fixture, XorShift};
use mapit_osm::{read_any, read_osm_xml, read_overpass_json, read_pbf, MemberType, OsmError};

type Reader = fn(&[u8]) -> Result<mapit_osm::OsmData, OsmError>;
const READERS: [(&str, Reader); 4] = [
    ("xml", read_osm_xml),
    ("json", read_overpass_json),
    ("pbf", read_pbf),
    ("any", read_any),
];

#[test]
fn runtime_error_remarks_are_errors() {
    for file in [
        "remark-runtime-error-01.xml",
        "remark-runtime-error-01.json",
    ] {
        let bytes = fixture(&format!("overpass-edge/{file}"));
        match read_any(&bytes) {
            Err(OsmError::OverpassRemark(text)) => {
                assert!(
                    text.starts_with("runtime error: Query timed out"),
                    "{file}: {text}"
                );
                assert!(
                    text.contains("\"query\" at line 4 after 2 seconds"),
                    "{file}: {text}"
                );
            }
            other => panic!("{file}: expected OverpassRemark, got {other:?}"),
        }
    }
    let e = read_osm_xml(&fixture("overpass-edge/remark-runtime-error-01.xml")).unwrap_err();
    assert!(e.to_string().contains("runtime error"), "{e}");
}

#[test]
fn informational_remarks_are_not_errors() {
    let xml = br#"<osm version="0.6"><remark>Results are limited to 100</remark>
        <node id="1" lat="1" lon="2"/></osm>"#;
    let d = read_osm_xml(xml).unwrap();
    assert_eq!(d.nodes.len(), 1);
    assert_eq!(
        d.stats.remarks,
        vec!["Results are limited to 100".to_string()]
    );
    let json = br#"{"elements":[{"type":"node","id":1,"lat":1,"lon":2}],"remark":"just saying"}"#;
    let d = read_overpass_json(json).unwrap();
    assert_eq!(d.nodes.len(), 1);
    assert_eq!(d.stats.remarks, vec!["just saying".to_string()]);
}

/// The fixtures of every format, one or two per format, small ones first.
fn sample_files() -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    for rel in [
        "overpass-edge/way-02.xml",
        "overpass-edge/way-02.json",
        "overpass-edge/relation-01.xml",
        "overpass-edge/relation-01.json",
        "overpass-xml/degenerate_bug.osm",
        "overpass-json/sf_ferry_mapquery.json",
        "pbf/kotka.osm.pbf",
        "pbf/helsinki.osm.pbf",
    ] {
        out.push((rel.to_string(), fixture(rel)));
    }
    out
}

/// Offsets where a PBF file can end cleanly (after a whole blob).
fn pbf_blob_ends(bytes: &[u8]) -> Vec<usize> {
    let mut ends = vec![0];
    let mut pos = 0usize;
    while pos + 4 <= bytes.len() {
        let hlen = u32::from_be_bytes(bytes[pos..pos + 4].try_into().unwrap()) as usize;
        let header = &bytes[pos + 4..pos + 4 + hlen];
        // datasize is field 3 (tag 0x18), the last varint of the header.
        let i = header.iter().rposition(|&b| b == 0x18).unwrap();
        let mut size = 0usize;
        for (k, &b) in header[i + 1..].iter().enumerate() {
            size |= ((b & 0x7f) as usize) << (7 * k);
        }
        pos += 4 + hlen + size;
        ends.push(pos);
    }
    assert_eq!(pos, bytes.len());
    ends
}

fn check_truncated(what: &str, bytes: &[u8], cut: usize, clean_ends: &[usize]) {
    let head = &bytes[..cut];
    let result = read_any(head);
    let tail_is_whitespace = bytes[cut..].iter().all(u8::is_ascii_whitespace);
    match result {
        Ok(_) => assert!(
            tail_is_whitespace || clean_ends.contains(&cut),
            "{what} cut at {cut}/{}: accepted truncated input",
            bytes.len()
        ),
        Err(e) => {
            let msg = e.to_string();
            let located = msg.contains("byte ")
                || e.element()
                    .is_some_and(|(k, id)| msg.contains(&format!("{k} {id}")))
                || matches!(e, OsmError::UnknownFormat(_));
            assert!(
                located,
                "{what} cut at {cut}: error without a location: {msg}"
            );
        }
    }
}

#[test]
fn truncated_fixtures_fail_with_located_errors() {
    let mut rng = XorShift::new(0x5eed_0001);
    for (what, bytes) in sample_files() {
        let ends = if what.ends_with(".pbf") {
            pbf_blob_ends(&bytes)
        } else {
            vec![]
        };
        let n = bytes.len();
        let mut cuts = vec![0, 1, 2, 5, 13, 20, n / 3, n / 2, n - n / 10, n - 3, n - 2];
        for _ in 0..12 {
            cuts.push(rng.below(n));
        }
        // Fixed cuts inside the document must fail.
        for &cut in &cuts[..cuts.len() - 12] {
            if cut >= n || ends.contains(&cut) || bytes[cut..].iter().all(u8::is_ascii_whitespace) {
                continue;
            }
            let r = read_any(&bytes[..cut]);
            assert!(r.is_err(), "{what} cut at {cut}/{n} was accepted");
        }
        for cut in cuts {
            if cut < n {
                check_truncated(&what, &bytes, cut, &ends);
            }
        }
    }
}

#[test]
fn every_xml_fixture_fails_when_cut_at_random_offsets() {
    let mut rng = XorShift::new(0x0a11_0005);
    for path in common::fixture_files("overpass-xml", ".osm") {
        let bytes = std::fs::read(&path).unwrap();
        let end = bytes.len()
            - bytes
                .iter()
                .rev()
                .take_while(|b| b.is_ascii_whitespace())
                .count();
        for _ in 0..3 {
            let cut = rng.below(end);
            let e = read_osm_xml(&bytes[..cut]).expect_err(&format!("{path:?} cut at {cut}"));
            assert!(e.offset().is_some(), "{path:?} cut at {cut}: {e}");
        }
    }
}

#[test]
fn truncation_errors_name_the_element_or_offset() {
    let bytes = fixture("overpass-edge/way-02.xml");
    // Cut inside the <way> body.
    let at = bytes.windows(8).position(|w| w == b"<tag k=\"").unwrap() + 3;
    let e = read_osm_xml(&bytes[..at]).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("byte "), "{msg}");
    // Cut between child elements: the open way is named.
    let at = bytes.windows(4).position(|w| w == b"<nd ").unwrap();
    let e = read_osm_xml(&bytes[..at]).unwrap_err();
    assert!(matches!(e, OsmError::Truncated { .. }), "{e:?}");
    assert!(e.to_string().contains("way 317146077"), "{e}");

    let json = fixture("overpass-edge/way-02.json");
    let e = read_overpass_json(&json[..json.len() / 2]).unwrap_err();
    assert!(matches!(e, OsmError::Truncated { .. }), "{e:?}");
    assert!(
        e.offset().is_some_and(|o| o as usize <= json.len() / 2),
        "{e}"
    );

    let pbf = fixture("pbf/kotka.osm.pbf");
    let e = read_pbf(&pbf[..pbf.len() - 100]).unwrap_err();
    assert!(matches!(e, OsmError::Truncated { .. }), "{e:?}");
    assert!(e.to_string().contains("byte "), "{e}");
}

#[test]
fn invalid_elements_are_named() {
    let cases: [(&[u8], MemberType, i64, &str); 5] = [
        (
            br#"<osm><node id="7" lat="abc" lon="1"/></osm>"#,
            MemberType::Node,
            7,
            "node 7",
        ),
        (
            br#"<osm><node id="7" lat="95" lon="1"/></osm>"#,
            MemberType::Node,
            7,
            "node 7",
        ),
        (
            br#"<osm><way id="123"><nd ref="x"/></way></osm>"#,
            MemberType::Way,
            123,
            "way 123",
        ),
        (
            br#"<osm><relation id="9"><member type="blob" ref="1" role=""/></relation></osm>"#,
            MemberType::Relation,
            9,
            "relation 9",
        ),
        (
            br#"{"elements":[{"type":"node","id":5,"lat":1}]}"#,
            MemberType::Node,
            5,
            "node 5",
        ),
    ];
    for (input, kind, id, text) in cases {
        let e = read_any(input).unwrap_err();
        assert_eq!(e.element(), Some((kind, id)), "{e}");
        assert!(e.to_string().contains(text), "{e}");
    }
}

#[test]
fn garbage_is_rejected() {
    let cases: [&[u8]; 16] = [
        b"",
        b"   \n",
        b"\xEF\xBB\xBF",
        b"hello world",
        b"<html><body>502 Bad Gateway</body></html>",
        b"<?xml version=\"1.0\"?>",
        b"<osm><node id=\"1\" lat=\"1\" lon=\"1\"></osm>",
        b"<osm></osm><osm></osm>",
        b"<osm>text</osm> trailing",
        b"{",
        b"{}",
        b"[1,2,3]",
        b"{\"elements\": 5}",
        b"\x00\x00\x00\x0d\x0a\x09OSMHeader\x18",
        b"\x00\x00\x00\x0d\x0a\x09OSMHeader\x18\x05\x01\x02",
        b"\xff\xff\xff\xff\x00\x01\x02",
    ];
    for input in cases {
        let e = read_any(input);
        assert!(
            e.is_err(),
            "{:?} was accepted",
            String::from_utf8_lossy(input)
        );
    }
    // Each reader rejects the other formats.
    let xml = fixture("overpass-edge/way-02.xml");
    let json = fixture("overpass-edge/way-02.json");
    let pbf = fixture("pbf/kotka.osm.pbf");
    assert!(read_pbf(&xml).is_err());
    assert!(read_pbf(&json).is_err());
    assert!(read_osm_xml(&json).is_err());
    assert!(read_osm_xml(&pbf).is_err());
    assert!(read_overpass_json(&xml).is_err());
    assert!(read_overpass_json(&pbf).is_err());
}

#[test]
fn corrupted_pbf_blobs_are_errors() {
    let bytes = fixture("pbf/kotka.osm.pbf");
    let ends = pbf_blob_ends(&bytes);
    let mut rng = XorShift::new(42);
    // Flip bytes inside the second blob's zlib data: zlib's checksum (or the
    // protobuf structure) must catch it.
    for _ in 0..20 {
        let mut b = bytes.clone();
        let at = ends[1] + 40 + rng.below(ends[2] - ends[1] - 40);
        b[at] ^= 1 << rng.below(8);
        match read_pbf(&b) {
            Ok(_) => {} // a flip inside a stored header field can be harmless
            Err(e) => assert!(e.offset().is_some(), "{e}"),
        }
    }
    // An unsupported compression is reported as such.
    let mut b = bytes[..ends[1]].to_vec();
    let hlen = u32::from_be_bytes(b[0..4].try_into().unwrap()) as usize;
    let blob = 4 + hlen;
    // Blob field 3 (zlib_data, tag 0x1a) → field 7 (zstd_data, tag 0x3a).
    let z = blob + b[blob..].iter().position(|&x| x == 0x1a).unwrap();
    b[z] = 0x3a;
    let e = read_pbf(&b).unwrap_err();
    assert!(matches!(e, OsmError::Unsupported { .. }), "{e:?}");
}

/// Mutate real fixtures and throw random bytes at every reader: errors are
/// fine, panics are not.
#[test]
fn fuzz_like_random_input_never_panics() {
    let mut rng = XorShift::new(0xf022_2024);
    let samples = sample_files();
    for round in 0..300 {
        let input: Vec<u8> = match round % 4 {
            // Pure noise.
            0 => {
                let n = rng.below(300);
                rng.bytes(n)
            }
            // Noise behind a plausible start for each format.
            1 => {
                let prefix: &[u8] = match rng.below(3) {
                    0 => b"<osm version=\"0.6\"><node id=\"",
                    1 => b"{\"elements\":[{\"type\":\"way\",\"id\":",
                    _ => b"\x00\x00\x00\x0d\x0a\x09OSMHeader\x18",
                };
                let n = rng.below(200);
                [prefix, &rng.bytes(n)].concat()
            }
            // A small fixture with a few random bytes changed.
            _ => {
                let (_, src) = &samples[rng.below(6)];
                let mut b = src.clone();
                for _ in 0..1 + rng.below(4) {
                    let at = rng.below(b.len());
                    b[at] = rng.next_u64() as u8;
                }
                let cut = b.len() - rng.below(b.len() / 4 + 1);
                b.truncate(cut);
                b
            }
        };
        for (_, read) in READERS {
            let _ = read(&input);
        }
    }
    // PBF with random mutations in the compressed stream (bigger inputs).
    let pbf = fixture("pbf/kotka.osm.pbf");
    for _ in 0..30 {
        let mut b = pbf.clone();
        for _ in 0..1 + rng.below(3) {
            let at = rng.below(b.len());
            b[at] = rng.next_u64() as u8;
        }
        let _ = read_pbf(&b);
    }
}
