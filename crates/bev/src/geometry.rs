//! Polylines and rings in scene pixels, and their conversion to fill paths.
//!
//! Scene space is the city's local tangent plane scaled to mask pixels:
//! `x = 2·east`, `y = −2·north` (y down, like the mask). Poses only rotate
//! and translate it, so strokes can be expanded to outlines once per city
//! instead of once per mask.

use tiny_skia::{
    LineCap, LineJoin, Path, PathBuilder, PathSegment, Point, Stroke, StrokeDash, Transform,
};

use crate::style::{Cap, Join};

/// A sequence of vertices; `closed` rings end where they start (the last
/// vertex is not repeated).
#[derive(Clone, Debug, PartialEq)]
pub struct Line {
    /// Vertices in scene pixels.
    pub pts: Vec<Point>,
    /// Whether the line is a closed ring.
    pub closed: bool,
}

impl Line {
    /// A line from vertices, dropping consecutive duplicates and the
    /// repeated closing vertex of a ring.
    pub fn new(mut pts: Vec<Point>, closed: bool) -> Line {
        pts.dedup();
        if closed && pts.len() > 1 && pts.first() == pts.last() {
            pts.pop();
        }
        Line { pts, closed }
    }

    /// Twice the signed area (positive is clockwise on screen, y down).
    pub fn signed_area2(&self) -> f64 {
        let n = self.pts.len();
        (0..n)
            .map(|i| {
                let (a, b) = (self.pts[i], self.pts[(i + 1) % n]);
                a.x as f64 * b.y as f64 - b.x as f64 * a.y as f64
            })
            .sum()
    }

    /// The same ring with its winding flipped if needed so that its signed
    /// area has the sign of `clockwise`.
    pub fn oriented(mut self, clockwise: bool) -> Line {
        if (self.signed_area2() > 0.0) != clockwise {
            self.pts.reverse();
        }
        self
    }

    fn append_to(&self, pb: &mut PathBuilder, close: bool) {
        let mut it = self.pts.iter();
        if let Some(p) = it.next() {
            pb.move_to(p.x, p.y);
            for p in it {
                pb.line_to(p.x, p.y);
            }
            if close {
                pb.close();
            }
        }
    }

    /// This line as a path.
    pub fn to_path(&self) -> Option<Path> {
        let mut pb = PathBuilder::new();
        self.append_to(&mut pb, self.closed);
        pb.finish()
    }

    /// The line moved sideways by `d` px, positive to the right of its
    /// direction (on screen, y down). Joins are mitred, with spikes at very
    /// sharp corners cut at 5× the offset (shapely's default limit).
    pub fn offset(&self, d: f32) -> Line {
        let n = self.pts.len();
        if n < 2 || d == 0.0 {
            return self.clone();
        }
        let seg_normal = |i: usize| -> Option<(f32, f32)> {
            let (a, b) = (self.pts[i], self.pts[(i + 1) % n]);
            let (dx, dy) = (b.x - a.x, b.y - a.y);
            let len = (dx * dx + dy * dy).sqrt();
            (len > 1e-6).then(|| (-dy / len, dx / len))
        };
        let segs = if self.closed { n } else { n - 1 };
        let normals: Vec<(f32, f32)> = (0..segs)
            .map(|i| seg_normal(i).unwrap_or((0.0, 0.0)))
            .collect();
        let mut out = Vec::with_capacity(n + 4);
        for i in 0..n {
            let p = self.pts[i];
            let prev = if i > 0 {
                Some(normals[i - 1])
            } else if self.closed {
                Some(normals[segs - 1])
            } else {
                None
            };
            let next = if i < segs { Some(normals[i]) } else { None };
            match (prev, next) {
                (Some(a), Some(b)) => {
                    let (mx, my) = (a.0 + b.0, a.1 + b.1);
                    let m2 = mx * mx + my * my;
                    // cos of half the turn angle = |m|/2; the miter length
                    // is d / cos(θ/2).
                    let scale = if m2 > 1e-12 { 2.0 / m2 } else { 0.0 };
                    let miter = scale * m2.sqrt();
                    if m2 > 1e-12 && miter <= 5.0 {
                        out.push(Point::from_xy(p.x + d * mx * scale, p.y + d * my * scale));
                    } else {
                        out.push(Point::from_xy(p.x + d * a.0, p.y + d * a.1));
                        out.push(Point::from_xy(p.x + d * b.0, p.y + d * b.1));
                    }
                }
                (Some(a), None) | (None, Some(a)) => {
                    out.push(Point::from_xy(p.x + d * a.0, p.y + d * a.1))
                }
                (None, None) => out.push(p),
            }
        }
        Line {
            pts: out,
            closed: self.closed,
        }
    }
}

