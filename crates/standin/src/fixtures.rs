//! The fixtures in memory, loaded once at start: the recorded Graph
//! entities (with their thumbnail URLs pointed at the stand-in's CDN and
//! any synthetic replicas added), the sequences' image ids, the Lund
//! photos, the recorded error bodies, and the OSM fixture moved onto the
//! recorded sequence. The routes answer from this and never read a
//! recording themselves, except the coverage tiles, read per request.

use std::collections::BTreeMap;
use std::io;
use std::path::{Path, PathBuf};

use mapit_core::{LatLon, LocalFrame};
use mapit_osm::OsmData;
use serde_json::{json, Value};

use crate::options::Options;

/// The place Nominatim knows, "Grand Junction": z14 tiles x 3250–3252,
/// y 6257–6258 — the four recorded coverage tiles (x 3251–3252) and the
/// tiles west of them where the recorded Graph sequence lies (served
/// empty, as no coverage was recorded there).
const PLACE_TILES: (u32, u32, u32, u32) = (3250, 3252, 6257, 6258);

fn tile_lon(x: u32) -> f64 {
    x as f64 / 16384.0 * 360.0 - 180.0
}
fn tile_lat(y: u32) -> f64 {
    (std::f64::consts::PI * (1.0 - 2.0 * y as f64 / 16384.0))
        .sinh()
        .atan()
        .to_degrees()
}

/// Fixtures in memory.
pub(crate) struct Data {
    /// The shared fixtures folder (coverage tiles are read from it).
    pub(crate) fixtures: PathBuf,
    /// Image entities by id, thumb URLs pointing at the stand-in's CDN.
    pub(crate) images: BTreeMap<String, Value>,
    /// Other Graph objects (users) by id.
    pub(crate) others: BTreeMap<String, Value>,
    /// `image_ids?sequence_id=` answers, by sequence id.
    pub(crate) sequences: BTreeMap<String, Vec<u8>>,
    /// The photos the CDN serves, in name order.
    pub(crate) photos: Vec<PathBuf>,
    /// Mapillary's recorded "Application request limit reached".
    pub(crate) rate_limit_body: Vec<u8>,
    /// The recorded answer to a bad token.
    pub(crate) bad_token_body: Vec<u8>,
    /// The OSM fixture, moved onto the recorded sequence.
    pub(crate) osm: OsmData,
    /// The place Nominatim knows: west, south, east, north.
    pub(crate) place_bbox: [f64; 4],
    /// The folder served at Hugging Face-shaped paths.
    pub(crate) weights: Option<PathBuf>,
}

fn read(p: &Path) -> io::Result<Vec<u8>> {
    std::fs::read(p).map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", p.display())))
}

/// The entity fields that hold a thumbnail URL.
const THUMB_URLS: [&str; 4] = [
    "thumb_256_url",
    "thumb_1024_url",
    "thumb_2048_url",
    "thumb_original_url",
];

/// Points the thumbnail URLs `v` has at the stand-in's CDN, as image `id`.
fn thumbs_to_cdn(v: &mut Value, base: &str, id: &str) {
    for key in THUMB_URLS {
        if v.get(key).is_some() {
            v[key] = json!(format!("{base}/cdn/{id}.jpg"));
        }
    }
}

impl Data {
    pub(crate) fn load(o: &Options, base: &str) -> io::Result<Data> {
        let f = &o.fixtures;
        let graph = f.join("mapillary/graph");
        let (mut images, others) = graph_objects(&graph, base)?;
        add_replicas(&mut images, o, base);
        let mut sequences = BTreeMap::new();
        for e in std::fs::read_dir(graph.join("image_ids"))? {
            let p = e?.path();
            if let Some(seq) = p.file_stem().and_then(|s| s.to_str()) {
                sequences.insert(seq.to_string(), read(&p)?);
            }
        }
        let mut photos: Vec<PathBuf> = std::fs::read_dir(f.join("images/lund"))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "jpg"))
            .collect();
        photos.sort();
        let bytes = read(&f.join(&o.osm))?;
        let mut osm = mapit_osm::read_any(&bytes)
            .map_err(|e| io::Error::new(io::ErrorKind::InvalidData, format!("{}: {e}", o.osm)))?;
        move_onto_sequence(&mut osm, &images);
        let (x0, x1, y0, y1) = PLACE_TILES;
        Ok(Data {
            fixtures: f.clone(),
            images,
            others,
            sequences,
            photos,
            rate_limit_body: read(
                &f.join("mapillary/errors/application_request_limit_reached.json"),
            )?,
            bad_token_body: read(&f.join("mapillary/errors/internal_server_error.json"))?,
            osm,
            // west, south, east, north
            place_bbox: [
                tile_lon(x0),
                tile_lat(y1 + 1),
                tile_lon(x1 + 1),
                tile_lat(y0),
            ],
            weights: o.weights.clone(),
        })
    }
}

