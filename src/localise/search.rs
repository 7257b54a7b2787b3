//! The route search: the authors' semantics (see `shared/golden/README.md`,
//! "The localisation the results follow") on a tree of parent links.
//!
//! Candidates are nodes in an arena (`loc`, `parent`, `score`, `ord`);
//! extending one never copies its path. The list of live candidates is kept
//! in no particular order: the authors' order (a stable sort of candidates
//! generated in (parent rank, successor order)) is recovered exactly by
//! [`Tree::cmp`], which compares scores and, on a tie, the parents' order,
//! recursively. So sorting is replaced by selections, which is where the
//! speed comes from (only the top-k and, when culling bites, the cut are
//! ever ordered).

use std::cmp::Ordering;

use super::bounded::Layout;
use super::golden::{AreaGraph, turn_angle};
use super::straight::{ForestWs, PrefixBufs, StraightForest};

/// How the turn bits enter the search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TurnMode {
    /// No turn information.
    Off,
    /// The authors' hard constraint: a candidate whose turn bit differs from
    /// the query's is dropped.
    Hard,
    /// A soft constraint: a differing turn bit adds this cost.
    Soft(f64),
}

/// Search settings (the authors': keep 100 or 50, cull above 100, top 5,
/// success over the last 5 locations).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SearchConfig {
    /// Percentage of candidates kept at each culling step (`P`).
    pub keep_pct: f64,
    /// Culling applies while more than this many candidates remain.
    pub cull_above: usize,
    /// How many leading candidates are checked for success (top-k).
    pub top: usize,
    /// A candidate is correct when its last `min(window, m)` locations
    /// equal the truth's.
    pub window: usize,
    /// Turn constraint; the threshold is [`SearchConfig::turn_threshold_deg`].
    pub turns: TurnMode,
    /// Turn threshold in degrees (used when `turns` is not `Off`).
    pub turn_threshold_deg: f64,
}

impl Default for SearchConfig {
    fn default() -> Self {
        SearchConfig {
            keep_pct: 100.0,
            cull_above: 100,
            top: 5,
            window: 5,
            turns: TurnMode::Off,
            turn_threshold_deg: 30.0,
        }
    }
}

impl SearchConfig {
    /// How many of `n` sorted candidates culling keeps: the MATLAB formula
    /// `floor(n/100*P)` in IEEE double, applied only above `cull_above`.
    pub fn kept(&self, n: usize) -> usize {
        if n > self.cull_above {
            ((n as f64 / 100.0 * self.keep_pct).floor() as usize).min(n)
        } else {
            n
        }
    }
}

/// The query of one route: its locations and, with turns, its turn bits
/// (`turns[s-1]` for the step `s-1 → s`).
#[derive(Debug, Clone, Copy)]
pub struct Query<'a> {
    /// Ground-truth locations (the query images are theirs).
    pub route: &'a [u32],
    /// Turn bits of the route; may be empty when turns are off.
    pub turns: &'a [bool],
}

/// Supplies step costs: the cost of a map location against one query step.
pub trait CostModel: Sync {
    /// The cost of matching step `step` of the query (its location `q`)
    /// against map location `v`. Must be finite, and non-negative for the
    /// bounded engine ([`super::bounded`]); the search memoises it per step.
    fn cost(&self, step: usize, q: u32, v: u32) -> f64;

    /// [`CostModel::cost`] of every map location, exactly the same values;
    /// a model may compute them faster together (the tree engine scores
    /// every location at the first step, and where most are reached).
    fn cost_row(&self, step: usize, q: u32, out: &mut Vec<f64>, n: usize) {
        out.clear();
        out.extend((0..n as u32).map(|v| self.cost(step, q, v)));
    }

    /// [`CostModel::cost`] of each of the map locations `locs`, into `out`
    /// (as long), exactly the same values: a model may compute several
    /// together faster than one by one (a single descriptor cost is a chain
    /// of dependent additions).
    fn costs(&self, step: usize, q: u32, locs: &[u32], out: &mut [f64]) {
        for (o, &v) in out.iter_mut().zip(locs) {
            *o = self.cost(step, q, v);
        }
    }

    /// Whether every step cost is 0 (the turn-only baseline): the tree
    /// engine then keeps [`Tree::flat_root`] to order its ties quickly.
    fn all_zero(&self) -> bool {
        false
    }

    /// Whether [`CostModel::cost`] ignores `step` (a query location's costs
    /// are then the same at every step, so routes may share their rows).
    fn step_free(&self) -> bool {
        false
    }

    /// A query location whose costs equal `q`'s at every step and map
    /// location (bit for bit), or `q` itself: the locations of one class
    /// share their rows. Every member of a class must name the same one,
    /// which names itself (the row sharing relies on it; the first member
    /// does). Descriptor costs group identical image descriptors (BSD's
    /// 4-bit codes take 16 values on Union Square).
    fn query_class(&self, q: u32) -> u32 {
        q
    }

