//! The hard turn constraint's straight prefix, listed once for every route.
//!
//! Under the authors' hard constraint (`--turns`), a candidate survives a
//! step only if its turn bit equals the query's. Most query steps go
//! straight (bit 0), and until a query first turns, its candidates are the
//! same paths for every route: the simple paths whose every step goes
//! straight, less the few the culling formula's floor quirk drops. On
//! Union Square at 30° half the routes first turn by step 9, and these
//! prefixes hold 94 % of the tree engine's candidates.
//!
//! A [`StraightForest`] lists those paths once per evaluation, level by
//! level (level `i`: paths of `i + 1` locations) in the authors' generation
//! order. A route then only scores each level (one pass: parent score plus
//! step cost), culls and selects its top-k there, and hands the candidates
//! of its first turning step to the tree engine
//! ([`super::search::search_route_prefixed`]), which goes on as before.
//! The ranks and top candidates are exactly the tree engine's.

use std::cmp::Ordering;
use std::collections::HashMap;

use super::search::{
    CostModel, EdgeRows, NONE, Query, Rank, SearchConfig, SearchGraph, StepBufs, StepCosts, Tree,
    TurnMode, full_row, offer_top,
};
use super::spare::Spare;

/// The most nodes a forest holds (13 bytes each); a route goes on in the
/// tree engine below the deepest level kept.
const FOREST_NODES: usize = 4 << 20;

/// The score of a node that culling dropped, and so of its descendants
/// (real scores are finite: costs are, and straight steps carry no
/// penalty). Above every threshold, so the top-k scan passes it over.
const DEAD: f64 = f64::INFINITY;

/// The straight simple paths of a graph under one turn threshold (see the
/// module documentation).
pub struct StraightForest {
    levels: Vec<Level>,
    /// The graph's edges (the width of an edge row).
    edges: usize,
    /// Exact cost rows of the query locations that several routes'
    /// prefixes share ([`StraightForest::share_rows`]).
    shared: Option<SharedRows>,
}

/// Whole exact cost rows, computed once for an evaluation.
struct SharedRows {
    /// Per location, its row's index, or [`NONE`] (a location-cost model).
    slot: Vec<u32>,
    /// Per pair of consecutive query locations, its edge row's index (an
    /// edge-cost model's steps after the first).
    pair_slot: HashMap<(u32, u32), u32>,
    /// Values per row: locations, or edges for pair rows.
    width: usize,
    /// `rows × width` costs.
    rows: Vec<f64>,
}

/// The most bytes of [`SharedRows`] (888 location rows, 36 MB, on Union
/// Square; 805 edge rows, 35 MB, for AR).
const SHARED_ROW_BYTES: usize = 64 << 20;

/// The shared rows' buffer of the last evaluation that dropped its forest,
/// for the next one.
static SPARE_ROWS: Spare<f64> = Spare::new(SHARED_ROW_BYTES);

impl Drop for SharedRows {
    fn drop(&mut self) {
        SPARE_ROWS.give(&mut self.rows);
    }
}

/// How many prefixes must score a query location for its row to be
/// shared. A shared row costs one computation for the evaluation and one
/// read from memory per use, against one computation per use (from the
/// cache): at two uses that saves nothing (measured on Union Square:
/// `--method fused --turns 30` took 161–169 ms sharing 1 472 rows, 154–155
/// ms at three uses with 818 rows, 182–185 ms sharing none; ES alike 96–108
/// ms in each).
const SHARED_ROW_USES: u32 = 3;

/// The paths of one length, in generation order: by parent (an index into
/// the level above, non-decreasing), then by successor order.
#[derive(Default)]
struct Level {
    /// Unused at level 0.
    parent: Vec<u32>,
    loc: Vec<u32>,
    /// The successor number of the last step (the tree's `ord`).
    ord: Vec<u8>,
    /// The CSR edge of the last step (unused at level 0).
    edge: Vec<u32>,
    /// The turning steps (turn bit 1) out of this level's nodes that the
    /// step rule allows, as (node, successor number) in generation order:
    /// where a query first turns, its candidates are these steps, the same
    /// for every route. `None` where they were not listed.
    turning: Option<Vec<(u32, u8)>>,
}

