//! StreetLearn import on fixture directories in both layouts, with its
//! bad-input errors.

#[path = "osm_common/mod.rs"]
mod osm_common;

use std::path::Path;

use yah::graph::fixture::ExtractBuilder;
use yah::graph::streetlearn::StreetLearn;
use yah::graph::{Direction, GraphConfig, GraphError};
use yah::osm::{Extract, RoadClass};
use yah::projection::LocalFrame;

/// A west–east street (y = 0) with panoramas every 10 m from x = 0 to 40,
/// and a branch north from x = 20 (the junction) with two more.
fn panos(frame: &LocalFrame) -> Vec<(String, f64, f64, f64)> {
    let mut v = Vec::new();
    for (i, x) in [0.0, 10.0, 20.0, 30.0, 40.0].into_iter().enumerate() {
        let (lat, lon) = frame.to_latlon([x, 0.0]);
        // Yaws as a capture car driving east, some written negative.
        let yaw = if i % 2 == 0 { 90.0 } else { -270.0 };
        v.push((format!("p{i}"), yaw, lat, lon));
    }
    for (i, y) in [10.0, 20.0].into_iter().enumerate() {
        let (lat, lon) = frame.to_latlon([20.0, y]);
        v.push((format!("n{i}"), -180.0, lat, lon)); // driving south
    }
    v
}

/// Links both ways between neighbours, with their bearings.
fn links() -> Vec<(&'static str, f64, &'static str)> {
    let mut v = Vec::new();
    for w in ["p0", "p1", "p2", "p3", "p4"].windows(2) {
        v.push((w[0], 90.0, w[1]));
        v.push((w[1], 270.0, w[0]));
    }
    for (a, b) in [("p2", "n0"), ("n0", "n1")] {
        v.push((a, 0.0, b));
        v.push((b, 180.0, a));
    }
    v
}

fn write_2019(dir: &Path, frame: &LocalFrame) {
    let nodes: String = panos(frame)
        .iter()
        .map(|(id, yaw, lat, lon)| format!("{id},{yaw},{lat},{lon}\n"))
        .collect();
    std::fs::write(dir.join("nodes.txt"), nodes).unwrap();
    let l: String = links()
        .iter()
        .map(|(a, b, c)| format!("{a},{b},{c}\n"))
        .collect();
    std::fs::write(dir.join("links.txt"), l).unwrap();
}

fn write_touchdown(dir: &Path, frame: &LocalFrame) {
    let mut nodes = String::from("panoid,pano_yaw_angle,latitude,longitude\n");
    for (id, yaw, lat, lon) in panos(frame) {
        nodes += &format!("{id},{yaw},{lat},{lon}\n");
    }
    std::fs::write(dir.join("nodes.txt"), nodes).unwrap();
    let mut l = String::from("start_panoid,heading,end_panoid\n");
    for (a, b, c) in links() {
        l += &format!("{a},{b},{c}\n");
    }
    std::fs::write(dir.join("links.txt"), l).unwrap();
}

fn extract() -> Extract {
    ExtractBuilder::new()
        .road(
            &[(1, [-10.0, 0.0]), (2, [20.0, 0.0]), (3, [50.0, 0.0])],
            RoadClass::Secondary,
            yah::osm::Oneway::No,
        )
        .street(&[(2, [20.0, 0.0]), (4, [20.0, 30.0])])
        .building([-10.0, -20.0, 50.0, -6.0])
        .build()
}

#[test]
fn both_layouts_give_the_same_graph() {
    let e = extract();
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    write_2019(a.path(), &e.frame);
    write_touchdown(b.path(), &e.frame);
    let cfg = GraphConfig::default();
    let ga = StreetLearn::read(a.path())
        .unwrap()
        .to_graph(&e, &cfg, &[])
        .unwrap();
    let gb = StreetLearn::read(b.path())
        .unwrap()
        .to_graph(&e, &cfg, &[])
        .unwrap();
    assert_eq!(ga.locations, gb.locations);
    assert_eq!(ga.edges, gb.edges);
}

