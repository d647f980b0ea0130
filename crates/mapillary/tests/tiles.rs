//! Polygon → tile sets, checked against shapely 2.2 + mercantile 1.2.1
//! (`[t for t in mercantile.tiles(*poly.bounds, 14) if box(*mercantile.bounds(t)).intersects(shape)]`,
//! run independently in a throwaway venv; the lists below are its output).

#![allow(clippy::needless_range_loop)]

use mapit_mapillary::tiles::{tiles_in_bbox, tiles_in_polygons, Polygon, Tile};
use serde_json::json;

fn xy(tiles: &[Tile]) -> Vec<(u32, u32)> {
    tiles.iter().map(|t| (t.x, t.y)).collect()
}

fn polys(v: serde_json::Value) -> Vec<Polygon> {
    Polygon::from_geojson(&v).unwrap()
}

#[test]
fn concave_polygon_with_hole() {
    let p = polys(json!({"type":"Polygon","coordinates":[
        [[-80.02,40.41],[-79.93,40.41],[-79.93,40.49],[-79.955,40.49],[-79.955,40.435],
         [-79.995,40.435],[-79.995,40.49],[-80.02,40.49],[-80.02,40.41]],
        [[-80.012,40.415],[-79.94,40.415],[-79.94,40.428],[-80.012,40.428],[-80.012,40.415]]]}));
    let t = tiles_in_polygons(&p, 14).unwrap();
    let want = vec![
        (4550, 6173),
        (4550, 6174),
        (4550, 6175),
        (4550, 6176),
        (4550, 6177),
        (4550, 6178),
        (4551, 6173),
        (4551, 6174),
        (4551, 6175),
        (4551, 6176),
        (4551, 6177),
        (4551, 6178),
        (4552, 6176),
        (4552, 6177),
        (4552, 6178),
        (4553, 6173),
        (4553, 6174),
        (4553, 6175),
        (4553, 6176),
        (4553, 6177),
        (4553, 6178),
        (4554, 6173),
        (4554, 6174),
        (4554, 6175),
        (4554, 6176),
        (4554, 6177),
        (4554, 6178),
    ];
    assert_eq!(xy(&t), want);
    // The bbox would have fetched 30.
    let bb = p[0].bbox().unwrap();
    assert_eq!(tiles_in_bbox(&bb, 14).unwrap().len(), 30);
}

#[test]
fn annulus_skips_the_tiles_inside_its_hole() {
    let p = polys(
        json!({"type":"Feature","properties":{},"geometry":{"type":"Polygon","coordinates":[
        [[-80.03,40.38],[-79.87,40.38],[-79.87,40.52],[-80.03,40.52],[-80.03,40.38]],
        [[-80.01,40.40],[-79.89,40.40],[-79.89,40.50],[-80.01,40.50],[-80.01,40.40]]]}}),
    );
    let t = tiles_in_polygons(&p, 14).unwrap();
    assert_eq!(t.len(), 65);
    let all = tiles_in_bbox(&p[0].bbox().unwrap(), 14).unwrap();
    assert_eq!(all.len(), 90);
    let skipped: Vec<(u32, u32)> = xy(&all)
        .into_iter()
        .filter(|c| !xy(&t).contains(c))
        .collect();
    let want: Vec<(u32, u32)> = (4551..=4555)
        .flat_map(|x| (6173..=6177).map(move |y| (x, y)))
        .collect();
    assert_eq!(skipped, want);
}

#[test]
fn thin_diagonal_polygon_takes_few_of_its_bbox_tiles() {
    let p = polys(json!({"type":"Polygon","coordinates":[
        [[-80.1,40.30],[-80.095,40.30],[-79.80,40.60],[-79.805,40.60],[-80.1,40.30]]]}));
    let t = tiles_in_polygons(&p, 14).unwrap();
    let want = vec![
        (4546, 6184),
        (4547, 6182),
        (4547, 6183),
        (4547, 6184),
        (4548, 6181),
        (4548, 6182),
        (4548, 6183),
        (4549, 6180),
        (4549, 6181),
        (4550, 6178),
        (4550, 6179),
        (4550, 6180),
        (4551, 6177),
        (4551, 6178),
        (4551, 6179),
        (4552, 6176),
        (4552, 6177),
        (4553, 6174),
        (4553, 6175),
        (4553, 6176),
        (4554, 6173),
        (4554, 6174),
        (4554, 6175),
        (4555, 6172),
        (4555, 6173),
        (4556, 6170),
        (4556, 6171),
        (4556, 6172),
        (4557, 6169),
        (4557, 6170),
        (4557, 6171),
        (4558, 6168),
        (4558, 6169),
        (4559, 6166),
        (4559, 6167),
        (4559, 6168),
        (4560, 6166),
        (4560, 6167),
    ];
    assert_eq!(xy(&t), want);
    assert_eq!(tiles_in_bbox(&p[0].bbox().unwrap(), 14).unwrap().len(), 285);
}

#[test]
fn multipolygon_uses_every_part() {
    // MIA used only the first polygon's bbox; both parts count here.
    let p = polys(
        json!({"type":"FeatureCollection","features":[{"type":"Feature","properties":{},
        "geometry":{"type":"MultiPolygon","coordinates":[
            [[[-79.95,40.44],[-79.94,40.44],[-79.945,40.447],[-79.95,40.44]]],
            [[[-108.58,39.06],[-108.56,39.06],[-108.57,39.075],[-108.58,39.06]]]]}}]}),
    );
    assert_eq!(p.len(), 2);
    let t = tiles_in_polygons(&p, 14).unwrap();
    assert_eq!(
        xy(&t),
        vec![
            (3250, 6257),
            (3250, 6258),
            (3251, 6257),
            (3251, 6258),
            (4553, 6175),
            (4553, 6176)
        ]
    );
}

#[test]
fn geojson_errors_name_the_problem() {
    let e = Polygon::from_geojson(&json!({"type":"Point","coordinates":[0,0]})).unwrap_err();
    assert!(e.to_string().contains("Point"), "{e}");
    assert!(Polygon::from_geojson(&json!({"type":"Polygon","coordinates":[[[0,0],[1]]]})).is_err());
    assert!(Polygon::from_geojson(&json!({"type":"Polygon"})).is_err());
}