/// Several rings filled together with the non-zero rule: outer rings one
/// way round, inner rings the other, so holes stay empty.
pub fn area_path(outers: &[Line], inners: &[Line]) -> Option<Path> {
    let mut pb = PathBuilder::new();
    for r in outers {
        if r.pts.len() >= 3 {
            r.clone().oriented(true).append_to(&mut pb, true);
        }
    }
    for r in inners {
        if r.pts.len() >= 3 {
            r.clone().oriented(false).append_to(&mut pb, true);
        }
    }
    pb.finish()
}

/// How a line is stroked.
#[derive(Clone, Debug)]
pub struct StrokeSpec {
    /// Width in px.
    pub width: f32,
    /// End caps.
    pub cap: Cap,
    /// Joins.
    pub join: Join,
    /// Dash pattern in px, if dashed.
    pub dash: Option<Vec<f32>>,
}

/// The outline of a stroked line, to be filled with the non-zero rule.
pub fn stroke_outline(line: &Line, spec: &StrokeSpec) -> Option<Path> {
    let mut path = line.to_path()?;
    if let Some(d) = &spec.dash {
        path = path.dash(&StrokeDash::new(d.clone(), 0.0)?, 1.0)?;
    }
    let stroke = Stroke {
        width: spec.width,
        // SVG's default miter limit.
        miter_limit: 4.0,
        line_cap: match spec.cap {
            Cap::Butt => LineCap::Butt,
            Cap::Round => LineCap::Round,
            Cap::Square => LineCap::Square,
        },
        line_join: match spec.join {
            Join::Miter => LineJoin::Miter,
            Join::Round => LineJoin::Round,
            Join::Bevel => LineJoin::Bevel,
        },
        dash: None,
    };
    // res_scale 2: curves of round caps are flattened finely enough for
    // sub-pixel accuracy after the pose's (nearly unit-scale) transform.
    path.stroke(&stroke, 2.0)
}

/// A disc as a path.
pub fn disc(center: Point, radius: f32) -> Option<Path> {
    PathBuilder::from_circle(center.x, center.y, radius)
}

/// Twice the signed area enclosed by a path's contours, curves taken by
/// their control polygons (enough for the sign). Positive is clockwise on
/// screen (y down).
pub fn path_area2(path: &Path) -> f64 {
    let mut total = 0.0;
    let mut start: Option<Point> = None;
    let mut last = Point::zero();
    let edge = |a: Point, b: Point| a.x as f64 * b.y as f64 - b.x as f64 * a.y as f64;
    let mut acc = 0.0;
    for seg in path.segments() {
        match seg {
            PathSegment::MoveTo(p) => {
                if let Some(s0) = start {
                    acc += edge(last, s0);
                }
                start = Some(p);
                last = p;
            }
            PathSegment::LineTo(p) => {
                acc += edge(last, p);
                last = p;
            }
            PathSegment::QuadTo(c, p) => {
                acc += edge(last, c) + edge(c, p);
                last = p;
            }
            PathSegment::CubicTo(c1, c2, p) => {
                acc += edge(last, c1) + edge(c1, c2) + edge(c2, p);
                last = p;
            }
            PathSegment::Close => {
                if let Some(s0) = start {
                    acc += edge(last, s0);
                    last = s0;
                }
            }
        }
    }
    if let Some(s0) = start {
        acc += edge(last, s0);
    }
    total += acc;
    total
}

