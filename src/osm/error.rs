//! Errors of the OSM ingest: each names the file and says what to do next.

use std::path::PathBuf;

/// Why an extract could not be read.
#[derive(Debug, thiserror::Error)]
pub enum OsmError {
    /// The file does not exist.
    #[error(
        "OSM extract {path} not found: check the path (the default extract is fetched with `make data/Helsinki.osm.pbf`)"
    )]
    NotFound {
        /// The path given.
        path: PathBuf,
    },
    /// The file exists but could not be read.
    #[error("cannot read OSM extract {path}: {source}; check its permissions")]
    Io {
        /// The path given.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The file is OSM XML (plain or gzip-compressed), which yah does not read.
    #[error(
        "{path} is OSM XML{gz}, which yah does not read (PBF only): convert it with `osmium cat {path} -o out.osm.pbf`"
    )]
    Xml {
        /// The path given.
        path: PathBuf,
        /// " (gzip)" when gzip-compressed, else empty.
        gz: &'static str,
    },
    /// The file does not start like an OSM PBF file.
    #[error(
        "{path} is not an OSM PBF file ({reason}): pass an .osm.pbf extract (e.g. from Geofabrik or `osmium extract`)"
    )]
    NotPbf {
        /// The path given.
        path: PathBuf,
        /// What was found instead.
        reason: String,
    },
    /// The file ends in the middle of a blob.
    #[error(
        "{path} is truncated: blob {blob} at byte {offset} needs {needed} bytes but the file ends at byte {len}; download or extract it again"
    )]
    Truncated {
        /// The path given.
        path: PathBuf,
        /// Index of the blob (0 is the header blob).
        blob: usize,
        /// Byte offset of the blob's frame.
        offset: u64,
        /// Bytes the frame declares, from `offset`.
        needed: u64,
        /// The file's length.
        len: u64,
    },
    /// A blob could not be decoded (bad compression, bad protobuf).
    #[error(
        "{path} is corrupt: blob {blob} at byte {offset}: {detail}; download or extract it again"
    )]
    Corrupt {
        /// The path given.
        path: PathBuf,
        /// Index of the blob.
        blob: usize,
        /// Byte offset of the blob's frame.
        offset: u64,
        /// What went wrong.
        detail: String,
    },
    /// The file decodes but holds no nodes.
    #[error("{path} holds no nodes: pass an extract that covers an area with map data")]
    Empty {
        /// The path given.
        path: PathBuf,
    },
}
