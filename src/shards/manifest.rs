//! The manifest of a shard set, its checksums and part merging.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::store::{self, ParquetError, StoreError};

/// One shard of a set.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ShardEntry {
    /// Shard number, from 0.
    pub index: usize,
    /// File name, relative to the set's directory.
    pub file: String,
    /// First location id covered.
    pub first_location: u32,
    /// One past the last location id covered.
    pub end_location: u32,
    /// Number of rows.
    pub rows: u64,
    /// SHA-256 of the file.
    pub sha256: String,
}

/// The manifest of a shard set (`<kind>-manifest.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// The kind of rows (`tiles`, `views`, …).
    pub kind: String,
    /// The yah version that wrote the set.
    pub yah_version: String,
    /// Digest of everything the rows depend on; a mismatch means rebuild.
    pub fingerprint: String,
    /// Locations in the whole dataset.
    pub n_locations: u32,
    /// Locations per shard.
    pub shard_size: u32,
    /// Number of shards of the whole set.
    pub n_shards: usize,
    /// The shards present, by index.
    pub shards: Vec<ShardEntry>,
}

/// A block `i` of `n` (`--shard i/n`), for running the stage on a cluster.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ShardPart {
    /// This job's block, `0..n`.
    pub index: usize,
    /// Number of blocks.
    pub count: usize,
}

impl std::str::FromStr for ShardPart {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (i, n) = s
            .split_once('/')
            .ok_or_else(|| format!("`{s}`: expected i/n, e.g. 0/4"))?;
        let (index, count) = (
            i.trim()
                .parse::<usize>()
                .map_err(|e| format!("`{s}`: {e}"))?,
            n.trim()
                .parse::<usize>()
                .map_err(|e| format!("`{s}`: {e}"))?,
        );
        if count == 0 || index >= count {
            return Err(format!("`{s}`: need 0 <= i < n"));
        }
        Ok(ShardPart { index, count })
    }
}

/// Errors of shard sets. Each names the file and how to recover.
#[derive(Debug, thiserror::Error)]
pub enum ShardError {
    /// I/O.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// Parquet.
    #[error(transparent)]
    Parquet(#[from] ParquetError),
    /// A manifest that cannot be parsed.
    #[error(
        "{path}: unreadable manifest ({message}); delete it and rerun the stage to rebuild the set"
    )]
    BadManifest {
        /// The manifest.
        path: PathBuf,
        /// The parse error.
        message: String,
    },
    /// A shard whose bytes do not match the manifest.
    #[error(
        "{path}: {problem}; it is corrupt or truncated. Delete it and rerun `yah {kind}` with the same pipeline to rebuild it (complete shards are kept)"
    )]
    Corrupt {
        /// The shard.
        path: PathBuf,
        /// What is wrong.
        problem: String,
        /// The stage that writes it.
        kind: String,
    },
    /// A set that is incomplete or missing.
    #[error("{dir}: {problem}; run `yah {kind}` with this pipeline to build it")]
    Incomplete {
        /// The directory.
        dir: PathBuf,
        /// What is missing.
        problem: String,
        /// The stage that writes it.
        kind: String,
    },
    /// The row builder failed.
    #[error("{0}")]
    Build(String),
}

/// The manifest path of `kind` in `dir` (or of one part of it).
pub fn manifest_path(dir: &Path, kind: &str, part: Option<ShardPart>) -> PathBuf {
    match part {
        None => dir.join(format!("{kind}-manifest.json")),
        Some(p) => dir.join(format!(
            "{kind}-manifest.part-{}-of-{}.json",
            p.index, p.count
        )),
    }
}

impl Manifest {
    /// Reads a manifest; `Ok(None)` when there is none.
    pub fn load(path: &Path) -> Result<Option<Manifest>, ShardError> {
        let text = match std::fs::read_to_string(path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(StoreError::io(path, e).into()),
        };
        serde_json::from_str(&text)
            .map(Some)
            .map_err(|e| ShardError::BadManifest {
                path: path.to_path_buf(),
                message: e.to_string(),
            })
    }

    /// Writes the manifest atomically, shards sorted by index.
    pub fn save(&self, path: &Path) -> Result<(), ShardError> {
        let mut m = self.clone();
        m.shards.sort_by_key(|s| s.index);
        let mut text = serde_json::to_string_pretty(&m).expect("manifest serialises");
        text.push('\n');
        store::write_bytes_atomic(path, text.as_bytes())?;
        Ok(())
    }

    /// Whether every shard of the set is present.
    pub fn is_complete(&self) -> bool {
        self.shards.len() == self.n_shards
    }
}

/// Checks that the set `kind` in `dir` is complete and every shard matches
/// its checksum; returns the manifest.
pub fn verify(dir: &Path, kind: &str) -> Result<Manifest, ShardError> {
    let path = manifest_path(dir, kind, None);
    let m = Manifest::load(&path)?.ok_or_else(|| ShardError::Incomplete {
        dir: dir.to_path_buf(),
        problem: format!("no {kind}-manifest.json"),
        kind: kind.to_string(),
    })?;
    if !m.is_complete() {
        return Err(ShardError::Incomplete {
            dir: dir.to_path_buf(),
            problem: format!("{} of {} {kind} shards present", m.shards.len(), m.n_shards),
            kind: kind.to_string(),
        });
    }
    for s in &m.shards {
        let p = dir.join(&s.file);
        if !p.exists() {
            return Err(ShardError::Corrupt {
                path: p,
                problem: "missing".into(),
                kind: kind.to_string(),
            });
        }
        let sum = store::sha256_file(&p)?;
        if sum != s.sha256 {
            return Err(ShardError::Corrupt {
                path: p,
                problem: format!("sha256 {sum} differs from the manifest's {}", s.sha256),
                kind: kind.to_string(),
            });
        }
    }
    Ok(m)
}

/// Merges the part manifests of `kind` in `dir` into `<kind>-manifest.json`
/// (keeping shards the main manifest already lists with the same
/// fingerprint), and returns the merged manifest.
pub fn merge_parts(dir: &Path, kind: &str) -> Result<Manifest, ShardError> {
    let prefix = format!("{kind}-manifest.part-");
    let mut names: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| StoreError::io(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with(&prefix) && n.ends_with(".json"))
        })
        .collect();
    names.sort();
    let main_path = manifest_path(dir, kind, None);
    let mut merged: Option<Manifest> = Manifest::load(&main_path)?;
    for p in &names {
        let part = Manifest::load(p)?.expect("listed file exists");
        match &mut merged {
            None => merged = Some(part),
            Some(m) => {
                if m.fingerprint != part.fingerprint || m.shard_size != part.shard_size {
                    return Err(ShardError::BadManifest {
                        path: p.clone(),
                        message: "its fingerprint or shard size differs from the other parts: the parts were built from different inputs".into(),
                    });
                }
                for s in part.shards {
                    if !m.shards.iter().any(|e| e.index == s.index) {
                        m.shards.push(s);
                    }
                }
            }
        }
    }
    let m = merged.ok_or_else(|| ShardError::Incomplete {
        dir: dir.to_path_buf(),
        problem: format!("no {kind} manifest or part manifests"),
        kind: kind.to_string(),
    })?;
    m.save(&main_path)?;
    Manifest::load(&main_path).map(|m| m.expect("just written"))
}