/// The same path traversed backwards: every contour reversed, so its
/// winding numbers change sign.
pub fn reverse_path(path: &Path) -> Option<Path> {
    // Split into contours of (start, segments, closed).
    struct Contour {
        start: Point,
        segs: Vec<PathSegment>,
        closed: bool,
    }
    let mut contours: Vec<Contour> = Vec::new();
    for seg in path.segments() {
        match seg {
            PathSegment::MoveTo(p) => contours.push(Contour {
                start: p,
                segs: Vec::new(),
                closed: false,
            }),
            PathSegment::Close => {
                if let Some(c) = contours.last_mut() {
                    c.closed = true;
                }
            }
            other => {
                if let Some(c) = contours.last_mut() {
                    c.segs.push(other);
                }
            }
        }
    }
    let mut pb = PathBuilder::new();
    for c in contours {
        // End points of each segment, to walk them backwards.
        let mut ends = vec![c.start];
        for s in &c.segs {
            ends.push(match *s {
                PathSegment::LineTo(p)
                | PathSegment::QuadTo(_, p)
                | PathSegment::CubicTo(_, _, p) => p,
                _ => unreachable!("only drawing segments are kept"),
            });
        }
        let last = *ends.last().expect("has the start");
        pb.move_to(last.x, last.y);
        for (i, s) in c.segs.iter().enumerate().rev() {
            let to = ends[i];
            match *s {
                PathSegment::LineTo(_) => pb.line_to(to.x, to.y),
                PathSegment::QuadTo(q, _) => pb.quad_to(q.x, q.y, to.x, to.y),
                PathSegment::CubicTo(c1, c2, _) => pb.cubic_to(c2.x, c2.y, c1.x, c1.y, to.x, to.y),
                _ => {}
            }
        }
        if c.closed {
            pb.close();
        }
    }
    pb.finish()
}

/// A path's contours flattened to closed polygons: `points[starts[k]..
/// starts[k + 1]]` is contour k (the last runs to the end). Curves are cut
/// into chords within ~0.05 px, so rendering never flattens again.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Polygons {
    /// All vertices.
    pub points: Vec<Point>,
    /// Index of each contour's first vertex.
    pub starts: Vec<u32>,
}

impl Polygons {
    /// Flattens `path`.
    pub fn from_path(path: &Path) -> Polygons {
        let mut out = Polygons::default();
        let mut last = Point::zero();
        for seg in path.segments() {
            match seg {
                PathSegment::MoveTo(p) => {
                    out.starts.push(out.points.len() as u32);
                    out.points.push(p);
                    last = p;
                }
                PathSegment::LineTo(p) => {
                    out.points.push(p);
                    last = p;
                }
                PathSegment::QuadTo(c, p) => {
                    let n = curve_steps(second_diff(last, c, p));
                    for i in 1..=n {
                        let t = i as f32 / n as f32;
                        let u = 1.0 - t;
                        out.points.push(Point::from_xy(
                            u * u * last.x + 2.0 * u * t * c.x + t * t * p.x,
                            u * u * last.y + 2.0 * u * t * c.y + t * t * p.y,
                        ));
                    }
                    last = p;
                }
                PathSegment::CubicTo(c1, c2, p) => {
                    let n =
                        curve_steps(second_diff(last, c1, c2).max(second_diff(c1, c2, p)) * 1.5);
                    for i in 1..=n {
                        let t = i as f32 / n as f32;
                        let u = 1.0 - t;
                        let (a, b, cc, d) =
                            (u * u * u, 3.0 * u * u * t, 3.0 * u * t * t, t * t * t);
                        out.points.push(Point::from_xy(
                            a * last.x + b * c1.x + cc * c2.x + d * p.x,
                            a * last.y + b * c1.y + cc * c2.y + d * p.y,
                        ));
                    }
                    last = p;
                }
                // Contours are closed implicitly.
                PathSegment::Close => {}
            }
        }
        out
    }

