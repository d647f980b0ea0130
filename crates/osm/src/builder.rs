//! The assembly step shared by all readers.
//!
//! Readers only decode syntax; they hand raw elements to [`Builder`], which
//! applies one policy for every format: duplicate ids keep the last element,
//! way node references are resolved to coordinates (nodes may come after the
//! ways that use them), ways with missing nodes are skipped and counted,
//! geometry-only ways get synthetic node ids, and relation members that carry
//! their own geometry become ways when the way element is absent. Keeping this
//! in one place is what makes the XML, JSON and PBF readers agree.

use crate::model::{
    id_map, Bounds, IdMap, LatLon, LoadStats, Member, MemberType, Node, OsmData, ReadOptions,
    Relation, Way, SYNTHETIC_NODE_ID_BASE,
};
use crate::tags::Tags;

/// A way as read, before its node references are resolved.
#[derive(Debug, Default)]
pub(crate) struct RawWay {
    pub id: i64,
    /// Node ids; may be empty when only `geom` was given.
    pub refs: Vec<i64>,
    /// Inline geometry: empty, or parallel to `refs` (entries may be `None`
    /// where the source had a null point), or — with `refs` empty — the only
    /// geometry there is.
    pub geom: Vec<Option<LatLon>>,
    pub tags: Tags,
}

/// A relation as read.
#[derive(Debug, Default)]
pub(crate) struct RawRelation {
    pub id: i64,
    pub members: Vec<Member>,
    /// Overpass `out geom` member geometry: (index into `members`, points).
    pub member_geom: Vec<(usize, Vec<Option<LatLon>>)>,
    pub tags: Tags,
}

/// Collects raw elements and turns them into [`OsmData`].
#[derive(Debug, Default)]
pub(crate) struct Builder {
    nodes: Vec<Node>,
    node_pos: IdMap<usize>,
    ways: Vec<RawWay>,
    way_pos: IdMap<usize>,
    relations: Vec<RawRelation>,
    relation_pos: IdMap<usize>,
    pub bounds: Option<Bounds>,
    pub stats: LoadStats,
    next_synthetic: i64,
}

/// Pushes `item`, or replaces the earlier element with the same id (the last
/// one wins, the first one's position is kept). Returns whether it was a
/// duplicate.
fn push_dedup<T>(items: &mut Vec<T>, pos: &mut IdMap<usize>, id: i64, item: T) -> bool {
    match pos.get(&id) {
        Some(&i) => {
            items[i] = item;
            true
        }
        None => {
            pos.insert(id, items.len());
            items.push(item);
            false
        }
    }
}

impl Builder {
    pub fn new() -> Self {
        Builder {
            next_synthetic: SYNTHETIC_NODE_ID_BASE,
            ..Default::default()
        }
    }

    pub fn reserve_nodes(&mut self, n: usize) {
        self.nodes.reserve(n);
        self.node_pos.reserve(n);
    }

    pub fn add_node(&mut self, node: Node) {
        let id = node.id;
        if push_dedup(&mut self.nodes, &mut self.node_pos, id, node) {
            self.stats.duplicate_ids += 1;
        }
    }

    pub fn add_way(&mut self, way: RawWay) {
        let id = way.id;
        if push_dedup(&mut self.ways, &mut self.way_pos, id, way) {
            self.stats.duplicate_ids += 1;
        }
    }

    pub fn add_relation(&mut self, rel: RawRelation) {
        let id = rel.id;
        if push_dedup(&mut self.relations, &mut self.relation_pos, id, rel) {
            self.stats.duplicate_ids += 1;
        }
    }

    fn synthetic_id(&mut self) -> i64 {
        let id = self.next_synthetic;
        self.next_synthetic = self.next_synthetic.saturating_sub(1);
        id
    }

    /// A way from geometry alone: null points are dropped; `None` if fewer
    /// than 2 points remain.
    fn way_from_geometry(&mut self, id: i64, geom: &[Option<LatLon>], tags: Tags) -> Option<Way> {
        let coords: Vec<LatLon> = geom.iter().flatten().copied().collect();
        if coords.len() < 2 {
            return None;
        }
        let node_ids = (0..coords.len()).map(|_| self.synthetic_id()).collect();
        Some(Way {
            id,
            node_ids,
            coords,
            tags,
        })
    }

    /// Resolves references and builds the indexed [`OsmData`].
    pub fn finish(mut self, options: &ReadOptions) -> OsmData {
        let raw_ways = std::mem::take(&mut self.ways);
        let mut ways = Vec::with_capacity(raw_ways.len());
        for raw in raw_ways {
            if raw.refs.is_empty() && !raw.geom.is_empty() {
                if let Some(w) = self.way_from_geometry(raw.id, &raw.geom, raw.tags) {
                    ways.push(w);
                }
                continue;
            }
            let resolve = |i: usize, r: i64| {
                raw.geom
                    .get(i)
                    .copied()
                    .flatten()
                    .or_else(|| self.node_pos.get(&r).map(|&k| self.nodes[k].pos))
            };
            // Fast path: every node resolves.
            let mut coords = Vec::with_capacity(raw.refs.len());
            for (i, &r) in raw.refs.iter().enumerate() {
                match resolve(i, r) {
                    Some(p) => coords.push(p),
                    None => break,
                }
            }
            if coords.len() == raw.refs.len() {
                ways.push(Way {
                    id: raw.id,
                    node_ids: raw.refs,
                    coords,
                    tags: raw.tags,
                });
                continue;
            }
            let resolved: Vec<Option<LatLon>> = raw
                .refs
                .iter()
                .enumerate()
                .map(|(i, &r)| resolve(i, r))
                .collect();
            let missing = resolved.iter().filter(|p| p.is_none()).count();
            self.stats.ways_missing_nodes += 1;
            self.stats.missing_node_refs += missing;
            if options.keep_partial_ways && raw.refs.len() - missing >= 2 {
                let (node_ids, coords): (Vec<i64>, Vec<LatLon>) = raw
                    .refs
                    .iter()
                    .zip(resolved)
                    .filter_map(|(&id, c)| c.map(|c| (id, c)))
                    .unzip();
                self.stats.partial_ways += 1;
                ways.push(Way {
                    id: raw.id,
                    node_ids,
                    coords,
                    tags: raw.tags,
                });
            }
        }

        // Relation members with their own geometry stand in for absent ways.
        let mut have_way: IdMap<()> = id_map(ways.len());
        for w in &ways {
            have_way.insert(w.id, ());
        }
        let raw_relations = std::mem::take(&mut self.relations);
        let mut relations = Vec::with_capacity(raw_relations.len());
        for raw in raw_relations {
            for (i, geom) in &raw.member_geom {
                let Some(m) = raw.members.get(*i) else {
                    continue;
                };
                if m.kind == MemberType::Way
                    && !geom.is_empty()
                    && !have_way.contains_key(&m.ref_id)
                {
                    if let Some(w) = self.way_from_geometry(m.ref_id, geom, Tags::new()) {
                        have_way.insert(w.id, ());
                        ways.push(w);
                        self.stats.synthesized_ways += 1;
                    }
                }
            }
            relations.push(Relation {
                id: raw.id,
                members: raw.members,
                tags: raw.tags,
            });
        }

        // Node and relation positions are final (nothing was dropped), so
        // their maps are reused; the way index is rebuilt.
        OsmData::with_indices(
            self.nodes,
            ways,
            relations,
            self.bounds,
            self.stats,
            self.node_pos,
            self.relation_pos,
        )
    }
}
