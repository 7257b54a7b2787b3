//! Stage 7a: route localisation over a location graph and its descriptors.
//!
//! * [`golden`]: the golden folder layout (graph, routes, turns, descriptors).
//! * [`search`]: the exact tree engine; [`bounded`]: the same search with
//!   provably safe pruning (keep 100 %); [`brute`]: their plain reference.
//! * [`cost`]: step-cost models (the authors' descriptors, fusion, turn-only);
//!   [`var`]: the AR localiser's residual model.
//! * [`results`]: ranks, accuracy curves and their CSV files.
//! * [`simulate`]: seeded test routes for yah's own datasets.

pub mod bounded;
pub mod brute;
pub mod cmd;
pub mod cost;
pub mod golden;
pub mod npy;
mod order;
mod qrow;
pub mod results;
pub mod search;
pub mod simd;
pub mod simulate;
mod spare;
pub mod straight;
pub mod var;

use rayon::prelude::*;

use bounded::BoundedPlan;
use cost::DescriptorCost;
use golden::{AreaGraph, FeaturePair, GoldenArea, Routes, TurnBits};
use results::RouteRanks;
use search::{
    CostModel, Query, SearchConfig, SearchGraph, TurnMode, Workspace, search_route_prefixed,
};
use straight::StraightForest;

/// Searches every route of `routes` (in parallel) and returns their ranks.
///
/// `turns` must be given when `cfg.turns` is not off.
pub fn localise_routes(
    graph: &AreaGraph,
    routes: &Routes,
    turns: Option<&TurnBits>,
    cost: &dyn CostModel,
    cfg: &SearchConfig,
    method: &str,
) -> RouteRanks {
    let sg = SearchGraph::new(graph, routes.route_len());
    localise_with(&sg, routes, turns, cost, cfg, method)
}

/// As [`localise_routes`], reusing a precomputed [`SearchGraph`]. Uses the
/// bounded engine where it applies (keep 100 %), else the tree engine; both
/// give exactly the authors' ranks.
pub fn localise_with(
    sg: &SearchGraph<'_>,
    routes: &Routes,
    turns: Option<&TurnBits>,
    cost: &dyn CostModel,
    cfg: &SearchConfig,
    method: &str,
) -> RouteRanks {
    localise_engine(sg, routes, turns, cost, cfg, method, Engine::Auto)
}

/// Which search engine runs (all give the same ranks).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Engine {
    /// The bounded engine where it applies and pays (keep 100 %, no hard
    /// turn constraint), else the tree engine.
    Auto,
    /// The bounded engine wherever it applies (else the tree engine).
    Bounded,
    /// Always the tree engine ([`search::search_route`]).
    Tree,
}

/// As [`localise_with`], with the engine chosen.
pub fn localise_engine(
    sg: &SearchGraph<'_>,
    routes: &Routes,
    turns: Option<&TurnBits>,
    cost: &dyn CostModel,
    cfg: &SearchConfig,
    method: &str,
    engine: Engine,
) -> RouteRanks {
    let (plan, edge_rows, forest) = engines(sg, routes, turns, cost, cfg, engine);
    let bar = crate::progress::bar(routes.routes.len() as u64, method);
    let ranks = each_route(routes, |r| {
        let bits = turns.map_or(&[][..], |t| &t.bits[r][..]);
        let q = Query {
            route: &routes.routes[r],
            turns: bits,
        };
        let out = with_workspace(|ws| match &plan {
            Some(p) => p.search_route(q, ws),
            None => {
                let (rows, forest) = (edge_rows.as_deref(), forest.as_ref());
                search_route_prefixed(sg, cost, rows, forest, cfg, q, ws)
            }
        });
        bar.inc(1);
        out
    });
    bar.finish_and_clear();
    if let Some(p) = &plan
        && p.fallbacks() > 0
    {
        let (a, b) = p.fallback_reasons();
        log::debug!(
            "{method}: {} of {} routes re-run on the tree engine ({a} without a witness, {b} with a wrong bound)",
            p.fallbacks(),
            routes.routes.len()
        );
    }
    RouteRanks {
        method: method.to_string(),
        top: cfg.top,
        ranks,
    }
}

/// Runs `search` on every route index, in parallel and in the order of
/// [`order::by_overlap`] (routes sharing locations one after the other, so
/// that their shared rows are still in cache), and returns the results in
/// route order.
fn each_route<T: Send>(routes: &Routes, search: impl Fn(usize) -> T + Sync) -> Vec<T> {
    let order = order::by_overlap(&routes.routes);
    let mut out: Vec<(u32, T)> = order.par_iter().map(|&r| (r, search(r as usize))).collect();
    out.sort_unstable_by_key(|&(r, _)| r);
    out.into_iter().map(|(_, t)| t).collect()
}

/// Runs `f` with this thread's search workspace. Its buffers (about 1.5 MB
/// for a Union Square route) are kept from route to route and from one
/// evaluation to the next: rayon starts a job (16 for 500 routes on 2
/// threads) far more often than a thread, and fresh buffers per job cost
/// page faults and the bounded engine's per-workspace rows. A call made
/// while the workspace is in use (nested parallel work) gets a fresh one.
fn with_workspace<R>(f: impl FnOnce(&mut Workspace) -> R) -> R {
    thread_local! {
        static WORKSPACE: std::cell::RefCell<Workspace> = std::cell::RefCell::default();
    }
    WORKSPACE.with(|cell| match cell.try_borrow_mut() {
        Ok(mut ws) => f(&mut ws),
        Err(_) => f(&mut Workspace::default()),
    })
}

