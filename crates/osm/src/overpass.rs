//! Overpass requests, sans I/O: the query mapit sends for a box and its
//! form encoding. The data engine and the browser app both send it, so the
//! OSM behind a mask is the same whichever of them fetched it.

/// The Overpass QL for a box (degrees): everything in it, the member ways
/// of the multipolygons it touches (complete rings), and the nodes of all
/// ways, as OSM XML.
pub fn bbox_query(south: f64, west: f64, north: f64, east: f64) -> String {
    let bb = format!("{south:.7},{west:.7},{north:.7},{east:.7}");
    format!(
        "[out:xml][timeout:180];\
         nwr({bb})->.a;\
         rel.a[type=multipolygon]->.m;\
         (.a;way(r.m);)->.b;\
         (.b;node(w.b););\
         out body;"
    )
}

/// The `application/x-www-form-urlencoded` body `data=<query>` for
/// `POST <overpass>/interpreter`.
pub fn form_body(query: &str) -> String {
    format!("data={}", mapit_core::url::encode_form_value(query))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn query_names_the_box_in_overpass_order_and_encodes() {
        let q = bbox_query(52.5, 13.4, 52.51, 13.41);
        assert!(q.contains("nwr(52.5000000,13.4000000,52.5100000,13.4100000)"));
        let body = form_body(&q);
        assert!(body.starts_with("data=%5Bout%3Axml%5D"));
        assert!(!body[5..].contains(['[', ';', ',', '(']));
    }
}
