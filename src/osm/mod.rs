//! Stage 1: read an `.osm.pbf` extract into typed features
//! ([`features::Extract`]) in a local metric frame.
//!
//! Blobs are framed sequentially ([`frames`]) and decoded in parallel on the
//! rayon pool ([`decode`]); the records are then merged in file order,
//! deduplicated by id (the last copy wins) and turned into features
//! ([`build`]), so the output does not depend on the decode order.

mod build;
pub mod cmd;
pub mod coastline;
mod decode;
mod error;
pub mod features;
mod frames;
mod nodes;
pub mod rings;
mod summary;
pub mod tags;

use std::path::Path;

use rayon::iter::{ParallelBridge, ParallelIterator};

pub use error::OsmError;
pub use features::{
    Area, AreaClass, Building, Extract, IngestStats, Oneway, Railway, Road, RoadClass, Tree,
};
pub use summary::summary;

/// Reads an `.osm.pbf` extract into typed features in its local frame
/// (centred on the header bbox, else on the nodes' extent).
///
/// Ways that reference nodes missing from the file are cut at each gap and
/// counted in [`IngestStats`]. Output order is by OSM id.
pub fn read_extract(path: &Path) -> Result<Extract, OsmError> {
    let frames = frames::Frames::open(path)?;
    let len = frames.len();
    let bar = crate::progress::bar(len, "reading OSM");
    let mut results: Vec<Result<decode::Block, OsmError>> = frames
        .par_bridge()
        .map(|frame| {
            let frame = frame?;
            bar.inc(frame.bytes.len() as u64);
            decode::decode(&frame).map_err(|detail| OsmError::Corrupt {
                path: path.to_path_buf(),
                blob: frame.index,
                offset: frame.offset,
                detail,
            })
        })
        .collect();
    bar.finish_and_clear();
    // Report the first failing blob in file order.
    results.sort_by_key(|r| match r {
        Ok(b) => (b.index, 1),
        Err(e) => (blob_of(e), 0),
    });
    let mut blocks = Vec::with_capacity(results.len());
    for r in results {
        blocks.push(r?);
    }
    build::build(blocks, len).ok_or_else(|| OsmError::Empty {
        path: path.to_path_buf(),
    })
}

/// The blob an error is about (framing errors come last in the stream).
fn blob_of(e: &OsmError) -> usize {
    match e {
        OsmError::Truncated { blob, .. } | OsmError::Corrupt { blob, .. } => *blob,
        _ => 0,
    }
}