/// The prepared engines of one evaluation: the bounded plan where `engine`
/// picks it, else the tree engine's edge rows (for an edge-cost model) and,
/// unless `engine` is the plain tree engine, the straight prefix where it
/// applies ([`StraightForest`]: the hard turn constraint, nothing culled),
/// with the exact rows the routes' prefixes share (`turns`: their bits).
#[allow(clippy::type_complexity)]
fn engines<'a>(
    sg: &'a SearchGraph<'a>,
    routes: &Routes,
    turns: Option<&TurnBits>,
    cost: &'a dyn CostModel,
    cfg: &SearchConfig,
    engine: Engine,
) -> (
    Option<BoundedPlan<'a>>,
    Option<Box<dyn search::EdgeRows + 'a>>,
    Option<StraightForest>,
) {
    let plan = match engine {
        // With the hard turn constraint the candidate set is small anyway
        // and the tree engine is faster than the bounded engine's dense
        // passes (measured on Union Square: also for AR's edge costs, 0.37
        // against 1.40 s), so it runs there.
        Engine::Auto if cfg.turns != TurnMode::Hard => BoundedPlan::new(sg, cost, cfg),
        Engine::Bounded => BoundedPlan::new(sg, cost, cfg),
        Engine::Auto | Engine::Tree => None,
    }
    .map(|p| p.share_rows(&routes.routes));
    let edge_rows = tree_edge_rows(sg, cost, plan.is_none());
    // Under culling few candidates remain after a few steps, and the tree
    // holds only those, where the forest would score every straight path.
    let forest = (plan.is_none() && engine != Engine::Tree && cfg.keep_pct >= 100.0)
        .then(|| StraightForest::new(sg, cfg))
        .flatten()
        .map(|f| match turns {
            Some(t) => f.share_rows(cost, edge_rows.as_deref(), &routes.routes, &t.bits),
            None => f,
        });
    (plan, edge_rows, forest)
}

/// An edge-cost model's rows of every edge, prepared once for the tree
/// engine's steps that reach many edges (where `tree` runs it).
fn tree_edge_rows<'s>(
    sg: &SearchGraph<'_>,
    cost: &'s dyn CostModel,
    tree: bool,
) -> Option<Box<dyn search::EdgeRows + 's>> {
    (tree && cost.edge_costs()).then(|| {
        let (from, to) = sg.csr_edges();
        cost.edge_rows(&from, &to)
    })
}

/// The top-1 candidate of every route at its full length (the path the
/// search believes in), e.g. as pseudo-matches for calibration.
pub fn top1_paths(
    sg: &SearchGraph<'_>,
    routes: &Routes,
    turns: Option<&TurnBits>,
    cost: &dyn CostModel,
    cfg: &SearchConfig,
) -> Vec<Vec<u32>> {
    // The engine `localise` itself would run: the bounded engine under the
    // hard turn constraint took most of a calibrated `--method ar --turns`
    // run.
    let (plan, edge_rows, forest) = engines(sg, routes, turns, cost, cfg, Engine::Auto);
    each_route(routes, |r| {
        let bits = turns.map_or(&[][..], |t| &t.bits[r][..]);
        let q = Query {
            route: &routes.routes[r],
            turns: bits,
        };
        with_workspace(|ws| {
            ws.record_tops = true;
            match &plan {
                Some(p) => p.search_route(q, ws),
                None => {
                    let (rows, forest) = (edge_rows.as_deref(), forest.as_ref());
                    search_route_prefixed(sg, cost, rows, forest, cfg, q, ws)
                }
            };
            ws.record_tops = false;
            ws.tops
                .last()
                .and_then(|t| t.first())
                .cloned()
                .unwrap_or_default()
        })
    })
}

/// Pseudo-matches: per route, (query location, map location) along `paths`
/// (routes whose path has another length are skipped).
fn pseudo_matches(area: &GoldenArea, paths: &[Vec<u32>]) -> Vec<Vec<(u32, u32)>> {
    area.routes
        .routes
        .iter()
        .zip(paths)
        .filter(|(r, p)| r.len() == p.len())
        .map(|(r, p)| r.iter().copied().zip(p.iter().copied()).collect())
        .collect()
}

/// The AR localiser's model of `pairs` ([`var::VarCost`]), calibrated on
/// pseudo-matches: the top-1 paths of the authors' search (first pair, same
/// turn setting, keep 100 %, full length). No ground truth is used.
pub fn calibrated_ar(
    sg: &SearchGraph<'_>,
    area: &GoldenArea,
    pairs: &[&FeaturePair],
    turns: Option<&TurnBits>,
    cfg: &SearchConfig,
) -> var::VarCost {
    let first = DescriptorCost::new(pairs[0]);
    let authors = SearchConfig {
        keep_pct: 100.0,
        ..*cfg
    };
    let paths = top1_paths(sg, &area.routes, turns, &first, &authors);
    var::VarCost::calibrate(pairs, &pseudo_matches(area, &paths))
}

/// The authors' method label: `<features>[_turns<T>]_keep<P>`.
pub fn method_label(features: &str, turns: Option<u32>, keep_pct: f64) -> String {
    let t = turns.map_or(String::new(), |t| format!("_turns{t}"));
    format!("{features}{t}_keep{keep_pct}")
}

/// As [`method_label`], with a soft turn penalty: `<features>_softturns<T>p<P>_keep<K>`.
pub fn method_label_soft(
    features: &str,
    turns: Option<u32>,
    penalty: Option<f64>,
    keep_pct: f64,
) -> String {
    match (turns, penalty) {
        (Some(t), Some(p)) => format!("{features}_softturns{t}p{p}_keep{keep_pct}"),
        _ => method_label(features, turns, keep_pct),
    }
}
