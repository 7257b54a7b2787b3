//! The bounded exact engine: the authors' search without culling (keep
//! 100 %), with pruning that provably keeps the exact top-k at every length.
//!
//! ## Why it is exact
//!
//! Write `T_i` for the score of the `top`-th candidate of the authors' full
//! search at step `i` (0-based; candidates of `i+1` locations). Suppose we
//! have numbers `U_i ≥ T_i`, and lower bounds `L_j(v) ≤ cost_j(v)` of every
//! step cost. Let
//!
//! ```text
//! g_i(v) = max( U_i , max over allowed edges v→s of  g_{i+1}(s) − L_{i+1}(s) − pen_i(v,s) )
//! ```
//!
//! (a max-plus backward pass; `pen` is the turn penalty of the edge, `+∞`
//! for an edge the hard constraint forbids). Then `g_i(v) ≥ U_k − h` for
//! every later step `k` and every continuation of cost at least `h`, so a
//! candidate ending at `v` at step `i` with score `> g_i(v)` can neither be
//! among the top-k at step `i` nor be the prefix of one at any later step:
//! it is dropped without changing any result. Everything kept is a genuine
//! candidate of the full search, scored and ordered exactly as there (the
//! tree of [`super::search`], exact `f64` costs, the authors' tie order).
//!
//! * `L` comes from [`CostModel::bounds`]: for descriptor costs an `f32`
//!   SIMD distance with a proven error margin. It is stored in 16-bit fixed
//!   point rounded down ([`super::qrow`]), so still a lower bound. For a
//!   model with edge costs
//!   ([`CostModel::edge_costs`], the AR localiser), every edge's cost is
//!   bounded per step and route ([`EdgeRows::bounds`]; `f32` dot products
//!   for AR), and `L_j(s)` is the least bound of an edge into `s` (the
//!   step's cost whatever the previous location). Exact edge costs are
//!   computed only for the candidates and walks that need one (memoised).
//! * `U_i` comes from a small beam of real candidates (exactly scored
//!   simple paths) carried forward from the best roots, and, up to the last
//!   step where the beam does not find the route's own path among its best,
//!   from a forward Viterbi pass over the lower bounds (the best walks to
//!   the best few end states of every other step, re-scored exactly, kept
//!   only if they are simple paths, so real candidates; long walks often
//!   loop, and the beam covers the steps between). `U_i` is the `top`-th
//!   best of them, or `+∞` when fewer are found (then nothing is pruned up
//!   to step `i`).
//! * Only the ranks are wanted, so `U_i` is then lowered to `Ŝ_i`, the
//!   route's own path's exact score, where that is smaller: the first
//!   correct candidate scores at most `Ŝ_i`, and a candidate scoring above
//!   it cannot change the rank. On Union Square's ES S1 this keeps 104
//!   candidates per route instead of 1 124, and 284 of the 500 routes skip
//!   the Viterbi pass. (Not when the top candidates themselves are
//!   recorded: then `U_i` stays, and the Viterbi covers every step.)
//! * With exact integer costs (Hamming; [`BoundedPlan::ties`]) many
//!   candidates tie at `U_i`. The authors' order breaks a tie by the
//!   parents' scores, so a candidate scoring `U_i` whose last step cost less
//!   than `δ_i`, the last step cost of the candidate that sets `U_i` (the
//!   `top`-th best by score, then parent score; or the route's own path),
//!   comes after it: its parent scores more. Its floor in `g_i` is then
//!   `U_i − 1` instead of `U_i` ([`TieFloor`]; nothing scores in between).
//!   On Union Square's BSD this keeps 5 964 candidates per route instead of
//!   6 754.
//! * After the search we check at every step that the kept `top`-th best,
//!   or else the first correct kept candidate, scores at most `U_i`:
//!   everything scoring at most `U_i` is kept, so the first is then the
//!   full search's top-k and the second has every candidate ranked before
//!   it, and the rank is certified (with `δ_i`: "at most `U_i`" becomes
//!   "below `U_i`, or at `U_i` after a step of at least `δ_i`", which is
//!   what its floors keep). If the check fails the route is re-run
//!   on the tree engine (counted in [`BoundedPlan::fallbacks`]).
//!
//! The floor quirk of the culling formula (`floor(n/100·100)` may be `n−1`,
//! dropping the worst candidate) needs the full count `n`, which pruning
//! does not know:
//!
//! * a *reach* row per step (the last step a walk can reach under the turn
//!   rules) tells when no descendant of a pruned candidate can exist any
//!   more; then the kept set is the full one and the quirk is applied
//!   exactly;
//! * without the hard turn constraint, `n` is the number of simple paths
//!   ([`SearchGraph::path_counts`], counted once per graph) less the
//!   descendants of the candidates the quirk may have dropped so far (each at
//!   most the most walks from one location), so the quirk is ruled out
//!   wherever no count in that range triggers it (on Union Square it
//!   triggers first at 21 locations, n = 13 339); with the hard constraint
//!   only a walk count bounds `n` (at or below `cull_above` the quirk cannot
//!   fire);
//! * otherwise *witnesses* show that the quirk drops none of ours. The
//!   first kind is a candidate pruned at this very step from a kept,
//!   certain parent: all its ancestors are ours and certain, so it is in
//!   the full search, and one scoring above every certain kept candidate
//!   shows that the drop (of the worst) takes none of them. Failing that, a
//!   few genuine candidates of the full search from distinct roots. A drop can
//!   take at most one of these lineages, so more of them scoring above
//!   every kept candidate than drops so far is proof. Without the hard
//!   turn constraint the plan's [`FixedLineages`] (fixed paths, scored by
//!   each route's bounds) are tried first; then the route's own
//!   [`Witnesses`], followed greedily along high bounds;
//! * failing that, the worst kept candidate is marked *uncertain* (it may be
//!   gone from the full search), with its descendants; the route falls back
//!   to the tree engine only if an uncertain candidate reaches the top-k.
//!
//! The simple-path rule and the turn rules are applied to every kept
//! candidate exactly as in the tree engine; the bounds may ignore them
//! (they only get looser), so short cycles are no problem.
//!
//! Dense work per route is five passes over `steps × locations` values
//! (bounds, Viterbi, backward), laid out so that most edges `v → s` become
//! `p → p+1` in a chain numbering of the locations ([`Layout`]): the passes
//! are shifted vector operations plus a short list of other edges.

use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering as AtOrd};

use rayon::prelude::*;

use super::golden::AreaGraph;
use super::qrow::{QRow, decode, quantise};
use super::search::{
    CostModel, EdgeRows, EdgeRule, NONE, PathCounts, Query, Rank, RowBounds, SearchConfig,
    SearchGraph, Tree, TurnMode, Workspace, cull, down_f32, edge_rule, search_route_with,
    select_top, turn_penalty, turn_rule,
};
use super::simd::dispatch;
use super::spare::Spare;

/// The most memory the rows shared by an evaluation's routes may take.
const ROW_CACHE_BYTES: usize = 512 << 20;

/// Lower-bound rows of an evaluation's query locations, shared by its
/// routes: test routes overlap, so the 20 000 steps of Union Square's 500
/// routes query only 4 358 distinct locations.
struct RowCache {
    /// Query location → slot, or [`NONE`].
    slot_of: Vec<u32>,
    /// For an edge-cost model: consecutive query locations
    /// (`key2(q_prev, q)`) → slot.
    pair_slot: HashMap<u64, u32>,
    /// `slots × n`, by position, quantised ([`super::qrow`]).
    rows: Vec<u16>,
    /// Per slot: the unit of its row.
    units: Vec<f32>,
}

/// The rows' buffer of the last evaluation that dropped its plan, for the
/// next one (at most 128 MB kept).
static SPARE_ROWS: Spare<u16> = Spare::new(128 << 20);

impl Drop for RowCache {
    fn drop(&mut self) {
        SPARE_ROWS.give(&mut self.rows);
    }
}

/// A row to share: of a query location, or (edge-cost models) of a pair of
/// consecutive ones.
enum RowJob {
    Node(u32),
    Pair(u32, u32),
}

/// A route's quantised lower-bound rows: each step's row is the route's own
/// (`own`, `steps × n`, units `own_units`) or a shared one.
#[derive(Clone, Copy)]
struct LbRows<'x> {
    own: &'x [u16],
    own_units: &'x [f32],
    shared: &'x [u16],
    shared_units: &'x [f32],
    /// Per step: the shared slot, or [`NONE`] for the own row.
    slots: &'x [u32],
    n: usize,
}

impl<'x> LbRows<'x> {
    #[inline(always)]
    fn get(&self, i: usize) -> QRow<'x> {
        let (s, n) = (self.slots[i] as usize, self.n);
        if s == NONE as usize {
            QRow {
                q: &self.own[i * n..(i + 1) * n],
                unit: self.own_units[i],
            }
        } else {
            QRow {
                q: &self.shared[s * n..(s + 1) * n],
                unit: self.shared_units[s],
            }
        }
    }
}

/// A location numbering in which most edges go from position `p` to `p+1`
/// (chains of single-successor locations become runs), with the remaining
/// edges listed apart.
pub(crate) struct Layout {
    /// Position → location.
    pub(crate) node: Vec<u32>,
    /// Location → position.
    pub(crate) pos: Vec<u32>,
    /// CSR edge index of `node[p] → node[p+1]`, or [`NONE`].
    pub(crate) chain: Vec<u32>,
    /// The other edges, by source position.
    pub(crate) exc: Vec<Exc>,
    /// The other edges again, by target position, each with its back-pointer
    /// code (1-based index among the target's other in-edges).
    pub(crate) exc_in: Vec<(Exc, u8)>,
    /// Every position has at most 254 other in-edges (codes fit a byte).
    pub(crate) codes_fit: bool,
}

/// An edge outside the chains.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Exc {
    /// Source position.
    pub(crate) from: u32,
    /// Target position.
    pub(crate) to: u32,
    /// CSR edge index.
    pub(crate) edge: u32,
}

impl Layout {
    /// Builds the chain numbering: each location takes its first successor
    /// that nobody took yet as its chain successor; chains are laid out from
    /// their heads, cycles are cut.
    pub(crate) fn new(graph: &AreaGraph, edge_start: &[u32]) -> Layout {
        let n = graph.len();
        let target = |v: usize, e: u32| graph.successors(v as u32)[(e - edge_start[v]) as usize];
        let mut next = vec![NONE; n];
        let mut has_pred = vec![false; n];
        for (v, nx) in next.iter_mut().enumerate() {
            for (o, &s) in graph.successors(v as u32).iter().enumerate() {
                if s as usize != v && !has_pred[s as usize] {
                    has_pred[s as usize] = true;
                    *nx = edge_start[v] + o as u32;
                    break;
                }
            }
        }
        let mut node = Vec::with_capacity(n);
        let mut placed = vec![false; n];
        let heads: Vec<usize> = (0..n).filter(|&v| !has_pred[v]).chain(0..n).collect();
        for h in heads {
            let mut v = h;
            while !placed[v] {
                placed[v] = true;
                node.push(v as u32);
                if next[v] == NONE {
                    break;
                }
                v = target(v, next[v]) as usize;
            }
        }
        let mut pos = vec![0u32; n];
        for (p, &v) in node.iter().enumerate() {
            pos[v as usize] = p as u32;
        }
        let chain: Vec<u32> = (0..n)
            .map(|p| {
                let v = node[p] as usize;
                let e = next[v];
                if e != NONE && p + 1 < n && node[p + 1] == target(v, e) {
                    e
                } else {
                    NONE
                }
            })
            .collect();
        let mut exc = Vec::new();
        for p in 0..n {
            let v = node[p] as usize;
            for (o, &s) in graph.successors(v as u32).iter().enumerate() {
                let e = edge_start[v] + o as u32;
                if chain[p] != e {
                    exc.push(Exc {
                        from: p as u32,
                        to: pos[s as usize],
                        edge: e,
                    });
                }
            }
        }
        let mut by_to: Vec<Exc> = exc.clone();
        by_to.sort_by_key(|e| (e.to, e.from, e.edge));
        let mut exc_in = Vec::with_capacity(by_to.len());
        let mut codes_fit = true;
        let mut k = 0usize;
        for (i, e) in by_to.iter().enumerate() {
            k = if i > 0 && by_to[i - 1].to == e.to {
                k + 1
            } else {
                0
            };
            if k >= 254 {
                codes_fit = false;
            }
            exc_in.push((*e, (k.min(253) + 1) as u8));
        }
        Layout {
            node,
            pos,
            chain,
            exc,
            exc_in,
            codes_fit,
        }
    }
}

