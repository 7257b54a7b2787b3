//! The graph's files: written atomically, read back equal, byte-identical
//! on rerun, and (when `YAH_PYTHON` names a python with pyarrow) readable
//! by pyarrow with the documented columns.

use std::path::Path;

use yah::graph::fixture::ExtractBuilder;
use yah::graph::output::{EDGES_FILE, FileRecord, LOCATIONS_FILE, MANIFEST_FILE};
use yah::graph::{GraphConfig, LocationGraph, read_edges, read_locations, write_graph};
use yah::pipeline::TestAreaSpec;

fn written(dir: &Path) -> LocationGraph {
    let e = ExtractBuilder::new()
        .street(&[(1, [-100.0, 0.0]), (0, [0.0, 0.0]), (2, [100.0, 0.0])])
        .street(&[(0, [0.0, 0.0]), (3, [0.0, -80.0])])
        .building([10.0, 6.0, 60.0, 20.0])
        .build();
    let (lat, lon) = e.frame.to_latlon([0.0, 0.0]);
    let areas = [TestAreaSpec {
        name: "middle".into(),
        lat,
        lon,
        size: 6,
    }];
    let g = LocationGraph::build(&e, &GraphConfig::default(), &areas).unwrap();
    let input = dir.join("input.bin");
    std::fs::write(&input, b"stand-in extract").unwrap();
    let inputs = [FileRecord::of(&input, "input.bin".into()).unwrap()];
    write_graph(dir, &g, &inputs, &GraphConfig::default(), &[]).unwrap();
    g
}

#[test]
fn files_read_back_equal_and_rerun_byte_identically() {
    let dir = tempfile::tempdir().unwrap();
    let g = written(dir.path());
    assert_eq!(
        read_locations(&dir.path().join(LOCATIONS_FILE)).unwrap(),
        g.locations
    );
    assert_eq!(read_edges(&dir.path().join(EDGES_FILE)).unwrap(), g.edges);
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join(MANIFEST_FILE)).unwrap()).unwrap();
    assert_eq!(m["counts"]["locations"], g.locations.len());
    assert_eq!(m["counts"]["edges"], g.edges.len());
    assert_eq!(
        m["inputs"][0]["sha256"],
        yah::store::sha256_bytes(b"stand-in extract")
    );
    assert_eq!(m["yah_version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(m["test_areas"][0]["locations"], 6);
    let outputs = m["outputs"].as_array().unwrap();
    for o in outputs {
        let f = dir.path().join(o["path"].as_str().unwrap());
        assert_eq!(o["sha256"], yah::store::sha256_file(&f).unwrap());
    }
    let before: Vec<Vec<u8>> = [LOCATIONS_FILE, EDGES_FILE, MANIFEST_FILE]
        .iter()
        .map(|f| std::fs::read(dir.path().join(f)).unwrap())
        .collect();
    written(dir.path());
    for (f, b) in [LOCATIONS_FILE, EDGES_FILE, MANIFEST_FILE]
        .iter()
        .zip(&before)
    {
        assert_eq!(&std::fs::read(dir.path().join(f)).unwrap(), b, "{f}");
    }
    // Only the three files: no temporary files left behind.
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 4, "{names:?}");
}

const PYARROW_CHECK: &str = r#"
import sys, pyarrow.parquet as pq
d = sys.argv[1]
loc = pq.read_table(f"{d}/locations.parquet")
edg = pq.read_table(f"{d}/edges.parquet")
want_loc = ["id", "lat", "lon", "x", "y", "heading_deg", "road_class", "is_tunnel",
            "is_bridge", "is_motorway", "junction_ahead_m", "junction_behind_m",
            "bsd_forward", "bsd_backward", "area_id", "area"]
assert loc.column_names == want_loc, loc.column_names
assert edg.column_names == ["from", "from_direction", "to", "to_direction",
                            "heading_change_deg", "turn"], edg.column_names
ids = loc.column("id").to_pylist()
assert ids == list(range(len(ids)))
areas = loc.column("area").to_pylist()
print(loc.num_rows, edg.num_rows, areas.count("middle"), sum(edg.column("turn").to_pylist()))
"#;

#[test]
fn pyarrow_reads_the_files() {
    let Some(python) = std::env::var_os("YAH_PYTHON") else {
        eprintln!(
            "\n*** WARNING: YAH_PYTHON is not set: SKIPPING the pyarrow check (make test sets it) ***\n"
        );
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let g = written(dir.path());
    let o = std::process::Command::new(python)
        .args(["-c", PYARROW_CHECK])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let turns = g.edges.iter().filter(|e| e.turn).count();
    let want = format!("{} {} 6 {turns}", g.locations.len(), g.edges.len());
    assert_eq!(String::from_utf8_lossy(&o.stdout).trim(), want);
}
