//! Stage 5: Parquet shard sets and their manifests.
//!
//! A shard set is one kind of per-location data (`tiles`, `views`,
//! `descriptors`, …) split by location id into files of `shard_size`
//! locations: `<kind>-00000.parquet`, `<kind>-00001.parquet`, … plus
//! `<kind>-manifest.json`, which records each shard's id range, row count and
//! sha256, and a fingerprint of everything the rows depend on (inputs,
//! configuration, seed, yah version).
//!
//! Writing is resumable: a rerun keeps every shard the manifest lists with a
//! matching fingerprint and checksum, and rebuilds the rest. Each shard is
//! written atomically and the manifest is rewritten after each one, so a
//! stage stopped at any point (SIGINT, SIGKILL) leaves a consistent set.
//!
//! Scale-out: `--shard i/n` builds only the i-th of n contiguous blocks of
//! shards and records them in a part manifest; [`merge_parts`] unions the
//! parts into the set's manifest, equal to that of a single run.

pub mod manifest;
pub mod write;

pub use manifest::{Manifest, ShardEntry, ShardError, ShardPart, verify};
pub use write::{ShardPlan, read_batches, write_shards};

/// Merges every part manifest of `kind` in `dir` into `<kind>-manifest.json`.
pub use manifest::merge_parts;
