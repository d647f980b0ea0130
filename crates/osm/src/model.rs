//! The in-memory OSM data model shared by every reader.
//!
//! All three input formats (XML, JSON, PBF) decode into the same types so the
//! renderer never cares where the data came from. Ways carry their resolved
//! coordinates next to their node ids: the renderer reads geometry directly
//! and never has to join ways to nodes again. [`OsmData`] keeps an id → index
//! map for each element kind, built once, so lookups stay O(1).

use std::collections::HashMap;
use std::fmt;
use std::hash::{BuildHasherDefault, Hasher};

use crate::tags::Tags;

pub use mapit_core::LatLon;

/// Node ids at or below this value are synthetic: the readers invent them for
/// way geometry that came without node ids (Overpass `out geom` relation
/// members). They never collide with real OSM ids, nor with the small negative
/// ids editors such as JOSM give to new objects.
pub const SYNTHETIC_NODE_ID_BASE: i64 = -(1 << 62);

/// Whether `id` is a synthetic node id (see [`SYNTHETIC_NODE_ID_BASE`]).
pub const fn is_synthetic_node_id(id: i64) -> bool {
    id <= SYNTHETIC_NODE_ID_BASE
}

/// Whether two way vertices are the same point for closing and gluing: by
/// node id when both ids are real, by exact coordinates when either is
/// synthetic.
pub fn same_vertex(id_a: i64, pos_a: LatLon, id_b: i64, pos_b: LatLon) -> bool {
    if is_synthetic_node_id(id_a) || is_synthetic_node_id(id_b) {
        pos_a == pos_b
    } else {
        id_a == id_b
    }
}

/// An OSM node.
#[derive(Clone, Debug, PartialEq)]
pub struct Node {
    /// OSM id.
    pub id: i64,
    /// Position.
    pub pos: LatLon,
    /// Tags (usually empty).
    pub tags: Tags,
}

/// An OSM way with its geometry resolved.
#[derive(Clone, Debug, PartialEq)]
pub struct Way {
    /// OSM id.
    pub id: i64,
    /// Node ids in order. Synthetic ids (see [`is_synthetic_node_id`]) stand
    /// in where the source had geometry but no ids.
    pub node_ids: Vec<i64>,
    /// `coords[i]` is the position of `node_ids[i]`; always the same length.
    pub coords: Vec<LatLon>,
    /// Tags.
    pub tags: Tags,
}

impl Way {
    /// Whether the way is a ring: at least 3 vertices and the last one is the
    /// first one (by node id, or by coordinates when the ids are synthetic).
    pub fn is_closed(&self) -> bool {
        if self.node_ids.len() < 3 {
            return false;
        }
        match (
            self.node_ids.first(),
            self.node_ids.last(),
            self.coords.first(),
            self.coords.last(),
        ) {
            (Some(&a), Some(&b), Some(&pa), Some(&pb)) => same_vertex(a, pa, b, pb),
            _ => false,
        }
    }

    /// Whether the node ids are synthetic (the source gave only geometry).
    pub fn has_synthetic_ids(&self) -> bool {
        self.node_ids
            .first()
            .is_some_and(|&id| is_synthetic_node_id(id))
    }
}

/// The kind of element a relation member (or an error) refers to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum MemberType {
    /// A node.
    Node,
    /// A way.
    Way,
    /// A relation.
    Relation,
}

impl MemberType {
    /// The OSM name: `node`, `way` or `relation`.
    pub const fn as_str(self) -> &'static str {
        match self {
            MemberType::Node => "node",
            MemberType::Way => "way",
            MemberType::Relation => "relation",
        }
    }

    /// Parses the OSM name (`node`, `way`, `relation`).
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "node" => Some(MemberType::Node),
            "way" => Some(MemberType::Way),
            "relation" => Some(MemberType::Relation),
            _ => None,
        }
    }
}

impl fmt::Display for MemberType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A relation member.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Member {
    /// What the member is.
    pub kind: MemberType,
    /// Its OSM id.
    pub ref_id: i64,
    /// Its role (may be empty).
    pub role: String,
}

/// An OSM relation. Members are references only; they may be absent from
/// the data (relations in bbox downloads are not completed).
#[derive(Clone, Debug, PartialEq)]
pub struct Relation {
    /// OSM id.
    pub id: i64,
    /// Members in order.
    pub members: Vec<Member>,
    /// Tags.
    pub tags: Tags,
}

