//! Load-time measurement for the city fixtures. Ignored by default; run with
//! `cargo test --release -p mapit-osm --test load_times -- --ignored --nocapture`.

mod common;

use std::time::Instant;

use common::fixture;

fn time(
    label: &str,
    bytes: &[u8],
    read: fn(&[u8]) -> Result<mapit_osm::OsmData, mapit_osm::OsmError>,
) {
    let runs = 20;
    let mut best = f64::INFINITY;
    let mut total = 0.0;
    let mut counts = (0, 0, 0);
    for _ in 0..runs {
        let t = Instant::now();
        let d = read(bytes).expect(label);
        let ms = t.elapsed().as_secs_f64() * 1e3;
        best = best.min(ms);
        total += ms;
        counts = (d.nodes.len(), d.ways.len(), d.relations.len());
    }
    println!(
        "{label}: {} KB, {counts:?} (nodes, ways, relations): best {best:.2} ms, mean {:.2} ms over {runs} runs",
        bytes.len() / 1024,
        total / runs as f64
    );
}

#[test]
#[ignore = "timing; run in release with --ignored --nocapture"]
fn load_times() {
    time(
        "pbf/helsinki.osm.pbf",
        &fixture("pbf/helsinki.osm.pbf"),
        mapit_osm::read_pbf,
    );
    time(
        "pbf/kotka.osm.pbf",
        &fixture("pbf/kotka.osm.pbf"),
        mapit_osm::read_pbf,
    );
    time(
        "overpass-xml/neukolln.osm",
        &fixture("overpass-xml/neukolln.osm"),
        mapit_osm::read_osm_xml,
    );
    time(
        "overpass-xml/st_georges_cycletrack.osm",
        &fixture("overpass-xml/st_georges_cycletrack.osm"),
        mapit_osm::read_osm_xml,
    );
    time(
        "overpass-json/sf_ferry_mapquery.json",
        &fixture("overpass-json/sf_ferry_mapquery.json"),
        mapit_osm::read_overpass_json,
    );
}