/// One CSR edge as the forward pass reads it.
#[derive(Clone, Copy)]
struct FwdEdge {
    /// The target location.
    to: u32,
    /// The target's position ([`Layout::pos`]).
    pos: u32,
    rule: EdgeRule,
}

/// A prepared bounded search: one graph, one cost model, one configuration.
pub struct BoundedPlan<'a> {
    sg: &'a SearchGraph<'a>,
    cost: &'a dyn CostModel,
    rows: Box<dyn RowBounds + 'a>,
    cfg: SearchConfig,
    /// Per turn-bit state (no bit, 0, 1): the penalty of the chain edge
    /// leaving each position (`+∞`: no chain edge, or forbidden), to the
    /// nearest `f32` for the Viterbi pass.
    chain_pen32: [Vec<f32>; 3],
    /// The same for the other edges, indexed like `Layout::exc_in`.
    exc_in_pen32: [Vec<f32>; 3],
    /// The chain and other-edge (`Layout::exc` order) penalties rounded down
    /// to `f32`: the backward pass subtracts them, so its values stay upper
    /// bounds.
    chain_pen_dn: [Vec<f32>; 3],
    exc_pen_dn: [Vec<f32>; 3],
    /// Per CSR edge, what the forward pass reads of it, in one record: its
    /// target, the target's position and its turn rule (one load instead of
    /// three, two of them dependent).
    fwd_edges: Vec<FwdEdge>,
    /// The other edges as separate arrays: by target ([`Layout::exc_in`])
    /// and by source ([`Layout::exc`]).
    exc_in_soa: ExcSoa,
    exc_soa: ExcSoa,
    /// Whether each chain edge / other edge is allowed (penalty finite).
    chain_allow: [Vec<u8>; 3],
    exc_allow: [Vec<bool>; 3],
    /// Every CSR edge's exact cost at a step, for a model whose steps after
    /// the first cost [`CostModel::edge_cost`] (else `None`): for routes
    /// that fall back to the tree engine.
    edge_rows: Option<Box<dyn EdgeRows + 'a>>,
    /// Lower bounds of the same edges' costs, for the dense passes
    /// ([`EdgeRows::bounds`]), over [`EdgeBoundOrder`]'s list.
    edge_bounds: Option<Box<dyn EdgeRows + 'a>>,
    bound_order: EdgeBoundOrder,
    fallbacks: AtomicUsize,
    /// Candidates dropped by the bounds (all routes).
    pruned: AtomicUsize,
    /// Fallbacks for want of a witness, and for an upper bound found wrong.
    fail_witness: AtomicUsize,
    fail_bound: AtomicUsize,
    /// Whether every step cost is an exact integer from the rows and an
    /// allowed step adds no penalty (exact node costs; turns off or hard):
    /// then ties at `U_i` are split by the last step cost (`δ_i`, see
    /// [`backward`]), which prunes many of integer costs' ties.
    ties: bool,
    /// Whether the rows give every step cost exactly (exact rows, no edge
    /// costs): the searches then read costs from them.
    exact_rows: bool,
    /// Unique per plan (keys the workspace's cached rows).
    id: u64,
    /// Rows shared by the routes of one evaluation ([`BoundedPlan::share_rows`]).
    cache: Option<RowCache>,
    /// The full search's candidate counts without turn rules, where known.
    counts: Option<&'a PathCounts>,
    /// Every count up to the largest of `counts` at which the culling
    /// formula drops one (ascending).
    quirk_counts: Vec<u64>,
    /// Route-independent witness lineages ([`FixedLineages`]); empty under
    /// the hard turn constraint.
    fixed: FixedLineages,
}

static PLAN_IDS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

/// Penalty of edge `v → s` under the turn rule, for a step whose query bit
/// is `qbit`: 0, the soft penalty, or `+∞` (hard, differing bit).
fn edge_penalty(graph: &AreaGraph, cfg: &SearchConfig, v: u32, s: u32, qbit: Option<bool>) -> f64 {
    turn_penalty(graph, cfg, v, s, qbit).unwrap_or(f64::INFINITY)
}

const QSTATES: [Option<bool>; 3] = [None, Some(false), Some(true)];

fn qstate(turns: &[bool], i: usize) -> usize {
    match turns.get(i) {
        None => 0,
        Some(false) => 1,
        Some(true) => 2,
    }
}

