//! yah, "You Are Here": geolocation of street-level images on a 2-D map.
//!
//! The crate is a staged pipeline. Data flows one way, and no module imports
//! one that sits above it in this list (see ARCHITECTURE.md):
//!
//! 1. [`osm`]: `.osm.pbf` → typed map features in a local metric frame.
//! 2. [`graph`]: features → the road location graph and its test areas.
//! 3. [`render`]: features + locations → heading-aligned map tiles.
//! 4. [`views`]: locations (+ features or StreetLearn panoramas) → 4-images.
//! 5. [`shards`]: Parquet shard sets with checksummed manifests.
//! 6. [`train`]: the training settings; the two-branch image/map embedding
//!    itself is the `yah-train` crate (`train/`), the one part that links
//!    libtorch.
//! 7. [`localise`] and [`eval`]: route search, metrics, plots and the report.
//!
//! Shared foundations: [`projection`] (the metric frame), [`geometry`], [`store`] (atomic
//! writes, checksums), [`pipeline`] (the TOML pipeline files), [`progress`].

// The module docs are a map of the code and link the private items they
// describe; `make doc` builds them with those items.
#![allow(rustdoc::private_intra_doc_links)]

pub mod cli;
pub mod eval;
pub mod geometry;
pub mod graph;
pub mod localise;
pub mod osm;
pub mod pipeline;
pub mod progress;
pub mod projection;
pub mod render;
pub mod shards;
pub mod store;
pub mod train;
pub mod views;

/// A digest of yah's sources (both crates) and lock file, set by the build
/// script. Stages that reuse earlier outputs (`yah embed`, `yah eval`) count
/// it among their inputs, so a rebuilt yah recomputes them.
pub const SOURCE_DIGEST: &str = env!("YAH_SOURCE_DIGEST");
