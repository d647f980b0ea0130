//! The view in the address bar, so a view can be shared: the hash holds the
//! map (`map=zoom/lat/lon`), the photo (`image=id`) or a free pose
//! (`at=lat,lon,heading`, with `fov=degrees` when the pose is a visitor's
//! own photo's: the address reopens the pose, never the photo), and the
//! style. `?cpu` turns WebGPU off; `?threads=N` sets the CPU backend's
//! threads in the threaded build (the benchmark's one-thread runs).

/// What the URL says.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ViewState {
    /// Map centre and zoom: (lat, lon, zoom).
    pub map: Option<(f64, f64, f64)>,
    /// A Mapillary image id, or a sample photo's id.
    pub image: Option<String>,
    /// A pose on the sample extract: (lat, lon, heading).
    pub at: Option<(f64, f64, f64)>,
    /// The camera's horizontal field of view at `at`, degrees.
    pub fov: Option<f64>,
    pub style: Option<String>,
    /// Run Mapper on the CPU even where WebGPU exists.
    pub cpu: bool,
    /// The CPU backend's threads (1 to 64), where the build has threads.
    pub threads: Option<usize>,
}

fn numbers(s: &str, sep: char) -> Option<Vec<f64>> {
    s.split(sep)
        .map(|x| x.parse::<f64>().ok().filter(|v| v.is_finite()))
        .collect()
}

fn plain(s: &str) -> bool {
    !s.is_empty()
        && s.len() <= 64
        && s.bytes()
            .all(|b| b.is_ascii_alphanumeric() || b"-_".contains(&b))
}

/// Parses a hash (without `#`); unknown or malformed parts are ignored.
pub fn parse(hash: &str, query: &str) -> ViewState {
    let query = || query.trim_start_matches('?').split('&');
    let mut v = ViewState {
        cpu: query().any(|kv| kv == "cpu" || kv == "cpu=1"),
        threads: query()
            .filter_map(|kv| kv.strip_prefix("threads="))
            .filter_map(|n| n.parse::<usize>().ok())
            .find(|n| (1..=64).contains(n)),
        ..ViewState::default()
    };
    for kv in hash.trim_start_matches('#').split('&') {
        let Some((k, val)) = kv.split_once('=') else {
            continue;
        };
        match k {
            "map" => {
                if let Some([z, lat, lon]) = numbers(val, '/').as_deref() {
                    if lat.abs() <= 90.0 && lon.abs() <= 180.0 {
                        v.map = Some((*lat, *lon, z.clamp(0.0, 22.0)));
                    }
                }
            }
            "at" => {
                if let Some([lat, lon, h]) = numbers(val, ',').as_deref() {
                    if lat.abs() <= 90.0 && lon.abs() <= 180.0 {
                        v.at = Some((*lat, *lon, h.rem_euclid(360.0)));
                    }
                }
            }
            "fov" => {
                if let Some([f]) = numbers(val, ',').as_deref() {
                    if (5.0..=170.0).contains(f) {
                        v.fov = Some(*f);
                    }
                }
            }
            "image" if plain(val) => v.image = Some(val.to_string()),
            "style" if plain(val) => v.style = Some(val.to_string()),
            _ => {}
        }
    }
    v
}

/// The hash for a view.
pub fn format(v: &ViewState) -> String {
    let mut parts = Vec::new();
    if let Some((lat, lon, z)) = v.map {
        parts.push(format!("map={z:.2}/{lat:.6}/{lon:.6}"));
    }
    if let Some(id) = &v.image {
        parts.push(format!("image={id}"));
    } else if let Some((lat, lon, h)) = v.at {
        parts.push(format!("at={lat:.7},{lon:.7},{h:.0}"));
        if let Some(f) = v.fov {
            parts.push(format!("fov={f:.1}"));
        }
    }
    if let Some(s) = &v.style {
        parts.push(format!("style={s}"));
    }
    format!("#{}", parts.join("&"))
}

/// The view of the page's address.
pub fn read() -> ViewState {
    let Some(loc) = web_sys::window().map(|w| w.location()) else {
        return ViewState::default();
    };
    parse(
        &loc.hash().unwrap_or_default(),
        &loc.search().unwrap_or_default(),
    )
}

/// Puts the view in the address without adding a history entry per move.
pub fn write(v: &ViewState) {
    let Some(w) = web_sys::window() else { return };
    if let Ok(h) = w.history() {
        let _ = h.replace_state_with_url(&wasm_bindgen::JsValue::NULL, "", Some(&format(v)));
    }
}

/// `YYYY-MM-DD` (UTC) of a time in ms since the epoch.
pub fn date_of(ms: i64) -> String {
    let (y, m, d) = mapit_core::time::civil_from_days(ms.div_euclid(86_400_000));
    format!("{y:04}-{m:02}-{d:02}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_and_ignores_junk() {
        let v = ViewState {
            map: Some((60.17, 24.95, 16.0)),
            image: Some("135511895288847".into()),
            at: None,
            fov: None,
            style: Some("mia-2024".into()),
            cpu: false,
            threads: None,
        };
        assert_eq!(parse(&format(&v), ""), v);
        let own = ViewState {
            image: None,
            at: Some((39.0683549, -108.5708159, 90.0)),
            fov: Some(54.4),
            ..v.clone()
        };
        assert_eq!(parse(&format(&own), ""), own);
        assert_eq!(parse("#at=1,2,3&fov=400", "").fov, None);
        let j = parse("#map=a/b/c&image=<script>&at=1,2,370&style=x y", "?cpu");
        assert_eq!(j.map, None);
        assert_eq!(j.image, None);
        assert_eq!(j.at, Some((1.0, 2.0, 10.0)));
        assert_eq!(j.style, None);
        assert!(j.cpu);
        assert_eq!(j.threads, None);
        assert_eq!(parse("", "?threads=2&cpu").threads, Some(2));
        assert_eq!(parse("", "?threads=0").threads, None);
        assert_eq!(parse("", "?threads=x&threads=65").threads, None);
    }

    #[test]
    fn dates() {
        assert_eq!(date_of(0), "1970-01-01");
        assert_eq!(date_of(1_583_000_000_000), "2020-02-29");
    }
}