    /// Lower bounds of whole cost rows, for the bounded engine: the returned
    /// object writes, for each position `p`, a value `≤ cost(step, q,
    /// order[p])` (as `f32`). The default evaluates [`CostModel::cost`]
    /// exactly (correct, not fast); descriptor costs override it with a
    /// vectorised approximation and a proven error margin.
    fn bounds<'s>(&'s self, order: &[u32]) -> Box<dyn RowBounds + 's> {
        Box::new(ExactRows {
            model: self,
            order: order.to_vec(),
        })
    }

    /// Whether a step's cost depends on the previous location too; then
    /// steps after the first cost [`CostModel::edge_cost`] (memoised per
    /// step and edge, or taken a whole row at a time where a step reaches
    /// many edges; the bounded engine bounds them, [`EdgeRows::bounds`]).
    fn edge_costs(&self) -> bool {
        false
    }

    /// The cost of step `step ≥ 1` (query locations `q_prev → q`) when the
    /// candidate moves `u → v`. Defaults to [`CostModel::cost`] of `v`.
    fn edge_cost(&self, step: usize, _q_prev: u32, q: u32, _u: u32, v: u32) -> f64 {
        self.cost(step, q, v)
    }

    /// [`CostModel::edge_cost`] of every edge `from[e] → to[e]` at step
    /// `step ≥ 1` into `out[e]`, exactly the same values; a model may
    /// compute them faster together (the bounded engine tabulates them).
    fn edge_cost_row(
        &self,
        step: usize,
        q_prev: u32,
        q: u32,
        (from, to): (&[u32], &[u32]),
        out: &mut [f64],
    ) {
        for ((o, &u), &v) in out.iter_mut().zip(from).zip(to) {
            *o = self.edge_cost(step, q_prev, q, u, v);
        }
    }

    /// The edges `from[e] → to[e]` prepared for [`EdgeRows::row`] at every
    /// step: a model may precompute what depends on the edges alone (the
    /// bounded engine asks for every edge's cost at every step of every
    /// route). The default calls [`CostModel::edge_cost_row`].
    fn edge_rows<'s>(&'s self, from: &[u32], to: &[u32]) -> Box<dyn EdgeRows + 's> {
        Box::new(PlainEdgeRows {
            model: self,
            from: from.to_vec(),
            to: to.to_vec(),
        })
    }
}

/// The exact costs of one fixed list of edges at any step (see
/// [`CostModel::edge_rows`]).
pub trait EdgeRows: Sync {
    /// [`CostModel::edge_cost`] of every edge of the list at step `step ≥ 1`
    /// (query locations `q_prev → q`) into `out`, bit for bit.
    fn row(&self, step: usize, q_prev: u32, q: u32, out: &mut [f64]);

    /// Lower bounds of the same costs into `out` (for the bounded engine's
    /// dense passes, which need no exact cost). The default rounds the
    /// exact row down to `f32`; a model may compute them more cheaply.
    fn bounds(&self, step: usize, q_prev: u32, q: u32, out: &mut [f32]) {
        let mut exact = vec![0.0; out.len()];
        self.row(step, q_prev, q, &mut exact);
        for (o, &c) in out.iter_mut().zip(&exact) {
            *o = down_f32(c);
        }
    }

    /// Whether [`EdgeRows::row`] and [`EdgeRows::bounds`] ignore `step` (a
    /// pair of query locations then has the same costs at every step, so an
    /// evaluation can share their bounds between routes).
    fn step_free(&self) -> bool {
        false
    }
}

/// The default [`EdgeRows`]: [`CostModel::edge_cost_row`] over the list.
struct PlainEdgeRows<'s, M: ?Sized> {
    model: &'s M,
    from: Vec<u32>,
    to: Vec<u32>,
}

impl<M: CostModel + ?Sized> EdgeRows for PlainEdgeRows<'_, M> {
    fn row(&self, step: usize, q_prev: u32, q: u32, out: &mut [f64]) {
        self.model
            .edge_cost_row(step, q_prev, q, (&self.from, &self.to), out);
    }
}

/// Row lower bounds of a cost model (see [`CostModel::bounds`]).
pub trait RowBounds: Sync {
    /// Writes the lower bound of every position into `out` (its length is
    /// the number of locations).
    fn row(&self, step: usize, q: u32, out: &mut [f32]);

    /// [`RowBounds::row`] of each query location of `qs`, one after another
    /// in `out` (`qs.len()` rows), bit for bit. A model may do them
    /// together, faster.
    fn rows(&self, step: usize, qs: &[u32], out: &mut [f32]) {
        if qs.is_empty() {
            return;
        }
        let n = out.len() / qs.len();
        for (&q, o) in qs.iter().zip(out.chunks_mut(n)) {
            self.row(step, q, o);
        }
    }

    /// Whether [`RowBounds::row`] ignores `step` (a query location's row is
    /// then the same at every step, so an evaluation can share it between
    /// routes).
    fn step_free(&self) -> bool {
        false
    }

    /// Whether every bound [`RowBounds::row`] writes is the exact cost (as
    /// for Hamming distances, small integers): the bounded engine then takes
    /// a candidate's cost from the row instead of computing it again. Such
    /// costs must be integers up to 65 535, which its 16-bit rows keep
    /// exactly.
    fn exact(&self) -> bool {
        false
    }
}

/// The default [`RowBounds`]: exact costs, rounded down to `f32`.
struct ExactRows<'s, M: ?Sized> {
    model: &'s M,
    order: Vec<u32>,
}

impl<M: CostModel + ?Sized> RowBounds for ExactRows<'_, M> {
    fn row(&self, step: usize, q: u32, out: &mut [f32]) {
        for (o, &v) in out.iter_mut().zip(&self.order) {
            *o = down_f32(self.model.cost(step, q, v));
        }
    }
}

/// The largest `f32` not above `x` (`x` finite or infinite).
///
/// Branch-free (rounding goes up about half the time): one step down in
/// the bit pattern is one `f32` down, away from zero for a negative value
/// (`f` is never `+0.0` above `x`, since a negative `x` rounds to `−0.0`).
#[inline]
pub fn down_f32(x: f64) -> f32 {
    let f = x as f32;
    let up = u32::from(f64::from(f) > x);
    let bits = f.to_bits();
    f32::from_bits(if f.is_sign_negative() {
        bits + up
    } else {
        bits - up
    })
}

/// A memo of one step's values by index (a location or a CSR edge),
/// cleared in O(1) by a generation stamp: with culling, a few hundred
/// candidates remain after a few steps, and filling a dense row per step
/// would cost more than scoring them.
#[derive(Default)]
pub(crate) struct StepMemo {
    vals: Vec<f64>,
    stamp: Vec<u32>,
    generation: u32,
}