impl<'a> BoundedPlan<'a> {
    /// Prepares the bounded engine, or `None` where it does not apply
    /// (culling below 100 %, top 0, or a graph whose layout does
    /// not fit).
    pub fn new(
        sg: &'a SearchGraph<'a>,
        cost: &'a dyn CostModel,
        cfg: &SearchConfig,
    ) -> Option<BoundedPlan<'a>> {
        let lay = &sg.layout;
        if cfg.keep_pct < 100.0 || cfg.top == 0 || !lay.codes_fit || sg.graph.is_empty() {
            return None;
        }
        if let TurnMode::Soft(p) = cfg.turns
            && !(p.is_finite() && p >= 0.0)
        {
            return None;
        }
        let graph = sg.graph;
        let n = graph.len();
        let src = |e: &Exc| lay.node[e.from as usize];
        let dst = |e: &Exc| lay.node[e.to as usize];
        let mut chain_pen: [Vec<f64>; 3] = Default::default();
        let mut exc_pen: [Vec<f64>; 3] = Default::default();
        let mut exc_in_pen32: [Vec<f32>; 3] = Default::default();
        for (k, &qbit) in QSTATES.iter().enumerate() {
            chain_pen[k] = (0..n)
                .map(|p| {
                    if lay.chain[p] == NONE {
                        f64::INFINITY
                    } else {
                        edge_penalty(graph, cfg, lay.node[p], lay.node[p + 1], qbit)
                    }
                })
                .collect();
            exc_pen[k] = lay
                .exc
                .iter()
                .map(|e| edge_penalty(graph, cfg, src(e), dst(e), qbit))
                .collect();
            exc_in_pen32[k] = lay
                .exc_in
                .iter()
                .map(|(e, _)| edge_penalty(graph, cfg, src(e), dst(e), qbit) as f32)
                .collect();
        }
        let (edge_from, edge_to) = if cost.edge_costs() {
            sg.csr_edges()
        } else {
            Default::default()
        };
        let edge_rows = cost
            .edge_costs()
            .then(|| cost.edge_rows(&edge_from, &edge_to));
        let bound_order = if cost.edge_costs() {
            EdgeBoundOrder::new(lay, &edge_from, &edge_to)
        } else {
            EdgeBoundOrder::default()
        };
        let edge_bounds = cost
            .edge_costs()
            .then(|| cost.edge_rows(&bound_order.from, &bound_order.to));
        let counts = sg.path_counts();
        let most = counts.map_or(0, |c| c.paths.iter().copied().max().unwrap_or(0));
        let quirk_counts = (0..=most)
            .filter(|&k| cfg.kept(k as usize) < k as usize)
            .collect();
        let chain_pen32 = chain_pen
            .clone()
            .map(|v| v.into_iter().map(|x| x as f32).collect());
        let chain_allow = chain_pen
            .clone()
            .map(|v| v.into_iter().map(|x| u8::from(x.is_finite())).collect());
        let exc_allow = exc_pen
            .clone()
            .map(|v| v.into_iter().map(f64::is_finite).collect());
        let down = |v: &Vec<f64>| v.iter().map(|&x| down_f32(x)).collect::<Vec<f32>>();
        let chain_pen_dn = [
            down(&chain_pen[0]),
            down(&chain_pen[1]),
            down(&chain_pen[2]),
        ];
        let exc_pen_dn = [down(&exc_pen[0]), down(&exc_pen[1]), down(&exc_pen[2])];
        let exc_in_soa = ExcSoa {
            from: lay.exc_in.iter().map(|(e, _)| e.from).collect(),
            to: lay.exc_in.iter().map(|(e, _)| e.to).collect(),
            code: lay.exc_in.iter().map(|&(_, c)| c).collect(),
        };
        let exc_soa = ExcSoa {
            from: lay.exc.iter().map(|e| e.from).collect(),
            to: lay.exc.iter().map(|e| e.to).collect(),
            code: Vec::new(),
        };
        let rows = cost.bounds(&lay.node);
        let exact_rows = rows.exact() && !cost.edge_costs();
        let ties = exact_rows && !matches!(cfg.turns, TurnMode::Soft(_));
        Some(BoundedPlan {
            sg,
            cost,
            chain_pen_dn,
            exc_pen_dn,
            fwd_edges: (0..n as u32)
                .flat_map(|v| graph.successors(v).iter().copied())
                .zip(&sg.rules)
                .map(|(s, &rule)| FwdEdge {
                    to: s,
                    pos: lay.pos[s as usize],
                    rule,
                })
                .collect(),
            exc_in_soa,
            exc_soa,
            rows,
            cfg: *cfg,
            chain_pen32,
            exc_in_pen32,
            chain_allow,
            exc_allow,
            edge_rows,
            edge_bounds,
            bound_order,
            fallbacks: AtomicUsize::new(0),
            pruned: AtomicUsize::new(0),
            fail_witness: AtomicUsize::new(0),
            fail_bound: AtomicUsize::new(0),
            ties,
            exact_rows,
            id: PLAN_IDS.fetch_add(1, AtOrd::Relaxed),
            cache: None,
            counts,
            quirk_counts,
            fixed: if cfg.turns == TurnMode::Hard {
                FixedLineages::default()
            } else {
                FixedLineages::new(sg, sg.max_len())
            },
        })
    }
    /// Computes once the lower-bound rows of the query locations of
    /// `routes` (and, for an edge-cost model, of their consecutive pairs),
    /// for all of them to share. Done only where the rows do not depend on
    /// the step, queries repeat (each row is used 1.5 times or more) and the
    /// rows fit in [`ROW_CACHE_BYTES`]; otherwise each route computes its
    /// own, as before. Results are the same either way.
    pub fn share_rows(mut self, routes: &[Vec<u32>]) -> Self {
        let n = self.sg.graph.len();
        let nodes = self.rows.step_free();
        let pairs = self.edge_bounds.as_ref().is_some_and(|e| e.step_free());
        if !(nodes || pairs) || n == 0 {
            return self;
        }
        let (mut slot_of, mut pair_slot) = (Vec::new(), HashMap::new());
        let (mut jobs, mut total) = (Vec::new(), 0usize);
        for r in routes {
            for (i, &q) in r.iter().enumerate() {
                if self.edge() && i > 0 {
                    // An edge-cost model's steps after the first.
                    if pairs {
                        total += 1;
                        let key = key2(r[i - 1], q);
                        pair_slot.entry(key).or_insert_with(|| {
                            jobs.push(RowJob::Pair(r[i - 1], q));
                            jobs.len() as u32 - 1
                        });
                    }
                } else if nodes {
                    total += 1;
                    // One row per class of query locations (the same row).
                    let c = self.cost.query_class(q) as usize;
                    let top = (q as usize).max(c);
                    if top >= slot_of.len() {
                        slot_of.resize(top + 1, NONE);
                    }
                    if slot_of[c] == NONE {
                        slot_of[c] = jobs.len() as u32;
                        jobs.push(RowJob::Node(c as u32));
                    }
                    slot_of[q as usize] = slot_of[c];
                }
            }
        }
        if jobs.len().saturating_mul(n * 4) > ROW_CACHE_BYTES || 3 * jobs.len() > 2 * total {
            return self;
        }
        let mut rows = SPARE_ROWS.take(jobs.len() * n);
        let mut units = vec![0f32; jobs.len()];
        // A few rows per task: a model may compute them together
        // ([`RowBounds::rows`]).
        const GROUP: usize = 4;
        rows.par_chunks_mut(GROUP * n)
            .zip(units.par_chunks_mut(GROUP))
            .zip(jobs.par_chunks(GROUP))
            .for_each_init(
                || (Vec::new(), Vec::new(), Vec::new()),
                |(tmp, etmp, qs), ((out, units), jobs)| {
                    tmp.resize(jobs.len() * n, 0.0);
                    qs.clear();
                    qs.extend(jobs.iter().map_while(|j| match *j {
                        RowJob::Node(q) => Some(q),
                        RowJob::Pair(..) => None,
                    }));
                    if qs.len() == jobs.len() {
                        self.rows.rows(0, qs, tmp);
                    } else {
                        for (job, t) in jobs.iter().zip(tmp.chunks_mut(n)) {
                            match *job {
                                RowJob::Node(q) => self.rows.row(0, q, t),
                                RowJob::Pair(qp, q) => self.edge_bound_row(1, (qp, q), etmp, t),
                            }
                        }
                    }
                    for ((t, o), unit) in tmp.chunks(n).zip(out.chunks_mut(n)).zip(units) {
                        *unit = quantise(t, o);
                    }
                },
            );
        self.cache = Some(RowCache {
            slot_of,
            pair_slot,
            rows,
            units,
        });
        self
    }

    /// The shared row of step `i` of `route`, if any.
    fn shared_slot(&self, route: &[u32], i: usize) -> Option<u32> {
        let c = self.cache.as_ref()?;
        let s = if self.edge() && i > 0 {
            let key = key2(route[i - 1], route[i]);
            c.pair_slot.get(&key).copied()?
        } else {
            c.slot_of.get(route[i] as usize).copied()?
        };
        (s != NONE).then_some(s)
    }

    /// The rows of the route whose per-step slots are `slots`.
    fn lb_rows<'x>(
        &'x self,
        (own, own_units): (&'x [u16], &'x [f32]),
        slots: &'x [u32],
        n: usize,
    ) -> LbRows<'x> {
        LbRows {
            own,
            own_units,
            shared: self.cache.as_ref().map_or(&[][..], |c| &c.rows[..]),
            shared_units: self.cache.as_ref().map_or(&[][..], |c| &c.units[..]),
            slots,
            n,
        }
    }

    /// Whether step costs depend on the previous location (an edge-cost
    /// model).
    fn edge(&self) -> bool {
        self.edge_rows.is_some()
    }

    /// How many routes so far could not be certified and were re-run on the
    /// tree engine.
    pub fn fallbacks(&self) -> usize {
        self.fallbacks.load(AtOrd::Relaxed)
    }

    /// Why routes fell back: (a candidate that the floor quirk may have
    /// dropped reached the top-k, an upper bound `U` below the true
    /// `top`-th score).
    pub fn fallback_reasons(&self) -> (usize, usize) {
        (
            self.fail_witness.load(AtOrd::Relaxed),
            self.fail_bound.load(AtOrd::Relaxed),
        )
    }

    /// How many candidates the bounds dropped so far (all routes, certified
    /// or not).
    pub fn pruned(&self) -> usize {
        self.pruned.load(AtOrd::Relaxed)
    }

    /// Searches one route: exactly the ranks of
    /// [`search_route`](super::search::search_route) (and, when recorded,
    /// its top candidates).
    pub fn search_route(&self, query: Query<'_>, ws: &mut Workspace) -> Vec<Rank> {
        if query.route.is_empty() {
            ws.tops.clear();
            return Vec::new();
        }
        match self.try_route(query, ws) {
            Some(r) => r,
            None => {
                self.fallbacks.fetch_add(1, AtOrd::Relaxed);
                let rows = self.edge_rows.as_deref();
                search_route_with(self.sg, self.cost, rows, &self.cfg, query, ws)
            }
        }
    }

    /// The bounded search; `None` when the result cannot be certified.
    fn try_route(&self, query: Query<'_>, ws: &mut Workspace) -> Option<Vec<Rank>> {
        let n = self.sg.graph.len();
        let len = query.route.len();
        let b = &mut ws.bounded;
        b.prepare(n, len);
        b.slots.clear();
        for (i, &q) in query.route.iter().enumerate() {
            if let Some(s) = self.shared_slot(query.route, i) {
                b.slots.push(s);
                continue;
            }
            b.row_tmp.resize(n, 0.0);
            if self.edge() && i > 0 {
                let pair = (query.route[i - 1], q);
                self.edge_bound_row(i, pair, &mut b.edge_tmp, &mut b.row_tmp);
            } else {
                self.rows.row(i, q, &mut b.row_tmp);
            }
            b.lb_units[i] = quantise(&b.row_tmp, &mut b.lb[i * n..(i + 1) * n]);
            b.slots.push(NONE);
        }
        b.qs.clear();
        b.qs.extend((0..len).map(|i| qstate(query.turns, i) as u8));
        let k2 = 2 * self.cfg.top + 2;
        // Without the hard constraint the walk counts and reach rows do not
        // depend on the route: computed once per workspace and length.
        let key = (self.id, len);
        let dynamic = self.cfg.turns == TurnMode::Hard || b.static_rows != Some(key);
        if dynamic {
            walk_counts(self, b, n, len);
        }
        // `U` from the beam alone first, lowered to the route's own score
        // where that is smaller; the Viterbi walks are added only up to the
        // last step where the route's own path is not among the best few
        // (`record_tops` needs the real top-k everywhere, so all of them).
        let until = if ws.record_tops {
            len
        } else {
            viterbi(self, b, n, 1, k2);
            self.upper_bounds(query, b, len, 1);
            self.lower_to_truth(query, b)
        };
        if until > 1 || ws.record_tops {
            viterbi(self, b, n, until, k2);
            self.upper_bounds(query, b, len, until);
            if !ws.record_tops {
                self.lower_to_truth(query, b);
            }
        }
        backward(self, b, n, len, dynamic);
        b.static_rows = (self.cfg.turns != TurnMode::Hard).then_some(key);
        self.forward(query, ws)
    }

    /// Lowers `U_i` to `Ŝ_i`, the exact score of the route's own path of
    /// `i + 1` locations (a correct candidate, wherever it is one), where
    /// that is smaller: a candidate scoring above a correct one cannot
    /// change the rank (see [`BoundedPlan::forward`]'s check). Returns one
    /// past the last step at which `Ŝ_i` is above `U_i` (the route's own
    /// path not among the best found), 0 if none.
    fn lower_to_truth(&self, query: Query<'_>, b: &mut BoundedWs) -> usize {
        let sg = self.sg;
        let route = query.route;
        let mut until = 0;
        let mut c = NONE;
        for (i, &q) in route.iter().enumerate() {
            let o = match i {
                0 => Some(0),
                _ => sg
                    .graph
                    .successors(route[i - 1])
                    .iter()
                    .position(|&s| s == q),
            };
            let Some(node) = o.and_then(|o| self.ub_node(query, b, i, c, (o, q))) else {
                return route.len();
            };
            let last = match i {
                0 => 0.0,
                _ => b.ub_tree.score[node as usize] - b.ub_tree.score[c as usize],
            };
            c = node;
            let sc = b.ub_tree.score[c as usize];
            if sc < b.u[i] {
                b.u[i] = sc;
                b.du[i] = if self.ties { last } else { 0.0 };
            } else if sc > b.u[i] {
                until = i + 1;
            } else if self.ties && last > b.du[i] {
                b.du[i] = last;
            }
        }
        until
    }

    /// A node of the bound tree for a real candidate, exactly scored: at
    /// step 0 the root at `s`; else the step from node `parent` to `s`, its
    /// `o`-th successor, or `None` where the turn and revisit rules forbid
    /// it. The one extension the beam, the walks and the route's own path
    /// share.
    fn ub_node(
        &self,
        query: Query<'_>,
        b: &mut BoundedWs,
        i: usize,
        parent: u32,
        (o, s): (usize, u32),
    ) -> Option<u32> {
        // Exact rows give every cost but edge costs, as in the forward pass
        // (no memo, no call through the model).
        let exact_row = |b: &BoundedWs| {
            let rows = self.lb_rows((&b.lb, &b.lb_units), &b.slots, self.sg.graph.len());
            let p = self.sg.layout.pos[s as usize] as usize;
            f64::from(rows.get(i).at(p))
        };
        if i == 0 {
            let c = if self.exact_rows {
                exact_row(b)
            } else {
                costs_exact(&mut b.exact.memo, self.cost, 0, query.route[0], s)
            };
            return Some(b.ub_tree.push(s, NONE, c, 0));
        }
        let v = b.ub_tree.loc[parent as usize];
        let qbit = query.turns.get(i - 1).copied();
        let pen = self
            .sg
            .step_penalty(&b.ub_tree, parent, v, (o, s), i, &self.cfg, qbit)?;
        let d = if self.exact_rows {
            exact_row(b)
        } else {
            self.step_exact(&mut b.exact, i, query, v, o, s)
        };
        Some(ub_child(&mut b.ub_tree, parent, (o as u8, s), pen, d))
    }

    /// For an edge-cost model, step `i ≥ 1` from `qp` to `q`: per position,
    /// a lower bound of the least cost of its in-edges (`+∞` without one),
    /// into `row` (`tmp`: scratch).
    fn edge_bound_row(&self, i: usize, (qp, q): (u32, u32), tmp: &mut Vec<f32>, row: &mut [f32]) {
        let n = self.sg.graph.len();
        let ord = &self.bound_order;
        tmp.resize(ord.from.len(), 0.0);
        self.edge_bounds
            .as_ref()
            .expect("an edge-cost model has edge bounds")
            .bounds(i, qp, q, tmp);
        let row = &mut row[..n];
        row.copy_from_slice(&tmp[..n]);
        for &p in &ord.no_in {
            row[p as usize] = f32::INFINITY;
        }
        for (&p, &c) in ord.extra_to.iter().zip(&tmp[n..]) {
            let p = p as usize;
            row[p] = row[p].min(c);
        }
    }

    /// The exact cost of step `step` for a candidate moving `u → v` (`v` the
    /// `o`-th successor of `u`; `u` unused at step 0).
    #[inline]
    fn step_exact(
        &self,
        ex: &mut ExactCosts,
        step: usize,
        query: Query<'_>,
        u: u32,
        o: usize,
        v: u32,
    ) -> f64 {
        if self.edge() && step > 0 {
            let e = self.sg.edge_start[u as usize] as usize + o;
            let key = key2(step as u32, e as u32);
            if let Some(c) = ex.edge.get(key) {
                return c;
            }
            let (qp, q) = (query.route[step - 1], query.route[step]);
            let c = self.cost.edge_cost(step, qp, q, u, v);
            ex.edge.insert(key, c);
            c
        } else {
            costs_exact(&mut ex.memo, self.cost, step, query.route[step], v)
        }
    }

    /// `U_i`: the `top`-th best exact score among distinct real candidates
    /// at step `i`: the Viterbi walks to the best end states that are simple
    /// paths (at the steps before `until`, which the last [`viterbi`] pass
    /// covered), and a small beam of such paths carried forward (long walks
    /// often loop, so the beam keeps `U` finite). `+∞` if fewer are found.
    fn upper_bounds(&self, query: Query<'_>, b: &mut BoundedWs, len: usize, until: usize) {
        let n = self.sg.graph.len();
        let sg = self.sg;
        let graph = sg.graph;
        // Twice `top`. With `U` lowered to the route's own score a wider
        // beam buys little: on Union Square's BSD, six times `top` kept 6 077
        // candidates per route against 6 754 at twice, but its own search
        // cost more than that saved (least of 5 one-thread runs: 598 against
        // 559 µs per route). (Before the lowering, six times `top` kept 43 %
        // fewer there, for integer costs' ties.)
        let width = 2 * self.cfg.top;
        b.u.clear();
        b.du.clear();
        b.walks.reset();
        b.exact.memo.reset();
        b.exact.edge.reset();
        b.ub_tree.clear();
        b.beam.clear();
        for i in 0..len {
            b.pool_ub.clear();
            // The beam, one step on.
            if i > 0 && !self.exact_rows && !self.edge() {
                self.extend_beam(query, b, i);
            } else if i > 0 {
                for k in 0..b.beam.len() {
                    let c = b.beam[k];
                    let v = b.ub_tree.loc[c as usize];
                    for (o, &s) in graph.successors(v).iter().enumerate() {
                        if let Some(id) = self.ub_node(query, b, i, c, (o, s)) {
                            b.pool_ub.push(id);
                        }
                    }
                }
            }
            // The Viterbi walks (up to `until`).
            let walks = if i < until {
                b.cand_start[i]..b.cand_start[i + 1]
            } else {
                0..0
            };
            for c in walks {
                let p = b.cands[c].1;
                let id = self.walk(query, b, n, i, p);
                if id != NONE && !b.pool_ub.iter().any(|&x| same_path(&b.ub_tree, x, id)) {
                    b.pool_ub.push(id);
                }
            }
            let tree = &b.ub_tree;
            let score = |x: u32| tree.score[x as usize];
            // With ties: ordered as the search orders them by their last two
            // scores, so that the `top`-th sets `δ_i` too.
            let before = |x: u32| match tree.parent[x as usize] {
                p if self.ties && p != NONE => score(p),
                _ => 0.0,
            };
            b.pool_ub.sort_by(|&x, &y| {
                score(x)
                    .total_cmp(&score(y))
                    .then(before(x).total_cmp(&before(y)))
            });
            let (ui, di) = match b.pool_ub.get(self.cfg.top - 1) {
                Some(&x) if self.ties && i > 0 => (score(x), score(x) - before(x)),
                Some(&x) => (score(x), 0.0),
                None => (f64::INFINITY, 0.0),
            };
            b.u.push(ui);
            b.du.push(di);
            b.beam.clear();
            b.beam.extend(b.pool_ub.iter().take(width));
        }
    }

    /// [`BoundedPlan::upper_bounds`]' beam one step on, to step `i ≥ 1`,
    /// into `pool_ub`: [`BoundedPlan::ub_node`] of each beam node and
    /// successor, in that order, but with the exact costs the memo lacks
    /// computed together ([`CostModel::costs`], the same values), for a
    /// location-cost model without exact rows. One at a time, they were a
    /// tenth of `--method fused`'s time.
    fn extend_beam(&self, query: Query<'_>, b: &mut BoundedWs, i: usize) {
        let graph = self.sg.graph;
        let qbit = query.turns.get(i - 1).copied();
        b.beam_steps.clear();
        b.beam_locs.clear();
        for &c in &b.beam {
            let v = b.ub_tree.loc[c as usize];
            for (o, &s) in graph.successors(v).iter().enumerate() {
                let Some(pen) = self
                    .sg
                    .step_penalty(&b.ub_tree, c, v, (o, s), i, &self.cfg, qbit)
                else {
                    continue;
                };
                let cost = match b.exact.memo.get(key2(i as u32, s)) {
                    Some(d) => BeamCost::Memo(d),
                    // (Beam nodes at one location share their successors.)
                    None => BeamCost::Asked(match b.beam_locs.iter().position(|&x| x == s) {
                        Some(k) => k,
                        None => {
                            b.beam_locs.push(s);
                            b.beam_locs.len() - 1
                        }
                    }),
                };
                b.beam_steps.push(BeamStep {
                    parent: c,
                    o: o as u8,
                    to: s,
                    pen,
                    cost,
                });
            }
        }
        b.beam_costs.resize(b.beam_locs.len(), 0.0);
        let q = query.route[i];
        self.cost.costs(i, q, &b.beam_locs, &mut b.beam_costs);
        for (&s, &d) in b.beam_locs.iter().zip(&b.beam_costs) {
            b.exact.memo.insert(key2(i as u32, s), d);
        }
        for st in &b.beam_steps {
            let d = match st.cost {
                BeamCost::Memo(d) => d,
                BeamCost::Asked(k) => b.beam_costs[k],
            };
            let id = ub_child(&mut b.ub_tree, st.parent, (st.o, st.to), st.pen, d);
            b.pool_ub.push(id);
        }
    }

    /// The Viterbi walk ending at position `p` at step `i` as a node of the
    /// bound tree (exactly scored), or [`NONE`] when it is not a simple path
    /// (memoised).
    fn walk(&self, query: Query<'_>, b: &mut BoundedWs, n: usize, i: usize, p: u32) -> u32 {
        let key = key2(i as u32, p);
        if let Some(w) = b.walks.get(key) {
            return w;
        }
        let lay = &self.sg.layout;
        let w = lay.node[p as usize];
        let id = if i == 0 {
            self.ub_node(query, b, 0, NONE, (0, w))
        } else {
            let (pp, e) = pred(lay, &b.bp[i * n..(i + 1) * n], p);
            let parent = if pp == NONE {
                NONE
            } else {
                self.walk(query, b, n, i - 1, pp)
            };
            (parent != NONE)
                .then(|| {
                    let v = lay.node[pp as usize];
                    let o = (e - self.sg.edge_start[v as usize]) as usize;
                    self.ub_node(query, b, i, parent, (o, w))
                })
                .flatten()
        }
        .unwrap_or(NONE);
        b.walks.insert(key, id);
        id
    }

    /// The pruned search on the candidate tree.
    fn forward(&self, query: Query<'_>, ws: &mut Workspace) -> Option<Vec<Rank>> {
        let sg = self.sg;
        let graph = sg.graph;
        let lay = &sg.layout;
        let cfg = &self.cfg;
        let n = graph.len();
        let len = query.route.len();
        let Workspace {
            tree,
            record_tops,
            tops,
            bounded: b,
            ..
        } = ws;
        tops.clear();
        tree.clear();
        // Its pushes do not keep the flat roots (the turn-only baseline runs
        // on the tree engine).
        tree.track_flat = false;
        let umax =
            b.u.iter()
                .filter(|u| u.is_finite())
                .fold(0.0f64, |a, &u| a.max(u.abs()));
        let slack = 1e-7 * (1.0 + umax);
        let BoundedWs {
            lb,
            lb_units,
            slots,
            g,
            reach,
            path_bits,
            walks_n,
            u,
            du,
            exact,
            cur,
            next,
            top,
            drops,
            witnesses,
            ..
        } = b;
        let rows = self.lb_rows((lb, lb_units), slots, n);
        let row0 = rows.get(0);
        let exact_rows = self.exact_rows;
        cur.clear();
        drops.clear();
        // The last step at which descendants of pruned candidates may exist
        // (`None`: nothing pruned). Where none can, the kept candidates are
        // the full search's, and its culling is applied exactly.
        let mut dmax: Option<usize> = None;
        // No step is later than the last: from there on the reach row (a
        // cache miss for most pruned steps) need not be read.
        let last = Some(len - 1);
        let note = |d: &mut Option<usize>, reach: &[u16], p: usize| {
            if *d != last {
                let r = reach[p] as usize;
                *d = Some(d.map_or(r, |x| x.max(r)));
            }
        };
        // The most any candidate pruned at the current step scores (a lower
        // bound of it), over those whose parents are certain. Each of them is
        // a candidate of the full search at this step: its ancestors are ours
        // and certain, so no drop of the floor quirk took them.
        let mut wit = f64::NEG_INFINITY;
        // Step 0: the roots that pass.
        let q0 = query.route[0];
        for (p, (&v, &g0)) in lay.node.iter().zip(&g[..n]).enumerate() {
            let gp = f64::from(g0) + slack;
            let l = f64::from(row0.at(p));
            if l > gp {
                note(&mut dmax, reach, p);
                wit = wit.max(l);
                continue;
            }
            let c = if exact_rows {
                l
            } else {
                costs_exact(&mut exact.memo, self.cost, 0, q0, v)
            };
            if c <= gp {
                cur.push(tree.push(v, NONE, c, 0));
            } else {
                note(&mut dmax, reach, p);
                wit = wit.max(c);
            }
        }
        witnesses.reset();
        let wcx = WitnessCtx {
            plan: self,
            rows,
            reach,
            turns: query.turns,
            len,
        };
        let mut dropped = n - cur.len();
        path_bits.clear();
        path_bits.extend(tree.loc.iter().map(|&v| loc_bit(v)));
        let mut ranks = Vec::with_capacity(len);
        // How many of `cur` are uncertain (counted as they are pushed).
        let mut n_unc = 0;
        for i in 0..len {
            let m = i + 1;
            let complete = dmax.is_none_or(|d| d < i);
            // Candidates that the full search may have dropped by the floor
            // quirk are marked uncertain (with their descendants); the result
            // stands as long as none of them reaches the top-k.
            debug_assert_eq!(
                n_unc,
                cur.iter()
                    .filter(|&&c| uncertain(path_bits[c as usize]))
                    .count()
            );
            if complete && n_unc == 0 {
                let keep = cfg.kept(cur.len());
                if keep < cur.len() {
                    drops.push(i);
                }
                cull(tree, cur, keep);
            } else {
                let n_hi = cur.len();
                let quirk_possible = if complete {
                    (n_hi - n_unc..=n_hi).any(|k| cfg.kept(k) < k)
                } else {
                    self.quirk_possible(i, drops, walks_n[i])
                };
                if quirk_possible {
                    drops.push(i);
                }
                // (Found only where a drop is possible: with ties, each
                // comparison may climb the paths.)
                let worst = quirk_possible
                    .then(|| {
                        cur.iter()
                            .copied()
                            .filter(|&c| !uncertain(path_bits[c as usize]))
                            .max_by(|&a, &b| tree.cmp(a, b))
                    })
                    .flatten();
                if let Some(worst) = worst {
                    // Each earlier possible drop may have taken one witness
                    // lineage; one more witness worse than every certain
                    // kept candidate shows this drop takes none of ours.
                    let worst_score = tree.score[worst as usize];
                    let certified = !complete
                        && (wit > worst_score
                            || witnesses.fixed_worse_than(&wcx, i, worst_score) >= drops.len()
                            || {
                                witnesses.ensure(&wcx, i);
                                witnesses.worse_than(worst_score) >= drops.len()
                            });
                    if !certified {
                        path_bits[worst as usize] |= UNCERTAIN;
                    }
                }
            }
            select_top(tree, cur, cfg.top, top);
            if top.iter().any(|&c| uncertain(path_bits[c as usize])) {
                self.fail_witness.fetch_add(1, AtOrd::Relaxed);
                return None;
            }
            let rank = top
                .iter()
                .position(|&c| tree.matches(c, query.route, m, cfg.window))
                .map_or(0, |k| (k + 1) as Rank);
            // Everything scoring at most `U_i` is kept. That holds the top-k
            // when its last scores at most `U_i`; else, when the first
            // correct candidate does, everything ranked before it.
            // (With `δ_i`: or else scoring `U_i` after a step of at least
            // `δ_i`, as [`tie_floor`] keeps.)
            let within = |k: usize| {
                let (c, ui) = (top[k] as usize, u[i]);
                let sc = tree.score[c];
                sc < ui
                    || sc == ui
                        && (du[i] == 0.0 || sc - tree.score[tree.parent[c] as usize] >= du[i])
            };
            let certified = (top.len() == cfg.top && within(cfg.top - 1))
                || (!*record_tops && rank > 0 && within(rank as usize - 1));
            if !complete && !certified {
                self.fail_bound.fetch_add(1, AtOrd::Relaxed);
                return None;
            }
            ranks.push(rank);
            if *record_tops {
                tops.push(top.iter().map(|&c| tree.path(c)).collect());
            }
            if m == len {
                break;
            }
            let qbit = query.turns.get(m - 1).copied();
            let (gi, li, oki) = (&g[m * n..(m + 1) * n], rows.get(m), &reach[m * n..]);
            next.clear();
            n_unc = 0;
            // The step's children are the tree's newest nodes, in order.
            let first_child = tree.loc.len() as u32;
            witnesses.step(&wcx, m);
            wit = f64::NEG_INFINITY;
            for &c in cur.iter() {
                let ci = c as usize;
                let v = tree.loc[ci];
                let base = tree.score[ci];
                let bits = path_bits[ci];
                let certain = !uncertain(bits);
                let edges =
                    sg.edge_start[v as usize] as usize..sg.edge_start[v as usize + 1] as usize;
                for (o, fe) in self.fwd_edges[edges].iter().enumerate() {
                    let s = fe.to;
                    // The walk up the path only where the path's bits allow
                    // `s` on it.
                    let revisits = || bits & loc_bit(s) != 0 && tree.on_path(c, s);
                    let Some(penalty) = edge_rule(fe.rule, m, cfg, qbit, revisits) else {
                        continue;
                    };
                    let p2 = fe.pos as usize;
                    let gp = f64::from(gi[p2]) + slack;
                    let lower = base + (penalty + f64::from(li.at(p2)));
                    if lower > gp {
                        note(&mut dmax, oki, p2);
                        dropped += 1;
                        if certain {
                            wit = wit.max(lower);
                        }
                        continue;
                    }
                    let d = if exact_rows {
                        f64::from(li.at(p2))
                    } else {
                        self.step_exact(exact, m, query, v, o, s)
                    };
                    let sc = base + (penalty + d);
                    if sc <= gp {
                        tree.push(s, c, sc, o as u8);
                        // The child's path bits and uncertainty, its parent's
                        // at hand.
                        path_bits.push(bits | loc_bit(s));
                        n_unc += usize::from(!certain);
                    } else {
                        note(&mut dmax, oki, p2);
                        dropped += 1;
                        if certain {
                            wit = wit.max(sc);
                        }
                    }
                }
            }
            next.extend(first_child..tree.loc.len() as u32);
            debug_assert_eq!(path_bits.len(), tree.loc.len());
            std::mem::swap(cur, next);
        }
        self.pruned.fetch_add(dropped, AtOrd::Relaxed);
        Some(ranks)
    }

    /// Whether the floor quirk may drop a candidate of the full search at
    /// step `i`, when pruning hides how many there are. Without the hard
    /// turn constraint the full search's candidates are the simple paths
    /// (counted once per graph, [`SearchGraph::path_counts`]) less the
    /// descendants of those the quirk may have dropped at the steps in
    /// `drops` (each at most the most walks from one location). Otherwise
    /// only `walks`, the number of walks, bounds the count.
    fn quirk_possible(&self, i: usize, drops: &[usize], walks: f64) -> bool {
        let cfg = &self.cfg;
        let counts = match (&self.counts, cfg.turns) {
            (Some(c), TurnMode::Off | TurnMode::Soft(_)) if i < c.paths.len() => c,
            // At most as many candidates as walks.
            _ => return walks > cfg.cull_above as f64,
        };
        let hi = counts.paths[i];
        let lost: u64 = drops
            .iter()
            .map(|&d| counts.max_walks[i - d])
            .fold(0u64, u64::saturating_add);
        let lo = hi.saturating_sub(lost);
        // The first count at or above `lo` that the quirk hits.
        let k = self.quirk_counts.partition_point(|&x| x < lo);
        self.quirk_counts.get(k).is_some_and(|&x| x <= hi)
    }
}

