//! Property tests of the sampling and successor invariants on random
//! street grids (jittered junctions, bent roads, missing blocks, oneways).

use proptest::prelude::*;
use std::collections::HashSet;

use yah::graph::fixture::ExtractBuilder;
use yah::graph::{Direction, GraphConfig, LocationGraph};
use yah::osm::{Oneway, RoadClass};
use yah::projection::distance;

/// One block edge of a 4×4 grid: whether it exists, its bend, its oneway.
#[derive(Debug, Clone)]
struct Block {
    present: bool,
    bend: (f64, f64),
    oneway: u8,
}

fn block() -> impl Strategy<Value = Block> {
    (
        prop::bool::weighted(0.8),
        (-15.0..15.0, -15.0..15.0),
        0u8..4,
    )
        .prop_map(|(present, bend, oneway)| Block {
            present,
            bend,
            oneway,
        })
}

const N: i64 = 4;

fn grid(blocks: &[Block], jitter: &[(f64, f64)], spacing_m: f64, oneway: bool) -> LocationGraph {
    let node = |i: i64, j: i64| i * N + j + 1;
    let xy = |i: i64, j: i64| {
        let (dx, dy) = jitter[(i * N + j) as usize];
        [i as f64 * 80.0 + dx, j as f64 * 70.0 + dy]
    };
    let mut b = ExtractBuilder::new();
    let mut k = 0;
    let mut mid = 1000;
    for i in 0..N {
        for j in 0..N {
            for (di, dj) in [(1, 0), (0, 1)] {
                let (i2, j2) = (i + di, j + dj);
                if i2 >= N || j2 >= N {
                    continue;
                }
                let bl = &blocks[k];
                k += 1;
                if !bl.present {
                    continue;
                }
                let (a, c) = (xy(i, j), xy(i2, j2));
                let m = [
                    (a[0] + c[0]) / 2.0 + bl.bend.0,
                    (a[1] + c[1]) / 2.0 + bl.bend.1,
                ];
                mid += 1;
                let pts = [(node(i, j), a), (mid, m), (node(i2, j2), c)];
                let ow = match bl.oneway {
                    1 => Oneway::Forward,
                    2 => Oneway::Backward,
                    _ => Oneway::No,
                };
                b = b.road(&pts, RoadClass::Residential, ow);
            }
        }
    }
    let e = b.build();
    let cfg = GraphConfig {
        spacing_m,
        respect_oneway: oneway,
        ..GraphConfig::default()
    };
    LocationGraph::build(&e, &cfg, &[]).unwrap()
}

fn blocks() -> impl Strategy<Value = Vec<Block>> {
    prop::collection::vec(block(), (2 * N * (N - 1)) as usize)
}

fn jitter() -> impl Strategy<Value = Vec<(f64, f64)>> {
    prop::collection::vec((-20.0..20.0, -20.0..20.0), (N * N) as usize)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Consecutive locations on a chain are exactly one spacing apart along
    /// the road, never further in a straight line, and a chain's first and
    /// last locations lie within [s/4, 3s/4] of its ends.
    #[test]
    fn spacing_is_exact_along_chains(b in blocks(), j in jitter(), s in 4.0f64..25.0) {
        prop_assume!(b.iter().any(|x| x.present));
        let g = grid(&b, &j, s, true);
        for w in 0..g.locations.len().saturating_sub(1) {
            let (p, q) = (g.chain_position(w as u32).unwrap(), g.chain_position(w as u32 + 1).unwrap());
            if p.chain != q.chain {
                continue;
            }
            prop_assert!((q.along_m - p.along_m - s).abs() < 1e-6);
            let (a, c) = (&g.locations[w], &g.locations[w + 1]);
            prop_assert!(distance([a.x, a.y], [c.x, c.y]) <= s + 1e-6);
        }
        for l in &g.locations {
            for d in [l.junction_ahead_m, l.junction_behind_m].into_iter().flatten() {
                prop_assert!(f64::from(d) >= s / 4.0 - 1e-3, "{d} m from a junction");
            }
            prop_assert!((0.0..360.0).contains(&l.heading_deg));
        }
    }

    /// Successors never stay put or U-turn; with oneways ignored every edge
    /// can be travelled back; every state reached has its own successors
    /// defined (the successor's successor set is reachable).
    #[test]
    fn successors_are_consistent(b in blocks(), j in jitter(), oneway in any::<bool>()) {
        prop_assume!(b.iter().any(|x| x.present));
        let g = grid(&b, &j, 10.0, oneway);
        let n = g.locations.len() as u32;
        let edges: HashSet<(u32, Direction, u32, Direction)> = g
            .edges
            .iter()
            .map(|e| (e.from, e.from_direction, e.to, e.to_direction))
            .collect();
        for e in &g.edges {
            prop_assert!(e.to < n && e.from != e.to);
            prop_assert!(!edges.contains(&(e.to, e.to_direction.reversed(), e.from, e.from_direction)),
                "U-turn: {:?}", e);
            for e2 in g.successors(e.to, e.to_direction) {
                prop_assert_eq!((e2.from, e2.from_direction), (e.to, e.to_direction));
            }
            if !oneway {
                prop_assert!(edges.contains(&(e.to, e.to_direction.reversed(), e.from, e.from_direction.reversed())),
                    "no way back: {:?}", e);
            }
            prop_assert_eq!(e.turn, e.heading_change_deg.abs() > 30.0);
        }
    }
}
