//! The exact area of a union of equal discs.
//!
//! By Green's theorem the area of a region is `½∮(x dy − y dx)` over its
//! boundary. The boundary of a union of discs is made of the arcs of each
//! circle that no other disc covers; each arc's integral has a closed form.
//! Only discs closer than two radii can cover each other, so a grid of
//! cells two radii wide finds every candidate: about O(n·k) for n discs
//! with k neighbours each.

use std::collections::HashMap;
use std::f64::consts::TAU;

/// Area of the union of discs of radius `r` centred at `centres` (any
/// planar metric coordinates). Exact up to floating point.
pub fn union_area(centres: &[[f64; 2]], r: f64) -> f64 {
    if r <= 0.0 || centres.is_empty() {
        return 0.0;
    }
    // Coincident discs add nothing: keep one of each.
    let mut pts: Vec<[f64; 2]> = centres
        .iter()
        .copied()
        .filter(|p| p[0].is_finite() && p[1].is_finite())
        .collect();
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    pts.dedup();

    let cell = 2.0 * r;
    let key = |p: &[f64; 2]| ((p[0] / cell).floor() as i64, (p[1] / cell).floor() as i64);
    let mut grid: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
    for (i, p) in pts.iter().enumerate() {
        grid.entry(key(p)).or_default().push(i);
    }

    let mut total = 0.0;
    let mut covered: Vec<(f64, f64)> = Vec::new();
    for (i, c) in pts.iter().enumerate() {
        covered.clear();
        let (kx, ky) = key(c);
        let mut inside_other = false;
        for dx in -1..=1 {
            for dy in -1..=1 {
                let Some(list) = grid.get(&(kx + dx, ky + dy)) else {
                    continue;
                };
                for &j in list {
                    if j == i {
                        continue;
                    }
                    let (ex, ey) = (pts[j][0] - c[0], pts[j][1] - c[1]);
                    let d = (ex * ex + ey * ey).sqrt();
                    if d >= 2.0 * r {
                        continue;
                    }
                    if d == 0.0 {
                        inside_other = true;
                        continue;
                    }
                    // Disc j covers the arc of circle i within ±α of the
                    // direction towards j.
                    let phi = ey.atan2(ex);
                    let alpha = (d / (2.0 * r)).acos();
                    push_interval(&mut covered, phi - alpha, phi + alpha);
                }
            }
        }
        if inside_other {
            continue;
        }
        for (a, b) in free_arcs(&mut covered) {
            // ½∫(x dy − y dx) over the arc c + r(cos θ, sin θ), θ ∈ [a, b].
            total += 0.5
                * (r * r * (b - a) + r * c[0] * (b.sin() - a.sin())
                    - r * c[1] * (b.cos() - a.cos()));
        }
    }
    total
}

/// Adds [a, b] (radians, b − a < 2π) to `v` as intervals inside [0, 2π).
fn push_interval(v: &mut Vec<(f64, f64)>, a: f64, b: f64) {
    let len = b - a;
    let a = a.rem_euclid(TAU);
    let b = a + len;
    if b <= TAU {
        v.push((a, b));
    } else {
        v.push((a, TAU));
        v.push((0.0, b - TAU));
    }
}

/// The complement in [0, 2π) of the union of `covered`.
fn free_arcs(covered: &mut [(f64, f64)]) -> Vec<(f64, f64)> {
    covered.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut free = Vec::new();
    let mut at = 0.0;
    for &(a, b) in covered.iter() {
        if a > at {
            free.push((at, a));
        }
        at = f64::max(at, b);
    }
    if at < TAU {
        free.push((at, TAU));
    }
    free
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// The area two discs of radius r share at distance d (the lens).
    fn lens(d: f64, r: f64) -> f64 {
        if d >= 2.0 * r {
            return 0.0;
        }
        2.0 * r * r * (d / (2.0 * r)).acos() - 0.5 * d * (4.0 * r * r - d * d).sqrt()
    }

    #[test]
    fn one_and_two_discs_match_the_analytic_areas() {
        let r = 112.0;
        assert!((union_area(&[[5.0, 7.0]], r) - PI * r * r).abs() < 1e-6);
        for d in [0.0, 1.0, 50.0, 111.0, 200.0, 223.9, 224.0, 500.0] {
            let a = union_area(&[[0.0, 0.0], [d, 0.0]], r);
            // Coincident discs count once.
            let want = if d == 0.0 {
                PI * r * r
            } else {
                2.0 * PI * r * r - lens(d, r)
            };
            assert!((a - want).abs() < 1e-6 * want, "d {d}: {a} vs {want}");
        }
    }

    #[test]
    fn many_discs_match_a_fine_numerical_integration() {
        // An independent estimate: midpoint rule on a 2 m grid.
        let mut s = 12345u64;
        let mut rnd = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let r = 112.0;
        let pts: Vec<[f64; 2]> = (0..30).map(|_| [rnd() * 800.0, rnd() * 500.0]).collect();
        let exact = union_area(&pts, r);
        let h = 2.0;
        let mut grid = 0.0;
        let (mut x, x_end) = (-r, 800.0 + r);
        while x < x_end {
            let mut y = -r;
            while y < 500.0 + r {
                let (cx, cy) = (x + h / 2.0, y + h / 2.0);
                if pts
                    .iter()
                    .any(|p| (p[0] - cx).powi(2) + (p[1] - cy).powi(2) < r * r)
                {
                    grid += h * h;
                }
                y += h;
            }
            x += h;
        }
        assert!(
            (exact - grid).abs() < 0.002 * grid,
            "exact {exact} grid {grid}"
        );
    }

    #[test]
    fn three_discs_through_one_point_and_nested_duplicates() {
        // Three unit discs centred on an equilateral triangle of side 1.
        let r = 1.0;
        let t = [[0.0, 0.0], [1.0, 0.0], [0.5, 3f64.sqrt() / 2.0]];
        // Inclusion–exclusion: 3πr² − 3·lens(1) + triple overlap, where the
        // triple overlap of unit discs at mutual distance 1 is the Reuleaux
        // triangle of width 1: (π − √3)/2.
        let want = 3.0 * PI - 3.0 * lens(1.0, 1.0) + (PI - 3f64.sqrt()) / 2.0;
        assert!(
            (union_area(&t, r) - want).abs() < 1e-9,
            "{} vs {want}",
            union_area(&t, r)
        );
        let mut dup = t.to_vec();
        dup.extend_from_slice(&t);
        assert!((union_area(&dup, r) - want).abs() < 1e-9);
    }
}