/// A lat/lon bounding box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    /// South-west corner.
    pub min: LatLon,
    /// North-east corner.
    pub max: LatLon,
}

impl Bounds {
    /// Whether `p` lies inside (edges included).
    pub fn contains(&self, p: LatLon) -> bool {
        (self.min.lat..=self.max.lat).contains(&p.lat)
            && (self.min.lon..=self.max.lon).contains(&p.lon)
    }

    /// The smallest box holding all `points`, or `None` if there are none.
    pub fn from_points(points: impl IntoIterator<Item = LatLon>) -> Option<Bounds> {
        let mut it = points.into_iter();
        let first = it.next()?;
        let mut b = Bounds {
            min: first,
            max: first,
        };
        for p in it {
            b.extend(p);
        }
        Some(b)
    }

    /// Grows the box to hold `p`.
    pub fn extend(&mut self, p: LatLon) {
        self.min.lat = self.min.lat.min(p.lat);
        self.min.lon = self.min.lon.min(p.lon);
        self.max.lat = self.max.lat.max(p.lat);
        self.max.lon = self.max.lon.max(p.lon);
    }
}

/// What a reader skipped or repaired while loading. None of it is an error.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct LoadStats {
    /// Ways that referenced at least one node absent from the data. They are
    /// dropped unless [`ReadOptions::keep_partial_ways`](crate::ReadOptions)
    /// is set.
    pub ways_missing_nodes: usize,
    /// Total node references that could not be resolved.
    pub missing_node_refs: usize,
    /// Elements whose id had already been seen (same kind); the last one wins.
    pub duplicate_ids: usize,
    /// Ways kept with only their resolvable nodes
    /// ([`ReadOptions::keep_partial_ways`](crate::ReadOptions)).
    pub partial_ways: usize,
    /// Ways built from relation-member geometry (Overpass `out geom`) because
    /// the way element itself was absent.
    pub synthesized_ways: usize,
    /// Top-level elements that are not node/way/relation/bounds/meta data,
    /// e.g. Overpass `area` or `count` elements, PBF changesets, unknown
    /// PBF blob types.
    pub skipped_elements: usize,
    /// Informational Overpass remarks (ones that are not runtime errors).
    pub remarks: Vec<String>,
}

/// Options for the `*_with` readers.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ReadOptions {
    /// Keep ways that reference missing nodes, with only the nodes that are
    /// present (if at least 2 are), instead of dropping them. Either way
    /// they are counted in [`LoadStats`]. Off by default.
    pub keep_partial_ways: bool,
}

/// A hasher for `i64` ids: one multiply, good enough for OSM ids (which are
/// dense-ish integers, not adversarial input that would need SipHash).
#[derive(Default, Clone, Copy)]
pub(crate) struct IdHasher(u64);

impl Hasher for IdHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0.rotate_left(8) ^ u64::from(b)).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        }
    }
    fn write_i64(&mut self, n: i64) {
        // Fibonacci hashing; the high bits are well mixed, fold them down.
        let h = (n as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        self.0 = h ^ (h >> 29);
    }
}

pub(crate) type IdMap<V> = HashMap<i64, V, BuildHasherDefault<IdHasher>>;

pub(crate) fn id_map<V>(capacity: usize) -> IdMap<V> {
    HashMap::with_capacity_and_hasher(capacity, BuildHasherDefault::default())
}

#[derive(Clone, Default, PartialEq)]
struct Index {
    nodes: IdMap<usize>,
    ways: IdMap<usize>,
    relations: IdMap<usize>,
}

impl fmt::Debug for Index {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Index")
            .field("nodes", &self.nodes.len())
            .field("ways", &self.ways.len())
            .field("relations", &self.relations.len())
            .finish()
    }
}

fn index_of<T>(items: &[T], id: impl Fn(&T) -> i64) -> IdMap<usize> {
    let mut m = id_map(items.len());
    for (i, x) in items.iter().enumerate() {
        m.insert(id(x), i);
    }
    m
}

