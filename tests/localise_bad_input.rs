//! Bad golden folders get one-line errors naming the file and the row.

use std::fs;
use std::path::Path;

use yah::localise::golden::GoldenArea;
use yah::localise::npy::encode_npy_f32;

/// A 3-location chain 0 → 1 → 2 with one route and its turn bits.
fn write_ok(dir: &Path) {
    fs::write(
        dir.join("metadata.csv"),
        "index,streetlearn_global_index,lat,lon,yaw_deg,highway_flag,out_degree\n0,0,,,0,0,1\n1,1,,,10,0,1\n2,2,,,90,0,0\n",
    )
    .unwrap();
    fs::write(
        dir.join("edges.csv"),
        "from_index,to_index,order,bearing_deg\n0,1,0,0\n1,2,0,0\n",
    )
    .unwrap();
    fs::write(
        dir.join("test_routes.csv"),
        "route_id,step,index\n0,0,0\n0,1,1\n0,2,2\n",
    )
    .unwrap();
    fs::write(
        dir.join("test_turns_30.csv"),
        "route_id,step,turn\n0,1,0\n0,2,1\n",
    )
    .unwrap();
    let d = [0.0f32; 6];
    fs::write(dir.join("es_s1_map.npy"), encode_npy_f32(3, 2, &d)).unwrap();
    fs::write(dir.join("es_s1_image.npy"), encode_npy_f32(3, 2, &d)).unwrap();
}

fn err_of(dir: &Path) -> String {
    GoldenArea::read(dir)
        .and_then(|a| a.turns(30).map(|_| a))
        .and_then(|a| a.features("es_s1"))
        .unwrap_err()
        .to_string()
}

#[test]
fn good_folder_reads() {
    let t = tempfile::tempdir().unwrap();
    write_ok(t.path());
    let a = GoldenArea::read(t.path()).unwrap();
    assert_eq!(a.routes.routes, vec![vec![0, 1, 2]]);
    assert_eq!(a.turns(30).unwrap().bits, vec![vec![false, true]]);
    assert_eq!(a.features("es_s1").unwrap().map.rows(), 3);
}

#[test]
fn missing_file_is_named() {
    let t = tempfile::tempdir().unwrap();
    write_ok(t.path());
    fs::remove_file(t.path().join("edges.csv")).unwrap();
    assert!(
        err_of(t.path()).contains("edges.csv"),
        "{}",
        err_of(t.path())
    );
}

#[test]
fn route_through_a_missing_edge_names_file_and_line() {
    let t = tempfile::tempdir().unwrap();
    write_ok(t.path());
    fs::write(
        t.path().join("test_routes.csv"),
        "route_id,step,index\n0,0,0\n0,1,2\n0,2,1\n",
    )
    .unwrap();
    let e = err_of(t.path());
    assert!(
        e.contains("test_routes.csv:3") && e.contains("not an edge"),
        "{e}"
    );
}

#[test]
fn mismatched_row_counts_are_rejected() {
    let t = tempfile::tempdir().unwrap();
    write_ok(t.path());
    fs::write(
        t.path().join("test_turns_30.csv"),
        "route_id,step,turn\n0,1,0\n",
    )
    .unwrap();
    let e = err_of(t.path());
    assert!(
        e.contains("test_turns_30.csv") && e.contains("expected 2"),
        "{e}"
    );
    write_ok(t.path());
    fs::write(
        t.path().join("es_s1_map.npy"),
        encode_npy_f32(2, 2, &[0.0; 4]),
    )
    .unwrap();
    let e = err_of(t.path());
    assert!(e.contains("es_s1_map.npy") && e.contains("2 rows"), "{e}");
    write_ok(t.path());
    fs::write(
        t.path().join("metadata.csv"),
        "index,yaw_deg,out_degree\n0,0,1\n1,10,2\n2,90,0\n",
    )
    .unwrap();
    let e = err_of(t.path());
    assert!(
        e.contains("metadata.csv:3") && e.contains("out_degree"),
        "{e}"
    );
}

#[test]
fn nan_descriptors_are_rejected() {
    let t = tempfile::tempdir().unwrap();
    write_ok(t.path());
    fs::write(
        t.path().join("es_s1_image.npy"),
        encode_npy_f32(3, 2, &[0.0, 0.0, 0.0, f32::NAN, 0.0, 0.0]),
    )
    .unwrap();
    let e = err_of(t.path());
    assert!(e.contains("es_s1_image.npy") && e.contains("row 1"), "{e}");
}