/// How many witness lineages are followed.
const WITNESSES: usize = 32;

/// How many fixed lineages a plan holds.
const FIXED_WITNESSES: usize = 64;

/// Witness lineages fixed once per plan where no turn rule forbids an edge
/// (every configuration but the hard turn constraint): simple paths of the
/// longest route's length from distinct roots spread over the layout.
/// Every route then only sums their bounds, instead of following
/// lineages of its own (which, for most routes, no longer need to start).
/// Random paths score far above the kept candidates, so they almost always
/// serve; where they do not, the route's own [`Witnesses`] are tried.
#[derive(Default)]
pub(crate) struct FixedLineages {
    /// Locations per lineage, `lineages × len`.
    paths: Vec<u32>,
    /// The CSR edge into each location (unused at step 0), `lineages × len`.
    edges: Vec<u32>,
    /// Locations per lineage (0: none).
    len: usize,
}

impl FixedLineages {
    fn new(sg: &SearchGraph<'_>, len: usize) -> FixedLineages {
        let graph = sg.graph;
        let n = graph.len();
        let mut out = FixedLineages {
            len,
            ..FixedLineages::default()
        };
        if n == 0 || len == 0 {
            out.len = 0;
            return out;
        }
        // One lineage at most per block of positions, from the first root
        // of the block with a simple path of `len` locations.
        let block = (n / FIXED_WITNESSES).max(1);
        let mut path = Vec::with_capacity(len);
        let mut edges = Vec::with_capacity(len);
        let mut stack: Vec<usize> = Vec::with_capacity(len);
        for b in (0..n).step_by(block) {
            for p in b..(b + block).min(n) {
                let root = sg.layout.node[p];
                path.clear();
                edges.clear();
                stack.clear();
                path.push(root);
                edges.push(NONE);
                stack.push(0);
                let mut budget = WITNESS_BUDGET;
                while path.len() < len && !path.is_empty() && budget > 0 {
                    budget -= 1;
                    let v = *path.last().expect("not empty");
                    let o = stack.last_mut().expect("not empty");
                    let succ = graph.successors(v);
                    match succ[*o..].iter().position(|s| !path.contains(s)) {
                        Some(k) => {
                            let at = *o + k;
                            *o = at + 1;
                            path.push(succ[at]);
                            edges.push(sg.edge_start[v as usize] + at as u32);
                            stack.push(0);
                        }
                        None => {
                            path.pop();
                            edges.pop();
                            stack.pop();
                        }
                    }
                }
                if path.len() == len {
                    out.paths.extend_from_slice(&path);
                    out.edges.extend_from_slice(&edges);
                    break;
                }
            }
        }
        out
    }
}

