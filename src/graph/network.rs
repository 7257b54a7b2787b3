//! The drivable road network as a graph of *chains* between *vertices*.
//!
//! OSM ways are split and joined at arbitrary points, so yah does not sample
//! per way. It takes every node-to-node segment of a drivable road, merges
//! duplicates, and counts each node's distinct neighbours (its degree). A
//! vertex is a node whose degree is not 2: a junction (degree ≥ 3) or an end
//! (degree 1: a dead end or a way cut at the extract's border). A chain is a
//! maximal run of segments between two vertices; it runs through degree-2
//! nodes even where one way ends and the next begins, so spacing stays
//! uniform along a street. Rings with no vertex (an isolated roundabout) get
//! their smallest node id as a vertex that is not a junction.
//!
//! Discovery is deterministic: vertices in ascending node id, their
//! neighbours in ascending node id, so chain `i` is the same on every run.

use std::collections::HashMap;

use crate::osm::{Extract, Oneway, Road};
use crate::projection::{Xy, distance};

use super::GraphConfig;

/// A node where chains meet or end.
#[derive(Debug, Clone)]
pub(crate) struct Vertex {
    /// The OSM node id.
    pub node: i64,
    /// A junction: three or more distinct drivable neighbours.
    pub junction: bool,
    /// The chain ends at this vertex: `(chain, at_start)`.
    pub ends: Vec<(usize, bool)>,
}

/// One segment of a chain, with the road it comes from.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ChainSegment {
    /// Index into `Extract::roads`.
    pub road: u32,
    /// The chain runs along the way's node order here.
    pub along_way: bool,
    /// Travel in the chain's direction is allowed.
    pub plus: bool,
    /// Travel against the chain's direction is allowed.
    pub minus: bool,
}

/// A run of segments between two vertices.
#[derive(Debug, Clone)]
pub(crate) struct Chain {
    /// Vertex index of the first point.
    pub start: usize,
    /// Vertex index of the last point.
    pub end: usize,
    /// The polyline, at least two points.
    pub points: Vec<Xy>,
    /// Cumulative length at each point (`cum[0] == 0`).
    pub cum: Vec<f64>,
    /// `points.len() - 1` segments.
    pub segments: Vec<ChainSegment>,
}

impl Chain {
    /// Total length, metres.
    pub fn length(&self) -> f64 {
        *self.cum.last().expect("a chain has points")
    }

    /// The segment that holds the point at distance `d` along the chain.
    pub fn segment_at(&self, d: f64) -> usize {
        let i = self.cum.partition_point(|&c| c <= d);
        i.saturating_sub(1).min(self.segments.len() - 1)
    }

    /// The point at distance `d` along the chain.
    pub fn point_at(&self, d: f64) -> Xy {
        let s = self.segment_at(d);
        let (a, b) = (self.points[s], self.points[s + 1]);
        let len = self.cum[s + 1] - self.cum[s];
        let t = if len > 0.0 {
            ((d - self.cum[s]) / len).clamp(0.0, 1.0)
        } else {
            0.0
        };
        [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
    }

    /// Whether travel over segments `from..=to` in the given direction is
    /// allowed (oneway restrictions).
    pub fn allows(&self, from: usize, to: usize, plus: bool) -> bool {
        let (lo, hi) = if from <= to { (from, to) } else { (to, from) };
        self.segments[lo..=hi]
            .iter()
            .all(|s| if plus { s.plus } else { s.minus })
    }
}

/// The drivable network of an extract.
#[derive(Debug, Clone)]
pub(crate) struct Network {
    /// Vertices, in ascending node id (ring vertices appended last).
    pub vertices: Vec<Vertex>,
    /// Chains, in discovery order.
    pub chains: Vec<Chain>,
}

/// A deduplicated node-to-node segment, in its way's node order.
#[derive(Debug, Clone, Copy)]
struct Seg {
    u: i64,
    v: i64,
    road: u32,
}

impl Network {
    /// Builds the network from the roads of `config.road_classes`.
    pub fn build(extract: &Extract, config: &GraphConfig) -> Network {
        let mut pos: HashMap<i64, Xy> = HashMap::new();
        let mut seen: HashMap<(i64, i64), usize> = HashMap::new();
        let mut segs: Vec<Seg> = Vec::new();
        for (ri, road) in extract.roads.iter().enumerate() {
            if !config.road_classes.contains(&road.class) {
                continue;
            }
            for (k, (&id, p)) in road.node_ids.iter().zip(road.line.0.iter()).enumerate() {
                pos.entry(id).or_insert([p.x, p.y]);
                if k == 0 {
                    continue;
                }
                let u = road.node_ids[k - 1];
                if u == id {
                    continue;
                }
                // The first road to claim a node pair keeps it (overlapping
                // ways would otherwise double the locations).
                let key = (u.min(id), u.max(id));
                if let std::collections::hash_map::Entry::Vacant(e) = seen.entry(key) {
                    e.insert(segs.len());
                    segs.push(Seg {
                        u,
                        v: id,
                        road: ri as u32,
                    });
                }
            }
        }
        let mut adj: HashMap<i64, Vec<(i64, usize)>> = HashMap::new();
        for (si, s) in segs.iter().enumerate() {
            adj.entry(s.u).or_default().push((s.v, si));
            adj.entry(s.v).or_default().push((s.u, si));
        }
        for list in adj.values_mut() {
            list.sort_unstable();
        }
        let mut nodes: Vec<i64> = adj
            .iter()
            .filter(|(_, l)| l.len() != 2)
            .map(|(&n, _)| n)
            .collect();
        nodes.sort_unstable();
        let mut net = Network {
            vertices: Vec::new(),
            chains: Vec::new(),
        };
        let mut vertex_of: HashMap<i64, usize> = HashMap::new();
        for &n in &nodes {
            net.add_vertex(n, adj[&n].len() >= 3, &mut vertex_of);
        }
        let mut used = vec![false; segs.len()];
        let walk = |net: &mut Network, vertex_of: &mut HashMap<i64, usize>, used: &mut [bool]| {
            for vi in 0..net.vertices.len() {
                let node = net.vertices[vi].node;
                for &(next, si) in &adj[&node] {
                    if !used[si] {
                        let chain = trace(node, next, si, &adj, &segs, &pos, vertex_of, used);
                        net.push_chain(chain, extract, config, vertex_of);
                    }
                }
            }
        };
        walk(&mut net, &mut vertex_of, &mut used);
        // What is left are rings of degree-2 nodes: give each a vertex.
        let mut rest: Vec<i64> = segs
            .iter()
            .zip(&used)
            .filter(|(_, u)| !**u)
            .map(|(s, _)| s.u.min(s.v))
            .collect();
        rest.sort_unstable();
        for n in rest {
            if adj[&n].iter().any(|&(_, si)| !used[si]) {
                net.add_vertex(n, false, &mut vertex_of);
                walk(&mut net, &mut vertex_of, &mut used);
            }
        }
        net
    }

