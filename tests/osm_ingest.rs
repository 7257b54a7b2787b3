//! Ingest of the real extracts: counts against the characterisation table
//! of `shared/osm/SOURCES.md` (made independently with pyosmium), the
//! Helsinki clip counters, coastline water in Manhattan, determinism.

mod osm_common;

use std::collections::HashSet;

use geo::{Contains, Point};
use yah::osm::{AreaClass, Extract, RoadClass, read_extract};

/// One row of SOURCES.md's table: file, nodes, ways, relations, highway
/// ways, building ways, building multipolygon relations.
struct Row {
    file: &'static str,
    nodes: u64,
    ways: u64,
    rels: u64,
    highway_ways: usize,
    building_ways: usize,
    building_mps: usize,
}

const TABLE: [Row; 6] = [
    Row {
        file: "manhattan_midtown.osm.pbf",
        nodes: 126241,
        ways: 27055,
        rels: 1499,
        highway_ways: 9052,
        building_ways: 8041,
        building_mps: 44,
    },
    Row {
        file: "manhattan_lower_brooklyn.osm.pbf",
        nodes: 226805,
        ways: 40635,
        rels: 1566,
        highway_ways: 17132,
        building_ways: 9937,
        building_mps: 107,
    },
    Row {
        file: "baltimore_east.osm.pbf",
        nodes: 51385,
        ways: 7230,
        rels: 167,
        highway_ways: 3844,
        building_ways: 1731,
        building_mps: 7,
    },
    Row {
        file: "monaco.osm.pbf",
        nodes: 180118,
        ways: 27377,
        rels: 212,
        highway_ways: 2927,
        building_ways: 23370,
        building_mps: 3,
    },
    Row {
        file: "helsinki_centre.osm.pbf",
        nodes: 24260,
        ways: 5130,
        rels: 620,
        highway_ways: 2650,
        building_ways: 433,
        building_mps: 67,
    },
    Row {
        file: "krems_old_town.osm.pbf",
        nodes: 15042,
        ways: 2402,
        rels: 73,
        highway_ways: 838,
        building_ways: 1195,
        building_mps: 0,
    },
];

fn in_bbox(ex: &Extract, xy: (f64, f64), tol_deg: f64) -> bool {
    let (lat, lon) = ex.frame.to_latlon([xy.0, xy.1]);
    let b = ex.bbox;
    lat >= b[0] - tol_deg && lat <= b[2] + tol_deg && lon >= b[1] - tol_deg && lon <= b[3] + tol_deg
}

#[test]
fn counts_are_plausible_for_every_shared_extract() {
    let Some(dir) = osm_common::shared_osm() else {
        return;
    };
    for row in &TABLE {
        let ex = read_extract(&dir.join(row.file)).unwrap();
        let s = &ex.stats;
        let f = row.file;
        // Element counts are exact: both readers see every element once.
        assert_eq!(
            (s.nodes, s.ways, s.relations),
            (row.nodes, row.ways, row.rels),
            "{f}"
        );
        // Highway ways yah keeps: all but construction/proposed/platform/…
        let hw: HashSet<i64> = ex.roads.iter().map(|r| r.way_id).collect();
        assert!(
            hw.len() <= row.highway_ways && hw.len() * 100 >= row.highway_ways * 85,
            "{f}: {} highway ways of {}",
            hw.len(),
            row.highway_ways
        );
        // Building ways yah keeps: the closed ones whose nodes are all present.
        let bw = ex.buildings.iter().filter(|b| !b.is_relation).count();
        let bm = ex.buildings.len() - bw;
        assert!(
            bw <= row.building_ways && bw * 100 >= row.building_ways * 85,
            "{f}: {bw} building ways of {}",
            row.building_ways
        );
        assert!(
            bm <= row.building_mps && bm * 100 >= row.building_mps * 80,
            "{f}: {bm} building MPs of {}",
            row.building_mps
        );
        // Every road piece has matching ids and points, at least two.
        assert!(
            ex.roads
                .iter()
                .all(|r| r.line.0.len() >= 2 && r.line.0.len() == r.node_ids.len()),
            "{f}"
        );
        // Output order is by OSM id.
        assert!(
            ex.roads.windows(2).all(|w| w[0].way_id <= w[1].way_id),
            "{f}"
        );
        // The frame is centred on the header bbox.
        assert!(
            (ex.frame.lat0 - (ex.bbox[0] + ex.bbox[2]) / 2.0).abs() < 1e-12,
            "{f}"
        );
    }
}

