//! OSM XML / Overpass XML: any bytes give `OsmData` or a typed error, and
//! whatever relations come out can be assembled into multipolygons.
#![no_main]

use libfuzzer_sys::fuzz_target;
use mapit_osm::{assemble_multipolygon, read_osm_xml_with, ReadOptions};

fuzz_target!(|data: &[u8]| {
    for keep_partial_ways in [false, true] {
        let options = ReadOptions { keep_partial_ways };
        if let Ok(osm) = read_osm_xml_with(data, &options) {
            for rel in &osm.relations {
                let _ = assemble_multipolygon(&osm, rel);
            }
        }
    }
});