#[test]
fn panoramas_become_locations_with_labels() {
    let e = extract();
    let dir = tempfile::tempdir().unwrap();
    write_2019(dir.path(), &e.frame);
    let sl = StreetLearn::read(dir.path()).unwrap();
    let g = sl.to_graph(&e, &GraphConfig::default(), &[]).unwrap();
    assert_eq!(g.locations.len(), 7);
    let l = &g.locations;
    // Negative yaws are normalised; positions are the panoramas' own.
    assert_eq!((l[1].heading_deg, l[5].heading_deg), (90.0, 180.0));
    assert!((l[3].x - 30.0).abs() < 1e-6 && l[3].y.abs() < 1e-6);
    // Class from the nearest road; the junction is p2 (three neighbours).
    assert_eq!(
        (l[0].road_class, l[5].road_class),
        (RoadClass::Secondary, RoadClass::Residential)
    );
    assert_eq!(g.stats.junctions, 1);
    assert_eq!(
        (l[1].junction_ahead_m, l[1].junction_behind_m),
        (Some(10.0), None)
    );
    assert_eq!(l[2].junction_ahead_m, Some(0.0));
    // Eastbound at p1: on to p2 only (no reversal).
    let s: Vec<u32> = g
        .successors(1, Direction::Forward)
        .iter()
        .map(|e| e.to)
        .collect();
    assert_eq!(s, vec![2]);
    // Eastbound at the junction p2: straight on to p3 or left into the
    // branch, entered backward (n0 faces south): a turn of −90°.
    let s = g.successors(2, Direction::Forward);
    assert_eq!(s.len(), 2);
    let left = s.iter().find(|e| e.to == 5).unwrap();
    assert_eq!(left.to_direction, Direction::Backward);
    assert!(left.turn && (left.heading_change_deg + 90.0).abs() < 1e-3);
    // Northbound on the branch at n1 (its backward): the street ends.
    assert!(g.successors(6, Direction::Backward).is_empty());
    // BSD: the building lies south of the street: on the right going east.
    assert!(!l[1].bsd[0].gap_right && l[1].bsd[0].gap_left);
    assert!(l[1].bsd[1].gap_right && !l[1].bsd[1].gap_left);
}

fn read_err(dir: &Path) -> String {
    match StreetLearn::read(dir) {
        Err(e @ GraphError::StreetLearn { .. }) => e.to_string(),
        other => panic!("expected a StreetLearn error, got {other:?}"),
    }
}

#[test]
fn unknown_neighbour_names_file_and_line() {
    let e = extract();
    let dir = tempfile::tempdir().unwrap();
    write_2019(dir.path(), &e.frame);
    let mut l = std::fs::read_to_string(dir.path().join("links.txt")).unwrap();
    l += "p4,90,ghost\n";
    std::fs::write(dir.path().join("links.txt"), l).unwrap();
    let msg = read_err(dir.path());
    assert!(
        msg.contains("links.txt:13:") && msg.contains("`ghost`"),
        "{msg}"
    );
}

#[test]
fn malformed_lines_name_file_and_line() {
    let e = extract();
    let dir = tempfile::tempdir().unwrap();
    write_touchdown(dir.path(), &e.frame);
    let mut n = std::fs::read_to_string(dir.path().join("nodes.txt")).unwrap();
    n += "p9,north,60.17,24.94\n";
    std::fs::write(dir.path().join("nodes.txt"), &n).unwrap();
    let msg = read_err(dir.path());
    assert!(
        msg.contains("nodes.txt:9:") && msg.contains("yaw `north`"),
        "{msg}"
    );
    std::fs::write(dir.path().join("nodes.txt"), n.replace("p9,north,", "p9,")).unwrap();
    let msg = read_err(dir.path());
    assert!(
        msg.contains("nodes.txt:9:") && msg.contains("expected 4 fields"),
        "{msg}"
    );
    std::fs::remove_file(dir.path().join("links.txt")).unwrap();
    std::fs::write(dir.path().join("nodes.txt"), "p0,0,60.17,24.94\n").unwrap();
    let msg = read_err(dir.path());
    assert!(
        msg.contains("links.txt") && msg.contains("cannot read"),
        "{msg}"
    );
}

#[test]
fn yah_graph_streetlearn_writes_the_pano_table() {
    let Some(pbf) = osm_common::helsinki() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let sl = dir.path().join("sl");
    std::fs::create_dir(&sl).unwrap();
    // The fixture placed in Helsinki's frame (the extract's own centre).
    let ex = yah::osm::read_extract(&pbf).unwrap();
    write_2019(&sl, &ex.frame);
    let out = dir.path().join("out");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_yah"))
        .args(["graph", "--streetlearn", sl.to_str().unwrap(), "--osm"])
        .arg(&pbf)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("locations    7"));
    let batches = yah::store::read_parquet(&out.join("streetlearn_panos.parquet")).unwrap();
    let ids = batches[0]
        .column_by_name("pano_id")
        .unwrap()
        .as_any()
        .downcast_ref::<arrow::array::StringArray>()
        .unwrap();
    let got: Vec<&str> = ids.iter().map(|s| s.unwrap()).collect();
    assert_eq!(got, ["p0", "p1", "p2", "p3", "p4", "n0", "n1"]);
    let m = std::fs::read_to_string(out.join("manifest.json")).unwrap();
    assert!(
        m.contains("streetlearn_panos.parquet") && m.contains("nodes.txt"),
        "{m}"
    );
    assert_eq!(
        yah::graph::read_locations(&out.join("locations.parquet"))
            .unwrap()
            .len(),
        7
    );
}