impl StepMemo {
    /// Forgets everything; the next values are for indices `0..len`.
    pub(crate) fn start(&mut self, len: usize) {
        if self.stamp.len() != len {
            self.vals = vec![0.0; len];
            self.stamp = vec![0; len];
            self.generation = 0;
        }
        self.generation = self.generation.wrapping_add(1);
        if self.generation == 0 {
            self.stamp.fill(0);
            self.generation = 1;
        }
    }

    /// Marks index `i` as wanted: `true` the first time since
    /// [`Self::start`] (its value must then be [`StepMemo::set`] before it
    /// is read).
    fn claim(&mut self, i: usize) -> bool {
        let new = self.stamp[i] != self.generation;
        self.stamp[i] = self.generation;
        new
    }

    fn set(&mut self, i: usize, v: f64) {
        self.vals[i] = v;
    }

    /// The value at `i`, computed by `f` the first time since [`Self::start`].
    #[inline]
    pub(crate) fn get_or(&mut self, i: usize, f: impl FnOnce() -> f64) -> f64 {
        if self.stamp[i] != self.generation {
            self.vals[i] = f();
            self.stamp[i] = self.generation;
        }
        self.vals[i]
    }
}

/// Correctness of the candidates at one step: rank 1..=top of the first
/// correct candidate, or 0.
pub type Rank = u8;

pub(crate) const NONE: u32 = u32::MAX;

/// The candidate arena.
#[derive(Default, Clone)]
pub(crate) struct Tree {
    pub(crate) loc: Vec<u32>,
    pub(crate) parent: Vec<u32>,
    pub(crate) score: Vec<f64>,
    pub(crate) ord: Vec<u8>,
    /// With [`Tree::track_flat`]: the root of a node whose every ancestor
    /// has its very score (each step cost 0 since the root), else
    /// [`NONE`]. Two such nodes with equal scores and different roots are
    /// ordered by their roots at once ([`Tree::cmp`]), where the walk would
    /// climb to the roots.
    flat_root: Vec<u32>,
    /// Whether [`Tree::flat_root`] is kept ([`Tree::push_tracked`]): by the
    /// tree engine for a cost model whose costs are all 0 (the turn-only
    /// baseline, all ties, which it makes about 45 % faster). Kept in every
    /// tree, it cost the other configurations 3–8 %.
    pub(crate) track_flat: bool,
}

impl Tree {
    pub(crate) fn clear(&mut self) {
        self.loc.clear();
        self.parent.clear();
        self.score.clear();
        self.ord.clear();
        self.flat_root.clear();
    }

    #[inline]
    pub(crate) fn push(&mut self, loc: u32, parent: u32, score: f64, ord: u8) -> u32 {
        self.loc.push(loc);
        self.parent.push(parent);
        self.score.push(score);
        self.ord.push(ord);
        (self.loc.len() - 1) as u32
    }

    /// [`Tree::push`], keeping [`Tree::flat_root`] too: for trees that
    /// [`Tree::track_flat`] (apart, so that other trees' pushes stay as
    /// they were).
    pub(crate) fn push_tracked(&mut self, loc: u32, parent: u32, score: f64, ord: u8) -> u32 {
        let id = self.push(loc, parent, score, ord);
        let flat_root = if parent == NONE {
            id
        } else if score == self.score[parent as usize] {
            self.flat_root[parent as usize]
        } else {
            NONE
        };
        self.flat_root.push(flat_root);
        id
    }

    /// The authors' order between two candidates of the same step: score,
    /// then the parents' order, then successor order; roots by location.
    #[inline]
    pub(crate) fn cmp(&self, a: u32, b: u32) -> Ordering {
        if self.track_flat {
            self.cmp_walk::<true>(a, b)
        } else {
            self.cmp_walk::<false>(a, b)
        }
    }

    /// [`Tree::cmp`]'s walk up the two paths; `FLAT`: with the shortcut of
    /// [`Tree::flat_root`].
    fn cmp_walk<const FLAT: bool>(&self, mut a: u32, mut b: u32) -> Ordering {
        loop {
            if a == b {
                return Ordering::Equal;
            }
            let (ia, ib) = (a as usize, b as usize);
            match self.score[ia].partial_cmp(&self.score[ib]) {
                Some(Ordering::Equal) | None => {}
                Some(o) => return o,
            }
            // Equal scores all the way up and disjoint paths (a common
            // ancestor would share the root): the walk would reach the
            // roots and compare their locations. (A node below a root whose
            // score is NaN is never flat, since NaN equals nothing, so it
            // takes the walk.)
            if FLAT {
                let (ra, rb) = (self.flat_root[ia], self.flat_root[ib]);
                if ra != NONE && rb != NONE && ra != rb {
                    return self.loc[ra as usize].cmp(&self.loc[rb as usize]);
                }
            }
            let (pa, pb) = (self.parent[ia], self.parent[ib]);
            if pa == NONE {
                return self.loc[ia].cmp(&self.loc[ib]);
            }
            if pa == pb {
                return self.ord[ia].cmp(&self.ord[ib]);
            }
            a = pa;
            b = pb;
        }
    }

    /// Whether `loc` is on the path ending at node `n`.
    pub(crate) fn on_path(&self, mut n: u32, loc: u32) -> bool {
        while n != NONE {
            if self.loc[n as usize] == loc {
                return true;
            }
            n = self.parent[n as usize];
        }
        false
    }

    /// Whether the last `min(window, m)` locations of node `n` equal the
    /// truth's `route[..m]`.
    pub(crate) fn matches(&self, mut n: u32, route: &[u32], m: usize, window: usize) -> bool {
        for &want in route[..m].iter().rev().take(window.min(m)) {
            if self.loc[n as usize] != want {
                return false;
            }
            n = self.parent[n as usize];
        }
        true
    }
}

