//! Building a shard set: resumable, atomic, optionally one block of many.

use std::ops::Range;
use std::path::{Path, PathBuf};

use arrow::datatypes::SchemaRef;
use arrow::record_batch::RecordBatch;
use indicatif::ProgressBar;

use super::manifest::{Manifest, ShardEntry, ShardError, ShardPart, manifest_path, verify};
use crate::store::{self, read_parquet, write_parquet};

/// What to build: which kind of rows, where, over how many locations.
#[derive(Debug, Clone)]
pub struct ShardPlan {
    /// The kind of rows; also the file prefix and the stage name in errors.
    pub kind: String,
    /// The output directory.
    pub dir: PathBuf,
    /// Locations in the dataset (ids `0..n_locations`).
    pub n_locations: u32,
    /// Locations per shard.
    pub shard_size: u32,
    /// Digest of everything the rows depend on (see [`crate::store::sha256_bytes`]).
    pub fingerprint: String,
    /// Only this block of the shards (`--shard i/n`), or all of them.
    pub part: Option<ShardPart>,
}

impl ShardPlan {
    /// Number of shards of the whole set.
    pub fn n_shards(&self) -> usize {
        (self.n_locations as usize).div_ceil(self.shard_size.max(1) as usize)
    }

    /// The location ids of shard `i`.
    pub fn shard_range(&self, i: usize) -> Range<u32> {
        let a = (i as u64 * self.shard_size as u64).min(self.n_locations as u64) as u32;
        let b = ((i as u64 + 1) * self.shard_size as u64).min(self.n_locations as u64) as u32;
        a..b
    }

    /// The shards this run builds: all, or the contiguous block of its part.
    pub fn shards_to_build(&self) -> Range<usize> {
        let n = self.n_shards();
        match self.part {
            None => 0..n,
            Some(p) => (p.index * n / p.count)..((p.index + 1) * n / p.count),
        }
    }

    /// The file name of shard `i`.
    pub fn file_name(&self, i: usize) -> String {
        format!("{}-{i:05}.parquet", self.kind)
    }

    fn empty_manifest(&self) -> Manifest {
        Manifest {
            kind: self.kind.clone(),
            yah_version: env!("CARGO_PKG_VERSION").to_string(),
            fingerprint: self.fingerprint.clone(),
            n_locations: self.n_locations,
            shard_size: self.shard_size,
            n_shards: self.n_shards(),
            shards: Vec::new(),
        }
    }
}

/// Builds the shards of `plan` that are not already complete, calling
/// `build(ids, progress)` for each missing shard's location range. Rows of
/// one shard come back as one record batch of `schema`.
///
/// Returns the manifest (of the part, when `plan.part` is set) and the
/// number of shards that were reused.
pub fn write_shards<F>(
    plan: &ShardPlan,
    schema: SchemaRef,
    progress: &ProgressBar,
    build: F,
) -> Result<(Manifest, usize), ShardError>
where
    F: Fn(Range<u32>, &ProgressBar) -> Result<RecordBatch, String>,
{
    std::fs::create_dir_all(&plan.dir).map_err(|e| store::StoreError::io(&plan.dir, e))?;
    let path = manifest_path(&plan.dir, &plan.kind, plan.part);
    let mut manifest = plan.empty_manifest();
    // Reuse the shards of a previous run with the same fingerprint whose
    // bytes still match. The main manifest also counts for a part run, so
    // a merged set is never rebuilt.
    let mut previous: Vec<ShardEntry> = Vec::new();
    for p in [manifest_path(&plan.dir, &plan.kind, None), path.clone()] {
        if let Ok(Some(old)) = Manifest::load(&p)
            && old.fingerprint == plan.fingerprint
            && old.shard_size == plan.shard_size
            && old.n_locations == plan.n_locations
        {
            previous.extend(old.shards);
        }
    }
    let todo = plan.shards_to_build();
    let total: u64 = todo.clone().map(|i| plan.shard_range(i).len() as u64).sum();
    progress.set_length(total);
    let mut reused = 0;
    for i in todo {
        let range = plan.shard_range(i);
        let file = plan.file_name(i);
        let shard_path = plan.dir.join(&file);
        if let Some(e) = previous.iter().find(|e| e.index == i && e.file == file)
            && store::sha256_file(&shard_path).ok().as_deref() == Some(e.sha256.as_str())
        {
            manifest.shards.push(e.clone());
            progress.inc(range.len() as u64);
            reused += 1;
            continue;
        }
        let batch = build(range.clone(), progress).map_err(ShardError::Build)?;
        write_parquet(&shard_path, schema.clone(), std::slice::from_ref(&batch))?;
        manifest.shards.push(ShardEntry {
            index: i,
            file,
            first_location: range.start,
            end_location: range.end,
            rows: batch.num_rows() as u64,
            sha256: store::sha256_file(&shard_path)?,
        });
        // Record progress after every shard, so a stopped run resumes here.
        manifest.save(&path)?;
    }
    manifest.save(&path)?;
    Ok((manifest, reused))
}