/// How many path-tree nodes one witness's depth-first search may visit.
const WITNESS_BUDGET: usize = 256;

/// Witnesses for the floor quirk: a few genuine candidates of the full
/// search with high scores, from distinct roots. They start (lazily, at the
/// first step that needs them) as the deepest-first search along the
/// highest bounds from the roots with the highest bounds, and then follow
/// the successor with the highest bound that can still reach the last
/// step. Their scores are only lower bounds (sums of row bounds and
/// penalties), which is all a witness needs: the quirk drops the full
/// search's worst candidate, so a witness scoring above every kept
/// candidate shows that the drop missed them. A drop can take at most one
/// lineage (they are distinct paths at every step).
#[derive(Default)]
struct Witnesses {
    /// Each lineage's path (oldest first) and score bound; dead ones are
    /// removed.
    paths: Vec<(Vec<u32>, f64)>,
    started: bool,
    /// Scratch: the ways on from one location; per depth of a witness's
    /// depth-first search (reused, so the search allocates nothing).
    ways: Vec<(f64, u32)>,
    pool: Vec<Vec<(f64, u32)>>,
    /// Scratch: the candidate roots (bound, position).
    roots: Vec<(f32, u32)>,
    /// The route's score bounds of the plan's fixed lineages at the steps
    /// so far asked for, one per lineage (extended step by step as asked:
    /// each step reads one row).
    fixed: Vec<f64>,
    /// How many steps `fixed` covers.
    fixed_upto: usize,
}

/// What the witnesses read: the route's bounds, reach rows and turn bits.
struct WitnessCtx<'x, 'a> {
    plan: &'x BoundedPlan<'a>,
    rows: LbRows<'x>,
    /// `len × n`.
    reach: &'x [u16],
    turns: &'x [bool],
    len: usize,
}

impl WitnessCtx<'_, '_> {
    /// The ways on from `v` into step `m`: (penalty + bound, successor) of
    /// every allowed successor not on `path` that can reach the last step.
    fn ways(&self, path: &[u32], v: u32, m: usize, out: &mut Vec<(f64, u32)>) {
        let sg = self.plan.sg;
        let n = sg.graph.len();
        let row = self.rows.get(m);
        let qbit = self.turns.get(m - 1).copied();
        out.clear();
        let e0 = sg.edge_start[v as usize] as usize;
        for (o, &s) in sg.graph.successors(v).iter().enumerate() {
            let Some(pen) = turn_rule(&self.plan.cfg, sg.rules[e0 + o].turn_deg, qbit) else {
                continue;
            };
            let p = sg.layout.pos[s as usize] as usize;
            if (self.reach[m * n + p] as usize) + 1 < self.len || path.contains(&s) {
                continue;
            }
            out.push((pen + f64::from(row.at(p)), s));
        }
    }
}

impl Witnesses {
    fn reset(&mut self) {
        self.started = false;
        self.paths.clear();
        self.fixed_upto = 0;
    }

