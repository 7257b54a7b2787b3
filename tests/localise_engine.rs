//! Property tests: the tree engine and the bounded engine give exactly the
//! brute-force reference's ranks and ordered top-k on random small graphs
//! (with short cycles and dead ends) and descriptors, with culling, turns
//! (hard and soft) and frequent exact ties (integer, BSD-like costs).

use std::sync::atomic::{AtomicUsize, Ordering};

use proptest::prelude::*;

use yah::localise::bounded::BoundedPlan;
use yah::localise::brute::brute_search_route;
use yah::localise::cost::{DescriptorCost, FusedCost, ZeroCost};
use yah::localise::golden::{AreaGraph, Descriptors, FeaturePair, Location, Metric};
use yah::localise::search::{
    CostModel, EdgeRows, Query, SearchConfig, SearchGraph, TurnMode, Workspace, search_route,
    search_route_prefixed, search_route_with,
};
use yah::localise::straight::StraightForest;

/// A random area: successor lists, yaw, integer descriptors, and a route
/// (random walk without revisits; may be cut short by a dead end).
#[derive(Debug, Clone)]
struct Case {
    succ: Vec<Vec<u32>>,
    yaw: Vec<i32>,
    image: Vec<f32>,
    map: Vec<f32>,
    hamming: bool,
    walk: Vec<usize>,
    cfg: SearchConfig,
}

fn case() -> impl Strategy<Value = Case> {
    (3usize..22).prop_flat_map(|n| {
        (
            prop::collection::vec(prop::collection::vec(0..n as u32, 0..4), n),
            prop::collection::vec(0i32..360, n),
            prop::collection::vec(0u8..3, n * 2),
            prop::collection::vec(0u8..3, n * 2),
            any::<bool>(),
            prop::collection::vec(0usize..1000, 1..9),
            (
                0usize..3,
                1usize..7,
                prop::sample::select(vec![100.0, 50.0, 70.0, 33.0, 99.0]),
            ),
            (
                0u8..3,
                prop::sample::select(vec![10.0, 30.0, 90.0]),
                1usize..6,
            ),
        )
            .prop_map(
                |(
                    mut succ,
                    yaw,
                    image,
                    map,
                    hamming,
                    walk,
                    (tmode, cull, keep),
                    (top, t, window),
                )| {
                    for (v, s) in succ.iter_mut().enumerate() {
                        // Distinct successors, no self-loops (as in real graphs).
                        let mut seen = std::collections::HashSet::new();
                        s.retain(|&x| x as usize != v && seen.insert(x));
                    }
                    let turns = match tmode {
                        0 => TurnMode::Off,
                        1 => TurnMode::Hard,
                        _ => TurnMode::Soft(1.0),
                    };
                    let cfg = SearchConfig {
                        keep_pct: keep,
                        cull_above: cull,
                        top: top as usize + 3,
                        window,
                        turns,
                        turn_threshold_deg: t,
                    };
                    let (image, map) = if hamming {
                        (
                            image.iter().map(|&x| f32::from(x % 2)).collect(),
                            map.iter().map(|&x| f32::from(x % 2)).collect(),
                        )
                    } else {
                        (
                            image.iter().map(|&x| f32::from(x)).collect(),
                            map.iter().map(|&x| f32::from(x)).collect(),
                        )
                    };
                    Case {
                        succ,
                        yaw,
                        image,
                        map,
                        hamming,
                        walk,
                        cfg,
                    }
                },
            )
    })
}

/// The turn bits of `route` at the threshold of `cfg` (the query's bits).
fn turns_of(graph: &AreaGraph, route: &[u32], cfg: &SearchConfig) -> Vec<bool> {
    route
        .windows(2)
        .map(|w| graph.turn_bit(w[0], w[1], cfg.turn_threshold_deg))
        .collect()
}

