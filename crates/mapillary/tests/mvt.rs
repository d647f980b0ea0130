//! MVT decoding against independent decoders.
//!
//! Expected numbers come from `mapbox-vector-tile` 2.2.0 (`decode(...,
//! y_coord_down=True, geojson=False)`) and `vt2geojson` 0.2.1
//! (`vt_bytes_to_geojson`), pip-installed into a throwaway venv and run on
//! the same bytes; nothing here was computed by this crate.

#![allow(clippy::needless_range_loop)]

use std::path::PathBuf;

use mapit_mapillary::mvt::{
    decode_tile, dedup_image_points, Geometry, ImagePoints, MvtError, PropValue, IMAGE_LAYER,
    SEQUENCE_LAYER,
};
use mapit_mapillary::tiles::Tile;

fn tiles_dir() -> PathBuf {
    mapit_fixtures::path("mapillary/tiles/mly1_public/2/14")
}

fn fixture(x: u32, y: u32) -> Vec<u8> {
    std::fs::read(tiles_dir().join(format!("{x}/{y}.mvt"))).unwrap()
}

fn hex(s: &str) -> Vec<u8> {
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&s[i..i + 2], 16).unwrap())
        .collect()
}

/// Written by `mapbox_vector_tile.encode` (y_coord_down=True; layer `area`
/// with extents=512): an `image` layer with a point carrying int, negative
/// int, bool, string and double properties and a multipoint in the buffer;
/// a `sequence` layer with a line and a multiline; an `area` polygon with a hole.
const PY_TILE: &str = "1aee010a05696d616765121d08071210000001010202030304040505060607071801220509fc15d02712120808120400080309180122061114281de03f1a0269641a0b63617074757265645f61741a0d636f6d706173735f616e676c651a0769735f70616e6f1a0b73657175656e63655f69641a0f6f7267616e697a6174696f6e5f69641a036e65671a05726174696f220920c0f5aae4d3da980222072080f4b0cca52f220220572202380022180a164162436445664768496a4b6c4d6e4f7051725374557622022005220b20f9ffffffffffffffff012209193d0ad7a3703dea3f22040a0234322202380128802078021a4d0a0873657175656e63651210120200001802220809000012141414131216120200011802220e0900000a020209080812020404041a02696422060a047365714122060a047365714228802078021a270a0461726561121a180322160900001a1400001413000f09040f1a000c0c00000b0f2880047802";

fn close(a: [f64; 2], b: [f64; 2]) -> bool {
    (a[0] - b[0]).abs() < 1e-12 && (a[1] - b[1]).abs() < 1e-12
}