    /// How many of the plan's fixed lineages score above `score` at step
    /// `i` (strictly, by their bounds). Their bounds are summed up to the
    /// step asked for, one row per step: the search often asks only at a
    /// few early steps, and summing all of a route's steps at once read
    /// 64 × 40 scattered bounds (on Union Square's ES S1, 8 µs of a route's
    /// pruned search of about 50 µs).
    fn fixed_worse_than(&mut self, cx: &WitnessCtx<'_, '_>, i: usize, score: f64) -> usize {
        let fixed = &cx.plan.fixed;
        let len = cx.len;
        if fixed.len < len {
            return 0;
        }
        let sg = cx.plan.sg;
        let lay = &sg.layout;
        let lineages = fixed.paths.len() / fixed.len;
        // (The search asks at rising steps; an earlier one starts over.)
        if i + 1 < self.fixed_upto {
            self.fixed_upto = 0;
        }
        if self.fixed_upto == 0 {
            self.fixed.clear();
            self.fixed.resize(lineages, 0.0);
        }
        for t in self.fixed_upto..=i {
            let row = cx.rows.get(t);
            let qbit = t.checked_sub(1).and_then(|k| cx.turns.get(k).copied());
            for (k, acc) in self.fixed.iter_mut().enumerate() {
                let at = k * fixed.len + t;
                let pen = if t == 0 {
                    0.0
                } else {
                    let angle = sg.rules[fixed.edges[at] as usize].turn_deg;
                    turn_rule(&cx.plan.cfg, angle, qbit).unwrap_or(f64::NEG_INFINITY)
                };
                let p = lay.pos[fixed.paths[at] as usize] as usize;
                *acc += pen + f64::from(row.at(p));
            }
        }
        self.fixed_upto = self.fixed_upto.max(i + 1);
        self.fixed.iter().filter(|&&acc| acc > score).count()
    }

    /// Starts the lineages at step `i` if not yet started.
    fn ensure(&mut self, cx: &WitnessCtx<'_, '_>, i: usize) {
        if self.started {
            return;
        }
        self.started = true;
        let lay = &cx.plan.sg.layout;
        let n = lay.node.len();
        let row0 = cx.rows.get(0);
        let mut roots = std::mem::take(&mut self.roots);
        roots.clear();
        roots.extend(
            (0..n)
                .filter(|&p| cx.reach[p] as usize + 1 >= cx.len)
                .map(|p| (row0.at(p), p as u32)),
        );
        // Roots beyond the best few are seldom reached: select, then sort.
        let order = |a: &(f32, u32), b: &(f32, u32)| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1));
        let head = (4 * WITNESSES).min(roots.len());
        if head < roots.len() {
            roots.select_nth_unstable_by(head, order);
            roots.truncate(head);
        }
        roots.sort_unstable_by(order);
        let mut pool = std::mem::take(&mut self.pool);
        for &(l, p) in &roots {
            if self.paths.len() == WITNESSES {
                break;
            }
            let mut path = vec![lay.node[p as usize]];
            let mut budget = WITNESS_BUDGET;
            if let Some(score) =
                Self::deepen(cx, &mut path, f64::from(l), i, &mut budget, &mut pool)
            {
                self.paths.push((path, score));
            }
        }
        self.roots = roots;
        self.pool = pool;
    }

    /// Extends `path` (score bound `score`) to `i + 1` locations, trying
    /// the highest bounds first; `None` when the budget runs out first.
    fn deepen(
        cx: &WitnessCtx<'_, '_>,
        path: &mut Vec<u32>,
        score: f64,
        i: usize,
        budget: &mut usize,
        pool: &mut Vec<Vec<(f64, u32)>>,
    ) -> Option<f64> {
        let m = path.len();
        if m > i {
            return Some(score);
        }
        if *budget == 0 {
            return None;
        }
        *budget -= 1;
        let v = *path.last().expect("never empty");
        if pool.len() <= m {
            pool.resize_with(m + 1, Vec::new);
        }
        let mut here = std::mem::take(&mut pool[m]);
        cx.ways(path, v, m, &mut here);
        here.sort_unstable_by(|a, b| b.0.total_cmp(&a.0));
        let mut found = None;
        for &(x, s) in &here {
            path.push(s);
            found = Self::deepen(cx, path, score + x, i, budget, pool);
            if found.is_some() {
                break;
            }
            path.pop();
        }
        pool[m] = here;
        found
    }

    /// Extends every started lineage into step `m`; a lineage with no way
    /// on ends.
    fn step(&mut self, cx: &WitnessCtx<'_, '_>, m: usize) {
        if !self.started {
            return;
        }
        let ways = &mut self.ways;
        self.paths.retain_mut(|(path, score)| {
            let v = *path.last().expect("lineages are never empty");
            cx.ways(path, v, m, ways);
            match ways.iter().copied().max_by(|a, b| a.0.total_cmp(&b.0)) {
                Some((x, s)) => {
                    path.push(s);
                    *score += x;
                    true
                }
                None => false,
            }
        });
    }

    /// How many lineages score above `score` (strictly, by their bounds).
    fn worse_than(&self, score: f64) -> usize {
        self.paths.iter().filter(|(_, s)| *s > score).count()
    }
}

fn costs_exact(
    memo: &mut StampMap<f64>,
    model: &dyn CostModel,
    step: usize,
    q: u32,
    v: u32,
) -> f64 {
    let key = key2(step as u32, v);
    if let Some(c) = memo.get(key) {
        return c;
    }
    let c = model.cost(step, q, v);
    memo.insert(key, c);
    c
}

/// The back-pointer of position `p` (one step): the predecessor position
/// and the edge, or `(NONE, NONE)`.
fn pred(lay: &Layout, bp_row: &[u8], p: u32) -> (u32, u32) {
    let code = bp_row[p as usize];
    if code == 0 {
        if p == 0 || lay.chain[p as usize - 1] == NONE {
            return (NONE, NONE);
        }
        (p - 1, lay.chain[p as usize - 1])
    } else {
        let start = lay.exc_in.partition_point(|(e, _)| e.to < p);
        let (e, _) = lay.exc_in[start + code as usize - 1];
        (e.from, e.edge)
    }
}

/// One of 63 bits for location `v` (a multiplicative hash; bit 62 takes
/// two hashes): a path whose bits lack `v`'s cannot contain `v`, so most
/// revisit checks of the pruned search skip their walk up the path (a BSD
/// route on Union Square walked some 14 000 parent links in them). The top
/// bit is [`UNCERTAIN`].
#[inline]
fn loc_bit(v: u32) -> u64 {
    1u64 << (v.wrapping_mul(0x9E37_79B9) >> 26).min(62)
}

/// The path bit of a candidate that the full search may have dropped by
/// the floor quirk (and of its descendants, which inherit their parent's
/// bits).
const UNCERTAIN: u64 = 1 << 63;

/// Whether path bits `bits` mark their candidate [`UNCERTAIN`].
#[inline]
fn uncertain(bits: u64) -> bool {
    bits & UNCERTAIN != 0
}

/// Whether two nodes of one tree (same step) hold the same path.
fn same_path(tree: &Tree, mut a: u32, mut b: u32) -> bool {
    while a != b {
        if a == NONE || b == NONE || tree.loc[a as usize] != tree.loc[b as usize] {
            return false;
        }
        a = tree.parent[a as usize];
        b = tree.parent[b as usize];
    }
    true
}

/// Buffers of the bounded engine (inside [`Workspace`]).
#[derive(Default)]
pub(crate) struct BoundedWs {
    /// Quantised lower bounds, `len × n`, by position (the steps whose row
    /// is not shared), and each step's unit.
    lb: Vec<u16>,
    lb_units: Vec<f32>,
    /// One row of bounds before quantising.
    row_tmp: Vec<f32>,
    /// Bounds of an edge-cost model's edges at one step.
    edge_tmp: Vec<f32>,
    /// Per step: the shared row's slot, or [`NONE`] (the row is in `lb`).
    slots: Vec<u32>,
    /// `g_i` rounded up to `f32`, `len × n`.
    g: Vec<f32>,
    /// The last step a walk from here can reach (turn rules kept), `len × n`.
    reach: Vec<u16>,
    /// Per tree node: the [`loc_bit`]s of its path's locations, and
    /// [`UNCERTAIN`].
    path_bits: Vec<u64>,
    /// Viterbi back-pointer codes, `len × n`.
    bp: Vec<u8>,
    fa: Vec<f32>,
    fb: Vec<f32>,
    qs: Vec<u8>,
    cands: Vec<(f32, u32)>,
    cand_start: Vec<usize>,
    /// Walk counts per step (upper bounds of the full candidate counts).
    walks_n: Vec<f64>,
    /// Chunk minima (scratch of the Viterbi pass's selection).
    mins: Vec<f32>,
    ca: Vec<f64>,
    cb: Vec<f64>,
    /// (plan id, length) whose route-independent reach and walk rows are held.
    static_rows: Option<(u64, usize)>,
    /// Per step: `U_i`, lowered to the route's own score where that is
    /// smaller (unless the top candidates are recorded).
    u: Vec<f64>,
    /// Per step: `δ_i`, the last step cost of the candidate that sets `U_i`
    /// (0 where unknown, and always 0 unless [`BoundedPlan::ties`]): ties at
    /// `U_i` whose last step cost less come after it.
    du: Vec<f64>,
    exact: ExactCosts,
    /// Viterbi walks materialised in `ub_tree` (node or [`NONE`]).
    walks: StampMap<u32>,
    ub_tree: Tree,
    beam: Vec<u32>,
    /// The beam's steps one on, and the locations whose costs they still
    /// need, with those costs ([`BoundedPlan::extend_beam`]).
    beam_steps: Vec<BeamStep>,
    beam_locs: Vec<u32>,
    beam_costs: Vec<f64>,
    pool_ub: Vec<u32>,
    cur: Vec<u32>,
    next: Vec<u32>,
    /// Steps at which the floor quirk may have dropped a candidate.
    drops: Vec<usize>,
    witnesses: Witnesses,
    top: Vec<u32>,
}

impl BoundedWs {
    fn prepare(&mut self, n: usize, len: usize) {
        let cells = n * len;
        self.lb.resize(cells, 0);
        self.lb_units.resize(len, 0.0);
        self.g.resize(cells, 0.0);
        self.reach.resize(cells, 0);
        self.bp.resize(cells, 0);
        for v in [&mut self.fa, &mut self.fb] {
            v.resize(n, 0.0);
        }
    }
}

/// Exact step costs of one route: memos by (step, location) and, for
/// edge-cost models, by (step, CSR edge).
#[derive(Default)]
struct ExactCosts {
    memo: StampMap<f64>,
    edge: StampMap<f64>,
}

/// An edge-cost model's edges in the order the dense passes bound them:
/// first one edge into each position, in position order (so that its
/// bounds are the row), then the positions' other in-edges.
#[derive(Default)]
struct EdgeBoundOrder {
    /// Source and target locations (a position without in-edges gets a
    /// stand-in, its bound then overwritten with `+∞`).
    from: Vec<u32>,
    to: Vec<u32>,
    /// Positions without in-edges.
    no_in: Vec<u32>,
    /// The target position of each edge after the first `n`.
    extra_to: Vec<u32>,
}