#[test]
fn helsinki_cuts_65_drivable_ways_at_186_missing_refs() {
    let Some(path) = osm_common::helsinki() else {
        return;
    };
    let ex = read_extract(&path).unwrap();
    assert_eq!(ex.stats.drivable_ways_clipped, 65);
    assert_eq!(ex.stats.drivable_missing_node_refs, 186);
    assert!(ex.stats.ways_clipped >= 65 && ex.stats.missing_node_refs >= 186);
    // Cut, not dropped: clipped drivable ways still have pieces.
    let drivable: HashSet<i64> = ex
        .roads
        .iter()
        .filter(|r| r.class.is_drivable())
        .map(|r| r.way_id)
        .collect();
    let pieces = ex.roads.iter().filter(|r| r.class.is_drivable()).count();
    // SOURCES.md lists 1002 drivable ways (service 245, residential 243,
    // unclassified 169, primary 145, secondary 144, tertiary 47, primary_link 7,
    // tertiary_link 2); 937 are complete. More than 937 survive, so clipped
    // ways are kept as pieces (those with under two nodes inside vanish).
    assert!(
        drivable.len() > 1002 - 65 && drivable.len() <= 1002,
        "{}",
        drivable.len()
    );
    assert!(pieces >= drivable.len());
    // Many buildings are multipolygons, some with courtyards.
    assert!(
        ex.buildings
            .iter()
            .any(|b| b.is_relation && b.footprint.0.iter().any(|p| !p.interiors().is_empty()))
    );
}

#[test]
fn drivable_set_is_the_graph_default() {
    let default: HashSet<RoadClass> = yah::graph::config::GraphConfig::default()
        .road_classes
        .into_iter()
        .collect();
    let drivable: HashSet<RoadClass> = RoadClass::ALL
        .into_iter()
        .filter(|c| c.is_drivable())
        .collect();
    assert_eq!(default, drivable);
}

#[test]
fn midtown_has_hudson_and_east_river_water_from_coastline() {
    let Some(dir) = osm_common::shared_osm() else {
        return;
    };
    let ex = read_extract(&dir.join("manhattan_midtown.osm.pbf")).unwrap();
    let sea: Vec<_> = ex
        .areas
        .iter()
        .filter(|a| a.osm_id == 0 && a.class == AreaClass::Water)
        .collect();
    assert!(!sea.is_empty());
    assert_eq!(ex.stats.coastline_problems, 0);
    for a in &sea {
        for p in &a.polygon.0 {
            assert!(
                p.exterior()
                    .0
                    .iter()
                    .all(|c| in_bbox(&ex, (c.x, c.y), 1e-7))
            );
        }
    }
    let water = |lat: f64, lon: f64| {
        let xy = ex.frame.to_xy(lat, lon);
        sea.iter()
            .any(|a| a.polygon.contains(&Point::new(xy[0], xy[1])))
    };
    assert!(water(40.7550, -74.0100), "Hudson off W 44th St");
    assert!(water(40.7450, -73.9650), "East River off E 34th St");
    assert!(!water(40.7484, -73.9857), "Empire State Building");
    assert!(!water(40.7420, -74.0000), "Chelsea");
}

#[test]
fn reading_twice_gives_identical_features() {
    let Some(path) = osm_common::helsinki() else {
        return;
    };
    let (a, b) = (read_extract(&path).unwrap(), read_extract(&path).unwrap());
    assert_eq!(a.roads, b.roads);
    assert_eq!(a.buildings, b.buildings);
    assert_eq!(a.areas, b.areas);
    assert_eq!(a.railways, b.railways);
    assert_eq!(a.trees, b.trees);
    assert_eq!(a.stats, b.stats);
}