/// Reads every row of a complete, verified shard set, shard by shard.
pub fn read_batches(dir: &Path, kind: &str) -> Result<Vec<RecordBatch>, ShardError> {
    let m = verify(dir, kind)?;
    let mut out = Vec::new();
    for s in &m.shards {
        out.extend(read_parquet(&dir.join(&s.file))?);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;
    use std::sync::atomic::{AtomicUsize, Ordering};

    use arrow::array::{ArrayRef, UInt32Array};
    use arrow::datatypes::{DataType, Field, Schema};

    use super::*;
    use crate::shards::merge_parts;

    fn schema() -> SchemaRef {
        Arc::new(Schema::new(vec![Field::new(
            "location_id",
            DataType::UInt32,
            false,
        )]))
    }

    fn plan(dir: &Path, part: Option<ShardPart>) -> ShardPlan {
        ShardPlan {
            kind: "test".into(),
            dir: dir.to_path_buf(),
            n_locations: 25,
            shard_size: 10,
            fingerprint: "f1".into(),
            part,
        }
    }

    fn ids(r: Range<u32>) -> Result<RecordBatch, String> {
        let a: ArrayRef = Arc::new(UInt32Array::from_iter_values(r));
        RecordBatch::try_new(schema(), vec![a]).map_err(|e| e.to_string())
    }

    fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
        let mut v: Vec<_> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| {
                let p = e.unwrap().path();
                (
                    p.file_name().unwrap().to_string_lossy().into_owned(),
                    std::fs::read(&p).unwrap(),
                )
            })
            .collect();
        v.sort();
        v
    }

    #[test]
    fn rerun_reuses_complete_shards_and_rebuilds_corrupt_ones() {
        let dir = tempfile::tempdir().unwrap();
        let calls = AtomicUsize::new(0);
        let counted = |r: Range<u32>, _: &ProgressBar| {
            calls.fetch_add(1, Ordering::Relaxed);
            ids(r)
        };
        let pb = ProgressBar::hidden();
        let (m, reused) = write_shards(&plan(dir.path(), None), schema(), &pb, counted).unwrap();
        assert_eq!(
            (m.shards.len(), reused, calls.load(Ordering::Relaxed)),
            (3, 0, 3)
        );
        let first = files(dir.path());
        let (_, reused) = write_shards(&plan(dir.path(), None), schema(), &pb, counted).unwrap();
        assert_eq!((reused, calls.load(Ordering::Relaxed)), (3, 3));

        // Truncate one shard: verify names it, a rerun rebuilds only it.
        let victim = dir.path().join("test-00001.parquet");
        let bytes = std::fs::read(&victim).unwrap();
        std::fs::write(&victim, &bytes[..bytes.len() / 2]).unwrap();
        let err = verify(dir.path(), "test").unwrap_err().to_string();
        assert!(
            err.contains("test-00001.parquet") && err.contains("rerun"),
            "{err}"
        );
        let (_, reused) = write_shards(&plan(dir.path(), None), schema(), &pb, counted).unwrap();
        assert_eq!((reused, calls.load(Ordering::Relaxed)), (2, 4));
        assert_eq!(files(dir.path()), first, "rebuilt set is byte-identical");
        assert_eq!(read_batches(dir.path(), "test").unwrap().len(), 3);
    }

    #[test]
    fn parts_union_equals_a_single_run() {
        let single = tempfile::tempdir().unwrap();
        let pb = ProgressBar::hidden();
        write_shards(&plan(single.path(), None), schema(), &pb, |r, _| ids(r)).unwrap();
        let parted = tempfile::tempdir().unwrap();
        for index in 0..2 {
            let part = Some(ShardPart { index, count: 2 });
            write_shards(&plan(parted.path(), part), schema(), &pb, |r, _| ids(r)).unwrap();
        }
        merge_parts(parted.path(), "test").unwrap();
        let keep = |v: Vec<(String, Vec<u8>)>| -> Vec<_> {
            v.into_iter()
                .filter(|(n, _)| !n.contains(".part-"))
                .collect()
        };
        assert_eq!(keep(files(parted.path())), files(single.path()));
    }
}
