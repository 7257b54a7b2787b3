//! Shared helpers of the OSM integration tests: where the real data is.

#![allow(dead_code)]

use std::path::PathBuf;

/// The shared data folder (`$YAH_SHARED`, default `../shared`), or `None`
/// with a loud warning; under `CI=true` its absence fails the test.
pub fn shared_osm() -> Option<PathBuf> {
    let dir = std::env::var_os("YAH_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared"))
        .join("osm");
    present(dir)
}

/// The embedded default extract `data/Helsinki.osm.pbf`, same rules.
pub fn helsinki() -> Option<PathBuf> {
    present(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/Helsinki.osm.pbf"))
}

fn present(p: PathBuf) -> Option<PathBuf> {
    if p.exists() {
        return Some(p);
    }
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!(
            "{} is missing (CI=true): set YAH_SHARED or run `make data/Helsinki.osm.pbf`",
            p.display()
        );
    }
    eprintln!(
        "\n\n*** WARNING: {} is missing: SKIPPING this test ***\n",
        p.display()
    );
    None
}
