//! Unit tests of the graph on hand-made extracts.

use super::fixture::ExtractBuilder;
use super::*;
use crate::osm::{Oneway, RoadClass};
use crate::pipeline::TestAreaSpec;
use crate::projection::distance;

use Direction::{Backward, Forward};

fn build(e: &crate::osm::Extract) -> LocationGraph {
    LocationGraph::build(e, &GraphConfig::default(), &[]).unwrap()
}

/// The location closest to `xy`.
fn at(g: &LocationGraph, xy: [f64; 2]) -> &Location {
    g.locations
        .iter()
        .min_by(|a, b| distance([a.x, a.y], xy).total_cmp(&distance([b.x, b.y], xy)))
        .unwrap()
}

/// The state at `xy` travelling closest to `heading`.
fn state(g: &LocationGraph, xy: [f64; 2], heading: f64) -> (u32, Direction) {
    let l = at(g, xy);
    let d = [Forward, Backward]
        .into_iter()
        .min_by(|a, b| {
            let da = crate::projection::heading_change_deg(heading, l.heading_towards(*a)).abs();
            let db = crate::projection::heading_change_deg(heading, l.heading_towards(*b)).abs();
            da.total_cmp(&db)
        })
        .unwrap();
    (l.id, d)
}

/// A `+` of two 100 m streets crossing at node 0, the origin.
fn cross() -> crate::osm::Extract {
    ExtractBuilder::new()
        .street(&[(1, [-100.0, 0.0]), (0, [0.0, 0.0]), (2, [100.0, 0.0])])
        .street(&[(3, [0.0, -100.0]), (0, [0.0, 0.0]), (4, [0.0, 100.0])])
        .build()
}

/// A `T`: a west–east street with a stem running south from node 0.
fn tee() -> crate::osm::Extract {
    ExtractBuilder::new()
        .street(&[(1, [-100.0, 0.0]), (0, [0.0, 0.0]), (2, [100.0, 0.0])])
        .street(&[(0, [0.0, 0.0]), (3, [0.0, -100.0])])
        .build()
}

/// `(heading of the target, turn)` of every successor of a state.
fn moves(g: &LocationGraph, s: (u32, Direction)) -> Vec<(i32, f32, bool)> {
    let mut v: Vec<_> = g
        .successors(s.0, s.1)
        .iter()
        .map(|e| {
            let h = g.locations[e.to as usize].heading_towards(e.to_direction);
            (h.round() as i32, e.heading_change_deg.round(), e.turn)
        })
        .collect();
    v.sort_by_key(|m| m.0);
    v
}

#[test]
fn a_straight_street_is_spaced_evenly_with_its_heading() {
    let e = ExtractBuilder::new()
        .street(&[(1, [0.0, 0.0]), (2, [100.0, 0.0])])
        .build();
    let g = build(&e);
    assert_eq!(g.locations.len(), 10);
    for w in g.locations.windows(2) {
        assert!((distance([w[0].x, w[0].y], [w[1].x, w[1].y]) - 10.0).abs() < 1e-6);
        assert_eq!(w[0].heading_deg, 90.0);
    }
    assert!((g.locations[0].x - 5.0).abs() < 1e-9);
    assert_eq!(
        g.locations[0].junction_ahead_m, None,
        "dead ends are no junctions"
    );
    assert_eq!(g.stats.ends, 2);
    assert!((g.stats.road_km - 0.1).abs() < 1e-9);
}

#[test]
fn heading_follows_the_way_even_when_the_chain_runs_against_it() {
    // Two ways meet head to head at node 2 (degree 2): one chain, two
    // way directions. Each location's forward heading follows its own way.
    let e = ExtractBuilder::new()
        .street(&[(1, [0.0, 0.0]), (2, [50.0, 0.0])])
        .street(&[(3, [100.0, 0.0]), (2, [50.0, 0.0])])
        .build();
    let g = build(&e);
    assert_eq!(g.stats.chains, 1);
    assert_eq!(g.locations.len(), 10);
    for l in &g.locations {
        let want = if l.x < 50.0 { 90.0 } else { 270.0 };
        assert_eq!(l.heading_deg, want, "at x = {}", l.x);
    }
    // Travelling east across the join: forward, then backward.
    let (a, d) = state(&g, [45.0, 0.0], 90.0);
    let s = g.successors(a, d);
    assert_eq!(s.len(), 1);
    assert_eq!((d, s[0].to_direction), (Forward, Backward));
    assert!(!s[0].turn);
}

#[test]
fn spacing_is_uniform_where_ways_split() {
    let e = ExtractBuilder::new()
        .street(&[(1, [0.0, 0.0]), (2, [37.0, 0.0])])
        .street(&[(2, [37.0, 0.0]), (3, [120.0, 0.0]), (4, [200.0, 0.0])])
        .build();
    let g = build(&e);
    assert_eq!(g.locations.len(), 20);
    let mut xs: Vec<f64> = g.locations.iter().map(|l| l.x).collect();
    xs.sort_by(f64::total_cmp);
    for w in xs.windows(2) {
        assert!((w[1] - w[0] - 10.0).abs() < 1e-6, "{w:?}");
    }
}

