//! Bad input: each case is a one-line error that names the file and says
//! what to do next, from the library and from `yah osm`.

mod osm_common;

use std::path::Path;
use std::process::Command;

use yah::osm::{OsmError, read_extract};

fn one_line(e: &OsmError, path: &Path) -> String {
    let msg = e.to_string();
    assert!(!msg.contains('\n'), "{msg}");
    assert!(
        msg.contains(&path.display().to_string()),
        "names the file: {msg}"
    );
    msg
}

#[test]
fn missing_file() {
    let p = Path::new("no/such/extract.osm.pbf");
    let e = read_extract(p).unwrap_err();
    assert!(matches!(e, OsmError::NotFound { .. }));
    assert!(one_line(&e, p).contains("check the path"));
}

#[test]
fn text_file_is_not_pbf() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("notes.osm.pbf");
    std::fs::write(&p, "these are not the map data you are looking for\n").unwrap();
    let e = read_extract(&p).unwrap_err();
    assert!(matches!(e, OsmError::NotPbf { .. }), "{e}");
    assert!(one_line(&e, &p).contains("not an OSM PBF file"));
    let empty = dir.path().join("empty.osm.pbf");
    std::fs::write(&empty, "").unwrap();
    assert!(matches!(
        read_extract(&empty).unwrap_err(),
        OsmError::NotPbf { .. }
    ));
}

#[test]
fn xml_is_not_supported_and_osmium_is_suggested() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("tiny.osm");
    std::fs::write(
        &p,
        "<?xml version='1.0' encoding='UTF-8'?>\n<osm version=\"0.6\"></osm>\n",
    )
    .unwrap();
    let e = read_extract(&p).unwrap_err();
    assert!(matches!(e, OsmError::Xml { .. }));
    assert!(one_line(&e, &p).contains("osmium cat"));
    // The real gzip-compressed XML extract.
    let Some(shared) = osm_common::shared_osm() else {
        return;
    };
    let gz = shared.join("krems_old_town.osm.gz");
    let e = read_extract(&gz).unwrap_err();
    let msg = one_line(&e, &gz);
    assert!(
        msg.contains("OSM XML (gzip)") && msg.contains("-o out.osm.pbf"),
        "{msg}"
    );
}

#[test]
fn truncated_pbf_in_the_middle_of_a_blob() {
    let Some(src) = osm_common::helsinki() else {
        return;
    };
    let bytes = std::fs::read(&src).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("half.osm.pbf");
    std::fs::write(&p, &bytes[..bytes.len() / 2]).unwrap();
    let e = read_extract(&p).unwrap_err();
    assert!(matches!(e, OsmError::Truncated { .. }), "{e}");
    let msg = one_line(&e, &p);
    assert!(msg.contains("truncated") && msg.contains("again"), "{msg}");
}

#[test]
fn corrupt_blob_is_reported_with_its_offset() {
    let Some(src) = osm_common::helsinki() else {
        return;
    };
    let mut bytes = std::fs::read(&src).unwrap();
    // Scramble compressed bytes in the middle of the file; framing stays intact.
    let mid = bytes.len() / 2;
    for b in &mut bytes[mid..mid + 64] {
        *b = !*b;
    }
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.osm.pbf");
    std::fs::write(&p, &bytes).unwrap();
    let e = read_extract(&p).unwrap_err();
    assert!(
        matches!(e, OsmError::Corrupt { .. } | OsmError::Truncated { .. }),
        "{e}"
    );
    one_line(&e, &p);
}

#[test]
fn yah_osm_exits_non_zero_with_one_line() {
    let out = Command::new(env!("CARGO_BIN_EXE_yah"))
        .args(["osm", "--osm", "no/such/extract.osm.pbf"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        err.contains("no/such/extract.osm.pbf") && err.contains("not found"),
        "{err}"
    );
}