/// Per-edge facts the search needs, computed once per graph.
pub struct SearchGraph<'g> {
    pub(crate) graph: &'g AreaGraph,
    /// Per CSR edge, what the extension rule reads ([`EdgeRule`]), in one
    /// record: the tree engine's inner loop waited on separate arrays.
    pub(crate) rules: Vec<EdgeRule>,
    pub(crate) edge_start: Vec<u32>,
    /// Chain layout for the bounded engine's vectorised passes.
    pub(crate) layout: Layout,
    /// Up to which length [`SearchGraph::path_counts`] counts.
    max_len: usize,
    counts: std::sync::OnceLock<Option<PathCounts>>,
}

/// What [`SearchGraph::step_penalty`] reads of an edge `v → s`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct EdgeRule {
    /// Its [`turn_angle`]: the search tests turn rules per edge, and the
    /// headings of random locations are far apart in memory.
    pub(crate) turn_deg: i32,
    /// The fewest edges of a directed path `s ⇝ v`, capped at `u16::MAX`. A
    /// candidate with fewer edges than this cannot contain `s`, so the
    /// revisit walk is skipped.
    pub(crate) back_dist: u16,
}

/// How many candidates the full search (no culling, no turn rules) has at
/// each step, and how many walks at most start from one location: the
/// bounded engine's exact check of the culling formula's floor quirk.
pub(crate) struct PathCounts {
    /// `paths[i]`: the simple directed paths of `i + 1` locations.
    pub(crate) paths: Vec<u64>,
    /// `max_walks[j]`: the most walks of `j` edges from any one location
    /// (saturating).
    pub(crate) max_walks: Vec<u64>,
}

/// The most path-tree nodes [`SearchGraph::path_counts`] visits before it
/// gives up (the counts are then unknown and the engine uses walk counts).
const PATH_COUNT_BUDGET: u64 = 50_000_000;

impl<'g> SearchGraph<'g> {
    /// Precomputes back distances up to `max_len` edges (the route length).
    pub fn new(graph: &'g AreaGraph, max_len: usize) -> Self {
        let n = graph.len();
        let mut edge_start = Vec::with_capacity(n + 1);
        let mut back_dist = Vec::with_capacity(graph.edge_count());
        let mut dist = vec![u16::MAX; n];
        let mut frontier = Vec::new();
        let mut next = Vec::new();
        let mut touched = Vec::new();
        edge_start.push(0);
        for v in 0..n as u32 {
            for &s in graph.successors(v) {
                // Bounded BFS from s looking for v.
                let mut found = u16::MAX;
                frontier.clear();
                frontier.push(s);
                dist[s as usize] = 0;
                touched.push(s);
                let mut d = 0u16;
                'bfs: while !frontier.is_empty() && (d as usize) < max_len {
                    for &u in &frontier {
                        if u == v {
                            found = d;
                            break 'bfs;
                        }
                    }
                    next.clear();
                    for &u in &frontier {
                        for &w in graph.successors(u) {
                            if dist[w as usize] == u16::MAX {
                                dist[w as usize] = d + 1;
                                touched.push(w);
                                next.push(w);
                            }
                        }
                    }
                    std::mem::swap(&mut frontier, &mut next);
                    d += 1;
                }
                for &t in &touched {
                    dist[t as usize] = u16::MAX;
                }
                touched.clear();
                back_dist.push(found);
            }
            edge_start.push(back_dist.len() as u32);
        }
        let layout = Layout::new(graph, &edge_start);
        let rules = (0..n as u32)
            .flat_map(|v| {
                let yv = graph.yaw(v);
                graph.successors(v).iter().map(move |&s| (yv, s))
            })
            .zip(back_dist)
            .map(|((yv, s), back_dist)| EdgeRule {
                turn_deg: turn_angle(yv, graph.yaw(s)),
                back_dist,
            })
            .collect();
        SearchGraph {
            graph,
            rules,
            edge_start,
            layout,
            max_len,
            counts: std::sync::OnceLock::new(),
        }
    }

    /// The full search's candidate counts (computed on first use, by a
    /// depth-first walk over every simple path of up to the route length,
    /// in parallel over start locations), or `None` for a graph with more
    /// than [`PATH_COUNT_BUDGET`] of them.
    pub(crate) fn path_counts(&self) -> Option<&PathCounts> {
        self.counts
            .get_or_init(|| count_paths(self.graph, self.max_len))
            .as_ref()
    }

    /// Every directed edge as (source, target) lists, in CSR order (edge
    /// `e` of [`SearchGraph::edge_start`]).
    pub fn csr_edges(&self) -> (Vec<u32>, Vec<u32>) {
        let (mut from, mut to) = (Vec::new(), Vec::new());
        for u in 0..self.graph.len() as u32 {
            for &v in self.graph.successors(u) {
                from.push(u);
                to.push(v);
            }
        }
        (from, to)
    }

    /// The longest route length searched for.
    pub(crate) fn max_len(&self) -> usize {
        self.max_len
    }

    /// The graph searched.
    pub fn graph(&self) -> &AreaGraph {
        self.graph
    }
}

/// Reusable per-thread buffers.
#[derive(Default)]
pub struct Workspace {
    pub(crate) tree: Tree,
    cur: Vec<u32>,
    next: Vec<u32>,
    /// One step's costs ([`StepCosts`]).
    steps: StepBufs,
    /// When set, the top candidates' paths at every length are kept in
    /// [`Workspace::tops`] (for tests and inspection; slower).
    pub record_tops: bool,
    /// The top candidates (paths, best first) at each length, if recorded.
    pub tops: Vec<Vec<Vec<u32>>>,
    /// Buffers of the bounded engine.
    pub(crate) bounded: super::bounded::BoundedWs,
    /// Buffers of the straight prefix ([`StraightForest`]).
    forest: ForestWs,
}