/// A route's buffers for the forest (kept in the search workspace).
#[derive(Default)]
pub(crate) struct ForestWs {
    /// Each level's scores, for the levels the route covers.
    score: Vec<Vec<f64>>,
    /// One level's step costs, where it takes no whole row.
    costs: Vec<f64>,
    /// Whether culling has dropped anything. A dropped node's score is set
    /// to [`DEAD`], which its descendants' sums then carry: no flags to
    /// pass down the levels.
    any_dead: bool,
    /// Scratch: a level's live nodes, for culling; the top-k.
    alive: Vec<u32>,
    top: Vec<u32>,
    /// Per level, the node last copied into the tree and its tree id.
    last: Vec<(u32, u32)>,
}

impl StraightForest {
    /// Lists the straight paths of `sg` up to its route length, or `None`
    /// unless `cfg` is the hard turn constraint.
    pub fn new(sg: &SearchGraph<'_>, cfg: &SearchConfig) -> Option<StraightForest> {
        let graph = sg.graph();
        let n = graph.len();
        if cfg.turns != TurnMode::Hard || n == 0 || sg.max_len() == 0 {
            return None;
        }
        let mut levels = vec![Level {
            parent: vec![NONE; n],
            loc: (0..n as u32).collect(),
            ord: vec![0; n],
            edge: vec![NONE; n],
            turning: None,
        }];
        let mut total = n;
        for i in 1..sg.max_len() {
            let prev = &levels[i - 1];
            let mut next = Level::default();
            let mut turning = Vec::new();
            for (j, &v) in prev.loc.iter().enumerate() {
                let e0 = sg.edge_start[v as usize] as usize;
                for (o, &s) in graph.successors(v).iter().enumerate() {
                    // A straight or a turning step (bit 0 or 1) out of a
                    // node of level i − 1, which has i locations.
                    let revisits = || on_path(&levels, i - 1, j as u32, s);
                    if sg
                        .step_rule(e0 + o, i, cfg, Some(false), revisits)
                        .is_none()
                    {
                        // (Under the hard constraint an allowed step costs
                        // no penalty.)
                        let revisits = || on_path(&levels, i - 1, j as u32, s);
                        if sg.step_rule(e0 + o, i, cfg, Some(true), revisits) == Some(0.0) {
                            turning.push((j as u32, o as u8));
                        }
                        continue;
                    }
                    next.parent.push(j as u32);
                    next.loc.push(s);
                    next.ord.push(o as u8);
                    next.edge.push((e0 + o) as u32);
                }
            }
            levels[i - 1].turning = Some(turning);
            total += next.loc.len();
            if next.loc.is_empty() || total > FOREST_NODES {
                break;
            }
            levels.push(next);
        }
        Some(StraightForest {
            levels,
            edges: graph.edge_count(),
            shared: None,
        })
    }

    /// Computes once the exact rows of the query locations that
    /// [`SHARED_ROW_USES`] or more of `routes`' prefixes (with their turn
    /// bits `turns`) score, the step into the tree engine included
    /// ([`Self::scored`]), for a step-free cost model
    /// ([`CostModel::step_free`]); the most used first, up to
    /// [`SHARED_ROW_BYTES`]. On Union Square at 30° the 500 prefixes score
    /// 6 406 rows of 2 893 locations, and 888 shared rows serve 3 709 of
    /// them. The values are those of each route's own rows.
    ///
    /// An edge-cost model ([`CostModel::edge_costs`]) shares instead the
    /// edge rows (`edge_rows`, if they are step-free) of the pairs of
    /// consecutive query locations that as many prefixes score: for AR on
    /// Union Square, 805 rows serve 3 268 of 5 906 steps.
    pub fn share_rows(
        mut self,
        cost: &dyn CostModel,
        edge_rows: Option<&dyn EdgeRows>,
        routes: &[Vec<u32>],
        turns: &[Vec<bool>],
    ) -> Self {
        use rayon::prelude::*;
        let n = self.levels[0].loc.len();
        if cost.edge_costs() {
            return match edge_rows.filter(|r| r.step_free()) {
                Some(rows) => self.share_edge_rows(rows, routes, turns),
                None => self,
            };
        }
        if !cost.step_free() || cost.all_zero() {
            return self;
        }
        // Counted by class: the locations of one share a row.
        let class = |q: u32| cost.query_class(q) as usize;
        let mut uses = vec![0u32; n];
        for (route, bits) in routes.iter().zip(turns) {
            for &q in self.scored(route, bits) {
                uses[class(q)] += 1;
            }
        }
        let qs = most_used((0..n as u32).map(|q| (q, uses[q as usize])), n);
        if qs.is_empty() {
            return self;
        }
        let mut rows = SPARE_ROWS.take(qs.len() * n);
        rows.par_chunks_mut(n)
            .zip(&qs)
            .for_each_init(Vec::new, |buf, (out, &q)| {
                full_row(cost, 0, q, buf, n);
                out.copy_from_slice(buf);
            });
        let mut slot = vec![NONE; n];
        for (k, &q) in qs.iter().enumerate() {
            slot[q as usize] = k as u32;
        }
        for q in 0..n as u32 {
            slot[q as usize] = slot[class(q)];
        }
        self.shared = Some(SharedRows {
            slot,
            pair_slot: HashMap::new(),
            width: n,
            rows,
        });
        self
    }

