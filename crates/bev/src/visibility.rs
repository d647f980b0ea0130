//! The visibility ("flood") mask: which pixels the camera can see past
//! buildings, by MIA's ray casting.
//!
//! Reproduced as MIA computes it — 100 rays over the half disc in front,
//! 200 px long, stopping 4 px into the first building pixel, the star polygon
//! of their ends, flood-filled from a free point — with two deliberate
//! changes: the free point that seeds the fill is drawn from a seeded
//! generator (MIA's shuffle is unseeded, so its masks are not reproducible),
//! and a ray that hits a building on its very last point ends there (MIA
//! reads a loop variable that was never set in that case).

use mapit_core::mask::{VisibilityMask, HIDDEN, MASK_SIZE, VISIBLE};
use mapit_core::{BevClass, BevMask};

const N: i32 = MASK_SIZE as i32;
const NUM_RAYS: usize = 100;
const RAY_PX: f64 = 200.0;
const INTO_BUILDING_PX: usize = 4;

/// Computes the visibility mask of `mask`'s building channel; `seed` picks
/// the flood fill's start among the free ray points.
///
/// If every pixel is building, nothing is visible.
pub fn visibility_mask(mask: &BevMask, seed: u64) -> VisibilityMask {
    let building = mask.plane(BevClass::Building);
    visibility_from_buildings(&building, seed)
}

/// [`visibility_mask`] from a 224×224 building plane (non-zero = building).
pub fn visibility_from_buildings(building: &[u8], seed: u64) -> VisibilityMask {
    let is_building = |r: i32, c: i32| building[(r * N + c) as usize] != 0;
    let Some(robot) = start_pixel(&is_building) else {
        return VisibilityMask {
            data: vec![HIDDEN; MASK_SIZE * MASK_SIZE],
        };
    };
    let in_grid = |p: (i32, i32)| p.0 >= 0 && p.0 < N && p.1 >= 0 && p.1 < N;
    let clamp = |p: (i32, i32)| (p.0.clamp(0, N - 1), p.1.clamp(0, N - 1));

    let mut free: Vec<(i32, i32)> = Vec::new();
    let mut hits: Vec<(i32, i32)> = Vec::with_capacity(NUM_RAYS);
    let mut line = Vec::with_capacity(256);
    for k in 0..NUM_RAYS {
        let theta =
            std::f64::consts::FRAC_PI_2 + k as f64 * std::f64::consts::PI / (NUM_RAYS - 1) as f64;
        let end = (
            round_half_even(robot.0 as f64 + RAY_PX * theta.cos()),
            round_half_even(robot.1 as f64 + RAY_PX * theta.sin()),
        );
        bresenham(robot, end, &mut line);
        let mut hit = None;
        for (i, &p) in line.iter().enumerate() {
            if !in_grid(p) {
                if i > 0 {
                    hit = Some(line[i - 1]);
                }
                break;
            }
            if is_building(p.0, p.1) {
                let n = INTO_BUILDING_PX.min(line.len() - i - 1);
                free.extend_from_slice(&line[i..i + n]);
                hit = Some(line[i + n]);
                break;
            }
            free.push(p);
            if i == line.len() - 1 {
                hit = Some(p);
            }
        }
        if let Some(h) = hit {
            hits.push(h);
        }
    }
    for p in free.iter_mut().chain(hits.iter_mut()) {
        *p = clamp(*p);
    }

    // The star polygon's outline, drawn as 0 on a grid of 127.
    let mut img = vec![HIDDEN; MASK_SIZE * MASK_SIZE];
    let set = |p: (i32, i32), img: &mut Vec<u8>| {
        if in_grid(p) {
            img[(p.0 * N + p.1) as usize] = VISIBLE;
        }
    };
    if let Some(&first) = hits.first() {
        let mut prev = robot;
        for &h in hits.iter().chain(std::iter::once(&first)) {
            bresenham(prev, h, &mut line);
            for &p in &line {
                set(p, &mut img);
            }
            prev = h;
        }
    }

    shuffle(&mut free, seed);
    if let Some(&start) = free
        .iter()
        .find(|p| img[(p.0 * N + p.1) as usize] != VISIBLE)
    {
        flood_fill(&mut img, start);
    }
    VisibilityMask { data: img }
}

/// (111, 111), or the nearest non-building pixel to it (Euclidean distance,
/// first in row-major order on ties).
fn start_pixel(is_building: &impl Fn(i32, i32) -> bool) -> Option<(i32, i32)> {
    let centre = (N / 2 - 1, N / 2 - 1);
    if !is_building(centre.0, centre.1) {
        return Some(centre);
    }
    let mut best: Option<((i32, i32), i32)> = None;
    for r in 0..N {
        for c in 0..N {
            if !is_building(r, c) {
                let d = (r - centre.0).pow(2) + (c - centre.1).pow(2);
                if best.is_none_or(|(_, bd)| d < bd) {
                    best = Some(((r, c), d));
                }
            }
        }
    }
    best.map(|(p, _)| p)
}