impl EdgeBoundOrder {
    fn new(lay: &Layout, from: &[u32], to: &[u32]) -> EdgeBoundOrder {
        let n = lay.node.len();
        let mut first = vec![NONE; n];
        let mut ord = EdgeBoundOrder::default();
        let mut extra_from = Vec::new();
        for (e, (&u, &v)) in from.iter().zip(to).enumerate() {
            let p = lay.pos[v as usize] as usize;
            if first[p] == NONE {
                first[p] = e as u32;
            } else {
                extra_from.push(u);
                ord.extra_to.push(p as u32);
            }
        }
        for (p, &e) in first.iter().enumerate() {
            let v = lay.node[p];
            if e == NONE {
                ord.no_in.push(p as u32);
                ord.from.push(v);
            } else {
                ord.from.push(from[e as usize]);
            }
            ord.to.push(v);
        }
        ord.from.extend(extra_from);
        ord.to
            .extend(ord.extra_to.iter().map(|&p| lay.node[p as usize]));
        ord
    }
}

/// A [`StampMap`] or pair-row key from two numbers (a step and a
/// location or edge, or two query locations).
#[inline]
fn key2(hi: u32, lo: u32) -> u64 {
    (u64::from(hi) << 32) | u64::from(lo)
}

/// A small open-addressing map from `u64` keys, cleared in O(1) by a
/// generation stamp.
pub(crate) struct StampMap<V> {
    keys: Vec<u64>,
    vals: Vec<V>,
    stamp: Vec<u32>,
    generation: u32,
    len: usize,
}

impl<V> Default for StampMap<V> {
    fn default() -> Self {
        StampMap {
            keys: Vec::new(),
            vals: Vec::new(),
            stamp: Vec::new(),
            generation: 1,
            len: 0,
        }
    }
}

impl<V: Copy + Default> StampMap<V> {
    fn reset(&mut self) {
        self.generation = self.generation.wrapping_add(1);
        if self.generation == 0 {
            self.stamp.fill(0);
            self.generation = 1;
        }
        self.len = 0;
        if self.keys.is_empty() {
            self.grow(1 << 10);
        }
    }

    fn grow(&mut self, cap: usize) {
        let old: Vec<(u64, V)> = (0..self.keys.len())
            .filter(|&i| self.stamp[i] == self.generation)
            .map(|i| (self.keys[i], self.vals[i]))
            .collect();
        self.keys = vec![0; cap];
        self.vals = vec![V::default(); cap];
        self.stamp = vec![0; cap];
        self.len = 0;
        for (k, v) in old {
            self.insert(k, v);
        }
    }

    #[inline]
    fn slot(&self, k: u64) -> usize {
        (k.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 32) as usize & (self.keys.len() - 1)
    }

    fn get(&self, k: u64) -> Option<V> {
        let mask = self.keys.len() - 1;
        let mut i = self.slot(k);
        while self.stamp[i] == self.generation {
            if self.keys[i] == k {
                return Some(self.vals[i]);
            }
            i = (i + 1) & mask;
        }
        None
    }

    fn insert(&mut self, k: u64, v: V) {
        if 2 * (self.len + 1) > self.keys.len() {
            self.grow(self.keys.len() * 2);
        }
        let mask = self.keys.len() - 1;
        let mut i = self.slot(k);
        while self.stamp[i] == self.generation {
            if self.keys[i] == k {
                self.vals[i] = v;
                return;
            }
            i = (i + 1) & mask;
        }
        self.stamp[i] = self.generation;
        self.keys[i] = k;
        self.vals[i] = v;
        self.len += 1;
    }
}

// ---------------------------------------------------------------------
// Dense passes. Each has a portable body (`#[inline(always)]`) and, on
// x86-64, an AVX2+FMA copy chosen at run time.

