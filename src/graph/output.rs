//! Writing a graph: `locations.parquet`, `edges.parquet` and, last,
//! `manifest.json`, each atomically. The manifest records the inputs and
//! outputs with their sha256, so a directory whose manifest matches its
//! files is complete; it holds no wall-clock time, so reruns are
//! byte-identical.

use std::path::{Path, PathBuf};

use serde::Serialize;

use super::areas::TestArea;
use super::build::{GraphStats, LocationGraph};
use super::edges::write_edges;
use super::{GraphError, write_locations};
use crate::store::{sha256_file, write_bytes_atomic};

/// Name of the locations table.
pub const LOCATIONS_FILE: &str = "locations.parquet";
/// Name of the edges table.
pub const EDGES_FILE: &str = "edges.parquet";
/// Name of the manifest.
pub const MANIFEST_FILE: &str = "manifest.json";

/// A file the manifest records.
#[derive(Debug, Clone, Serialize)]
pub struct FileRecord {
    /// The path as given (inputs) or the file name (outputs).
    pub path: String,
    /// Size in bytes.
    pub bytes: u64,
    /// SHA-256, lowercase hex.
    pub sha256: String,
}

impl FileRecord {
    /// Hashes `path`, recording it as `name`.
    pub fn of(path: &Path, name: String) -> Result<FileRecord, GraphError> {
        let bytes = std::fs::metadata(path)
            .map_err(|e| crate::store::StoreError::io(path, e))?
            .len();
        Ok(FileRecord {
            path: name,
            bytes,
            sha256: sha256_file(path)?,
        })
    }
}

#[derive(Serialize)]
struct Manifest<'a, P: Serialize> {
    stage: &'static str,
    yah_version: &'static str,
    inputs: &'a [FileRecord],
    pipeline: &'a P,
    counts: Counts<'a>,
    test_areas: &'a [TestArea],
    outputs: Vec<FileRecord>,
}

#[derive(Serialize)]
struct Counts<'a> {
    locations: usize,
    edges: usize,
    turn_edges: usize,
    #[serde(flatten)]
    stats: &'a GraphStats,
}

/// Writes the graph's files into `dir`; `extra` are further outputs already
/// written there (e.g. `streetlearn_panos.parquet`), recorded in the
/// manifest. Returns the paths written.
pub fn write_graph<P: Serialize>(
    dir: &Path,
    graph: &LocationGraph,
    inputs: &[FileRecord],
    pipeline: &P,
    extra: &[&str],
) -> Result<Vec<PathBuf>, GraphError> {
    let loc_path = dir.join(LOCATIONS_FILE);
    let edge_path = dir.join(EDGES_FILE);
    write_locations(&loc_path, &graph.locations, &graph.area_names())?;
    write_edges(&edge_path, &graph.edges)?;
    let mut outputs = Vec::new();
    for name in [LOCATIONS_FILE, EDGES_FILE].iter().chain(extra) {
        outputs.push(FileRecord::of(&dir.join(name), name.to_string())?);
    }
    let manifest = Manifest {
        stage: "graph",
        yah_version: env!("CARGO_PKG_VERSION"),
        inputs,
        pipeline,
        counts: Counts {
            locations: graph.locations.len(),
            edges: graph.edges.len(),
            turn_edges: graph.edges.iter().filter(|e| e.turn).count(),
            stats: &graph.stats,
        },
        test_areas: &graph.areas,
        outputs,
    };
    let mut json = serde_json::to_vec_pretty(&manifest).expect("manifest serialises");
    json.push(b'\n');
    let man_path = dir.join(MANIFEST_FILE);
    write_bytes_atomic(&man_path, &json)?;
    let mut written = vec![loc_path, edge_path];
    written.extend(extra.iter().map(|n| dir.join(n)));
    written.push(man_path);
    Ok(written)
}