/// The buffers one step's costs are kept in.
#[derive(Default)]
pub(crate) struct StepBufs {
    /// A whole step's costs, by location or CSR edge (see
    /// [`DENSE_ROW_SHARE`]).
    row: Vec<f64>,
    /// Per-step memo of step costs, by location.
    costs: StepMemo,
    /// Per-step memo of edge costs, by CSR edge index.
    edge_memo: StepMemo,
    /// Locations (or CSR edges, `want_from → want_to`) whose costs
    /// [`StepCosts::resolve`] computes together, and their costs.
    want: Vec<u32>,
    want_from: Vec<u32>,
    want_to: Vec<u32>,
    got: Vec<f64>,
    /// The candidates whose scores wait on them: (node, penalty).
    waiting: Vec<(u32, f64)>,
}

/// Where one extension step takes its costs from (each gives the same
/// values).
#[derive(Debug, Clone, Copy, PartialEq)]
enum StepSource {
    /// A whole row of edge costs ([`EdgeRows`]).
    EdgeRow,
    /// Edge costs one by one, memoised.
    EdgeMemo,
    /// A whole row of location costs.
    Row,
    /// Location costs one by one, memoised.
    Memo,
}

/// The costs of one extension step `m ≥ 1` of a query (into its location
/// `m`): from a whole row where the step reaches many locations or edges,
/// else computed one by one and memoised.
pub(crate) struct StepCosts<'c> {
    src: StepSource,
    sg: &'c SearchGraph<'c>,
    cost: &'c dyn CostModel,
    m: usize,
    q_prev: u32,
    q: u32,
}

impl<'c> StepCosts<'c> {
    /// Prepares step `m` for `reach` candidates to extend: fills the row or
    /// starts the memo in `bufs`.
    pub(crate) fn prepare(
        sg: &'c SearchGraph<'c>,
        cost: &'c dyn CostModel,
        edge_rows: Option<&dyn EdgeRows>,
        query: Query<'_>,
        m: usize,
        reach: usize,
        bufs: &mut StepBufs,
    ) -> StepCosts<'c> {
        let graph = sg.graph;
        let n = graph.len();
        let (q_prev, q) = (query.route[m - 1], query.route[m]);
        let edge = cost.edge_costs();
        // Where candidates reach a good part of the locations (the first
        // steps under culling), one whole row costs less than scoring them
        // one by one.
        let dense = !edge && reach * DENSE_ROW_SHARE >= n;
        let edge_rows = edge_rows.filter(|_| reach * DENSE_EDGE_SHARE >= graph.edge_count());
        let src = if let (true, Some(rows)) = (edge, edge_rows) {
            bufs.row.resize(graph.edge_count(), 0.0);
            rows.row(m, q_prev, q, &mut bufs.row);
            StepSource::EdgeRow
        } else if edge {
            // Many candidates share their last edge: score each edge once.
            bufs.edge_memo.start(graph.edge_count());
            StepSource::EdgeMemo
        } else if dense {
            full_row(cost, m, q, &mut bufs.row, n);
            StepSource::Row
        } else {
            bufs.costs.start(n);
            StepSource::Memo
        };
        StepCosts {
            src,
            sg,
            cost,
            m,
            q_prev,
            q,
        }
    }

    /// Step `m` with its whole row given (`row`, by edge if `edge`, else by
    /// location), copied into `bufs`: a row that several routes share.
    pub(crate) fn from_row(
        sg: &'c SearchGraph<'c>,
        cost: &'c dyn CostModel,
        query: Query<'_>,
        m: usize,
        (row, edge): (&[f64], bool),
        bufs: &mut StepBufs,
    ) -> StepCosts<'c> {
        bufs.row.clear();
        bufs.row.extend_from_slice(row);
        StepCosts {
            src: if edge {
                StepSource::EdgeRow
            } else {
                StepSource::Row
            },
            sg,
            cost,
            m,
            q_prev: query.route[m - 1],
            q: query.route[m],
        }
    }

    /// The cost of the step `v → s`, `s` the `o`-th successor of `v`.
    #[inline]
    pub(crate) fn get(&self, bufs: &mut StepBufs, v: u32, o: usize, s: u32) -> f64 {
        match self.src {
            StepSource::EdgeRow => bufs.row[self.sg.edge_start[v as usize] as usize + o],
            StepSource::EdgeMemo => {
                let e = self.sg.edge_start[v as usize] as usize + o;
                bufs.edge_memo
                    .get_or(e, || self.cost.edge_cost(self.m, self.q_prev, self.q, v, s))
            }
            StepSource::Row => bufs.row[s as usize],
            StepSource::Memo => bufs
                .costs
                .get_or(s as usize, || self.cost.cost(self.m, self.q, s)),
        }
    }

    /// [`StepCosts::get`], except that a memoised cost not yet known is
    /// left for [`StepCosts::resolve`] (`None`): the model then computes
    /// them together ([`CostModel::costs`], [`CostModel::edge_cost_row`]),
    /// faster than one by one.
    #[inline]
    pub(crate) fn get_later(&self, bufs: &mut StepBufs, v: u32, o: usize, s: u32) -> Option<f64> {
        let (memo, i) = match self.src {
            StepSource::Memo => (&mut bufs.costs, s as usize),
            StepSource::EdgeMemo => (
                &mut bufs.edge_memo,
                self.sg.edge_start[v as usize] as usize + o,
            ),
            StepSource::Row | StepSource::EdgeRow => return Some(self.get(bufs, v, o, s)),
        };
        if memo.claim(i) {
            // Costs are finite: NaN marks one that is wanted.
            memo.set(i, f64::NAN);
            bufs.want.push(i as u32);
            if self.src == StepSource::EdgeMemo {
                bufs.want_from.push(v);
                bufs.want_to.push(s);
            }
            return None;
        }
        let d = memo.vals[i];
        (!d.is_nan()).then_some(d)
    }

    /// Computes the costs [`StepCosts::get_later`] left, and the scores of
    /// the candidates waiting on them ([`StepBufs::waiting`]): the parent's
    /// plus `penalty + cost`.
    pub(crate) fn resolve(&self, bufs: &mut StepBufs, tree: &mut Tree) {
        let StepBufs {
            costs,
            edge_memo,
            want,
            want_from,
            want_to,
            got,
            waiting,
            ..
        } = bufs;
        if want.is_empty() {
            return;
        }
        got.resize(want.len(), 0.0);
        let edge = self.src == StepSource::EdgeMemo;
        let memo = if edge {
            let lists = (&want_from[..], &want_to[..]);
            self.cost
                .edge_cost_row(self.m, self.q_prev, self.q, lists, got);
            want_from.clear();
            want_to.clear();
            edge_memo
        } else {
            self.cost.costs(self.m, self.q, want, got);
            costs
        };
        for (&k, &c) in want.iter().zip(got.iter()) {
            memo.set(k as usize, c);
        }
        want.clear();
        for &(id, penalty) in waiting.iter() {
            let i = id as usize;
            let p = tree.parent[i] as usize;
            // (An edge cost is memoised by CSR edge: the parent's first edge
            // plus the successor number.)
            let k = if edge {
                self.sg.edge_start[tree.loc[p] as usize] as usize + tree.ord[i] as usize
            } else {
                tree.loc[i] as usize
            };
            tree.score[i] = tree.score[p] + (penalty + memo.vals[k]);
        }
        waiting.clear();
    }

    /// The whole row, if the step has one, and whether it is by CSR edge
    /// (else by location).
    pub(crate) fn dense<'r>(&self, bufs: &'r StepBufs) -> Option<(&'r [f64], bool)> {
        match self.src {
            StepSource::EdgeRow => Some((&bufs.row, true)),
            StepSource::Row => Some((&bufs.row, false)),
            StepSource::EdgeMemo | StepSource::Memo => None,
        }
    }
}