fn route_of(graph: &AreaGraph, picks: &[usize]) -> Vec<u32> {
    let mut route = vec![(picks[0] % graph.len()) as u32];
    for &p in &picks[1..] {
        let last = *route.last().unwrap();
        let opts: Vec<u32> = graph
            .successors(last)
            .iter()
            .copied()
            .filter(|s| !route.contains(s))
            .collect();
        if opts.is_empty() {
            break;
        }
        route.push(opts[p % opts.len()]);
    }
    route
}

fn graph_of(c: &Case) -> AreaGraph {
    let locations = c
        .yaw
        .iter()
        .map(|&y| Location {
            yaw_deg: y,
            highway: false,
            lat_lon: None,
        })
        .collect();
    AreaGraph::new(locations, &c.succ)
}

fn features_of(c: &Case) -> FeaturePair {
    FeaturePair {
        name: "t".into(),
        image: Descriptors {
            dim: 2,
            data: c.image.clone(),
        },
        map: Descriptors {
            dim: 2,
            data: c.map.clone(),
        },
        metric: if c.hamming {
            Metric::Hamming
        } else {
            Metric::Euclidean
        },
    }
}

/// The ordered top candidates (paths) at each length.
type Tops = Vec<Vec<Vec<u32>>>;

/// Under the hard turn constraint, the tree engine with the straight prefix
/// on a [`StraightForest`] (whatever is kept, so that its culling is tested
/// too), with and without shared exact rows (the route three times, so
/// that its locations are shared): the ranks and ordered top-k of each, or
/// none under another turn mode.
fn with_forest(
    sg: &SearchGraph<'_>,
    cost: &dyn CostModel,
    rows: Option<&dyn EdgeRows>,
    cfg: &SearchConfig,
    q: Query<'_>,
) -> Vec<(Vec<u8>, Tops)> {
    let mut out = Vec::new();
    for share in [false, true] {
        let Some(forest) = StraightForest::new(sg, cfg) else {
            return out;
        };
        let forest = if share {
            let (r, t) = (q.route.to_vec(), q.turns.to_vec());
            forest.share_rows(
                cost,
                rows,
                &[r.clone(), r.clone(), r],
                &[t.clone(), t.clone(), t],
            )
        } else {
            forest
        };
        let mut ws = Workspace::default();
        ws.record_tops = true;
        let ranks = search_route_prefixed(sg, cost, rows, Some(&forest), cfg, q, &mut ws);
        out.push((ranks, ws.tops));
    }
    out
}

/// Bounded-engine cases run and how many fell back to the tree engine.
static BOUNDED_RUNS: AtomicUsize = AtomicUsize::new(0);
static BOUNDED_FALLBACKS: AtomicUsize = AtomicUsize::new(0);

