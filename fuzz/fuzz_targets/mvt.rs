//! Mapbox vector tiles: any bytes decode to a tile or a typed error; every
//! decoded layer's features read as Mapillary image points (or are rejected
//! with a reason) and project to lon/lat without a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use mapit_mapillary::mvt::{decode_tile, ImagePoints};
use mapit_mapillary::tiles::Tile;

/// The tile the seed corpus comes from (Grand Junction, z14).
const TILE: Tile = Tile {
    x: 3251,
    y: 6257,
    z: 14,
};

fuzz_target!(|data: &[u8]| {
    let Ok(tile) = decode_tile(data) else { return };
    for layer in &tile.layers {
        for feature in &layer.features {
            for (_, value) in layer.properties(feature) {
                let _ = (
                    value.as_str(),
                    value.as_i64(),
                    value.as_f64(),
                    value.as_bool(),
                );
            }
            for p in feature.geometry.vertices() {
                let _ = layer.to_lonlat(TILE, p);
            }
        }
        let points = ImagePoints::from_layer(layer, TILE);
        assert_eq!(
            points.points.len() + points.rejected.len(),
            layer.features.len()
        );
    }
});