    /// [`Self::share_rows`] for an edge-cost model: the edge rows of the
    /// pairs `(route[i − 1], route[i])` of prefix steps `i ≥ 1`.
    fn share_edge_rows(
        mut self,
        edge_rows: &dyn EdgeRows,
        routes: &[Vec<u32>],
        turns: &[Vec<bool>],
    ) -> Self {
        use rayon::prelude::*;
        let width = self.edges;
        let mut uses: HashMap<(u32, u32), u32> = HashMap::new();
        for (route, bits) in routes.iter().zip(turns) {
            for w in self.scored(route, bits).windows(2) {
                *uses.entry((w[0], w[1])).or_default() += 1;
            }
        }
        let pairs = most_used(uses.into_iter(), width);
        if pairs.is_empty() {
            return self;
        }
        let mut rows = SPARE_ROWS.take(pairs.len() * width);
        rows.par_chunks_mut(width)
            .zip(&pairs)
            .for_each(|(out, &(q_prev, q))| edge_rows.row(1, q_prev, q, out));
        let pair_slot = pairs
            .iter()
            .enumerate()
            .map(|(k, &pair)| (pair, k as u32))
            .collect();
        self.shared = Some(SharedRows {
            slot: Vec::new(),
            pair_slot,
            width,
            rows,
        });
        self
    }

