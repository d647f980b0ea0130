//! Stage 1: a place's boundary, resolved once and then read from
//! `boundary_info.json` on every later run.
//!
//! MIA queried Nominatim on every run, so the projection origin (the bbox
//! centre) and with it every `t_c2w` could move when OSM changed;
//! it also crashed on an empty answer and sent no throttled, identifying
//! requests. Here the first run stores the answer and every later
//! run reuses it — after checking that the config still asks for the same
//! place, so a changed entry is an error instead of a silent mix.
//!
//! `boundary_info.json` is MIA's city entry (`name`, `state`, `country`
//! as `""` when absent, `bound_type`, `custom_bbox`/`custom_size` when
//! used, `bbox`, and `shape` for `auto_shape`) plus a `mapit` object with
//! what Nominatim matched.

use mapit_core::url::encode_form_value;
use mapit_mapillary::projection::Projection;
use mapit_mapillary::tiles::{Bbox, Polygon};
use mapit_osm::nominatim::{parse_places, Place};
use serde_json::{json, Value};

use crate::config::{Bound, PlaceSpec};
use crate::ctx::Ctx;
use crate::error::EngineError;
use crate::http::{classify_plain, Service, Verdict};
use crate::state::{read_json_optional, to_json, PlaceDir};

/// A resolved boundary.
#[derive(Debug, Clone)]
pub struct Boundary {
    /// The bbox (also the projection's reference: its centre).
    pub bbox: Bbox,
    /// The outline, for `auto_shape` (tiles touching it, points inside it).
    pub polygons: Option<Vec<Polygon>>,
}

impl Boundary {
    /// Whether a point belongs to the place: strictly inside the outline for
    /// shapes (MIA's `in_shape_filter`), inside or on the box otherwise
    /// (MIA did not clip boxes at all).
    pub fn contains(&self, lon: f64, lat: f64) -> bool {
        match &self.polygons {
            Some(polys) => polys.iter().any(|p| p.contains(lon, lat)),
            None => {
                if self.bbox.west <= self.bbox.east {
                    self.bbox.contains(lon, lat)
                } else {
                    // Across the antimeridian.
                    (lat >= self.bbox.south && lat <= self.bbox.north)
                        && (lon >= self.bbox.west || lon <= self.bbox.east)
                }
            }
        }
    }

    /// MIA's per-city frame: topocentric at the bbox centre, altitude 0.
    pub fn projection(&self) -> Projection {
        let mut lon = (self.bbox.west + self.bbox.east) / 2.0;
        if self.bbox.west > self.bbox.east {
            lon = if lon > 0.0 { lon - 180.0 } else { lon + 180.0 };
        }
        Projection::mia((self.bbox.south + self.bbox.north) / 2.0, lon)
    }
}

/// The keys that identify the query, as MIA writes them.
fn query_entry(spec: &PlaceSpec) -> serde_json::Map<String, Value> {
    let mut m = serde_json::Map::new();
    m.insert("name".into(), json!(spec.name));
    m.insert(
        "state".into(),
        json!(spec.state.clone().unwrap_or_default()),
    );
    m.insert(
        "country".into(),
        json!(spec.country.clone().unwrap_or_default()),
    );
    m.insert("bound_type".into(), json!(spec.bound.mia_name()));
    match &spec.bound {
        Bound::CustomBbox(b) => {
            m.insert(
                "custom_bbox".into(),
                json!(format!("{},{},{},{}", b.west, b.south, b.east, b.north)),
            );
        }
        Bound::CustomSize { side_km } => {
            m.insert("custom_size".into(), json!(side_km));
        }
        _ => {}
    }
    m
}

fn bbox_json(b: &Bbox) -> Value {
    json!({"west": b.west, "south": b.south, "east": b.east, "north": b.north})
}

/// Runs stage 1; returns its summary line.
pub(crate) fn run(ctx: &Ctx<'_>, dir: &PlaceDir, spec: &PlaceSpec) -> Result<String, EngineError> {
    let path = dir.boundary();
    if let Some(existing) = read_json_optional::<Value>(&path)? {
        check_same_query(&existing, spec, &path)?;
        load(dir, spec)?;
        ctx.progress.advance(1);
        return Ok(format!(
            "places: {} boundary reused from {}",
            spec.name,
            path.display()
        ));
    }
    let mut entry = query_entry(spec);
    let mut mapit = serde_json::Map::new();
    let bbox = match &spec.bound {
        Bound::CustomBbox(b) => {
            mapit.insert("resolved_by".into(), json!("config"));
            *b
        }
        bound => {
            let place = nominatim(ctx, spec, matches!(bound, Bound::AutoShape))?;
            mapit.insert("resolved_by".into(), json!("nominatim"));
            for k in ["display_name", "osm_type", "osm_id", "place_id"] {
                if let Some(v) = place.raw.get(k) {
                    mapit.insert(k.into(), v.clone());
                }
            }
            let nb = place
                .wsen()
                .and_then(|[w, s, e, n]| Bbox::new(w, s, e, n).ok());
            let nb = nb.ok_or_else(|| EngineError::Place {
                place: spec.name.clone(),
                message: "Nominatim's answer has no usable boundingbox".into(),
            })?;
            match bound {
                Bound::AutoShape => {
                    let geometry = place.raw.get("geojson").cloned().ok_or_else(|| EngineError::Place {
                        place: spec.name.clone(),
                        message: "Nominatim's answer has no geojson outline (asked with polygon_geojson=1)".into(),
                    })?;
                    let polys =
                        Polygon::from_geojson(&geometry).map_err(|e| EngineError::Place {
                            place: spec.name.clone(),
                            message: format!("Nominatim's outline: {e}"),
                        })?;
                    if polys.is_empty() {
                        return Err(EngineError::Place {
                            place: spec.name.clone(),
                            message: "Nominatim's outline has no polygon (a point or line place?)"
                                .into(),
                        });
                    }
                    entry.insert(
                        "shape".into(),
                        json!({"type": "FeatureCollection", "features": [
                            {"type": "Feature", "properties": {}, "geometry": geometry}
                        ]}),
                    );
                    nb
                }
                Bound::CustomSize { side_km } => {
                    mapit.insert(
                        "custom_size_meaning".into(),
                        json!("side of the square, km"),
                    );
                    let (cx, cy) = ((nb.west + nb.east) / 2.0, (nb.south + nb.north) / 2.0);
                    Bbox::around(cy, cx, side_km * 500.0).map_err(|e| EngineError::Place {
                        place: spec.name.clone(),
                        message: format!("custom_size box: {e}"),
                    })?
                }
                _ => nb,
            }
        }
    };
    entry.insert("bbox".into(), bbox_json(&bbox));
    entry.insert("mapit".into(), Value::Object(mapit));
    ctx.write(&path, &to_json(&Value::Object(entry)))?;
    ctx.progress.advance(1);
    Ok(format!(
        "places: {} resolved to W {:.6} S {:.6} E {:.6} N {:.6}",
        spec.name, bbox.west, bbox.south, bbox.east, bbox.north
    ))
}