#[test]
fn cross_junction_successors_and_turns() {
    let g = build(&cross());
    assert_eq!(g.stats.junctions, 1);
    assert_eq!(g.locations.len(), 40);
    // Northbound on the south arm, just before the junction: straight on
    // north, right turn east, left turn west; never back south.
    let s = state(&g, [0.0, -5.0], 0.0);
    assert_eq!(
        moves(&g, s),
        vec![(0, 0.0, false), (90, 90.0, true), (270, -90.0, true)]
    );
    // The step across the junction is one spacing.
    for e in g.successors(s.0, s.1) {
        let (a, b) = (&g.locations[e.from as usize], &g.locations[e.to as usize]);
        let d = distance([a.x, a.y], [b.x, b.y]);
        assert!((5.0..=15.0).contains(&d), "{d}");
    }
    let l = at(&g, [0.0, -5.0]);
    let bsd = l.bsd[s.1.index() as usize];
    assert!(bsd.junction_ahead && !bsd.junction_behind);
}

#[test]
fn t_junction_successors_and_turns() {
    let g = build(&tee());
    assert_eq!(g.stats.junctions, 1);
    // Westbound on the bar: straight on west, or left turn south.
    let s = state(&g, [5.0, 0.0], 270.0);
    assert_eq!(moves(&g, s), vec![(180, -90.0, true), (270, 0.0, false)]);
    // Northbound up the stem: right (east) or left (west), no straight on.
    let s = state(&g, [0.0, -5.0], 0.0);
    assert_eq!(moves(&g, s), vec![(90, 90.0, true), (270, -90.0, true)]);
    // Southbound at the stem's dead end: no successor (no U-turn).
    let s = state(&g, [0.0, -95.0], 180.0);
    assert!(g.successors(s.0, s.1).is_empty());
}

#[test]
fn turn_threshold_is_configurable() {
    let e = ExtractBuilder::new()
        .street(&[(1, [0.0, 0.0]), (0, [100.0, 0.0])])
        .street(&[(0, [100.0, 0.0]), (2, [200.0, 40.0])])
        .street(&[(0, [100.0, 0.0]), (3, [100.0, -100.0])])
        .build();
    let bend = |t: f64| {
        let cfg = GraphConfig {
            turn_threshold_deg: t,
            ..GraphConfig::default()
        };
        let g = LocationGraph::build(&e, &cfg, &[]).unwrap();
        let s = state(&g, [95.0, 0.0], 90.0);
        let e = *g
            .successors(s.0, s.1)
            .iter()
            .find(|e| g.locations[e.to as usize].y > 0.0)
            .unwrap();
        (e.heading_change_deg.round(), e.turn)
    };
    // atan2(100, 40) is 68.2° from north: a bend of 21.8° to the left.
    assert_eq!(bend(30.0), (-22.0, false));
    assert_eq!(bend(20.0), (-22.0, true));
}

/// Every successor is a valid state one step on; none goes back to where it
/// came from; and on a two-way network every edge can be travelled back.
fn check_consistency(g: &LocationGraph, two_way: bool) {
    let n = g.locations.len() as u32;
    for e in &g.edges {
        assert!(e.to < n && e.from != e.to, "{e:?}");
        let (a, b) = (&g.locations[e.from as usize], &g.locations[e.to as usize]);
        let h = a.heading_towards(e.from_direction).to_radians();
        let step = [b.x - a.x, b.y - a.y];
        assert!(
            step[0] * h.sin() + step[1] * h.cos() > 0.0,
            "reverses: {e:?}"
        );
        // The successor's successors are states, and none is the origin.
        for e2 in g.successors(e.to, e.to_direction) {
            assert_ne!(e2.to, e.from, "{e:?} then {e2:?} is a U-turn");
        }
        if two_way {
            let back = g.successors(e.to, e.to_direction.reversed());
            assert!(
                back.iter()
                    .any(|r| r.to == e.from && r.to_direction == e.from_direction.reversed()),
                "{e:?} has no way back"
            );
        }
    }
}

#[test]
fn successors_are_consistent() {
    for e in [cross(), tee()] {
        check_consistency(&build(&e), true);
    }
}

#[test]
fn oneway_is_respected_and_can_be_switched_off() {
    let e = ExtractBuilder::new()
        .road(
            &[(1, [0.0, 0.0]), (2, [100.0, 0.0])],
            RoadClass::Secondary,
            Oneway::Forward,
        )
        .road(
            &[(2, [100.0, 0.0]), (3, [200.0, 0.0])],
            RoadClass::Secondary,
            Oneway::Backward,
        )
        .street(&[(2, [100.0, 0.0]), (4, [100.0, 100.0])])
        .build();
    let g = build(&e);
    check_consistency(&g, false);
    // Eastbound before node 2 may go north but not on east (against -1).
    let s = state(&g, [95.0, 0.0], 90.0);
    assert_eq!(moves(&g, s), vec![(0, -90.0, true)]);
    // Westbound on the first road is against its oneway: no successor.
    let s = state(&g, [55.0, 0.0], 270.0);
    assert!(g.successors(s.0, s.1).is_empty());
    let cfg = GraphConfig {
        respect_oneway: false,
        ..GraphConfig::default()
    };
    let g = LocationGraph::build(&e, &cfg, &[]).unwrap();
    check_consistency(&g, true);
    let s = state(&g, [95.0, 0.0], 90.0);
    assert_eq!(moves(&g, s).len(), 2);
}