    /// The query locations of `route` (turn bits `bits`) whose rows its
    /// prefix scores: those of the prefix and of the step into the tree
    /// engine.
    fn scored<'r>(&self, route: &'r [u32], bits: &[bool]) -> &'r [u32] {
        let m = self.prefix_len(Query { route, turns: bits });
        &route[..(m + 1).min(route.len())]
    }

    /// The shared exact row of step `i` of `query`, if there is one, and
    /// whether it is indexed by edge (else by location).
    fn shared_row(&self, query: Query<'_>, i: usize) -> Option<(&[f64], bool)> {
        let sh = self.shared.as_ref()?;
        let row = |k: u32| &sh.rows[k as usize * sh.width..(k as usize + 1) * sh.width];
        if sh.pair_slot.is_empty() {
            let k = sh.slot[query.route[i] as usize];
            (k != NONE).then(|| (row(k), false))
        } else {
            let pair = (query.route[i.checked_sub(1)?], query.route[i]);
            sh.pair_slot.get(&pair).map(|&k| (row(k), true))
        }
    }

    /// How many leading lengths of `query` the forest covers: while the
    /// query goes straight (bit 0; a missing bit is no constraint) and the
    /// forest has the level.
    fn prefix_len(&self, query: Query<'_>) -> usize {
        let len = query.route.len();
        let mut m = 1;
        while m < len && m < self.levels.len() && query.turns.get(m - 1) == Some(&false) {
            m += 1;
        }
        m
    }

    /// Runs lengths `1..=M` of the tree engine's search on the forest
    /// (`M`: [`Self::prefix_len`]), pushing their ranks (and, if recorded,
    /// top candidates). Unless the route ends there, the candidates of
    /// length `M + 1` are then put in `tree` and `cur` for the tree engine,
    /// and `M + 1` is returned; otherwise `len + 1`.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn search_prefix(
        &self,
        sg: &SearchGraph<'_>,
        cost: &dyn CostModel,
        edge_rows: Option<&dyn EdgeRows>,
        cfg: &SearchConfig,
        query: Query<'_>,
        bufs: PrefixBufs<'_>,
    ) -> usize {
        let PrefixBufs {
            fw,
            tree,
            cur,
            steps,
            ranks,
            mut tops,
        } = bufs;
        let n = sg.graph().len();
        let len = query.route.len();
        let big_m = self.prefix_len(query);
        if fw.score.len() < big_m {
            fw.score.resize_with(big_m, Vec::new);
        }
        fw.any_dead = false;
        // Every cost 0 (the turn-only baseline): all scores tie, and the
        // order is the generation order.
        let flat = cost.all_zero();
        let mut alive = n;
        for m in 1..=big_m {
            let i = m - 1;
            let lv = &self.levels[i];
            let shared = self.shared_row(query, i);
            if i == 0 {
                match shared {
                    Some((r, _)) => {
                        fw.score[0].clear();
                        fw.score[0].extend_from_slice(r);
                    }
                    None => full_row(cost, 0, query.route[0], &mut fw.score[0], n),
                }
            } else {
                let (done, rest) = fw.score.split_at_mut(i);
                let (prev, out) = (&done[i - 1], &mut rest[0]);
                out.resize(lv.loc.len(), 0.0);
                // (With no penalty, `base + (0 + d)` is the tree engine's sum.)
                let step = match shared {
                    Some(_) => None,
                    None => Some(StepCosts::prepare(
                        sg, cost, edge_rows, query, i, alive, steps,
                    )),
                };
                let dense = match &step {
                    Some(step) => step.dense(steps),
                    None => shared,
                };
                match dense {
                    Some((r, false)) => {
                        for ((o, &p), &l) in out.iter_mut().zip(&lv.parent).zip(&lv.loc) {
                            *o = prev[p as usize] + (0.0 + r[l as usize]);
                        }
                    }
                    Some((r, true)) => {
                        for ((o, &p), &e) in out.iter_mut().zip(&lv.parent).zip(&lv.edge) {
                            *o = prev[p as usize] + (0.0 + r[e as usize]);
                        }
                    }
                    None if !cost.edge_costs() => {
                        // Location costs, all of the level's together
                        // ([`CostModel::costs`]; its locations are nearly
                        // all distinct).
                        fw.costs.resize(lv.loc.len(), 0.0);
                        cost.costs(i, query.route[i], &lv.loc, &mut fw.costs);
                        for ((o, &p), &d) in out.iter_mut().zip(&lv.parent).zip(&fw.costs) {
                            *o = prev[p as usize] + (0.0 + d);
                        }
                    }
                    None => {
                        let step = step.expect("a step without a shared row");
                        let up = &self.levels[i - 1].loc;
                        for (j, o) in out.iter_mut().enumerate() {
                            let p = lv.parent[j] as usize;
                            let d = step.get(steps, up[p], lv.ord[j] as usize, lv.loc[j]);
                            *o = prev[p] + (0.0 + d);
                        }
                    }
                }
                alive = lv.loc.len();
                if fw.any_dead {
                    alive = fw.score[i].iter().filter(|&&x| x != DEAD).count();
                }
            }
            let keep = cfg.kept(alive);
            if keep < alive {
                self.cull(i, fw, keep, flat);
                alive = keep;
            }
            self.select_top(i, fw, cfg.top, flat);
            let rank = fw
                .top
                .iter()
                .position(|&j| self.matches(i, j, query.route, m, cfg.window))
                .map_or(0, |k| (k + 1) as Rank);
            ranks.push(rank);
            if let Some(tops) = tops.as_deref_mut() {
                tops.push(fw.top.iter().map(|&j| self.path(i, j)).collect());
            }
            if m == len {
                return len + 1;
            }
        }
        // Into length M + 1, by the tree engine's rule.
        let i = big_m - 1;
        let lv = &self.levels[i];
        let qbit = query.turns.get(i).copied();
        let step = match self.shared_row(query, big_m) {
            Some(row) => StepCosts::from_row(sg, cost, query, big_m, row, steps),
            None => StepCosts::prepare(sg, cost, edge_rows, query, big_m, alive, steps),
        };
        tree.clear();
        tree.track_flat = flat;
        cur.clear();
        fw.last.clear();
        fw.last.resize(big_m, (NONE, NONE));
        if let (Some(true), Some(turning)) = (qbit, &lv.turning) {
            // The query turns: its candidates are the level's listed
            // turning steps (the hard constraint charges them nothing).
            let mut parent = (NONE, NONE);
            for &(j, o) in turning {
                if fw.score[i][j as usize] == DEAD {
                    continue;
                }
                if parent.0 != j {
                    let id = self.materialise(i, j, &fw.score, &mut fw.last, tree);
                    parent = (j, id);
                }
                let v = lv.loc[j as usize];
                let s = sg.graph().successors(v)[o as usize];
                let d = step.get(steps, v, o as usize, s);
                let base = fw.score[i][j as usize];
                cur.push(push(tree, s, parent.1, base + (0.0 + d), o));
            }
            return big_m + 1;
        }
        for (j, &v) in lv.loc.iter().enumerate() {
            if fw.score[i][j] == DEAD {
                continue;
            }
            let base = fw.score[i][j];
            let e0 = sg.edge_start[v as usize] as usize;
            let mut parent = NONE;
            for (o, &s) in sg.graph().successors(v).iter().enumerate() {
                let revisits = || on_path(&self.levels, i, j as u32, s);
                let Some(penalty) = sg.step_rule(e0 + o, big_m, cfg, qbit, revisits) else {
                    continue;
                };
                if parent == NONE {
                    parent = self.materialise(i, j as u32, &fw.score, &mut fw.last, tree);
                }
                let d = step.get(steps, v, o, s);
                cur.push(push(tree, s, parent, base + (penalty + d), o as u8));
            }
        }
        big_m + 1
    }

    /// The authors' order of nodes `a` and `b` of level `i`: as
    /// [`Tree::cmp`]. Generation order is that order among equal scores
    /// (parents are non-decreasing), so a walk that ties up to a common
    /// ancestor or the roots ends in it.
    fn cmp(&self, score: &[Vec<f64>], i: usize, a: u32, b: u32, flat: bool) -> Ordering {
        if flat {
            return a.cmp(&b);
        }
        let (mut x, mut y, mut l) = (a, b, i);
        loop {
            if x == y {
                return a.cmp(&b);
            }
            match score[l][x as usize].partial_cmp(&score[l][y as usize]) {
                Some(Ordering::Equal) | None => {}
                Some(o) => return o,
            }
            if l == 0 {
                return a.cmp(&b);
            }
            let parent = &self.levels[l].parent;
            x = parent[x as usize];
            y = parent[y as usize];
            l -= 1;
        }
    }

    /// Drops all but the `keep` best live nodes of level `i`.
    fn cull(&self, i: usize, fw: &mut ForestWs, keep: usize, flat: bool) {
        let len = self.levels[i].loc.len();
        fw.alive.clear();
        fw.alive
            .extend((0..len as u32).filter(|&j| fw.score[i][j as usize] != DEAD));
        fw.any_dead = true;
        let score = &fw.score;
        if keep + 1 == fw.alive.len() {
            // The floor quirk at 100 %: only the worst goes, found by a scan
            // on scores (the full order only for ties with the worst).
            let mut worst = fw.alive[0];
            for &j in &fw.alive[1..] {
                let (x, w) = (score[i][j as usize], score[i][worst as usize]);
                if x > w || (x == w && self.cmp(score, i, j, worst, flat) == Ordering::Greater) {
                    worst = j;
                }
            }
            fw.score[i][worst as usize] = DEAD;
            return;
        }
        if keep > 0 {
            fw.alive
                .select_nth_unstable_by(keep - 1, |&a, &b| self.cmp(score, i, a, b, flat));
        }
        for &j in &fw.alive[keep..] {
            fw.score[i][j as usize] = DEAD;
        }
    }

    /// The `k` best live nodes of level `i`, best first, into `fw.top` (as
    /// [`super::search::select_top`]).
    fn select_top(&self, i: usize, fw: &mut ForestWs, k: usize, flat: bool) {
        let ForestWs { score, top, .. } = fw;
        top.clear();
        if k == 0 {
            return;
        }
        let sc = &score[i];
        if flat {
            // All tie: the first k live nodes.
            top.extend(
                (0..sc.len() as u32)
                    .filter(|&j| sc[j as usize] != DEAD)
                    .take(k),
            );
            return;
        }
        // Candidates above the k-th best score so far are out; most are, so
        // runs of them are passed over by a vectorised scan.
        let mut thr = f64::INFINITY;
        let mut j = 0;
        loop {
            j += first_not_above(&sc[j..], thr);
            if j >= sc.len() {
                break;
            }
            if sc[j] != DEAD {
                offer_top(top, k, j as u32, |a, b| self.cmp(score, i, a, b, flat));
                if top.len() == k {
                    thr = sc[top[k - 1] as usize];
                }
            }
            j += 1;
        }
    }

    /// Whether the last `min(window, m)` locations of node `j` of level `i`
    /// (`m = i + 1` locations) equal the truth's `route[..m]`.
    fn matches(&self, i: usize, j: u32, route: &[u32], m: usize, window: usize) -> bool {
        let (mut l, mut j) = (i, j as usize);
        for &want in route[..m].iter().rev().take(window.min(m)) {
            if self.levels[l].loc[j] != want {
                return false;
            }
            if l > 0 {
                j = self.levels[l].parent[j] as usize;
                l -= 1;
            }
        }
        true
    }

    /// The locations of node `j` of level `i`, oldest first.
    fn path(&self, i: usize, j: u32) -> Vec<u32> {
        let mut p = Vec::with_capacity(i + 1);
        let (mut l, mut j) = (i, j as usize);
        loop {
            p.push(self.levels[l].loc[j]);
            if l == 0 {
                break;
            }
            j = self.levels[l].parent[j] as usize;
            l -= 1;
        }
        p.reverse();
        p
    }

    /// Node `j` of level `i` and its ancestors as tree nodes (each once:
    /// the nodes are copied in generation order, so an ancestor already
    /// copied is the last one copied at its level).
    fn materialise(
        &self,
        i: usize,
        j: u32,
        score: &[Vec<f64>],
        last: &mut [(u32, u32)],
        tree: &mut Tree,
    ) -> u32 {
        if last[i].0 == j {
            return last[i].1;
        }
        let lv = &self.levels[i];
        let (parent, ord) = if i == 0 {
            (NONE, 0)
        } else {
            let p = lv.parent[j as usize];
            (
                self.materialise(i - 1, p, score, last, tree),
                lv.ord[j as usize],
            )
        };
        let id = push(tree, lv.loc[j as usize], parent, score[i][j as usize], ord);
        last[i] = (j, id);
        id
    }
}