#[test]
fn python_encoded_tile_decodes_like_mapbox_vector_tile() {
    let t = decode_tile(&hex(PY_TILE)).unwrap();
    let names: Vec<&str> = t.layers.iter().map(|l| l.name.as_str()).collect();
    assert_eq!(names, ["image", "sequence", "area"]);
    let extents: Vec<u32> = t.layers.iter().map(|l| l.extent).collect();
    assert_eq!(extents, [4096, 4096, 512]);
    assert!(t.layers.iter().all(|l| l.version == 2));

    let img = t.layer(IMAGE_LAYER).unwrap();
    assert_eq!(img.features[0].id, Some(7));
    assert_eq!(img.features[1].id, Some(8));
    assert_eq!(
        img.features[0].geometry,
        Geometry::Points(vec![[1406, 2536]])
    );
    assert_eq!(
        img.features[1].geometry,
        Geometry::Points(vec![[10, 20], [-5, 4100]])
    );
    let props: Vec<(&str, &PropValue)> = img.properties(&img.features[0]).collect();
    assert_eq!(
        props,
        vec![
            ("id", &PropValue::Int(1234567890123456)),
            ("captured_at", &PropValue::Int(1625000000000)),
            ("compass_angle", &PropValue::Int(87)),
            ("is_pano", &PropValue::Bool(false)),
            (
                "sequence_id",
                &PropValue::String("AbCdEfGhIjKlMnOpQrStUv".into())
            ),
            ("organization_id", &PropValue::Int(5)),
            ("neg", &PropValue::Int(-7)),
            ("ratio", &PropValue::Double(0.82)),
        ]
    );

    let seq = t.layer(SEQUENCE_LAYER).unwrap();
    assert_eq!(seq.features[0].id, None);
    assert_eq!(
        seq.features[0].geometry,
        Geometry::Lines(vec![vec![[0, 0], [10, 10], [20, 0]]])
    );
    assert_eq!(
        seq.features[1].geometry,
        Geometry::Lines(vec![vec![[0, 0], [1, 1]], vec![[5, 5], [6, 7], [8, 9]]])
    );
    let area = t.layer("area").unwrap();
    assert_eq!(
        area.features[0].geometry,
        Geometry::Polygons(vec![vec![
            vec![[0, 0], [10, 0], [10, 10], [0, 10], [0, 0]],
            vec![[2, 2], [2, 8], [8, 8], [8, 2], [2, 2]],
        ]])
    );

    // vt2geojson.vt_bytes_to_geojson(b, 4555, 6176, 14)
    let tile = Tile::new(4555, 6176, 14).unwrap();
    assert!(close(
        img.to_lonlat(tile, [1406, 2536]),
        [-79.90700840950012, 40.43659339819999]
    ));
    assert!(close(
        img.to_lonlat(tile, [-5, 4100]),
        [-79.91457760334015, 40.43020730100565]
    ));
    assert!(close(
        seq.to_lonlat(tile, [10, 10]),
        [-79.9144971370697, 40.446906235991634]
    ));
    assert!(close(
        area.to_lonlat(tile, [10, 10]),
        [-79.91412162780762, 40.44662047003544]
    ));

    let pts = ImagePoints::from_layer(img, tile);
    assert!(pts.rejected.is_empty(), "{:?}", pts.rejected);
    let p = &pts.points[0];
    assert_eq!(p.id, "1234567890123456");
    assert_eq!(p.captured_at, Some(1625000000000));
    assert_eq!(p.compass_angle, Some(87.0));
    assert_eq!(p.is_pano, Some(false));
    assert_eq!(p.sequence_id.as_deref(), Some("AbCdEfGhIjKlMnOpQrStUv"));
    assert_eq!(p.organization_id.as_deref(), Some("5"));
    assert_eq!(
        p.extra,
        vec![
            ("neg".to_string(), PropValue::Int(-7)),
            ("ratio".to_string(), PropValue::Double(0.82))
        ]
    );
    assert!(close(
        [p.lon, p.lat],
        [-79.90700840950012, 40.43659339819999]
    ));
    assert_eq!(pts.points[1].id, "42");
    assert_eq!(pts.points[1].is_pano, Some(true));
    let doubled = [pts.points.clone(), pts.points.clone()].concat();
    assert_eq!(dedup_image_points(doubled), pts.points);
}

struct Expect {
    x: u32,
    y: u32,
    seq_features: usize,
    seq_parts: usize,
    seq_vertices: usize,
    seq_sum: [i64; 2],
    images: usize,
    image_sum: [i64; 2],
    with_org: usize,
    first: [f64; 2],
    last: [f64; 2],
}

/// Per tile, from mapbox-vector-tile / vt2geojson: sequence features, line
/// parts, vertices and coordinate sums; image points, coordinate sums,
/// features carrying `organization_id`; first and last image lon/lat.
const EXPECT: [Expect; 4] = [
    Expect {
        x: 3251,
        y: 6257,
        seq_features: 331,
        seq_parts: 1034,
        seq_vertices: 28825,
        seq_sum: [51844952, 64276266],
        images: 31261,
        image_sum: [56764914, 68794703],
        with_org: 8750,
        first: [-108.55935215950012, 39.068346686334564],
        last: [-108.55710983276367, 39.07041661415013],
    },
    Expect {
        x: 3251,
        y: 6258,
        seq_features: 96,
        seq_parts: 130,
        seq_vertices: 7991,
        seq_sum: [11387078, 16233633],
        images: 7890,
        image_sum: [11272177, 16042505],
        with_org: 4539,
        first: [-108.54545295238495, 39.05083941674479],
        last: [-108.56026411056519, 39.045940102979245],
    },
    Expect {
        x: 3252,
        y: 6257,
        seq_features: 89,
        seq_parts: 243,
        seq_vertices: 7957,
        seq_sum: [15077880, 14483574],
        images: 8695,
        image_sum: [16568589, 15284523],
        with_org: 1487,
        first: [-108.53743851184845, 39.074772843373665],
        last: [-108.54244887828827, 39.06710136852317],
    },
    Expect {
        x: 3252,
        y: 6258,
        seq_features: 70,
        seq_parts: 90,
        seq_vertices: 4922,
        seq_sum: [9250804, 11695949],
        images: 4888,
        image_sum: [9171714, 11628474],
        with_org: 4418,
        first: [-108.53372633457184, 39.05859180303375],
        last: [-108.54226112365723, 39.05565924328221],
    },
];

