//! Multipolygon assembly: relation member ways → outer and inner rings.
//!
//! A multipolygon's rings are usually split over several ways that meet at
//! their end nodes. [`assemble_multipolygon`] picks the `outer` and `inner`
//! way members present in the data and glues open ways end to end (in any of
//! the four orientations) until they close. Chains that cannot be closed —
//! typically because a member lies outside a bbox download — are kept as
//! open rings and flagged, so the renderer can decide not to fill them.
//! Missing members are counted, never an error.

use std::collections::VecDeque;

use crate::model::{same_vertex, LatLon, MemberType, OsmData, Relation, Way};

/// One ring of a multipolygon: a closed ring repeats its first vertex at
/// the end, like a closed OSM way.
#[derive(Clone, Debug, PartialEq)]
pub struct Ring {
    /// Node ids (possibly synthetic, see [`crate::is_synthetic_node_id`]).
    pub node_ids: Vec<i64>,
    /// `coords[i]` is the position of `node_ids[i]`.
    pub coords: Vec<LatLon>,
    /// Whether the last vertex is the first one. Open rings come from
    /// incomplete relations.
    pub closed: bool,
}

impl Ring {
    /// Twice the signed area in degrees² by the shoelace formula, with
    /// longitude as x and latitude as y: positive when counter-clockwise.
    /// Open rings are measured as if closed by a chord.
    pub fn signed_area2(&self) -> f64 {
        let n = self.coords.len();
        if n < 3 {
            return 0.0;
        }
        let mut s = 0.0;
        for i in 0..n {
            let p = self.coords[i];
            let q = self.coords[(i + 1) % n];
            s += p.lon * q.lat - q.lon * p.lat;
        }
        s
    }

    /// Whether the ring runs clockwise (lon = x east, lat = y north).
    pub fn is_clockwise(&self) -> bool {
        self.signed_area2() < 0.0
    }
}

/// The rings of a multipolygon relation.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Multipolygon {
    /// Rings from `outer` members.
    pub outers: Vec<Ring>,
    /// Rings from `inner` members.
    pub inners: Vec<Ring>,
    /// `outer`/`inner` way members absent from the data (outside the
    /// download, or dropped because their own nodes were missing).
    pub missing_members: usize,
    /// Members that are not ways, or whose role is neither `outer` nor
    /// `inner` (the empty role included).
    pub ignored_members: usize,
}

impl Multipolygon {
    /// No member was missing and every ring is closed.
    pub fn is_complete(&self) -> bool {
        self.missing_members == 0 && self.outers.iter().chain(&self.inners).all(|r| r.closed)
    }
}

/// Builds the rings of `rel` from the ways present in `data`. It does not
/// check the relation's `type` tag; callers choose which relations to treat
/// as multipolygons.
pub fn assemble_multipolygon(data: &OsmData, rel: &Relation) -> Multipolygon {
    let mut mp = Multipolygon::default();
    let mut outers: Vec<&Way> = Vec::new();
    let mut inners: Vec<&Way> = Vec::new();
    for m in &rel.members {
        let dest = match (m.kind, m.role.as_str()) {
            (MemberType::Way, "outer") => &mut outers,
            (MemberType::Way, "inner") => &mut inners,
            _ => {
                mp.ignored_members += 1;
                continue;
            }
        };
        match data.way(m.ref_id) {
            Some(w) => dest.push(w),
            None => mp.missing_members += 1,
        }
    }
    mp.outers = glue_ways(outers);
    mp.inners = glue_ways(inners);
    mp
}

struct Chain {
    ids: Vec<i64>,
    coords: Vec<LatLon>,
}

impl Chain {
    fn first(&self) -> (i64, LatLon) {
        (self.ids[0], self.coords[0])
    }

    fn last(&self) -> (i64, LatLon) {
        let n = self.ids.len() - 1;
        (self.ids[n], self.coords[n])
    }

    fn is_closed(&self) -> bool {
        self.ids.len() >= 3 && same(self.first(), self.last())
    }