fn lookup<'a, T>(
    map: &IdMap<usize>,
    items: &'a [T],
    want: i64,
    id: fn(&T) -> i64,
) -> Option<&'a T> {
    if map.len() == items.len() {
        let hit = map.get(&want).and_then(|&i| items.get(i));
        match hit {
            Some(x) if id(x) == want => return Some(x),
            None => return None,
            Some(_) => {} // stale index: fall through to the scan
        }
    }
    items.iter().rev().find(|x| id(x) == want)
}

/// Everything one reader call produced.
///
/// The element vectors are public for iteration. Lookups by id go through an
/// index built by [`OsmData::new`]; after changing the vectors call
/// [`OsmData::rebuild_index`] (lookups stay correct without it, but fall back
/// to a linear scan).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct OsmData {
    /// Nodes, ids unique.
    pub nodes: Vec<Node>,
    /// Ways with resolved coordinates, ids unique.
    pub ways: Vec<Way>,
    /// Relations, ids unique.
    pub relations: Vec<Relation>,
    /// The bounds the source declared (`<bounds>`, JSON `bounds`, PBF header
    /// bbox), if any.
    pub bounds: Option<Bounds>,
    /// What was skipped or repaired.
    pub stats: LoadStats,
    index: Index,
}

impl OsmData {
    /// Assembles data and builds the id index. Ids should be unique per kind;
    /// if not, lookups find the last element with the id.
    pub fn new(
        nodes: Vec<Node>,
        ways: Vec<Way>,
        relations: Vec<Relation>,
        bounds: Option<Bounds>,
        stats: LoadStats,
    ) -> Self {
        let mut d = OsmData {
            nodes,
            ways,
            relations,
            bounds,
            stats,
            index: Index::default(),
        };
        d.rebuild_index();
        d
    }

    /// Like [`OsmData::new`], reusing id maps the caller already built for
    /// nodes and relations (they must match the vectors exactly).
    pub(crate) fn with_indices(
        nodes: Vec<Node>,
        ways: Vec<Way>,
        relations: Vec<Relation>,
        bounds: Option<Bounds>,
        stats: LoadStats,
        node_index: IdMap<usize>,
        relation_index: IdMap<usize>,
    ) -> Self {
        debug_assert_eq!(node_index.len(), nodes.len());
        debug_assert_eq!(relation_index.len(), relations.len());
        let ways_index = index_of(&ways, |w| w.id);
        OsmData {
            nodes,
            ways,
            relations,
            bounds,
            stats,
            index: Index {
                nodes: node_index,
                ways: ways_index,
                relations: relation_index,
            },
        }
    }

    /// Rebuilds the id → index maps after the vectors were changed.
    pub fn rebuild_index(&mut self) {
        self.index = Index {
            nodes: index_of(&self.nodes, |n| n.id),
            ways: index_of(&self.ways, |w| w.id),
            relations: index_of(&self.relations, |r| r.id),
        };
    }

    /// The way with this id.
    pub fn way(&self, id: i64) -> Option<&Way> {
        lookup(&self.index.ways, &self.ways, id, |w| w.id)
    }

    /// The node with this id.
    pub fn node(&self, id: i64) -> Option<&Node> {
        lookup(&self.index.nodes, &self.nodes, id, |n| n.id)
    }

    /// The relation with this id.
    pub fn relation(&self, id: i64) -> Option<&Relation> {
        lookup(&self.index.relations, &self.relations, id, |r| r.id)
    }

    /// The declared bounds if present, else the extent of all node positions
    /// and way coordinates; `None` for empty data.
    pub fn bbox(&self) -> Option<Bounds> {
        if self.bounds.is_some() {
            return self.bounds;
        }
        Bounds::from_points(
            self.nodes
                .iter()
                .map(|n| n.pos)
                .chain(self.ways.iter().flat_map(|w| w.coords.iter().copied())),
        )
    }