dispatch!(viterbi, viterbi_avx2, viterbi_body, (plan: &BoundedPlan<'_>, b: &mut BoundedWs, n: usize, until: usize, k: usize));
dispatch!(backward, backward_avx2, backward_body, (plan: &BoundedPlan<'_>, b: &mut BoundedWs, n: usize, len: usize, dynamic: bool));

/// The `k` smallest finite values of `row` with their positions, ascending
/// (ties by position), appended to `out`. The `k`-th smallest of the
/// minima of 64-value chunks is a threshold with at least `k` values at or
/// below it, and only the chunks whose minimum is below it are read again.
#[inline(always)]
fn smallest(row: &[f32], k: usize, out: &mut Vec<(f32, u32)>, mins: &mut Vec<f32>) {
    const CHUNK: usize = 64;
    if k == 0 {
        return;
    }
    mins.clear();
    for chunk in row.chunks(CHUNK) {
        let mut acc = [f32::INFINITY; 8];
        let mut it = chunk.chunks_exact(8);
        for c in &mut it {
            for j in 0..8 {
                acc[j] = if c[j] < acc[j] { c[j] } else { acc[j] };
            }
        }
        let mut mn = acc
            .iter()
            .fold(f32::INFINITY, |a, &x| if x < a { x } else { a });
        for &x in it.remainder() {
            if x < mn {
                mn = x;
            }
        }
        mins.push(mn);
    }
    let thresh = if mins.len() > k {
        // The minima are read again in chunk order below, so the selection
        // works on a copy appended after them (no allocation per step).
        let half = mins.len();
        mins.extend_from_within(..half);
        let (_, t, _) = mins[half..].select_nth_unstable_by(k - 1, f32::total_cmp);
        let t = *t;
        mins.truncate(half);
        t
    } else {
        f32::INFINITY
    };
    let start = out.len();
    for (ci, &mn) in mins.iter().enumerate() {
        if !(mn <= thresh && mn.is_finite()) {
            continue;
        }
        // Eight at a time: one compare of the vector says whether any lane
        // is a candidate (most groups hold none).
        let base = ci * CHUNK;
        let chunk = &row[base..(base + CHUNK).min(row.len())];
        let mut groups = chunk.chunks_exact(8);
        let mut at = base;
        for g in &mut groups {
            if g.iter().fold(false, |a, &x| a | (x <= thresh)) {
                for (j, &x) in g.iter().enumerate() {
                    if x <= thresh && x.is_finite() {
                        out.push((x, (at + j) as u32));
                    }
                }
            }
            at += 8;
        }
        for (j, &x) in groups.remainder().iter().enumerate() {
            if x <= thresh && x.is_finite() {
                out.push((x, (at + j) as u32));
            }
        }
    }
    out[start..].sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    out.truncate(start + k.min(out.len() - start));
}

/// The Viterbi step along the edges outside the chains: `fb[to]` improves
/// to `fa[from] + pen + li[to]` with its back-pointer code. Plain slices in
/// structure-of-arrays form, so nothing is reloaded per edge.
#[inline(always)]
fn other_in_edges(
    soa: &ExcSoa,
    pen: &[f32],
    fa: &[f32],
    li: QRow<'_>,
    fb: &mut [f32],
    bp: &mut [u8],
) {
    let m = soa.from.len();
    let (from, to, code, pen) = (&soa.from[..m], &soa.to[..m], &soa.code[..m], &pen[..m]);
    for k in 0..m {
        let t = to[k] as usize;
        let val = (fa[from[k] as usize] + pen[k]) + li.at(t);
        // Branch-free (whether an edge improves is a coin toss): a mask
        // selects the code, `min` the value.
        let cur = fb[t];
        let mask = u8::from(val < cur).wrapping_neg();
        bp[t] = (code[k] & mask) | (bp[t] & !mask);
        fb[t] = val.min(cur);
    }
}

/// The bound tree's child of `parent` at `s`, its `o`-th successor, for a
/// step of penalty `pen` and cost `d`: scored as the search scores it.
#[inline]
fn ub_child(tree: &mut Tree, parent: u32, (o, s): (u8, u32), pen: f64, d: f64) -> u32 {
    let sc = tree.score[parent as usize] + if pen != 0.0 { pen + d } else { d };
    tree.push(s, parent, sc, o)
}

/// A step of [`BoundedPlan::extend_beam`]: from beam node `parent` to
/// `to`, its `o`-th successor, paying `pen`, at exact cost `cost`.
#[derive(Clone, Copy)]
struct BeamStep {
    parent: u32,
    o: u8,
    to: u32,
    pen: f64,
    cost: BeamCost,
}

/// Where a [`BeamStep`]'s exact cost comes from: the memo, or the `k`-th
/// of the locations asked together.
#[derive(Clone, Copy)]
enum BeamCost {
    Memo(f64),
    Asked(usize),
}

/// [`Layout::exc_in`] as separate arrays (source, target, code) for the
/// Viterbi pass, and [`Layout::exc`] (source, target) for the backward pass.
#[derive(Default)]
struct ExcSoa {
    from: Vec<u32>,
    to: Vec<u32>,
    code: Vec<u8>,
}

/// The Viterbi walks feed [`BoundedPlan::upper_bounds`] at every
/// `WALK_EVERY`-th step (and the last it reaches); the beam carries them
/// over the steps between. Selecting the best end positions costs more than the rest of a
/// step's Viterbi pass, and the beam's candidates one step on bound `U`
/// almost as well: on Union Square at 2 the kept candidates grow 4 % (ES S1)
/// to 17 % (BSD) and a route's search takes 9–13 % less time; at 3 the
/// growth (28 %, 33 %) eats the gain.
const WALK_EVERY: usize = 2;

/// Forward Viterbi over the lower bounds (walks, hard turns respected) for
/// the steps before `until`: back-pointers and the `k` best end positions
/// of step 0, of every [`WALK_EVERY`]-th step and of the last (none at the
/// others).
#[inline(always)]
fn viterbi_body(plan: &BoundedPlan<'_>, b: &mut BoundedWs, n: usize, until: usize, k: usize) {
    let BoundedWs {
        lb,
        lb_units,
        slots,
        bp,
        fa,
        fb,
        qs,
        cands,
        cand_start,
        mins,
        ..
    } = b;
    cands.clear();
    cand_start.clear();
    cand_start.push(0);
    let rows = plan.lb_rows((lb, lb_units), slots, n);
    let row0 = rows.get(0);
    for (f, &q) in fa.iter_mut().zip(row0.q) {
        *f = decode(q, row0.unit);
    }
    smallest(fa, k, cands, mins);
    cand_start.push(cands.len());
    for i in 1..until {
        let qk = qs[i - 1] as usize;
        let pen = &plan.chain_pen32[qk][..n];
        let li = rows.get(i);
        let (lq, unit) = (&li.q[..n], li.unit);
        let bpi = &mut bp[i * n..(i + 1) * n];
        fb[0] = f32::INFINITY;
        viterbi_chain(&mut fb[1..n], (&fa[..n - 1], &pen[..n - 1], &lq[1..]), unit);
        fb[0] += li.at(0);
        bpi.fill(0);
        other_in_edges(
            &plan.exc_in_soa,
            &plan.exc_in_pen32[qk],
            &fa[..n],
            li,
            &mut fb[..n],
            bpi,
        );
        if i % WALK_EVERY == 0 || i + 1 == until {
            smallest(fb, k, cands, mins);
        }
        cand_start.push(cands.len());
        std::mem::swap(fa, fb);
    }
}

/// Walk counts per step (upper bounds of the full search's candidate
/// counts, hard turns respected) into `walks_n`.
fn walk_counts(plan: &BoundedPlan<'_>, b: &mut BoundedWs, n: usize, len: usize) {
    let lay = &plan.sg.layout;
    let BoundedWs {
        qs,
        walks_n,
        ca,
        cb,
        ..
    } = b;
    walks_n.clear();
    walks_n.push(n as f64);
    ca.clear();
    ca.resize(n, 1.0);
    cb.resize(n, 0.0);
    for i in 1..len {
        let qk = qs[i - 1] as usize;
        let allow = &plan.chain_allow[qk];
        cb[0] = 0.0;
        for ((o, &c), &al) in cb[1..n].iter_mut().zip(&ca[..n - 1]).zip(&allow[..n - 1]) {
            *o = if al != 0 { c } else { 0.0 };
        }
        for (e, &al) in lay.exc.iter().zip(&plan.exc_allow[qk]) {
            if al {
                cb[e.to as usize] += ca[e.from as usize];
            }
        }
        let mut acc = [0.0f64; 8];
        let mut it = cb.chunks_exact(8);
        for c in &mut it {
            for j in 0..8 {
                acc[j] += c[j];
            }
        }
        walks_n.push(acc.iter().sum::<f64>() + it.remainder().iter().sum::<f64>());
        std::mem::swap(ca, cb);
    }
}

dispatch!(viterbi_chain, viterbi_chain_avx2, viterbi_chain_body, (out: &mut [f32], rows: (&[f32], &[f32], &[u16]), unit: f32));

/// The Viterbi step along the chain edges: `f_i(p+1) = f_{i−1}(p) + pen(p) +
/// L(p+1)`. Apart, like [`backward_chain`], so that it is vectorised.
#[inline(always)]
fn viterbi_chain_body(out: &mut [f32], (fa, pen, lq): (&[f32], &[f32], &[u16]), unit: f32) {
    for (((o, &f), &pe), &l) in out.iter_mut().zip(fa).zip(pen).zip(lq) {
        *o = (f + pe) + decode(l, unit);
    }
}

dispatch!(backward_chain, backward_chain_avx2, backward_chain_body, (out: &mut [f32], rows: (&[f32], &[u16], &[f32]), unit: f32, ui: f32, eps: f32));

/// The backward step along the chain edges: `g_i(p) = max(U_i, g_{i+1}(p+1)
/// − L(p+1) − pen(p) + eps)`. A function of its own (inline, the loop is not
/// vectorised).
#[inline(always)]
fn backward_chain_body(
    out: &mut [f32],
    (g1, lq, pen): (&[f32], &[u16], &[f32]),
    unit: f32,
    ui: f32,
    eps: f32,
) {
    for (((o, &gx), &l), &pe) in out.iter_mut().zip(g1).zip(lq).zip(pen) {
        *o = above(step_back(gx, decode(l, unit), pe, eps), ui);
    }
}

/// One backward step's value over an edge into a position: its `g`, less
/// its cost and the edge's penalty (rounded down), plus `eps`, in this
/// order (the rounding [`backward_body`]'s margin covers). The one formula
/// of the dense and chain steps.
#[inline(always)]
fn step_back(g1: f32, cost: f32, pen_dn: f32, eps: f32) -> f32 {
    ((g1 - cost) - pen_dn) + eps
}

/// `v`, or the floor `f` where `v` is not above it (also where `v` is NaN,
/// `∞ − ∞`).
#[inline(always)]
fn above(v: f32, f: f32) -> f32 {
    if v > f { v } else { f }
}

/// The backward max-plus pass (`g`, in `f32`, kept above the exact values)
/// and the reach rows.
///
/// Costs and penalties are non-negative, so a value that can beat `U_i ≥ 0`
/// is at most the largest `g`, itself hardly above the largest `U`; each
/// `f32` step then errs by at most two half-ulps of that, and `eps` (2⁻²⁰
/// of it, over 8 times the error) added to every value keeps `g` an upper
/// bound. Penalties are rounded down, since they are subtracted.
#[inline(always)]
fn backward_body(plan: &BoundedPlan<'_>, b: &mut BoundedWs, n: usize, len: usize, dynamic: bool) {
    let lay = &plan.sg.layout;
    let BoundedWs {
        lb,
        lb_units,
        slots,
        g,
        reach,
        qs,
        u,
        du,
        ..
    } = b;
    let rows = plan.lb_rows((lb, lb_units), slots, n);
    // No pruning at or before the last step whose U is unknown.
    let inf_until = u.iter().rposition(|x| !x.is_finite());
    let last = len - 1;
    if dynamic {
        reach[last * n..].fill(last as u16);
    }
    let umax = u
        .iter()
        .filter(|x| x.is_finite())
        .fold(0.0f64, |a, &x| a.max(x));
    let eps = (umax * 1.01 / 1_048_576.0) as f32 + f32::MIN_POSITIVE;
    let up = |x: f64| {
        let f = x as f32;
        if f64::from(f) < x { f.next_up() } else { f }
    };
    let finite_last = inf_until.is_none_or(|k| k < last);
    if finite_last {
        let ui = up(u[last]);
        let gl = &mut g[last * n..];
        match tie_floor(rows.get(last), ui, du[last]) {
            Some(fl) => gl
                .iter_mut()
                .zip(rows.get(last).q)
                .for_each(|(o, &q)| *o = fl.at(q)),
            None => gl.fill(ui),
        }
    } else {
        g[last * n..].fill(f32::INFINITY);
    }
    for i in (0..last).rev() {
        let qk = qs[i] as usize;
        let here = i as u16;
        if dynamic {
            let (lo, hi) = reach.split_at_mut((i + 1) * n);
            let (ri, rn) = (&mut lo[i * n..], &hi[..n]);
            let allow = &plan.chain_allow[qk];
            for ((o, &nx), &al) in ri[..n - 1].iter_mut().zip(&rn[1..]).zip(&allow[..n - 1]) {
                *o = if al != 0 { nx } else { here };
            }
            ri[n - 1] = here;
            for (e, &al) in lay.exc.iter().zip(&plan.exc_allow[qk]) {
                let nx = rn[e.to as usize];
                let f = e.from as usize;
                if al && nx > ri[f] {
                    ri[f] = nx;
                }
            }
        }
        if inf_until.is_some_and(|k| i <= k) {
            g[i * n..(i + 1) * n].fill(f32::INFINITY);
            continue;
        }
        let ui = up(u[i]);
        let floor = tie_floor(rows.get(i), ui, du[i]);
        let l1 = rows.get(i + 1);
        let (lq, unit) = (&l1.q[..n], l1.unit);
        let pen = &plan.chain_pen_dn[qk][..n];
        let (lo, hi) = g.split_at_mut((i + 1) * n);
        let (gi, g1) = (&mut lo[i * n..], &hi[..n]);
        let chain = (&g1[1..n], &lq[1..n], &pen[..n - 1]);
        match floor {
            Some(fl) => {
                backward_chain_ties(&mut gi[..n - 1], chain, unit, fl, eps);
                gi[n - 1] = fl.at(fl.row.q[n - 1]);
            }
            None => {
                backward_chain(&mut gi[..n - 1], chain, unit, ui, eps);
                gi[n - 1] = ui;
            }
        }
        let soa = &plan.exc_soa;
        let m = soa.from.len();
        let (from, to, epen) = (&soa.from[..m], &soa.to[..m], &plan.exc_pen_dn[qk][..m]);
        for k in 0..m {
            let t = to[k] as usize;
            let v = step_back(g1[t], decode(lq[t], unit), epen[k], eps);
            let f = from[k] as usize;
            // Branch-free, and it ignores a NaN `v` (∞ − ∞); `g` itself is
            // never NaN.
            gi[f] = above(v, gi[f]);
        }
    }
}

/// `g_i`'s floor where ties at `U_i` are split by `δ_i > 0`
/// ([`BoundedPlan::ties`]): `U_i − 1` at a position whose step cost (exact,
/// from `row`) is below `δ_i`, else `U_i`. A candidate there scoring `U_i`
/// comes after the one that sets `U_i` (its parent scores more, and the
/// authors' order compares the parents next), and with integer costs nothing
/// scores between `U_i − 1` and `U_i`.
#[derive(Clone, Copy)]
struct TieFloor<'x> {
    row: QRow<'x>,
    ui: f32,
    di: f32,
}

impl TieFloor<'_> {
    /// The floor at a position of step cost code `q`.
    #[inline(always)]
    fn at(&self, q: u16) -> f32 {
        if decode(q, self.row.unit) >= self.di {
            self.ui
        } else {
            self.ui - 1.0
        }
    }
}

/// The [`TieFloor`] of step `i`, or `None` (the floor is `U_i`) where
/// `δ_i = 0`.
fn tie_floor(row: QRow<'_>, ui: f32, di: f64) -> Option<TieFloor<'_>> {
    // `δ_i` is an integer (a difference of integer scores).
    (di > 0.0).then_some(TieFloor {
        row,
        ui,
        di: di as f32,
    })
}

dispatch!(backward_chain_ties, backward_chain_ties_avx2, backward_chain_ties_body, (out: &mut [f32], rows: (&[f32], &[u16], &[f32]), unit: f32, floor: TieFloor<'_>, eps: f32));

/// [`backward_chain`] with a [`TieFloor`] in place of `U_i`.
#[inline(always)]
fn backward_chain_ties_body(
    out: &mut [f32],
    (g1, lq, pen): (&[f32], &[u16], &[f32]),
    unit: f32,
    floor: TieFloor<'_>,
    eps: f32,
) {
    let own = &floor.row.q[..out.len()];
    for ((((o, &gx), &l), &pe), &q) in out.iter_mut().zip(g1).zip(lq).zip(pen).zip(own) {
        *o = above(step_back(gx, decode(l, unit), pe, eps), floor.at(q));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::localise::golden::Location;

    fn graph(succ: &[Vec<u32>]) -> AreaGraph {
        let locations = (0..succ.len())
            .map(|v| Location {
                yaw_deg: (v * 37 % 360) as i32,
                highway: false,
                lat_lon: None,
            })
            .collect();
        AreaGraph::new(locations, succ)
    }

    #[test]
    fn fixed_lineages_are_simple_paths_from_distinct_roots() {
        // A ring of 200 with chords and a dead-end spur: depth-first
        // searches must back out of the spur and never revisit.
        let n = 210u32;
        let mut succ: Vec<Vec<u32>> = (0..n).map(|v| vec![(v + 1) % 200]).collect();
        for v in (0..200).step_by(7) {
            succ[v as usize].insert(0, 200 + v % 10);
        }
        for v in 200..n {
            succ[v as usize] = if v < 209 { vec![v + 1] } else { vec![] };
        }
        let g = graph(&succ);
        let sg = SearchGraph::new(&g, 40);
        let fixed = FixedLineages::new(&sg, 40);
        assert_eq!(fixed.len, 40);
        let count = fixed.paths.len() / 40;
        assert!(count >= 32, "only {count} lineages");
        let mut roots = std::collections::HashSet::new();
        for (path, edges) in fixed.paths.chunks(40).zip(fixed.edges.chunks(40)) {
            assert!(roots.insert(path[0]), "root {} twice", path[0]);
            let distinct: std::collections::HashSet<_> = path.iter().collect();
            assert_eq!(distinct.len(), 40, "not simple: {path:?}");
            for t in 1..40 {
                let (v, e) = (path[t - 1], edges[t] as usize);
                let o = e - sg.edge_start[v as usize] as usize;
                assert_eq!(g.successors(v)[o], path[t], "edge {t} of {path:?}");
            }
        }
    }

    #[test]
    fn no_fixed_lineages_where_no_path_is_long_enough() {
        let succ: Vec<Vec<u32>> = (0..10u32)
            .map(|v| if v < 9 { vec![v + 1] } else { vec![] })
            .collect();
        let g = graph(&succ);
        let sg = SearchGraph::new(&g, 12);
        assert!(FixedLineages::new(&sg, 12).paths.is_empty());
        assert_eq!(FixedLineages::new(&sg, 10).paths.len(), 10);
    }
}