    fn add_vertex(&mut self, node: i64, junction: bool, of: &mut HashMap<i64, usize>) {
        of.insert(node, self.vertices.len());
        self.vertices.push(Vertex {
            node,
            junction,
            ends: Vec::new(),
        });
    }

    fn push_chain(
        &mut self,
        t: Traced,
        extract: &Extract,
        config: &GraphConfig,
        of: &HashMap<i64, usize>,
    ) {
        let (start, end) = (of[&t.nodes[0]], of[t.nodes.last().expect("traced")]);
        let mut cum = Vec::with_capacity(t.points.len());
        let mut acc = 0.0;
        cum.push(0.0);
        for w in t.points.windows(2) {
            acc += distance(w[0], w[1]);
            cum.push(acc);
        }
        let segments = t
            .segs
            .iter()
            .map(|&(road, along_way)| {
                let r: &Road = &extract.roads[road as usize];
                let (fwd, bwd) = match (config.respect_oneway, r.oneway) {
                    (false, _) | (true, Oneway::No) => (true, true),
                    (true, Oneway::Forward) => (true, false),
                    (true, Oneway::Backward) => (false, true),
                };
                let (plus, minus) = if along_way { (fwd, bwd) } else { (bwd, fwd) };
                ChainSegment {
                    road,
                    along_way,
                    plus,
                    minus,
                }
            })
            .collect();
        let ci = self.chains.len();
        self.vertices[start].ends.push((ci, true));
        self.vertices[end].ends.push((ci, false));
        self.chains.push(Chain {
            start,
            end,
            points: t.points,
            cum,
            segments,
        });
    }
}

/// A chain as traced: node ids, points and `(road, along_way)` per segment.
struct Traced {
    nodes: Vec<i64>,
    points: Vec<Xy>,
    segs: Vec<(u32, bool)>,
}

/// Walks from vertex `from` through `next` until the next vertex.
#[allow(clippy::too_many_arguments)]
fn trace(
    from: i64,
    mut next: i64,
    mut si: usize,
    adj: &HashMap<i64, Vec<(i64, usize)>>,
    segs: &[Seg],
    pos: &HashMap<i64, Xy>,
    vertex_of: &HashMap<i64, usize>,
    used: &mut [bool],
) -> Traced {
    let mut t = Traced {
        nodes: vec![from],
        points: vec![pos[&from]],
        segs: Vec::new(),
    };
    let mut cur = from;
    loop {
        used[si] = true;
        t.segs.push((segs[si].road, segs[si].u == cur));
        t.nodes.push(next);
        t.points.push(pos[&next]);
        if vertex_of.contains_key(&next) {
            return t;
        }
        // A degree-2 node: continue on its other segment.
        let &(n2, s2) = adj[&next]
            .iter()
            .find(|&&(_, s)| s != si)
            .expect("degree-2 node has two segments");
        cur = next;
        next = n2;
        si = s2;
    }
}