proptest! {
    #![proptest_config(ProptestConfig::with_cases(600))]

    #[test]
    fn bounded_engine_equals_brute_force(mut c in case(), keep in prop::sample::select(vec![100.0, 100.0, 150.0])) {
        c.cfg.keep_pct = keep;
        let n = c.yaw.len();
        let graph = graph_of(&c);
        let features = features_of(&c);
        let route = route_of(&graph, &c.walk);
        let turns = turns_of(&graph, &route, &c.cfg);
        let q = Query { route: &route, turns: &turns };
        let cost = DescriptorCost::new(&features);
        let (want, want_tops) = brute_search_route(&graph, &cost, &c.cfg, q);
        let sg = SearchGraph::new(&graph, route.len());
        let plan = BoundedPlan::new(&sg, &cost, &c.cfg).expect("keep >= 100 uses the bounded engine");
        // Half the cases share rows between routes (the route twice, so its
        // locations repeat and the rows are shared).
        let plan = if c.walk.len() % 2 == 0 { plan.share_rows(&[route.clone(), route.clone()]) } else { plan };
        // Without the top candidates recorded the bounds are lowered to the
        // route's own score, so only the ranks are exact: checked first.
        let mut ws = Workspace::default();
        let got = plan.search_route(q, &mut ws);
        prop_assert_eq!(&got, &want, "ranks (only), n={}", n);
        ws.record_tops = true;
        let got = plan.search_route(q, &mut ws);
        BOUNDED_RUNS.fetch_add(1, Ordering::Relaxed);
        BOUNDED_FALLBACKS.fetch_add(plan.fallbacks(), Ordering::Relaxed);
        prop_assert_eq!(got, want, "ranks, n={}", n);
        prop_assert_eq!(&ws.tops, &want_tops, "top candidates, n={}", n);
    }

    #[test]
    fn tree_engine_equals_brute_force(c in case()) {
        let n = c.yaw.len();
        let graph = graph_of(&c);
        let features = features_of(&c);
        let route = route_of(&graph, &c.walk);
        let turns = turns_of(&graph, &route, &c.cfg);
        let q = Query { route: &route, turns: &turns };
        let cost = DescriptorCost::new(&features);
        let (want, want_tops) = brute_search_route(&graph, &cost, &c.cfg, q);
        let sg = SearchGraph::new(&graph, route.len());
        let mut ws = Workspace::default();
        ws.record_tops = true;
        let got = search_route(&sg, &cost, &c.cfg, q, &mut ws);
        prop_assert_eq!(&got, &want, "ranks, n={}", n);
        // The whole ordered top-k, not just the ranks: this pins the tie order.
        prop_assert_eq!(&ws.tops, &want_tops, "top candidates, n={}", n);
        for (got, tops) in with_forest(&sg, &cost, None, &c.cfg, q) {
            prop_assert_eq!(&got, &want, "forest ranks, n={}", n);
            prop_assert_eq!(&tops, &want_tops, "forest top candidates, n={}", n);
        }
    }

    /// Every cost 0 (the turn-only baseline): all candidates tie, and the
    /// trees order them by their roots at once (`Tree::flat_root`).
    #[test]
    fn engines_without_costs_equal_brute_force(c in case()) {
        let n = c.yaw.len();
        let graph = graph_of(&c);
        let route = route_of(&graph, &c.walk);
        let turns = turns_of(&graph, &route, &c.cfg);
        let q = Query { route: &route, turns: &turns };
        let (want, want_tops) = brute_search_route(&graph, &ZeroCost, &c.cfg, q);
        let sg = SearchGraph::new(&graph, route.len());
        let mut ws = Workspace::default();
        ws.record_tops = true;
        let got = search_route(&sg, &ZeroCost, &c.cfg, q, &mut ws);
        prop_assert_eq!(got, want.clone(), "tree ranks, n={}", n);
        prop_assert_eq!(&ws.tops, &want_tops, "tree top candidates, n={}", n);
        for (got, tops) in with_forest(&sg, &ZeroCost, None, &c.cfg, q) {
            prop_assert_eq!(got, want.clone(), "forest ranks, n={}", n);
            prop_assert_eq!(&tops, &want_tops, "forest top candidates, n={}", n);
        }
        if let Some(plan) = BoundedPlan::new(&sg, &ZeroCost, &c.cfg) {
            let got = plan.search_route(q, &mut ws);
            prop_assert_eq!(got, want, "bounded ranks, n={}", n);
            prop_assert_eq!(&ws.tops, &want_tops, "bounded top candidates, n={}", n);
        }
    }
}