/// Bresenham's line from `a` to `b` inclusive, in the point order of the
/// classic "roguebasin" formulation MIA uses (always from `a`).
fn bresenham(a: (i32, i32), b: (i32, i32), out: &mut Vec<(i32, i32)>) {
    out.clear();
    let (mut x1, mut y1, mut x2, mut y2) = (a.0, a.1, b.0, b.1);
    let steep = (y2 - y1).abs() > (x2 - x1).abs();
    if steep {
        std::mem::swap(&mut x1, &mut y1);
        std::mem::swap(&mut x2, &mut y2);
    }
    let swapped = x1 > x2;
    if swapped {
        std::mem::swap(&mut x1, &mut x2);
        std::mem::swap(&mut y1, &mut y2);
    }
    let dx = x2 - x1;
    let dy = (y2 - y1).abs();
    // Python's int(dx / 2.0) truncates toward zero; dx ≥ 0 here.
    let mut error = dx / 2;
    let ystep = if y1 < y2 { 1 } else { -1 };
    let mut y = y1;
    for x in x1..=x2 {
        out.push(if steep { (y, x) } else { (x, y) });
        error -= dy;
        if error < 0 {
            y += ystep;
            error += dx;
        }
    }
    if swapped {
        out.reverse();
    }
}

/// 4-connected flood fill of the region of `start`'s value with VISIBLE,
/// span by span: each seed fills its whole run along the row, then looks
/// for runs to continue in the rows above and below.
fn flood_fill(img: &mut [u8], start: (i32, i32)) {
    let n = N as usize;
    let target = img[(start.0 * N + start.1) as usize];
    if target == VISIBLE {
        return;
    }
    let mut stack = vec![(start.0 as usize, start.1 as usize)];
    while let Some((r, c)) = stack.pop() {
        let row = &mut img[r * n..(r + 1) * n];
        if row[c] != target {
            continue;
        }
        let (mut lo, mut hi) = (c, c);
        while lo > 0 && row[lo - 1] == target {
            lo -= 1;
        }
        while hi + 1 < n && row[hi + 1] == target {
            hi += 1;
        }
        row[lo..=hi].iter_mut().for_each(|v| *v = VISIBLE);
        for nr in [r.wrapping_sub(1), r + 1] {
            if nr >= n {
                continue;
            }
            let next = &img[nr * n..(nr + 1) * n];
            let mut x = lo;
            while x <= hi {
                if next[x] == target {
                    stack.push((nr, x));
                    while x <= hi && next[x] == target {
                        x += 1;
                    }
                } else {
                    x += 1;
                }
            }
        }
    }
}

/// Fisher–Yates with SplitMix64: deterministic for a seed on every platform.
fn shuffle<T>(v: &mut [T], seed: u64) {
    let mut state = seed;
    let mut next = || {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    };
    for i in (1..v.len()).rev() {
        let j = (next() % (i as u64 + 1)) as usize;
        v.swap(i, j);
    }
}

fn round_half_even(x: f64) -> i32 {
    crate::camera::round_half_even(x) as i32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bresenham_matches_the_textbook_order() {
        let mut l = Vec::new();
        bresenham((0, 0), (3, 1), &mut l);
        assert_eq!(l, vec![(0, 0), (1, 0), (2, 1), (3, 1)]);
        bresenham((3, 1), (0, 0), &mut l);
        assert_eq!(l, vec![(3, 1), (2, 1), (1, 0), (0, 0)]);
        bresenham((0, 0), (1, 4), &mut l);
        assert_eq!(l.len(), 5);
        assert_eq!((l[0], l[4]), ((0, 0), (1, 4)));
    }

    #[test]
    fn empty_scene_sees_the_front_half_disc() {
        let v = visibility_from_buildings(&vec![0; MASK_SIZE * MASK_SIZE], 0);
        // Ahead of the camera is visible, behind is not.
        assert!(v.is_visible(20, 111));
        assert!(v.is_visible(111, 200));
        assert!(!v.is_visible(200, 111));
        // The half disc of radius ~112 px clipped by the grid: between a
        // half disc (19,700) and the top half of the grid (25,000).
        let n = v.visible_count();
        assert!(n > 19_000 && n < 25_500, "{n}");
    }

    #[test]
    fn a_wall_ahead_hides_what_is_behind_it() {
        let mut b = vec![0u8; MASK_SIZE * MASK_SIZE];
        for r in 60..70 {
            for c in 80..140 {
                b[r * MASK_SIZE + c] = 1;
            }
        }
        let v = visibility_from_buildings(&b, 7);
        assert!(v.is_visible(90, 111));
        assert!(
            v.is_visible(66, 111) && !v.is_visible(64, 111),
            "4 px into the wall are visible"
        );
        assert!(!v.is_visible(40, 111), "behind the wall is hidden");
        assert!(v.is_visible(40, 40), "beside the wall is visible");
        assert_eq!(visibility_from_buildings(&b, 7), v, "deterministic");
    }
}