/// The index of the first of `scores` not above `thr` (`scores.len()` if
/// none is). Blocks are tested without a branch per score: most scores
/// are above the top-k's threshold, and a scan that stops at each one
/// mispredicts or waits on every compare.
fn first_not_above(scores: &[f64], thr: f64) -> usize {
    #[cfg(target_arch = "x86_64")]
    if super::simd::has_avx2() {
        // SAFETY: the CPU supports AVX2 (checked just above).
        return unsafe { first_not_above_avx2(scores, thr) };
    }
    first_not_above_portable(scores, thr)
}

/// [`first_not_above`] sixteen scores at a time: one compare and mask per
/// four, one branch per sixteen (the compiler keeps the portable scan
/// scalar: a profile of `--method fused --turns 30` gave it 4.9 % of the
/// samples, this one 1.3 %).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn first_not_above_avx2(scores: &[f64], thr: f64) -> usize {
    use std::arch::x86_64::{
        _CMP_NGT_UQ, _mm256_cmp_pd, _mm256_loadu_pd, _mm256_movemask_pd, _mm256_set1_pd,
    };
    let t = _mm256_set1_pd(thr);
    let mut blocks = scores.chunks_exact(16);
    for (b, block) in (&mut blocks).enumerate() {
        // (`NGT_UQ`: not above, NaN included.)
        let mask = |k: usize| {
            // SAFETY: `block` holds 16 values, so `4k..4k + 4` is in it.
            let x = unsafe { _mm256_loadu_pd(block.as_ptr().add(4 * k)) };
            _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_NGT_UQ>(x, t)) as u32
        };
        let m = mask(0) | mask(1) << 4 | mask(2) << 8 | mask(3) << 12;
        if m != 0 {
            return b * 16 + m.trailing_zeros() as usize;
        }
    }
    let base = scores.len() - blocks.remainder().len();
    base + first_not_above_portable(blocks.remainder(), thr)
}