    /// Whether there are no nodes, ways or relations.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty() && self.ways.is_empty() && self.relations.is_empty()
    }

    /// One dataset from answers for adjoining boxes (a query that was too
    /// large for the server, asked again in pieces): each element once (the
    /// first seen), every kind in id order as Overpass writes an answer, the
    /// bounds' union, the load statistics summed.
    pub fn merge(parts: Vec<OsmData>) -> OsmData {
        let mut nodes: Vec<Node> = Vec::new();
        let mut ways: Vec<Way> = Vec::new();
        let mut relations: Vec<Relation> = Vec::new();
        let mut bounds: Option<Bounds> = None;
        let mut stats = LoadStats::default();
        for p in parts {
            nodes.extend(p.nodes);
            ways.extend(p.ways);
            relations.extend(p.relations);
            if let Some(b) = p.bounds {
                let u = bounds.get_or_insert(b);
                u.extend(b.min);
                u.extend(b.max);
            }
            let s = p.stats;
            stats.ways_missing_nodes += s.ways_missing_nodes;
            stats.missing_node_refs += s.missing_node_refs;
            stats.partial_ways += s.partial_ways;
            stats.synthesized_ways += s.synthesized_ways;
            stats.skipped_elements += s.skipped_elements;
            for r in s.remarks {
                if !stats.remarks.contains(&r) {
                    stats.remarks.push(r);
                }
            }
        }
        // Stable sorts: of equal ids the first part's element stays first.
        nodes.sort_by_key(|n| n.id);
        nodes.dedup_by_key(|n| n.id);
        ways.sort_by_key(|w| w.id);
        ways.dedup_by_key(|w| w.id);
        relations.sort_by_key(|r| r.id);
        relations.dedup_by_key(|r| r.id);
        OsmData::new(nodes, ways, relations, bounds, stats)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn merged_pieces_hold_each_element_once_in_id_order() {
        let node = |id, lat, lon| Node {
            id,
            pos: LatLon::new(lat, lon),
            tags: Tags::new(),
        };
        let mut w2 = way(&[1, 2], &[(0.0, 0.0), (0.0, 1.0)]);
        w2.id = 2;
        let w1 = way(&[2, 3], &[(0.0, 1.0), (0.0, 2.0)]);
        let bound = |a: f64, b: f64| Bounds {
            min: LatLon::new(0.0, a),
            max: LatLon::new(1.0, b),
        };
        let left = OsmData::new(
            vec![node(2, 0.0, 1.0), node(1, 0.0, 0.0)],
            vec![w2.clone()],
            vec![],
            Some(bound(0.0, 1.0)),
            LoadStats::default(),
        );
        let right = OsmData::new(
            vec![node(3, 0.0, 2.0), node(2, 0.0, 1.0)],
            vec![w1, w2],
            vec![],
            Some(bound(1.0, 2.0)),
            LoadStats::default(),
        );
        let m = OsmData::merge(vec![left, right]);
        assert_eq!(m.nodes.iter().map(|n| n.id).collect::<Vec<_>>(), [1, 2, 3]);
        assert_eq!(m.ways.iter().map(|w| w.id).collect::<Vec<_>>(), [1, 2]);
        assert_eq!(m.bounds, Some(bound(0.0, 2.0)));
        assert_eq!(m.way(2).map(|w| w.node_ids.clone()), Some(vec![1, 2]));
    }

    fn way(ids: &[i64], coords: &[(f64, f64)]) -> Way {
        Way {
            id: 1,
            node_ids: ids.to_vec(),
            coords: coords.iter().map(|&(a, b)| LatLon::new(a, b)).collect(),
            tags: Tags::new(),
        }
    }

    #[test]
    fn closed_by_id_or_coords() {
        let c = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 0.0)];
        assert!(way(&[1, 2, 3, 1], &c).is_closed());
        assert!(!way(&[1, 2, 3, 4], &c).is_closed());
        let s = SYNTHETIC_NODE_ID_BASE;
        assert!(way(&[s, s - 1, s - 2, s - 3], &c).is_closed());
        assert!(!way(&[1, 1], &c[..2]).is_closed());
    }

    #[test]
    fn lookups_survive_stale_index() {
        let mut d = OsmData::new(
            vec![Node {
                id: 5,
                pos: LatLon::new(1.0, 2.0),
                tags: Tags::new(),
            }],
            vec![],
            vec![],
            None,
            LoadStats::default(),
        );
        assert!(d.node(5).is_some());
        assert!(d.node(6).is_none());
        d.nodes.insert(
            0,
            Node {
                id: 6,
                pos: LatLon::new(0.0, 0.0),
                tags: Tags::new(),
            },
        );
        assert_eq!(d.node(5).unwrap().id, 5);
        assert_eq!(d.node(6).unwrap().id, 6);
        d.rebuild_index();
        assert_eq!(d.node(6).unwrap().id, 6);
        assert_eq!(d.bbox().unwrap().max, LatLon::new(1.0, 2.0));
    }
}
