//! OSM PBF (blobs, zlib, blocks, DenseNodes): any bytes give `OsmData` or a typed error, and
//! whatever relations come out can be assembled into multipolygons.
#![no_main]

use libfuzzer_sys::fuzz_target;
use mapit_osm::{assemble_multipolygon, read_pbf_with, ReadOptions};

fuzz_target!(|data: &[u8]| {
    for keep_partial_ways in [false, true] {
        let options = ReadOptions { keep_partial_ways };
        if let Ok(osm) = read_pbf_with(data, &options) {
            for rel in &osm.relations {
                let _ = assemble_multipolygon(&osm, rel);
            }
        }
    }
});
