//! A small hand-made street scene, for tests, benchmarks and examples that
//! must not depend on a real extract.
//!
//! A straight north–south street along x = 0 (y from −300 to 300 m), 8 m
//! wide, with a junction: an east–west street at y = 100. On the **west**
//! (left when travelling north) a row of buildings 12–24 m tall from
//! x = −30 to −7, with a 20 m gap at y ∈ [10, 30]. On the **east** a park
//! from x = 7 to 60 (y ∈ [−60, 60]) with trees, and buildings beyond it.
//! Water south of y = −150 on the east side.

use geo::{LineString, MultiPolygon, Polygon};

use crate::graph::{Bsd, Location};
use crate::osm::{Area, AreaClass, Building, Extract, IngestStats, Oneway, Road, RoadClass, Tree};
use crate::projection::LocalFrame;

fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Polygon<f64> {
    Polygon::new(
        LineString::from(vec![(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)]),
        vec![],
    )
}

fn road(way_id: i64, a: (f64, f64), b: (f64, f64)) -> Road {
    Road {
        way_id,
        class: RoadClass::Residential,
        oneway: Oneway::No,
        tunnel: false,
        bridge: false,
        layer: 0,
        width_m: Some(8.0),
        lanes: None,
        node_ids: vec![way_id * 10, way_id * 10 + 1],
        line: LineString::from(vec![a, b]),
    }
}

fn building(osm_id: i64, p: Polygon<f64>, height_m: f32) -> Building {
    Building {
        osm_id,
        is_relation: false,
        height_m: Some(height_m),
        levels: None,
        footprint: MultiPolygon(vec![p]),
    }
}

/// The fixture street (see the module doc).
pub fn street_extract() -> Extract {
    let mut buildings = Vec::new();
    // West row: blocks of 20 m along the street, a gap at y ∈ [10, 30].
    let mut id = 1;
    for k in -14..14 {
        let y0 = k as f64 * 20.0 + 10.0;
        if y0 == 10.0 || (90.0..110.0).contains(&(y0 + 10.0)) {
            continue;
        }
        let h = 12.0 + ((k + 14) % 4) as f32 * 4.0;
        buildings.push(building(id, rect(-30.0, y0, -7.0, y0 + 19.0), h));
        id += 1;
    }
    // East: buildings beyond the park.
    for k in -3..3 {
        let y0 = k as f64 * 20.0;
        buildings.push(building(id, rect(65.0, y0, 90.0, y0 + 18.0), 20.0));
        id += 1;
    }
    let trees = (0..6)
        .flat_map(|i| {
            (0..4).map(move |j| Tree {
                xy: [15.0 + i as f64 * 8.0, -45.0 + j as f64 * 30.0],
            })
        })
        .collect();
    Extract {
        frame: LocalFrame::new(60.17, 24.94),
        bbox: [60.165, 24.93, 60.175, 24.95],
        roads: vec![
            road(1, (0.0, -300.0), (0.0, 300.0)),
            road(2, (-200.0, 100.0), (200.0, 100.0)),
        ],
        buildings,
        areas: vec![
            Area {
                osm_id: 100,
                class: AreaClass::Park,
                polygon: MultiPolygon(vec![rect(7.0, -60.0, 60.0, 60.0)]),
            },
            Area {
                osm_id: 101,
                class: AreaClass::Water,
                polygon: MultiPolygon(vec![rect(7.0, -300.0, 300.0, -150.0)]),
            },
        ],
        railways: vec![],
        trees,
        stats: IngestStats::default(),
    }
}

/// A location of the fixture street at `(x, y)` facing `heading_deg`.
pub fn location(id: u32, x: f64, y: f64, heading_deg: f32) -> Location {
    let frame = LocalFrame::new(60.17, 24.94);
    let (lat, lon) = frame.to_latlon([x, y]);
    Location {
        id,
        lat,
        lon,
        x,
        y,
        heading_deg,
        road_class: RoadClass::Residential,
        is_tunnel: false,
        is_bridge: false,
        is_motorway: false,
        junction_ahead_m: None,
        junction_behind_m: None,
        bsd: [Bsd::default(); 2],
        area: None,
    }
}

/// `n` locations every 10 m up the fixture street, heading north.
pub fn street_locations(n: u32) -> Vec<Location> {
    (0..n)
        .map(|i| location(i, 0.0, -100.0 + i as f64 * 10.0 % 300.0, 0.0))
        .collect()
}