/// The bounded engine must mostly certify its own result (not fall back):
/// over many random cases, count the fallbacks and check the ranks too.
#[test]
fn bounded_engine_mostly_certifies() {
    use proptest::strategy::ValueTree;
    let mut runner = proptest::test_runner::TestRunner::deterministic();
    let (mut runs, mut fallbacks, mut pruned_cases) = (0usize, 0usize, 0usize);
    for _ in 0..3000 {
        let mut c = case().new_tree(&mut runner).unwrap().current();
        c.cfg.keep_pct = 100.0;
        let graph = graph_of(&c);
        let features = features_of(&c);
        let route = route_of(&graph, &c.walk);
        let turns: Vec<bool> = route
            .windows(2)
            .map(|w| graph.turn_bit(w[0], w[1], c.cfg.turn_threshold_deg))
            .collect();
        let q = Query {
            route: &route,
            turns: &turns,
        };
        let cost = DescriptorCost::new(&features);
        let (want, _) = brute_search_route(&graph, &cost, &c.cfg, q);
        let sg = SearchGraph::new(&graph, route.len());
        let plan = BoundedPlan::new(&sg, &cost, &c.cfg).unwrap();
        let mut ws = Workspace::default();
        assert_eq!(plan.search_route(q, &mut ws), want);
        runs += 1;
        fallbacks += plan.fallbacks();
        pruned_cases += usize::from(plan.pruned() > 0);
    }
    eprintln!(
        "bounded engine: {runs} cases, {fallbacks} fell back, {pruned_cases} pruned something"
    );
    assert!(fallbacks * 5 < runs, "{fallbacks} of {runs} fell back");
    assert!(
        pruned_cases * 4 > runs,
        "pruning rarely applied: {pruned_cases} of {runs}"
    );
}

/// A cost model with edge costs and many ties: small integers from the
/// previous and current locations.
struct EdgeTieCost;

impl yah::localise::search::CostModel for EdgeTieCost {
    fn cost(&self, step: usize, q: u32, v: u32) -> f64 {
        f64::from((q * 3 + v * 5 + step as u32) % 3)
    }
    fn edge_costs(&self) -> bool {
        true
    }
    fn edge_cost(&self, step: usize, q_prev: u32, q: u32, u: u32, v: u32) -> f64 {
        f64::from((q_prev + q * 3 + u * 7 + v * 5 + step as u32) % 4)
    }
}

/// [`EdgeTieCost`] at one step for all: its edge rows are step-free, as the
/// AR model's are, so the straight prefix shares them between routes.
struct StepFreeEdgeCost;

impl yah::localise::search::CostModel for StepFreeEdgeCost {
    fn cost(&self, _step: usize, q: u32, v: u32) -> f64 {
        EdgeTieCost.cost(0, q, v)
    }
    fn edge_costs(&self) -> bool {
        true
    }
    fn edge_cost(&self, _step: usize, q_prev: u32, q: u32, u: u32, v: u32) -> f64 {
        EdgeTieCost.edge_cost(1, q_prev, q, u, v)
    }
    fn edge_rows<'s>(&'s self, from: &[u32], to: &[u32]) -> Box<dyn EdgeRows + 's> {
        Box::new(StepFreeRows(
            from.iter().copied().zip(to.iter().copied()).collect(),
        ))
    }
}

/// [`StepFreeEdgeCost`]'s rows of the edges (from, to).
struct StepFreeRows(Vec<(u32, u32)>);

