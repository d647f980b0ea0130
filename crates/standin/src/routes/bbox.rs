//! Bounding boxes as the services' query strings write them
//! (`bbox=w,s,e,n`), for the searches and the admission checks that read
//! one.

/// `w,s,e,n` with `w <= e` and `s <= n`; `None` otherwise.
pub(super) fn parse_bbox(s: &str) -> Option<[f64; 4]> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse().ok())
        .collect::<Option<_>>()?;
    (v.len() == 4 && v[0] <= v[2] && v[1] <= v[3]).then(|| [v[0], v[1], v[2], v[3]])
}