#[test]
fn bsd_gap_on_a_street_with_a_building_gap() {
    // An eastbound street along y = 0; buildings on its north side with a
    // 24 m gap between x = 38 and 62, nothing on the south side.
    let e = ExtractBuilder::new()
        .street(&[(1, [0.0, 0.0]), (2, [100.0, 0.0])])
        .building([0.0, 6.0, 38.0, 20.0])
        .building([62.0, 6.0, 100.0, 20.0])
        .build();
    let g = build(&e);
    for l in &g.locations {
        let [f, b] = l.bsd;
        let in_gap = (40.0..60.0).contains(&l.x);
        assert_eq!(f.gap_left, in_gap, "forward left at x = {}", l.x);
        assert!(f.gap_right, "nothing south");
        assert_eq!((b.gap_right, b.gap_left), (f.gap_left, f.gap_right));
        assert!(!f.junction_ahead && !f.junction_behind);
    }
}

#[test]
fn junction_bits_use_the_configured_range() {
    let g = build(&cross());
    for l in &g.locations {
        let d = distance([l.x, l.y], [0.0, 0.0]);
        let near = d <= 15.0;
        let [f, b] = l.bsd;
        assert_eq!(f.junction_ahead || f.junction_behind, near, "at {d} m");
        assert_eq!(
            (f.junction_ahead, f.junction_behind),
            (b.junction_behind, b.junction_ahead)
        );
        assert!((l.junction_ahead_m.or(l.junction_behind_m).unwrap() as f64 - d).abs() < 1e-3);
    }
}

#[test]
fn no_drivable_roads_is_an_error() {
    let e = ExtractBuilder::new()
        .road(
            &[(1, [0.0, 0.0]), (2, [100.0, 0.0])],
            RoadClass::Path,
            Oneway::No,
        )
        .build();
    let err = LocationGraph::build(&e, &GraphConfig::default(), &[]).unwrap_err();
    assert!(matches!(err, GraphError::NoDrivableRoads { .. }), "{err}");
    assert!(err.to_string().contains("no drivable roads"));
}

fn spec(name: &str, e: &crate::osm::Extract, xy: [f64; 2], size: usize) -> TestAreaSpec {
    let (lat, lon) = e.frame.to_latlon(xy);
    TestAreaSpec {
        name: name.into(),
        lat,
        lon,
        size,
    }
}

#[test]
fn test_areas_grow_by_bfs_from_the_centre() {
    let e = cross();
    let areas = [spec("a", &e, [1.0, 1.0], 12), spec("b", &e, [0.0, 90.0], 5)];
    let g = LocationGraph::build(&e, &GraphConfig::default(), &areas).unwrap();
    assert_eq!(g.areas[0].locations, 12);
    let in_a: Vec<&Location> = g.locations.iter().filter(|l| l.area == Some(0)).collect();
    assert_eq!(in_a.len(), 12);
    // BFS from the centre grows along all four arms at once.
    assert!(in_a.iter().all(|l| distance([l.x, l.y], [0.0, 0.0]) < 40.0));
    for arm in [[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]] {
        let on_arm = |l: &&&Location| l.x * arm[0] + l.y * arm[1] > 0.0;
        assert!(in_a.iter().filter(on_arm).count() >= 2, "arm {arm:?}");
    }
    assert!(g.areas[0].km2 > 0.0 && g.areas[0].km2 < 0.01);
    assert_eq!(g.locations.iter().filter(|l| l.area == Some(1)).count(), 5);
    assert_eq!(g.areas[1].seed_location, at(&g, [0.0, 95.0]).id);
}

#[test]
fn a_centre_far_outside_the_extract_is_an_error() {
    let e = cross();
    // 500 m past the bbox (which already has a 50 m margin) is accepted…
    let near = spec("near", &e, [0.0, 650.0], 10);
    assert!(LocationGraph::build(&e, &GraphConfig::default(), &[near]).is_ok());
    // …5 km is not.
    let far = spec("far", &e, [5000.0, 0.0], 10);
    let err = LocationGraph::build(&e, &GraphConfig::default(), &[far]).unwrap_err();
    assert!(err.to_string().contains("outside the extract"), "{err}");
}

#[test]
fn rebuilding_gives_identical_graphs() {
    let e = cross();
    let (a, b) = (build(&e), build(&e));
    assert_eq!(a.locations, b.locations);
    assert_eq!(a.edges, b.edges);
}
