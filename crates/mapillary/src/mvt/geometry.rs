//! Feature geometries: the MVT geometry types and the command stream
//! (`MoveTo`, `LineTo`, `ClosePath` with zigzag deltas) decoded into
//! points, lines or polygons with their holes, checked against the spec.

use mapit_core::wire;

/// The `GeomType` of a feature.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GeomType {
    /// 0, or any unknown value.
    Unknown,
    /// 1.
    Point,
    /// 2.
    LineString,
    /// 3.
    Polygon,
}

/// A feature's geometry in tile-local integer coordinates `[px, py]`.
#[derive(Debug, Clone, PartialEq)]
pub enum Geometry {
    /// One or more points (a `MoveTo` with count ≥ 1).
    Points(Vec<[i32; 2]>),
    /// One or more line strings.
    Lines(Vec<Vec<[i32; 2]>>),
    /// One or more polygons, each a list of closed rings (first point
    /// repeated at the end): the exterior (positive area by the MVT spec's
    /// surveyor's formula, y down) then its holes.
    Polygons(Vec<Vec<Vec<[i32; 2]>>>),
    /// A feature of unknown type: its geometry is not interpreted.
    Unknown,
}

impl Geometry {
    /// Every vertex, in order.
    pub fn vertices(&self) -> Box<dyn Iterator<Item = [i32; 2]> + '_> {
        match self {
            Geometry::Points(p) => Box::new(p.iter().copied()),
            Geometry::Lines(l) => Box::new(l.iter().flatten().copied()),
            Geometry::Polygons(p) => Box::new(p.iter().flatten().flatten().copied()),
            Geometry::Unknown => Box::new(std::iter::empty()),
        }
    }
}

const MOVE_TO: u64 = 1;
const LINE_TO: u64 = 2;
const CLOSE_PATH: u64 = 7;

/// Walks the command stream into runs: each run is one `MoveTo` point
/// followed by its `LineTo` points, with a flag for a trailing `ClosePath`.
pub(super) fn decode_geometry(kind: GeomType, cmds: &[u64]) -> Result<Geometry, String> {
    if kind == GeomType::Unknown {
        return Ok(Geometry::Unknown);
    }
    let mut cursor = [0i64; 2];
    let mut i = 0;
    let mut points: Vec<[i32; 2]> = Vec::new();
    let mut runs: Vec<(Vec<[i32; 2]>, bool)> = Vec::new();
    let param = |i: &mut usize, cursor: &mut [i64; 2]| -> Result<[i32; 2], String> {
        let (Some(&dx), Some(&dy)) = (cmds.get(*i), cmds.get(*i + 1)) else {
            return Err(format!("command parameters truncated at integer {i}"));
        };
        *i += 2;
        for (c, d) in cursor.iter_mut().zip([dx, dy]) {
            // ParameterIntegers are zigzag-encoded 32-bit values.
            *c += wire::zigzag(d & 0xffff_ffff);
        }
        let x = i32::try_from(cursor[0]).map_err(|_| "coordinate overflows i32".to_string())?;
        let y = i32::try_from(cursor[1]).map_err(|_| "coordinate overflows i32".to_string())?;
        Ok([x, y])
    };
    while i < cmds.len() {
        let c = cmds[i];
        let (id, count) = (c & 7, c >> 3);
        i += 1;
        match (id, kind) {
            (MOVE_TO, GeomType::Point) => {
                if count == 0 {
                    return Err("MoveTo with count 0".into());
                }
                for _ in 0..count {
                    points.push(param(&mut i, &mut cursor)?);
                }
            }
            (MOVE_TO, _) => {
                if count != 1 {
                    return Err(format!("MoveTo with count {count} in a line or polygon"));
                }
                let p = param(&mut i, &mut cursor)?;
                runs.push((vec![p], false));
            }
            (LINE_TO, GeomType::LineString | GeomType::Polygon) => {
                let Some((run, _)) = runs.last_mut().filter(|(_, c)| !*c) else {
                    return Err("LineTo without a preceding MoveTo".into());
                };
                if count == 0 {
                    return Err("LineTo with count 0".into());
                }
                for _ in 0..count {
                    run.push(param(&mut i, &mut cursor)?);
                }
            }
            (CLOSE_PATH, GeomType::Polygon) => {
                let Some((run, closed)) = runs.last_mut().filter(|(_, c)| !*c) else {
                    return Err("ClosePath without an open ring".into());
                };
                if count != 1 {
                    return Err(format!("ClosePath with count {count}"));
                }
                let first = run[0];
                run.push(first);
                *closed = true;
            }
            _ => {
                return Err(format!(
                    "command {id} (count {count}) is not valid in a {kind:?} geometry"
                ))
            }
        }
    }
    match kind {
        GeomType::Point => {
            if points.is_empty() {
                return Err("point feature without points".into());
            }
            Ok(Geometry::Points(points))
        }
        GeomType::LineString => {
            if runs.is_empty() {
                return Err("line feature without lines".into());
            }
            if let Some((r, _)) = runs.iter().find(|(r, _)| r.len() < 2) {
                return Err(format!("line with {} vertex", r.len()));
            }
            Ok(Geometry::Lines(runs.into_iter().map(|(r, _)| r).collect()))
        }
        GeomType::Polygon => {
            let mut polys: Vec<Vec<Vec<[i32; 2]>>> = Vec::new();
            for (ring, closed) in runs {
                if !closed {
                    return Err("polygon ring without ClosePath".into());
                }
                let area = ring_area(&ring);
                if area > 0.0 || polys.is_empty() {
                    polys.push(vec![ring]);
                } else if let Some(p) = polys.last_mut() {
                    p.push(ring);
                }
            }
            if polys.is_empty() {
                return Err("polygon feature without rings".into());
            }
            Ok(Geometry::Polygons(polys))
        }
        GeomType::Unknown => Ok(Geometry::Unknown),
    }
}

/// Twice the signed area by the MVT spec's surveyor's formula (positive for
/// an exterior ring, which is clockwise on screen with y down).
fn ring_area(ring: &[[i32; 2]]) -> f64 {
    ring.windows(2)
        .map(|w| f64::from(w[0][0]) * f64::from(w[1][1]) - f64::from(w[1][0]) * f64::from(w[0][1]))
        .sum()
}