impl Tree {
    pub(crate) fn path(&self, mut n: u32) -> Vec<u32> {
        let mut p = Vec::new();
        while n != NONE {
            p.push(self.loc[n as usize]);
            n = self.parent[n as usize];
        }
        p.reverse();
        p
    }
}

/// A step scores every location at once ([`CostModel::cost_row`]) when it
/// has at least one candidate per this many locations: a whole row costs
/// much less per location than single costs (one distance alone is a chain
/// of dependent additions), and candidates share locations. Measured on
/// Union Square: 4 was a little faster than 2 or 8 for ES.
const DENSE_ROW_SHARE: usize = 4;

/// Step `step`'s cost of every location into `row` (`n` values), by
/// [`CostModel::cost_row`] or, should that give another length, one by one.
pub(crate) fn full_row(cost: &dyn CostModel, step: usize, q: u32, row: &mut Vec<f64>, n: usize) {
    cost.cost_row(step, q, row, n);
    if row.len() != n {
        row.clear();
        row.extend((0..n as u32).map(|v| cost.cost(step, q, v)));
    }
}

/// Searches one route; returns the rank (0 or 1..=top) at each length.
pub fn search_route(
    sg: &SearchGraph<'_>,
    cost: &dyn CostModel,
    cfg: &SearchConfig,
    query: Query<'_>,
    ws: &mut Workspace,
) -> Vec<Rank> {
    search_route_with(sg, cost, None, cfg, query, ws)
}

/// One candidate per this many CSR edges, or more, and the tree engine
/// takes a step's edge costs from a whole row ([`EdgeRows`]) instead of
/// one by one: a prepared row costs much less per edge (the AR model's is
/// vectorised over edges; a single cost is a chain of dependent sums).
/// Chosen by that reasoning, not tuned: with it AR + turns took 254–258
/// ms against 338 ms one by one (bench, Union Square).
const DENSE_EDGE_SHARE: usize = 16;

/// [`search_route`], with `edge_rows` ([`CostModel::edge_rows`] of
/// [`SearchGraph::csr_edges`]) for an edge-cost model's steps that reach
/// many edges. The same ranks either way.
pub fn search_route_with(
    sg: &SearchGraph<'_>,
    cost: &dyn CostModel,
    edge_rows: Option<&dyn EdgeRows>,
    cfg: &SearchConfig,
    query: Query<'_>,
    ws: &mut Workspace,
) -> Vec<Rank> {
    search_route_prefixed(sg, cost, edge_rows, None, cfg, query, ws)
}