fn check_same_query(
    existing: &Value,
    spec: &PlaceSpec,
    path: &std::path::Path,
) -> Result<(), EngineError> {
    let want = query_entry(spec);
    for (k, v) in &want {
        let have = existing.get(k).unwrap_or(&Value::Null);
        let same = match (have, v) {
            (Value::Number(a), Value::Number(b)) => a.as_f64() == b.as_f64(),
            (a, b) => a == b,
        };
        if !same {
            return Err(EngineError::Data {
                path: path.to_path_buf(),
                message: format!(
                    "was resolved for {k} = {have}, the config now says {v}; remove the file (the projection origin will move) or use another --out"
                ),
            });
        }
    }
    Ok(())
}

/// Reads the stored boundary.
pub(crate) fn load(dir: &PlaceDir, spec: &PlaceSpec) -> Result<Boundary, EngineError> {
    let path = dir.boundary();
    let v: Value = read_json_optional(&path)?.ok_or_else(|| EngineError::Place {
        place: spec.name.clone(),
        message: format!("{} is missing: run stage 1 (places) first", path.display()),
    })?;
    let bad = |m: String| EngineError::Data {
        path: path.clone(),
        message: m,
    };
    let b = &v["bbox"];
    let num = |k: &str| {
        b[k].as_f64()
            .ok_or_else(|| bad(format!("bbox.{k} is not a number")))
    };
    let bbox = Bbox::new(num("west")?, num("south")?, num("east")?, num("north")?)
        .map_err(|e| bad(e.to_string()))?;
    let polygons = match v.get("shape") {
        Some(shape) if !shape.is_null() => {
            Some(Polygon::from_geojson(shape).map_err(|e| bad(format!("shape: {e}")))?)
        }
        _ => None,
    };
    Ok(Boundary { bbox, polygons })
}

/// One Nominatim search, throttled by the client's per-service rate (1/s
/// by default, the usage policy), with the client's identifying User-Agent
/// rather than MIA's `mapperceptionnet_<city>`; empty `state`/`country`
/// are left out instead of sent empty.
fn nominatim(ctx: &Ctx<'_>, spec: &PlaceSpec, shape: bool) -> Result<Place, EngineError> {
    let mut q = format!("city={}", encode_form_value(&spec.name));
    if let Some(s) = &spec.state {
        q.push_str(&format!("&state={}", encode_form_value(s)));
    }
    if let Some(c) = &spec.country {
        q.push_str(&format!("&country={}", encode_form_value(c)));
    }
    q.push_str(&format!(
        "&format=json&limit=1&polygon_geojson={}",
        u8::from(shape)
    ));
    let url = format!(
        "{}/search?{q}",
        ctx.config.services.nominatim.trim_end_matches('/')
    );
    let classify = |r: &crate::http::Response| match classify_plain(r) {
        Verdict::Accept => match parse_places(&r.body) {
            Ok(_) => Verdict::Accept,
            // A proxy's HTML error page with a 200: try again.
            Err(e) => Verdict::Retry(e.to_string()),
        },
        v => v,
    };
    let resp = ctx
        .client
        .get(Service::Nominatim, &url, &[], &classify)
        .map_err(|e| EngineError::Place {
            place: spec.name.clone(),
            message: format!("Nominatim: {e}"),
        })?;
    match parse_places(&resp.body)
        .ok()
        .and_then(|p| p.into_iter().next())
    {
        Some(p) => Ok(p),
        None => Err(EngineError::Place {
            place: spec.name.clone(),
            message: format!(
                "Nominatim found no place for city={:?}{}{}",
                spec.name,
                spec.state
                    .as_ref()
                    .map(|s| format!(", state={s:?}"))
                    .unwrap_or_default(),
                spec.country
                    .as_ref()
                    .map(|s| format!(", country={s:?}"))
                    .unwrap_or_default()
            ),
        }),
    }
}
