//! `yah graph` end to end: the summary, the files, and one-line errors with
//! a non-zero exit and no output on bad input.

#[path = "osm_common/mod.rs"]
mod osm_common;

use std::path::Path;
use std::process::{Command, Output};

fn yah(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_yah"))
        .args(args)
        .env("NO_COLOR", "1")
        .output()
        .unwrap()
}

/// `yah graph --osm F --out DIR`.
fn graph_osm(f: &Path, out: &Path) -> Output {
    yah(&[
        "graph",
        "--osm",
        f.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ])
}

/// The run failed with exactly one line on stderr containing every `needle`,
/// and left nothing in `out`.
fn fails_cleanly(o: &Output, out: &Path, needles: &[&str]) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "succeeded: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "not one line: {err}");
    for n in needles {
        assert!(err.contains(n), "`{n}` missing from: {err}");
    }
    let left = std::fs::read_dir(out).map(|d| d.count()).unwrap_or(0);
    assert_eq!(left, 0, "output left behind in {}", out.display());
}

fn pipeline(dir: &Path, pbf: &Path, extra: &str) -> std::path::PathBuf {
    let p = dir.join("p.toml");
    let text = format!(
        "[dataset]\nname = \"t\"\nosm = \"{}\"\nout = \"{}\"\n{extra}",
        pbf.display(),
        dir.join("out").display()
    );
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn graph_of_helsinki_with_flag_overrides() {
    let Some(pbf) = osm_common::helsinki() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let run = || {
        yah(&[
            "graph",
            "--pipeline",
            "pipelines/helsinki.toml",
            "--osm",
            pbf.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--spacing",
            "12.5",
            "--oneway",
            "off",
            "--test-area-size",
            "300",
        ])
    };
    let o = run();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for want in [
        "locations",
        "edges",
        "km",
        "junctions",
        "test area    centre: 300 locations",
        "km²",
        "clipped      65 drivable ways",
        "every 12.5 m, oneway ignored",
        "time",
    ] {
        assert!(text.contains(want), "`{want}` missing from:\n{text}");
    }
    let manifest = std::fs::read_to_string(out.join("manifest.json")).unwrap();
    assert!(manifest.contains("\"spacing_m\": 12.5"), "{manifest}");
    assert!(manifest.contains("\"respect_oneway\": false"));
    assert!(manifest.contains(&yah::store::sha256_file(&pbf).unwrap()));
    let first: Vec<Vec<u8>> = ["locations.parquet", "edges.parquet", "manifest.json"]
        .iter()
        .map(|f| std::fs::read(out.join(f)).unwrap())
        .collect();
    assert!(run().status.success());
    for (f, bytes) in ["locations.parquet", "edges.parquet", "manifest.json"]
        .iter()
        .zip(&first)
    {
        assert_eq!(
            &std::fs::read(out.join(f)).unwrap(),
            bytes,
            "{f} differs on rerun"
        );
    }
}

#[test]
fn missing_extract_is_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = graph_osm(Path::new("no/such.osm.pbf"), &out);
    fails_cleanly(&o, &out, &["no/such.osm.pbf", "not found"]);
}

#[test]
fn a_text_file_is_not_pbf() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("roads.osm.pbf");
    std::fs::write(&f, "just some text, not protobuf\n").unwrap();
    let out = dir.path().join("out");
    let o = graph_osm(&f, &out);
    fails_cleanly(&o, &out, &["roads.osm.pbf", "not an OSM PBF"]);
}

#[test]
fn truncated_pbf_is_one_line() {
    let Some(pbf) = osm_common::helsinki() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("cut.osm.pbf");
    let bytes = std::fs::read(&pbf).unwrap();
    std::fs::write(&f, &bytes[..bytes.len() / 2]).unwrap();
    let out = dir.path().join("out");
    let o = graph_osm(&f, &out);
    fails_cleanly(&o, &out, &["cut.osm.pbf", "truncated"]);
}

#[test]
fn no_drivable_roads_is_one_line() {
    // Central Helsinki has no motorway: with only that class it has no roads.
    let Some(pbf) = osm_common::helsinki() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let p = pipeline(dir.path(), &pbf, "[graph]\nroad_classes = [\"motorway\"]\n");
    let o = yah(&["graph", "--pipeline", p.to_str().unwrap()]);
    fails_cleanly(
        &o,
        &dir.path().join("out"),
        &["Helsinki.osm.pbf", "no drivable roads", "road_classes"],
    );
}

#[test]
fn test_area_centre_outside_the_extract_is_one_line() {
    let Some(pbf) = osm_common::helsinki() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    // Tallinn, 80 km south of Helsinki.
    let p = pipeline(
        dir.path(),
        &pbf,
        "[[test_area]]\nname = \"tallinn\"\nlat = 59.437\nlon = 24.745\n",
    );
    let o = yah(&["graph", "--pipeline", p.to_str().unwrap()]);
    fails_cleanly(
        &o,
        &dir.path().join("out"),
        &["tallinn", "outside the extract"],
    );
}

#[test]
fn unknown_pipeline_key_is_one_line_with_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let p = pipeline(
        dir.path(),
        Path::new("x.osm.pbf"),
        "[graph]\nspacnig_m = 5\n",
    );
    let o = yah(&["graph", "--pipeline", p.to_str().unwrap()]);
    let want = format!("{}:6:", p.display());
    fails_cleanly(&o, &dir.path().join("out"), &[&want, "spacnig_m"]);
}

#[test]
fn bad_flag_values_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = yah(&[
        "graph",
        "--osm",
        "a.osm.pbf",
        "--out",
        out.to_str().unwrap(),
        "--oneway",
        "maybe",
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("use `on` or `off`"));
}