/// [`first_not_above`] without vector instructions.
fn first_not_above_portable(scores: &[f64], thr: f64) -> usize {
    const BLOCK: usize = 16;
    let not_above = |x: &f64| x.partial_cmp(&thr) != Some(Ordering::Greater);
    let mut blocks = scores.chunks_exact(BLOCK);
    for (b, block) in (&mut blocks).enumerate() {
        if block.iter().fold(false, |any, x| any | not_above(x)) {
            return b * BLOCK + block.iter().position(not_above).unwrap_or(0);
        }
    }
    let rest = blocks.remainder();
    scores.len() - rest.len() + rest.iter().position(not_above).unwrap_or(rest.len())
}

/// What [`StraightForest::search_prefix`] writes into.
pub(crate) struct PrefixBufs<'w> {
    pub(crate) fw: &'w mut ForestWs,
    pub(crate) tree: &'w mut Tree,
    pub(crate) cur: &'w mut Vec<u32>,
    pub(crate) steps: &'w mut StepBufs,
    pub(crate) ranks: &'w mut Vec<Rank>,
    pub(crate) tops: Option<&'w mut Vec<Vec<Vec<u32>>>>,
}

/// A tree push that keeps the flat roots where the tree tracks them.
fn push(tree: &mut Tree, loc: u32, parent: u32, score: f64, ord: u8) -> u32 {
    if tree.track_flat {
        tree.push_tracked(loc, parent, score, ord)
    } else {
        tree.push(loc, parent, score, ord)
    }
}

