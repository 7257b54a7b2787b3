//! Pipeline files: the TOML that says which extract to read, where outputs
//! go, and how each stage is set. `pipelines/*.toml` are examples.
//!
//! Each stage owns the struct of its own section (`[graph]`, `[tiles]`, …);
//! this module only composes them and reports errors with the file, line and
//! key. Relative paths are resolved against the directory yah runs in (the
//! repository root for `make` targets).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

/// The whole pipeline file.
#[derive(Debug, Clone, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Pipeline {
    /// Inputs, outputs, seed and shard size.
    pub dataset: Dataset,
    /// The graph stage.
    #[serde(default)]
    pub graph: crate::graph::GraphConfig,
    /// The test areas, grown by BFS over the graph.
    #[serde(default, rename = "test_area")]
    pub test_areas: Vec<TestAreaSpec>,
    /// The tiles stage.
    #[serde(default)]
    pub tiles: crate::render::TileConfig,
    /// The views stage.
    #[serde(default)]
    pub views: crate::views::ViewConfig,
    /// Training.
    #[serde(default)]
    pub train: crate::train::TrainConfig,
    /// Evaluation.
    #[serde(default)]
    pub eval: crate::eval::EvalConfig,
}

/// The `[dataset]` section.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Dataset {
    /// A short name, used in reports.
    pub name: String,
    /// The input `.osm.pbf` extract.
    pub osm: PathBuf,
    /// The output directory of every stage.
    pub out: PathBuf,
    /// The seed of every random choice (routes, augmentation, synthetic views).
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Locations per Parquet shard.
    #[serde(default = "default_shard_size")]
    pub shard_size: usize,
}

impl Default for Dataset {
    fn default() -> Self {
        Dataset {
            name: "unnamed".into(),
            osm: PathBuf::new(),
            out: PathBuf::from("out"),
            seed: default_seed(),
            shard_size: default_shard_size(),
        }
    }
}

fn default_seed() -> u64 {
    42
}
fn default_shard_size() -> usize {
    2000
}

/// One `[[test_area]]`: a BFS over the graph from the location nearest
/// `(lat, lon)` until it holds `size` locations.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TestAreaSpec {
    /// The area's name (e.g. `unionsquare`).
    pub name: String,
    /// Latitude of the centre, degrees.
    pub lat: f64,
    /// Longitude of the centre, degrees.
    pub lon: f64,
    /// Number of locations (the paper uses 5,000).
    #[serde(default = "default_area_size")]
    pub size: usize,
}

fn default_area_size() -> usize {
    5000
}

/// A pipeline file that could not be read or understood.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    /// The file could not be read.
    #[error("{path}: cannot read pipeline file: {source}")]
    Read {
        /// The pipeline file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// Bad TOML, an unknown key or a wrong type.
    #[error("{path}:{line}: {message}")]
    Parse {
        /// The pipeline file.
        path: PathBuf,
        /// 1-based line of the offending key (0 when unknown).
        line: usize,
        /// toml's description, which names the key.
        message: String,
    },
}

impl Pipeline {
    /// Reads and validates a pipeline file.
    pub fn load(path: &Path) -> Result<Pipeline, PipelineError> {
        let text = std::fs::read_to_string(path).map_err(|source| PipelineError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// Parses pipeline text; `path` is used in error messages only.
    pub fn parse(text: &str, path: &Path) -> Result<Pipeline, PipelineError> {
        toml::from_str(text).map_err(|e| {
            let line = e
                .span()
                .map(|s| {
                    text.as_bytes()[..s.start.min(text.len())]
                        .iter()
                        .filter(|&&b| b == b'\n')
                        .count()
                        + 1
                })
                .unwrap_or(0);
            // toml's message is multi-line with a source excerpt; keep the
            // last line, which says what is wrong and names the key.
            let message = e.message().trim().to_string();
            PipelineError::Parse {
                path: path.to_path_buf(),
                line,
                message,
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = "[dataset]\nname = \"t\"\nosm = \"a.osm.pbf\"\nout = \"out/t\"\n";

    #[test]
    fn minimal_pipeline_gets_defaults() {
        let p = Pipeline::parse(MINIMAL, Path::new("p.toml")).unwrap();
        assert_eq!(p.dataset.seed, 42);
        assert_eq!(p.graph.spacing_m, 10.0);
        assert!(p.test_areas.is_empty());
    }

    #[test]
    fn unknown_key_names_file_line_and_key() {
        let text = format!("{MINIMAL}\n[graph]\nspacing_m = 10.0\nspacnig = 3\n");
        let e = Pipeline::parse(&text, Path::new("pipelines/x.toml")).unwrap_err();
        let s = e.to_string();
        assert!(s.starts_with("pipelines/x.toml:8:"), "{s}");
        assert!(s.contains("spacnig"), "{s}");
    }

    #[test]
    fn wrong_type_is_an_error_with_line() {
        let text = format!("{MINIMAL}seed = \"seven\"\n");
        let s = Pipeline::parse(&text, Path::new("p.toml"))
            .unwrap_err()
            .to_string();
        assert!(s.starts_with("p.toml:5:"), "{s}");
    }
}