    /// Each contour's vertices.
    pub fn contours(&self) -> impl Iterator<Item = &[Point]> {
        let ends = self
            .starts
            .iter()
            .skip(1)
            .map(|&e| e as usize)
            .chain(std::iter::once(self.points.len()));
        self.starts
            .iter()
            .zip(ends)
            .map(|(&s, e)| &self.points[s as usize..e])
    }
}

fn second_diff(a: Point, b: Point, c: Point) -> f32 {
    let (x, y) = (a.x - 2.0 * b.x + c.x, a.y - 2.0 * b.y + c.y);
    (x * x + y * y).sqrt()
}

/// Chords that keep a flattened curve within ~0.05 px of it: the error of
/// n chords is about |second difference| / (8 n²).
fn curve_steps(dd: f32) -> usize {
    ((dd * 2.5).sqrt().ceil() as usize).clamp(1, 64)
}

/// Appends `path` mapped through `ts` to `pb`, without allocating.
pub fn push_transformed(pb: &mut PathBuilder, path: &Path, ts: &Transform) {
    let map = |p: Point| {
        Point::from_xy(
            ts.sx * p.x + ts.kx * p.y + ts.tx,
            ts.ky * p.x + ts.sy * p.y + ts.ty,
        )
    };
    for seg in path.segments() {
        match seg {
            PathSegment::MoveTo(p) => {
                let p = map(p);
                pb.move_to(p.x, p.y)
            }
            PathSegment::LineTo(p) => {
                let p = map(p);
                pb.line_to(p.x, p.y)
            }
            PathSegment::QuadTo(c, p) => {
                let (c, p) = (map(c), map(p));
                pb.quad_to(c.x, c.y, p.x, p.y)
            }
            PathSegment::CubicTo(c1, c2, p) => {
                let (c1, c2, p) = (map(c1), map(c2), map(p));
                pb.cubic_to(c1.x, c1.y, c2.x, c2.y, p.x, p.y)
            }
            PathSegment::Close => pb.close(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pt(x: f32, y: f32) -> Point {
        Point::from_xy(x, y)
    }

    #[test]
    fn offset_goes_to_the_right_of_travel_on_screen() {
        // Travelling east (+x) on a y-down screen, the right is +y (south).
        let l = Line::new(vec![pt(0.0, 0.0), pt(10.0, 0.0)], false).offset(3.0);
        assert_eq!(l.pts, vec![pt(0.0, 3.0), pt(10.0, 3.0)]);
        // A right-angle corner keeps the distance to both legs.
        let l = Line::new(vec![pt(0.0, 0.0), pt(10.0, 0.0), pt(10.0, 10.0)], false).offset(2.0);
        assert!(
            (l.pts[1].x - 8.0).abs() < 1e-5 && (l.pts[1].y - 2.0).abs() < 1e-5,
            "{:?}",
            l.pts
        );
    }

    #[test]
    fn rings_drop_the_repeated_vertex_and_orient() {
        let r = Line::new(
            vec![
                pt(0.0, 0.0),
                pt(0.0, 10.0),
                pt(10.0, 10.0),
                pt(10.0, 0.0),
                pt(0.0, 0.0),
            ],
            true,
        );
        assert_eq!(r.pts.len(), 4);
        let cw = r.clone().oriented(true);
        let ccw = r.oriented(false);
        assert!(cw.signed_area2() > 0.0 && ccw.signed_area2() < 0.0);
        assert_eq!(cw.signed_area2().abs(), 200.0);
    }

    #[test]
    fn reversing_a_stroke_outline_flips_its_area_only() {
        let l = Line::new(vec![pt(0.0, 0.0), pt(10.0, 0.0), pt(10.0, 10.0)], false);
        let spec = StrokeSpec {
            width: 4.0,
            cap: Cap::Round,
            join: Join::Round,
            dash: None,
        };
        let o = stroke_outline(&l, &spec).unwrap();
        let r = reverse_path(&o).unwrap();
        assert!((path_area2(&o) + path_area2(&r)).abs() < 1e-3);
        assert!(path_area2(&o).abs() > 100.0);
        assert_eq!(o.bounds(), r.bounds());
    }
}
