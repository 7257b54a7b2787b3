//! Shared helpers of the localise/eval integration tests: where the golden
//! data is, and the loud skip when it is absent (a failure under CI=true).
//! Included by the other test files with `#[path]`; on its own it has no tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// The golden Union Square folder, or `None` (after a loud warning) when the
/// shared data is absent. Panics under `CI=true` instead of skipping.
pub fn golden_area() -> Option<PathBuf> {
    let shared = std::env::var_os("YAH_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared"));
    let dir = shared.join("golden/unionsquare5k");
    if dir.join("metadata.csv").is_file() {
        return Some(dir);
    }
    let msg = format!(
        "golden data not found at {} (set YAH_SHARED to the shared folder)",
        dir.display()
    );
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("{msg}");
    }
    eprintln!("\n!!!!!!!! SKIPPED: {msg} !!!!!!!!\n");
    None
}

/// Rows of a results CSV whose first column is `method`, keyed by method:
/// each row's remaining fields.
pub fn rows_by_method(
    path: &std::path::Path,
) -> std::collections::BTreeMap<String, Vec<Vec<String>>> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut out: std::collections::BTreeMap<String, Vec<Vec<String>>> = Default::default();
    for line in text.lines().skip(1) {
        let mut f = line.split(',').map(str::to_string);
        let m = f.next().expect("method");
        out.entry(m).or_default().push(f.collect());
    }
    out
}
