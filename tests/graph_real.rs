//! The location graph of the real extracts: data/Helsinki.osm.pbf and
//! $YAH_SHARED/osm/manhattan_midtown.osm.pbf (skipped loudly when absent,
//! failing under CI=true).

#[path = "osm_common/mod.rs"]
mod osm_common;

use std::collections::{HashSet, VecDeque};
use std::path::Path;

use yah::graph::{GraphConfig, LocationGraph};
use yah::pipeline::Pipeline;
use yah::projection::distance;

fn graph_of(pbf: &Path, pipeline: &str) -> LocationGraph {
    let extract = yah::osm::read_extract(pbf).unwrap();
    let p = Pipeline::load(Path::new(pipeline)).unwrap();
    LocationGraph::build(&extract, &p.graph, &p.test_areas).unwrap()
}

/// Consecutive locations on a chain are one spacing apart along the road;
/// away from junctions, on straight road (|Δheading| ≤ 10°), the straight
/// line between them is too (±0.5 m) for all but a few pairs with a jog in
/// the polyline between them, and never longer. Returns the pairs checked.
fn check_spacing(g: &LocationGraph, spacing: f64) -> usize {
    let far = |d: Option<f32>| d.is_none_or(|d| f64::from(d) > spacing);
    let (mut checked, mut off) = (0, Vec::new());
    for e in &g.edges {
        let (a, b) = (&g.locations[e.from as usize], &g.locations[e.to as usize]);
        let (pa, pb) = (
            g.chain_position(e.from).unwrap(),
            g.chain_position(e.to).unwrap(),
        );
        if pa.chain != pb.chain || e.from.abs_diff(e.to) != 1 {
            continue;
        }
        assert!(
            ((pa.along_m - pb.along_m).abs() - spacing).abs() < 1e-6,
            "{e:?}"
        );
        let d = distance([a.x, a.y], [b.x, b.y]);
        assert!(d <= spacing + 1e-6, "chord {d} longer than the road: {e:?}");
        let away = [a, b]
            .iter()
            .all(|l| far(l.junction_ahead_m) && far(l.junction_behind_m));
        if away && e.heading_change_deg.abs() <= 10.0 {
            checked += 1;
            if (d - spacing).abs() > 0.5 {
                off.push((e.from, e.to, d));
            }
        }
    }
    assert!(
        off.len() * 1000 <= checked,
        "{} of {checked} pairs off spacing: {:?}",
        off.len(),
        &off[..off.len().min(10)]
    );
    checked
}

/// No successor stays put or U-turns, and every edge's successor list
/// starts where the edge ends.
fn check_successors(g: &LocationGraph) {
    let edges: HashSet<_> = g
        .edges
        .iter()
        .map(|e| (e.from, e.from_direction, e.to, e.to_direction))
        .collect();
    for e in &g.edges {
        assert_ne!(e.from, e.to);
        let back = (e.to, e.to_direction.reversed(), e.from, e.from_direction);
        assert!(!edges.contains(&back), "U-turn {e:?}");
        for e2 in g.successors(e.to, e.to_direction) {
            assert_eq!((e2.from, e2.from_direction), (e.to, e.to_direction));
        }
    }
}

/// Every test area is connected through edges inside it.
fn check_areas_connected(g: &LocationGraph) {
    for (ai, a) in g.areas.iter().enumerate() {
        let inside: HashSet<u32> = g
            .locations
            .iter()
            .filter(|l| l.area == Some(ai as u16))
            .map(|l| l.id)
            .collect();
        assert_eq!(inside.len(), a.locations);
        let mut adj: std::collections::HashMap<u32, Vec<u32>> = Default::default();
        for e in &g.edges {
            if inside.contains(&e.from) && inside.contains(&e.to) {
                adj.entry(e.from).or_default().push(e.to);
                adj.entry(e.to).or_default().push(e.from);
            }
        }
        let mut seen = HashSet::from([a.seed_location]);
        let mut q = VecDeque::from([a.seed_location]);
        while let Some(v) = q.pop_front() {
            for &n in adj.get(&v).into_iter().flatten() {
                if seen.insert(n) {
                    q.push_back(n);
                }
            }
        }
        assert_eq!(seen.len(), inside.len(), "area {} is not connected", a.name);
    }
}

/// The checks every real extract passes: road km against SOURCES.md,
/// ~one location per spacing of road, junctions in range, spacing,
/// connected test areas, consistent successors.
fn check_real(g: &LocationGraph, road_km: f64, junctions: std::ops::RangeInclusive<usize>) {
    let km = g.stats.road_km;
    assert!((km - road_km).abs() < road_km * 0.01 + 0.1, "{km} km");
    let per_km = g.locations.len() as f64 / km;
    assert!(
        (90.0..=102.0).contains(&per_km),
        "{per_km} locations per km"
    );
    assert!(
        junctions.contains(&g.stats.junctions),
        "{}",
        g.stats.junctions
    );
    let n = check_spacing(g, GraphConfig::default().spacing_m);
    assert!(n > g.locations.len() / 2, "only {n} pairs checked");
    check_areas_connected(g);
    check_successors(g);
}

#[test]
fn helsinki_graph() {
    let Some(pbf) = osm_common::helsinki() else {
        return;
    };
    let g = graph_of(&pbf, "pipelines/helsinki.toml");
    // SOURCES.md: 32.7 km of drivable road, 280 drivable junctions, 65
    // drivable ways clipped.
    check_real(&g, 32.7, 250..=300);
    assert_eq!(g.stats.ways_clipped, 65);
    assert_eq!(g.areas[0].locations, 800);
}

#[test]
fn manhattan_midtown_graph() {
    let Some(dir) = osm_common::shared_osm() else {
        return;
    };
    let pbf = dir.join("manhattan_midtown.osm.pbf");
    let g = graph_of(&pbf, "pipelines/manhattan.toml");
    // SOURCES.md: 192.1 km of drivable road, 1147 drivable junctions.
    check_real(&g, 192.1, 1050..=1200);
    // The Union Square centre lies ~150 m south of the extract: it still works.
    let a = &g.areas[0];
    assert_eq!((a.name.as_str(), a.locations), ("unionsquare", 5000));
    assert!(a.seed_distance_m < 300.0, "{}", a.seed_distance_m);
    assert!((0.5..5.0).contains(&a.km2), "{} km²", a.km2);
}