/// [`search_route_with`], running the lengths a query goes straight on
/// `forest` ([`StraightForest::new`] of `sg` and `cfg`) where given: the
/// same ranks and top candidates, faster under the hard turn constraint.
pub fn search_route_prefixed(
    sg: &SearchGraph<'_>,
    cost: &dyn CostModel,
    edge_rows: Option<&dyn EdgeRows>,
    forest: Option<&StraightForest>,
    cfg: &SearchConfig,
    query: Query<'_>,
    ws: &mut Workspace,
) -> Vec<Rank> {
    let graph = sg.graph;
    let len = query.route.len();
    let Workspace {
        tree,
        cur,
        next,
        steps,
        record_tops,
        tops,
        forest: fw,
        ..
    } = ws;
    tops.clear();
    tree.clear();
    tree.track_flat = cost.all_zero();
    let track = tree.track_flat;
    cur.clear();
    let mut ranks = Vec::with_capacity(len);
    if len == 0 {
        return ranks;
    }
    let n = graph.len();
    let first = match forest {
        Some(f) => f.search_prefix(
            sg,
            cost,
            edge_rows,
            cfg,
            query,
            PrefixBufs {
                fw,
                tree,
                cur,
                steps,
                ranks: &mut ranks,
                tops: record_tops.then_some(tops),
            },
        ),
        None => {
            full_row(cost, 0, query.route[0], &mut steps.row, n);
            for (v, &c) in steps.row.iter().enumerate() {
                cur.push(if track {
                    tree.push_tracked(v as u32, NONE, c, 0)
                } else {
                    tree.push(v as u32, NONE, c, 0)
                });
            }
            1
        }
    };
    let mut top: Vec<u32> = Vec::with_capacity(cfg.top);
    for m in first..=len {
        cull(tree, cur, cfg.kept(cur.len()));
        select_top(tree, cur, cfg.top, &mut top);
        let rank = top
            .iter()
            .position(|&n| tree.matches(n, query.route, m, cfg.window))
            .map_or(0, |i| (i + 1) as Rank);
        ranks.push(rank);
        if *record_tops {
            tops.push(top.iter().map(|&n| tree.path(n)).collect());
        }
        if m == len {
            break;
        }
        // Extend into step m+1, with its turn rule and cost applied at once.
        let qbit = query.turns.get(m - 1).copied();
        let step = StepCosts::prepare(sg, cost, edge_rows, query, m, cur.len(), steps);
        next.clear();
        for &c in cur.iter() {
            let ci = c as usize;
            let v = tree.loc[ci];
            let base = tree.score[ci];
            for (o, &s) in graph.successors(v).iter().enumerate() {
                let Some(penalty) = sg.step_penalty(tree, c, v, (o, s), m, cfg, qbit) else {
                    continue;
                };
                // (IEEE addition is commutative, so this equals the reference's
                // `inc += p`; with no penalty, 0 + d is d exactly for d ≥ 0.)
                let id = if track {
                    let d = step.get(steps, v, o, s);
                    tree.push_tracked(s, c, base + (penalty + d), o as u8)
                } else {
                    match step.get_later(steps, v, o, s) {
                        Some(d) => tree.push(s, c, base + (penalty + d), o as u8),
                        None => {
                            let id = tree.push(s, c, f64::NAN, o as u8);
                            steps.waiting.push((id, penalty));
                            id
                        }
                    }
                };
                next.push(id);
            }
        }
        step.resolve(steps, tree);
        std::mem::swap(cur, next);
    }
    ranks
}

impl SearchGraph<'_> {
    /// Whether candidate `c` (of `m` locations, ending at `v`) may step to
    /// `s`, its successor number `o`, and the turn penalty it then pays:
    /// `None` when `s` is already on the candidate (no revisits) or the hard
    /// turn constraint drops the step. One rule for every engine.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    pub(crate) fn step_penalty(
        &self,
        tree: &Tree,
        c: u32,
        v: u32,
        (o, s): (usize, u32),
        m: usize,
        cfg: &SearchConfig,
        qbit: Option<bool>,
    ) -> Option<f64> {
        let e = self.edge_start[v as usize] as usize + o;
        self.step_rule(e, m, cfg, qbit, || tree.on_path(c, s))
    }

    /// [`SearchGraph::step_penalty`] for CSR edge `e` out of a candidate of
    /// `m` locations, with `revisits` telling whether the edge's target is
    /// on the candidate (asked only where it can be): the rule every engine
    /// and the straight prefix share.
    #[inline]
    pub(crate) fn step_rule(
        &self,
        e: usize,
        m: usize,
        cfg: &SearchConfig,
        qbit: Option<bool>,
        revisits: impl FnOnce() -> bool,
    ) -> Option<f64> {
        edge_rule(self.rules[e], m, cfg, qbit, revisits)
    }
}

/// [`SearchGraph::step_rule`] for an edge whose [`EdgeRule`] the caller
/// holds (the bounded engine keeps it beside the edge's target).
#[inline]
pub(crate) fn edge_rule(
    rule: EdgeRule,
    m: usize,
    cfg: &SearchConfig,
    qbit: Option<bool>,
    revisits: impl FnOnce() -> bool,
) -> Option<f64> {
    // The turn rule first: it is one load, and under the hard constraint it
    // drops about half the steps before their revisit walk.
    let penalty = turn_rule(cfg, rule.turn_deg, qbit)?;
    // A candidate of m locations has m-1 edges; one with fewer than the
    // shortest way back from the target cannot contain it.
    if (rule.back_dist as usize) < m && revisits() {
        return None;
    }
    Some(penalty)
}

/// The turn rule for the step `v → s` of a query whose turn bit is `qbit`:
/// `None` when the hard constraint drops the step, else the penalty it pays
/// (0 unless a soft constraint sees a differing bit). One rule for every
/// engine.
pub(crate) fn turn_penalty(
    graph: &AreaGraph,
    cfg: &SearchConfig,
    v: u32,
    s: u32,
    qbit: Option<bool>,
) -> Option<f64> {
    turn_rule(cfg, turn_angle(graph.yaw(v), graph.yaw(s)), qbit)
}

/// [`turn_penalty`] of a step whose heading changes by `angle`
/// ([`turn_angle`]).
#[inline]
pub(crate) fn turn_rule(cfg: &SearchConfig, angle: i32, qbit: Option<bool>) -> Option<f64> {
    let Some(q) = qbit else {
        return Some(0.0);
    };
    if cfg.turns == TurnMode::Off {
        // Bits may be given without a constraint (one turn file serves
        // every configuration).
        return Some(0.0);
    }
    let differs = (f64::from(angle) > cfg.turn_threshold_deg) != q;
    match cfg.turns {
        TurnMode::Hard if differs => None,
        TurnMode::Soft(p) if differs => Some(p),
        _ => Some(0.0),
    }
}