/// Image entities and other Graph objects, each by id.
type GraphObjects = (BTreeMap<String, Value>, BTreeMap<String, Value>);

/// The recorded Graph objects in `graph`: image entities (those with a
/// geometry, their thumbnails on the stand-in's CDN) and the others
/// (users).
fn graph_objects(graph: &Path, base: &str) -> io::Result<GraphObjects> {
    let mut images = BTreeMap::new();
    let mut others = BTreeMap::new();
    for e in std::fs::read_dir(graph)
        .map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", graph.display())))?
    {
        let p = e?.path();
        if p.extension().is_some_and(|x| x == "json") {
            let mut v: Value = serde_json::from_slice(&read(&p)?).map_err(|e| {
                io::Error::new(io::ErrorKind::InvalidData, format!("{}: {e}", p.display()))
            })?;
            let id = v["id"].as_str().unwrap_or_default().to_string();
            if v.get("geometry").is_some() {
                thumbs_to_cdn(&mut v, base, &id);
                images.insert(id, v);
            } else {
                others.insert(id, v);
            }
        }
    }
    Ok((images, others))
}

/// Synthetic copies (Options::replicas), each `replica_step_m` further
/// east, under new image and sequence ids.
fn add_replicas(images: &mut BTreeMap<String, Value>, o: &Options, base: &str) {
    let originals: Vec<Value> = images.values().cloned().collect();
    for r in 1..=o.replicas {
        for v in &originals {
            let mut c = v.clone();
            let id = format!("{r}{}", v["id"].as_str().unwrap_or_default());
            c["id"] = json!(id);
            if let Some(seq) = v["sequence"].as_str() {
                c["sequence"] = json!(format!("{seq}r{r}"));
            }
            for key in ["geometry", "computed_geometry"] {
                let coords = &mut c[key]["coordinates"];
                if let (Some(lon), Some(lat)) = (coords[0].as_f64(), coords[1].as_f64()) {
                    let dlon = o.replica_step_m * r as f64 / (111_320.0 * lat.to_radians().cos());
                    coords[0] = json!(lon + dlon);
                }
            }
            thumbs_to_cdn(&mut c, base, &id);
            images.insert(id, c);
        }
    }
}

/// Moves the OSM fixture onto the recorded sequence, keeping metric
/// geometry: through the source's and the target's tangent planes.
fn move_onto_sequence(osm: &mut OsmData, images: &BTreeMap<String, Value>) {
    let target = {
        let pts: Vec<(f64, f64)> = images
            .values()
            .filter_map(|v| {
                let c = v["computed_geometry"]["coordinates"].as_array()?;
                Some((c[1].as_f64()?, c[0].as_f64()?))
            })
            .collect();
        let n = pts.len().max(1) as f64;
        LatLon::new(
            pts.iter().map(|p| p.0).sum::<f64>() / n,
            pts.iter().map(|p| p.1).sum::<f64>() / n,
        )
    };
    // The neighbourhood's centre: the median vertex (extents are skewed
    // by whole ways and relations reaching far out).
    let mut lats: Vec<f64> = osm
        .ways
        .iter()
        .flat_map(|w| w.coords.iter().map(|c| c.lat))
        .collect();
    let mut lons: Vec<f64> = osm
        .ways
        .iter()
        .flat_map(|w| w.coords.iter().map(|c| c.lon))
        .collect();
    if lats.is_empty() {
        return;
    }
    lats.sort_by(f64::total_cmp);
    lons.sort_by(f64::total_cmp);
    let src = LocalFrame::new(LatLon::new(lats[lats.len() / 2], lons[lons.len() / 2]));
    let dst = LocalFrame::new(target);
    let mv = |p: &mut mapit_osm::LatLon| {
        let q = dst.to_latlon(src.to_local(LatLon::new(p.lat, p.lon)));
        *p = mapit_osm::LatLon::new(q.lat, q.lon);
    };
    osm.nodes.iter_mut().for_each(|n| mv(&mut n.pos));
    osm.ways
        .iter_mut()
        .for_each(|w| w.coords.iter_mut().for_each(&mv));
    osm.bounds = None;
    osm.rebuild_index();
}