impl EdgeRows for StepFreeRows {
    fn row(&self, step: usize, q_prev: u32, q: u32, out: &mut [f64]) {
        for (o, &(u, v)) in out.iter_mut().zip(&self.0) {
            *o = StepFreeEdgeCost.edge_cost(step, q_prev, q, u, v);
        }
    }
    fn step_free(&self) -> bool {
        true
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    /// Edge costs (the AR model's kind): the tree engine equals brute force,
    /// and so does the bounded engine (at 100 % kept, where it applies).
    #[test]
    fn edge_costs_equal_brute_force(c in case()) {
        let graph = graph_of(&c);
        let route = route_of(&graph, &c.walk);
        let turns = turns_of(&graph, &route, &c.cfg);
        let q = Query { route: &route, turns: &turns };
        let (want, want_tops) = brute_search_route(&graph, &EdgeTieCost, &c.cfg, q);
        let sg = SearchGraph::new(&graph, route.len());
        let mut ws = Workspace::default();
        ws.record_tops = true;
        let got = search_route(&sg, &EdgeTieCost, &c.cfg, q, &mut ws);
        prop_assert_eq!(&got, &want);
        prop_assert_eq!(&ws.tops, &want_tops);
        // With whole rows of edge costs where a step reaches many edges.
        let (from, to) = sg.csr_edges();
        let rows = EdgeTieCost.edge_rows(&from, &to);
        let got = search_route_with(&sg, &EdgeTieCost, Some(rows.as_ref()), &c.cfg, q, &mut ws);
        prop_assert_eq!(&got, &want, "edge rows");
        prop_assert_eq!(&ws.tops, &want_tops, "edge rows, top candidates");
        for rows in [None, Some(rows.as_ref())] {
            for (got, tops) in with_forest(&sg, &EdgeTieCost, rows, &c.cfg, q) {
                prop_assert_eq!(&got, &want, "forest ranks");
                prop_assert_eq!(&tops, &want_tops, "forest top candidates");
            }
        }
        // Step-free edge rows, which the straight prefix shares.
        let (want_free, want_free_tops) = brute_search_route(&graph, &StepFreeEdgeCost, &c.cfg, q);
        let rows = StepFreeEdgeCost.edge_rows(&from, &to);
        for (got, tops) in with_forest(&sg, &StepFreeEdgeCost, Some(rows.as_ref()), &c.cfg, q) {
            prop_assert_eq!(&got, &want_free, "forest ranks, shared edge rows");
            prop_assert_eq!(&tops, &want_free_tops, "forest top candidates, shared edge rows");
        }
        let all = SearchConfig { keep_pct: 100.0, ..c.cfg };
        let (want, want_tops) = brute_search_route(&graph, &EdgeTieCost, &all, q);
        let plan = BoundedPlan::new(&sg, &EdgeTieCost, &all).expect("keep 100 uses the bounded engine");
        let got = plan.search_route(q, &mut ws);
        prop_assert_eq!(got, want, "bounded ranks");
        prop_assert_eq!(&ws.tops, &want_tops, "bounded top candidates");
    }
}

/// The AR localiser's VAR(1) calibration recovers a known, non-diagonal
/// transition matrix and innovation covariance of a synthetic residual
/// process `r_i = A r_{i−1} + e_i`, and its edge cost is the Gaussian
/// `½ eᵀ Σ_e⁻¹ e` of the innovation.
#[test]
fn ar_calibration_recovers_the_var_model() {
    use rand::{Rng, SeedableRng};
    use yah::localise::search::CostModel;
    use yah::localise::var::VarCost;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let (n, dim) = (20_000usize, 2usize);
    let a_true = [0.6, 0.2, -0.1, 0.5];
    let mut image = Vec::with_capacity(n * dim);
    let mut map = Vec::with_capacity(n * dim);
    let mut r = [0.0f64; 2];
    for _ in 0..n {
        // Innovations U(-1, 1) each (variance 1/3), the second correlated
        // with the first.
        let (u, w): (f64, f64) = (rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
        let e = [u, 0.5 * u + w];
        r = [
            a_true[0] * r[0] + a_true[1] * r[1] + e[0],
            a_true[2] * r[0] + a_true[3] * r[1] + e[1],
        ];
        for &x in &r {
            let y: f64 = rng.random_range(-5.0..5.0);
            map.push(y as f32);
            image.push((y + x) as f32);
        }
    }
    let pair = FeaturePair {
        name: "t".into(),
        image: Descriptors { dim, data: image },
        map: Descriptors { dim, data: map },
        metric: Metric::Euclidean,
    };
    let matches = vec![(0..n as u32).map(|i| (i, i)).collect::<Vec<_>>()];
    let var = VarCost::calibrate(&[&pair], &matches);
    for (got, want) in var.transition.iter().zip(a_true) {
        assert!((got - want).abs() < 0.03, "A {:?}", var.transition);
    }
    // Σ_e = [[1/3, 1/6], [1/6, 1/4 · 1/3 + 1/3]].
    let cov = [1.0 / 3.0, 1.0 / 6.0, 1.0 / 6.0, 5.0 / 12.0];
    for (got, want) in var.innovation_cov.iter().zip(cov) {
        assert!((got - want).abs() < 0.02, "cov {:?}", var.innovation_cov);
    }
    // The edge cost is ½ eᵀ Σ⁻¹ e for the fitted model, e = r_v − A r_u.
    let resid = |q: u32| {
        let (i, m) = (pair.image.row(q as usize), pair.map.row(q as usize));
        [f64::from(i[0] - m[0]), f64::from(i[1] - m[1])]
    };
    let (ru, rv) = (resid(10), resid(11));
    let a = &var.transition;
    let e = [
        rv[0] - a[0] * ru[0] - a[1] * ru[1],
        rv[1] - a[2] * ru[0] - a[3] * ru[1],
    ];
    let c = &var.innovation_cov;
    let tr = (c[0] + c[3]) / 2.0 * 1e-3; // the model's relative ridge
    let (p, q, s) = (c[0] + tr, c[1], c[3] + tr);
    let det = p * s - q * q;
    let want = 0.5 * (s * e[0] * e[0] - 2.0 * q * e[0] * e[1] + p * e[1] * e[1]) / det;
    // (The costs are summed in `f32` from descriptors transformed into
    // `f32`: within about 10⁻⁶ of the sums' terms.)
    let got = var.edge_cost(1, 10, 11, 10, 11);
    assert!((got - want).abs() < 1e-5 * want.max(1.0), "{got} vs {want}");
    // The prepared rows (32 edges at a time, a part block at the end) give
    // the same bits.
    for edges in [11u32, 32, 37, 70] {
        let from: Vec<u32> = (0..edges).map(|e| (e * 37) % 500).collect();
        let to: Vec<u32> = (0..edges).map(|e| (e * 91 + 7) % 500).collect();
        let rows = var.edge_rows(&from, &to);
        let mut row = vec![0.0; edges as usize];
        rows.row(3, 42, 43, &mut row);
        for (e, &c) in row.iter().enumerate() {
            let one = var.edge_cost(3, 42, 43, from[e], to[e]);
            assert_eq!(c.to_bits(), one.to_bits(), "edge {e} of {edges}");
        }
        // Their `f32` lower bounds stay below, and close.
        let mut low = vec![0f32; edges as usize];
        rows.bounds(3, 42, 43, &mut low);
        for (e, (&l, &c)) in low.iter().zip(&row).enumerate() {
            let l = f64::from(l);
            assert!(l <= c, "edge {e}: bound {l} above the cost {c}");
            assert!(
                l >= 0.999 * c - 1e-3,
                "edge {e}: bound {l} far below the cost {c}"
            );
        }
    }
    // So do the first step's.
    let order: Vec<u32> = (0..500).rev().collect();
    let mut low = vec![0f32; order.len()];
    var.bounds(&order).row(0, 42, &mut low);
    for (&l, &v) in low.iter().zip(&order) {
        let (l, c) = (f64::from(l), var.cost(0, 42, v));
        assert!(l <= c, "location {v}: bound {l} above the cost {c}");
        assert!(
            l >= 0.999 * c - 1e-3,
            "location {v}: bound {l} far below the cost {c}"
        );
    }
}

proptest! {
    /// A fused cost's whole rows (the tree engine's dense steps) and its
    /// costs at listed locations are its single costs, bit for bit, for
    /// Euclidean and Hamming parts alike, and for Euclidean parts alone
    /// (one kernel for all parts) across the kernels' block ends; and its
    /// bounds (the bounded engine's) stay below them, and close.
    #[test]
    fn fused_rows_are_the_single_costs(
        n in 1usize..80,
        vals in prop::collection::vec(-3i32..4, 80 * 8),
        frac in prop::collection::vec(0.0f32..1.0, 40 * 16),
    ) {
        let es = |side: usize| Descriptors {
            dim: 16,
            data: (0..n * 16).map(|i| frac[(i + side * 7) % frac.len()] * 3.0 - 1.0).collect(),
        };
        let bsd = |side: usize| Descriptors {
            dim: 4,
            data: (0..n * 4).map(|i| (vals[i + side * n * 4] > 0) as i32 as f32).collect(),
        };
        let pair = |image, map, metric| FeaturePair { name: "t".into(), image, map, metric };
        let a = pair(es(0), es(1), Metric::Euclidean);
        let b = pair(bsd(0), bsd(1), Metric::Hamming);
        let c = pair(es(2), es(3), Metric::Euclidean);
        let locs: Vec<u32> = (0..n as u32 * 2).map(|k| k * 7 % n as u32).collect();
        let order: Vec<u32> = (0..n as u32).rev().collect();
        for fused in [FusedCost::new(vec![&a, &b]), FusedCost::new(vec![&a, &c])] {
            let (mut row, mut listed) = (Vec::new(), vec![f64::NAN; locs.len()]);
            let bounds = fused.bounds(&order);
            let mut low = vec![f32::NAN; n];
            for q in 0..n as u32 {
                fused.cost_row(0, q, &mut row, n);
                prop_assert_eq!(row.len(), n);
                bounds.row(0, q, &mut low);
                for (&l, &v) in low.iter().zip(&order) {
                    let (l, c) = (f64::from(l), row[v as usize]);
                    prop_assert!(l <= c, "q {} v {}: bound {} above the cost {}", q, v, l, c);
                    prop_assert!(l >= 0.999 * c - 1e-2, "q {} v {}: bound {} far below {}", q, v, l, c);
                }
                for (v, &c) in row.iter().enumerate() {
                    let want = fused.cost(0, q, v as u32);
                    prop_assert_eq!(c.to_bits(), want.to_bits(), "q {} v {}", q, v);
                }
                fused.costs(0, q, &locs, &mut listed);
                for (&v, &c) in locs.iter().zip(&listed) {
                    let want = fused.cost(0, q, v);
                    prop_assert_eq!(c.to_bits(), want.to_bits(), "q {} v {} listed", q, v);
                }
            }
        }
    }
}

/// The straight prefix hands its candidates to the tree engine at the
/// query's first turn with the revisit rule applied: on a triangle `a → b
/// → c → a` whose last edge turns, the straight path `a b c` must not turn
/// back onto `a`. (Random cases seldom build such a triangle.)
#[test]
fn forest_hand_over_keeps_the_revisit_rule() {
    // a, b, c, d; c → d turns too, so the route a b c d has bits 0 0 1.
    let yaw = [0, 80, 160, 270];
    let succ = vec![vec![1], vec![2], vec![0, 3], vec![]];
    let c = Case {
        succ,
        yaw: yaw.to_vec(),
        image: vec![0.0, 1.0, 2.0, 3.0],
        map: vec![0.0, 1.0, 2.0, 3.0],
        hamming: false,
        walk: vec![0, 0, 0, 1],
        cfg: SearchConfig {
            turns: TurnMode::Hard,
            turn_threshold_deg: 90.0,
            ..SearchConfig::default()
        },
    };
    let graph = graph_of(&c);
    let features = FeaturePair {
        name: "t".into(),
        image: Descriptors {
            dim: 1,
            data: c.image.clone(),
        },
        map: Descriptors {
            dim: 1,
            data: c.map.clone(),
        },
        metric: Metric::Euclidean,
    };
    let route = vec![0, 1, 2, 3];
    let turns = turns_of(&graph, &route, &c.cfg);
    assert_eq!(turns, [false, false, true]);
    let q = Query {
        route: &route,
        turns: &turns,
    };
    let cost = DescriptorCost::new(&features);
    let (want, want_tops) = brute_search_route(&graph, &cost, &c.cfg, q);
    assert_eq!(want_tops[3], [vec![0, 1, 2, 3]], "the reference's one path");
    let sg = SearchGraph::new(&graph, route.len());
    let runs = with_forest(&sg, &cost, None, &c.cfg, q);
    assert_eq!(runs.len(), 2, "hard turns use the forest");
    for (got, tops) in runs {
        assert_eq!(got, want);
        assert_eq!(tops, want_tops);
    }
}