/// Keeps the `keep` best of `cur` (in any order).
pub(crate) fn cull(tree: &Tree, cur: &mut Vec<u32>, keep: usize) {
    let n = cur.len();
    if keep >= n {
        return;
    }
    if keep + 1 == n {
        // The common "100%" case: drop only the worst.
        let mut worst = 0;
        for i in 1..n {
            if tree.cmp(cur[i], cur[worst]) == Ordering::Greater {
                worst = i;
            }
        }
        cur.swap_remove(worst);
    } else if keep == 0 {
        cur.clear();
    } else {
        // First the cut's score, by a selection on scores alone; only the
        // candidates tied at the cut are then ordered through the tree
        // (with small integer costs, BSD's, ties are many and each tie-break
        // walks up the parents).
        let mut keys: Vec<(f64, u32)> = cur.iter().map(|&c| (tree.score[c as usize], c)).collect();
        let (_, &mut (cut, _), _) =
            keys.select_nth_unstable_by(keep - 1, |a, b| a.0.total_cmp(&b.0));
        cur.clear();
        cur.extend(keys.iter().filter(|k| k.0 < cut).map(|k| k.1));
        let mut tied: Vec<(f64, u32)> = keys.into_iter().filter(|k| k.0 == cut).collect();
        let need = keep - cur.len();
        if need < tied.len() {
            tied.select_nth_unstable_by(need - 1, |a, b| tree.cmp(a.1, b.1));
        }
        cur.extend(tied[..need].iter().map(|k| k.1));
    }
}

/// The `k` best of `cur`, best first, into `top`.
pub(crate) fn select_top(tree: &Tree, cur: &[u32], k: usize, top: &mut Vec<u32>) {
    top.clear();
    if k == 0 {
        return;
    }
    for &c in cur {
        // Fast reject on score alone; ties go through the full order.
        if top.len() == k && tree.score[c as usize] > tree.score[top[k - 1] as usize] {
            continue;
        }
        offer_top(top, k, c, |a, b| tree.cmp(a, b));
    }
}

/// Offers `c` to `top`, the `k` best so far in `cmp`'s order (best first,
/// `k ≥ 1`): it goes in at its place if it is not worse than the last, which
/// then leaves. The insertion of every top-k selection of the search.
#[inline]
pub(crate) fn offer_top(top: &mut Vec<u32>, k: usize, c: u32, cmp: impl Fn(u32, u32) -> Ordering) {
    if top.len() == k {
        if cmp(c, top[k - 1]) == Ordering::Greater {
            return;
        }
        top.pop();
    }
    let at = top
        .iter()
        .position(|&t| cmp(c, t) == Ordering::Less)
        .unwrap_or(top.len());
    top.insert(at, c);
}

/// Counts simple paths by length (see [`PathCounts`]).
fn count_paths(graph: &AreaGraph, max_len: usize) -> Option<PathCounts> {
    use rayon::prelude::*;
    use std::sync::atomic::{AtomicU64, Ordering as AtOrd};
    let n = graph.len();
    if max_len == 0 {
        return Some(PathCounts {
            paths: Vec::new(),
            max_walks: vec![1],
        });
    }
    let visited = AtomicU64::new(0);
    let per_root = (0..n as u32)
        .into_par_iter()
        .map_init(
            || (vec![false; n], Vec::new()),
            |(on, stack), root| {
                let mut counts = vec![0u64; max_len];
                // Depth-first over (location, depth, next successor index).
                stack.clear();
                stack.push((root, 0usize, 0usize));
                on[root as usize] = true;
                counts[0] += 1;
                let mut nodes = 1u64;
                while let Some(top) = stack.last_mut() {
                    let (v, depth, k) = *top;
                    let succ = graph.successors(v);
                    if depth + 1 >= max_len || k >= succ.len() {
                        on[v as usize] = false;
                        stack.pop();
                        continue;
                    }
                    top.2 += 1;
                    let s = succ[k];
                    if on[s as usize] {
                        continue;
                    }
                    on[s as usize] = true;
                    counts[depth + 1] += 1;
                    nodes += 1;
                    if nodes > PATH_COUNT_BUDGET {
                        on.fill(false);
                        return None;
                    }
                    stack.push((s, depth + 1, 0));
                }
                let total = visited.fetch_add(nodes, AtOrd::Relaxed) + nodes;
                (total <= PATH_COUNT_BUDGET).then_some(counts)
            },
        )
        .collect::<Option<Vec<Vec<u64>>>>()?;
    let mut paths = vec![0u64; max_len];
    for c in &per_root {
        for (p, &x) in paths.iter_mut().zip(c) {
            *p += x;
        }
    }
    // Walks of j edges from each location, j = 0..max_len.
    let mut w = vec![1u64; n];
    let mut max_walks = vec![1u64];
    for _ in 1..max_len {
        let next: Vec<u64> = (0..n as u32)
            .map(|v| {
                graph
                    .successors(v)
                    .iter()
                    .fold(0u64, |a, &s| a.saturating_add(w[s as usize]))
            })
            .collect();
        w = next;
        max_walks.push(w.iter().copied().max().unwrap_or(0));
    }
    Some(PathCounts { paths, max_walks })
}

#[cfg(test)]
mod down_tests {
    use super::down_f32;
    use proptest::prelude::*;

    fn reference(x: f64) -> f32 {
        let f = x as f32;
        if f64::from(f) > x { f.next_down() } else { f }
    }

    #[test]
    fn special_values_round_down() {
        for x in [
            0.0,
            -0.0,
            1e-50,
            -1e-50,
            1e300,
            -1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::from(f32::MAX),
            f64::from(f32::MIN_POSITIVE) / 3.0,
            0.1,
            -0.1,
        ] {
            assert_eq!(down_f32(x).to_bits(), reference(x).to_bits(), "{x}");
        }
    }

    proptest! {
        #[test]
        fn matches_next_down(x in proptest::num::f64::ANY) {
            prop_assume!(!x.is_nan());
            prop_assert_eq!(down_f32(x).to_bits(), reference(x).to_bits());
        }
    }
}
