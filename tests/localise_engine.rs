//! Property tests: the fast tree engine gives exactly the brute-force
//! reference's ranks on random small graphs and descriptors, with culling,
//! turns (hard and soft) and frequent exact ties (integer, BSD-like costs).

use proptest::prelude::*;

use yah::localise::brute::brute_search_route;
use yah::localise::cost::DescriptorCost;
use yah::localise::golden::{AreaGraph, Descriptors, FeaturePair, Location, Metric};
use yah::localise::search::{Query, SearchConfig, SearchGraph, TurnMode, Workspace, search_route};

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

proptest! {
    #![proptest_config(ProptestConfig::with_cases(600))]

    #[test]
    fn tree_engine_equals_brute_force(c in case()) {
        let n = c.yaw.len();
        let locations = c.yaw.iter().map(|&y| Location { yaw_deg: y, highway: false, lat_lon: None }).collect();
        let graph = AreaGraph::new(locations, &c.succ);
        let features = FeaturePair {
            name: "t".into(),
            image: Descriptors { dim: 2, data: c.image.clone() },
            map: Descriptors { dim: 2, data: c.map.clone() },
            metric: if c.hamming { Metric::Hamming } else { Metric::Euclidean },
        };
        let route = route_of(&graph, &c.walk);
        let turns: Vec<bool> = route.windows(2).map(|w| graph.turn_bit(w[0], w[1], c.cfg.turn_threshold_deg)).collect();
        let q = Query { route: &route, turns: &turns };
        let cost = DescriptorCost { features: &features };
        let (want, want_tops) = brute_search_route(&graph, &cost, &c.cfg, q);
        let sg = SearchGraph::new(&graph, route.len());
        let mut ws = Workspace::default();
        ws.record_tops = true;
        let got = search_route(&sg, &cost, &c.cfg, q, &mut ws);
        prop_assert_eq!(got, want, "ranks, n={}", n);
        // The whole ordered top-k, not just the ranks: this pins the tie order.
        prop_assert_eq!(&ws.tops, &want_tops, "top candidates, n={}", n);
    }
}