/// The keys (query locations or pairs) with [`SHARED_ROW_USES`] or more
/// uses, the most used first (ties by key, so the choice is the same from
/// run to run), as many as rows of `width` values fit in
/// [`SHARED_ROW_BYTES`].
fn most_used<K: Ord + Copy>(uses: impl Iterator<Item = (K, u32)>, width: usize) -> Vec<K> {
    let mut keys: Vec<(K, u32)> = uses.filter(|&(_, u)| u >= SHARED_ROW_USES).collect();
    keys.sort_unstable_by_key(|&(key, u)| (std::cmp::Reverse(u), key));
    keys.truncate(SHARED_ROW_BYTES / (8 * width.max(1)));
    keys.into_iter().map(|(key, _)| key).collect()
}

/// Whether `loc` is on the path of node `j` of level `i`.
fn on_path(levels: &[Level], i: usize, j: u32, loc: u32) -> bool {
    let (mut l, mut j) = (i, j as usize);
    loop {
        if levels[l].loc[j] == loc {
            return true;
        }
        if l == 0 {
            return false;
        }
        j = levels[l].parent[j] as usize;
        l -= 1;
    }
}

#[cfg(test)]
mod tests {
    use super::{first_not_above, first_not_above_portable};
    use proptest::prelude::*;

    proptest! {
        /// The blocked scans (vectorised where the CPU can, and portable)
        /// find what a plain scan finds, across block ends, with ties at
        /// the threshold and NaN (never above it).
        #[test]
        fn blocked_scan_is_the_plain_scan(
            scores in prop::collection::vec(prop_oneof![0.0f64..4.0, Just(2.0), Just(f64::NAN)], 0..70),
            thr in prop_oneof![0.0f64..4.0, Just(2.0), Just(f64::INFINITY)],
        ) {
            let want = scores
                .iter()
                .position(|x| x.partial_cmp(&thr) != Some(std::cmp::Ordering::Greater))
                .unwrap_or(scores.len());
            prop_assert_eq!(first_not_above(&scores, thr), want);
            prop_assert_eq!(first_not_above_portable(&scores, thr), want);
        }
    }
}
