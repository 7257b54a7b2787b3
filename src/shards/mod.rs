//! Stage 5: Parquet shard sets and their manifests.