    fn into_ring(self, closed: bool) -> Ring {
        Ring {
            node_ids: self.ids,
            coords: self.coords,
            closed,
        }
    }

    /// Appends `other`'s vertices, optionally reversed, dropping the first
    /// `skip` of them (in the order they are appended).
    fn extend_from(&mut self, other: &Chain, reversed: bool, skip: usize) {
        let n = other.ids.len();
        if reversed {
            for i in (0..n).rev().skip(skip) {
                self.ids.push(other.ids[i]);
                self.coords.push(other.coords[i]);
            }
        } else {
            for i in (0..n).skip(skip) {
                self.ids.push(other.ids[i]);
                self.coords.push(other.coords[i]);
            }
        }
    }
}

fn same(a: (i64, LatLon), b: (i64, LatLon)) -> bool {
    same_vertex(a.0, a.1, b.0, b.1)
}

/// How two open chains `a` and `b` meet (the four glue cases).
#[derive(Clone, Copy)]
enum Join {
    /// `a0 == b0`: reverse(b[1:]) + a
    FirstFirst,
    /// `a0 == b−1`: b[:-1] + a
    FirstLast,
    /// `a−1 == b−1`: a + reverse(b[:-1])
    LastLast,
    /// `a−1 == b0`: a + b[1:]
    LastFirst,
}

fn join_kind(a: &Chain, b: &Chain) -> Option<Join> {
    let (a0, a1, b0, b1) = (a.first(), a.last(), b.first(), b.last());
    if same(a0, b0) {
        Some(Join::FirstFirst)
    } else if same(a0, b1) {
        Some(Join::FirstLast)
    } else if same(a1, b1) {
        Some(Join::LastLast)
    } else if same(a1, b0) {
        Some(Join::LastFirst)
    } else {
        None
    }
}

fn join(mut a: Chain, b: &Chain, how: Join) -> Chain {
    match how {
        Join::FirstFirst | Join::FirstLast => {
            let mut out = Chain {
                ids: Vec::with_capacity(a.ids.len() + b.ids.len()),
                coords: Vec::with_capacity(a.ids.len() + b.ids.len()),
            };
            // b (reversed for FirstFirst) without its vertex shared with a0.
            out.extend_from(b, matches!(how, Join::FirstFirst), 0);
            out.ids.pop();
            out.coords.pop();
            out.extend_from(&a, false, 0);
            out
        }
        Join::LastLast => {
            a.extend_from(b, true, 1);
            a
        }
        Join::LastFirst => {
            a.extend_from(b, false, 1);
            a
        }
    }
}

/// Glues ways into rings: closed ways become rings as they are; open ways
/// are joined at shared end nodes (by id; by coordinates for synthetic ids)
/// until they close. A chain that matches nothing more is emitted open.
/// Ways with fewer than two nodes are ignored.
pub fn glue_ways<'a>(ways: impl IntoIterator<Item = &'a Way>) -> Vec<Ring> {
    let mut rings = Vec::new();
    let mut pending: VecDeque<Chain> = VecDeque::new();
    for w in ways {
        let n = w.node_ids.len().min(w.coords.len());
        if n < 2 {
            continue;
        }
        let chain = Chain {
            ids: w.node_ids[..n].to_vec(),
            coords: w.coords[..n].to_vec(),
        };
        if w.is_closed() {
            rings.push(chain.into_ring(true));
        } else {
            pending.push_back(chain);
        }
    }
    while let Some(mut a) = pending.pop_front() {
        loop {
            if a.is_closed() {
                rings.push(a.into_ring(true));
                break;
            }
            let found = pending
                .iter()
                .enumerate()
                .find_map(|(i, b)| join_kind(&a, b).map(|how| (i, how)));
            match found {
                Some((i, how)) => {
                    if let Some(b) = pending.remove(i) {
                        a = join(a, &b, how);
                    }
                }
                None => {
                    rings.push(a.into_ring(false));
                    break;
                }
            }
        }
    }
    rings
}