#[test]
fn real_coverage_tiles() {
    for e in &EXPECT {
        let what = format!("tile {}/{}", e.x, e.y);
        let t = decode_tile(&fixture(e.x, e.y)).unwrap();
        let names: Vec<&str> = t.layers.iter().map(|l| l.name.as_str()).collect();
        assert_eq!(names, ["sequence", "image"], "{what}");
        let tile = Tile::new(e.x, e.y, 14).unwrap();

        let seq = t.layer(SEQUENCE_LAYER).unwrap();
        assert_eq!((seq.version, seq.extent), (2, 4096), "{what}");
        assert_eq!(seq.features.len(), e.seq_features, "{what}");
        let mut parts = 0;
        let mut verts = 0;
        let mut sum = [0i64; 2];
        for f in &seq.features {
            let Geometry::Lines(lines) = &f.geometry else {
                panic!("{what}: not a line")
            };
            parts += lines.len();
            for p in f.geometry.vertices() {
                verts += 1;
                sum[0] += i64::from(p[0]);
                sum[1] += i64::from(p[1]);
            }
            // The recorders kept sequence ids only.
            assert!(matches!(seq.property(f, "id"), Some(PropValue::String(s)) if !s.is_empty()));
            assert_eq!(
                seq.property(f, "captured_at"),
                Some(&PropValue::String(String::new()))
            );
        }
        assert_eq!(
            (parts, verts, sum),
            (e.seq_parts, e.seq_vertices, e.seq_sum),
            "{what}"
        );

        let img = t.layer(IMAGE_LAYER).unwrap();
        assert_eq!((img.version, img.extent), (2, 4096), "{what}");
        assert_eq!(img.features.len(), e.images, "{what}");
        let mut sum = [0i64; 2];
        let mut with_org = 0;
        let b = tile.bounds();
        // Largest distance between two adjacent grid positions, metres.
        let (dlon, dlat) = ((b.east - b.west) / 4096.0, (b.north - b.south) / 4096.0);
        for f in &img.features {
            let Geometry::Points(p) = &f.geometry else {
                panic!("{what}: not a point")
            };
            assert_eq!(p.len(), 1);
            sum[0] += i64::from(p[0][0]);
            sum[1] += i64::from(p[0][1]);
            with_org += usize::from(img.property(f, "organization_id").is_some());
            let [lon, lat] = img.to_lonlat(tile, p[0]);
            assert!(
                lon >= b.west - 1e-9 && lon <= b.east + 1e-9,
                "{what}: lon {lon}"
            );
            assert!(
                lat >= b.south - 1e-9 && lat <= b.north + 1e-9,
                "{what}: lat {lat}"
            );
            assert!(
                matches!(img.property(f, "sequence_id"), Some(PropValue::String(s)) if !s.is_empty())
            );
        }
        assert_eq!((sum, with_org), (e.image_sum, e.with_org), "{what}");
        let first = img.features.first().unwrap();
        let last = img.features.last().unwrap();
        let pt = |f: &mapit_mapillary::mvt::Feature| match &f.geometry {
            Geometry::Points(p) => img.to_lonlat(tile, p[0]),
            _ => unreachable!(),
        };
        assert!(close(pt(first), e.first), "{what}: {:?}", pt(first));
        assert!(close(pt(last), e.last), "{what}: {:?}", pt(last));

        // Scale: one unit of extent 4096 at z14 is 360/2^26 degrees of
        // longitude ≈ 0.60 m here, and ≈ 0.47 m of latitude at 39°N.
        assert!((dlon - 360.0 / f64::from(1u32 << 26)).abs() < 1e-15);
        let m_per_unit_lat = dlat.to_radians() * 6_371_000.0;
        assert!((0.45..0.49).contains(&m_per_unit_lat), "{m_per_unit_lat}");

        // Blank ids: every image feature is rejected, naming the key.
        let pts = ImagePoints::from_layer(img, tile);
        assert!(pts.points.is_empty());
        assert_eq!(pts.rejected.len(), e.images);
        assert!(matches!(
            &pts.rejected[0],
            MvtError::ImageProperty {
                feature: 0,
                key: "id",
                ..
            }
        ));
    }
}
