//! Durable output: atomic writes and content checksums.
//!
//! Every file yah produces is written to a temporary file in the destination
//! directory and renamed into place, so a stage that is stopped (SIGINT,
//! SIGKILL, disk full) leaves either the previous file or the complete new
//! one, never a half-written one.

use std::fs;
use std::io::{self, Read, Write};
use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

/// Errors of the storage layer. Each names the path it concerns.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// Any I/O failure, with the file it happened on (and, for a full disk
    /// or a missing permission, what to do).
    #[error("{path}: {source}{hint}", hint = io_hint(source))]
    Io {
        /// The file or directory concerned.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: io::Error,
    },
}

/// What to do after an I/O error that the user, not yah, must fix. Every
/// output is written to a temporary file and renamed, so earlier outputs
/// survive such a failure and a rerun resumes.
fn io_hint(e: &io::Error) -> &'static str {
    use io::ErrorKind::*;
    match e.kind() {
        StorageFull | QuotaExceeded | FileTooLarge => {
            "; free some disk space (or set another `out` directory) and rerun: \
             what was already written is intact, and complete outputs are reused"
        }
        PermissionDenied | ReadOnlyFilesystem => {
            "; make the directory writable (or set another `out` directory) and \
             rerun: existing outputs were not touched"
        }
        _ => "",
    }
}

impl StoreError {
    /// Wraps an I/O error with the path it concerns.
    pub fn io(path: impl Into<PathBuf>, source: io::Error) -> Self {
        StoreError::Io {
            path: path.into(),
            source,
        }
    }
}

/// Writes `path` atomically with the bytes produced by `fill`.
///
/// The parent directory is created if needed. On any error the destination
/// is untouched and the temporary file is removed.
pub fn write_atomic<F>(path: &Path, fill: F) -> Result<(), StoreError>
where
    F: FnOnce(&mut (dyn Write + Send)) -> io::Result<()>,
{
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    fs::create_dir_all(&dir).map_err(|e| StoreError::io(&dir, e))?;
    let mut tmp = tempfile::Builder::new()
        .prefix(".yah-tmp-")
        .tempfile_in(&dir)
        .map_err(|e| StoreError::io(&dir, e))?;
    {
        let mut w = io::BufWriter::new(tmp.as_file_mut());
        fill(&mut w).map_err(|e| StoreError::io(path, e))?;
        w.flush().map_err(|e| StoreError::io(path, e))?;
    }
    tmp.as_file()
        .sync_all()
        .map_err(|e| StoreError::io(path, e))?;
    // tempfile creates 0600 files; outputs are data to share, so give them
    // the usual 0644 before they appear under their final name.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        tmp.as_file()
            .set_permissions(fs::Permissions::from_mode(0o644))
            .map_err(|e| StoreError::io(path, e))?;
    }
    tmp.persist(path)
        .map_err(|e| StoreError::io(path, e.error))?;
    Ok(())
}

/// Writes `bytes` to `path` atomically.
pub fn write_bytes_atomic(path: &Path, bytes: &[u8]) -> Result<(), StoreError> {
    write_atomic(path, |w| w.write_all(bytes))
}

/// The SHA-256 of a file's contents, as lowercase hex.
pub fn sha256_file(path: &Path) -> Result<String, StoreError> {
    let mut f = fs::File::open(path).map_err(|e| StoreError::io(path, e))?;
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 1 << 16];
    loop {
        let n = f.read(&mut buf).map_err(|e| StoreError::io(path, e))?;
        if n == 0 {
            break;
        }
        h.update(&buf[..n]);
    }
    Ok(hex::encode(h.finalize()))
}

/// The SHA-256 of a byte slice, as lowercase hex.
pub fn sha256_bytes(bytes: &[u8]) -> String {
    hex::encode(Sha256::digest(bytes))
}

/// Every regular file under `dir` (recursively, sorted), except hidden
/// ones (a stopped writer's temporary files).
pub fn files_under(dir: &Path) -> Result<Vec<PathBuf>, StoreError> {
    fn walk(d: &Path, out: &mut Vec<PathBuf>) -> Result<(), StoreError> {
        for e in fs::read_dir(d).map_err(|e| StoreError::io(d, e))? {
            let e = e.map_err(|e| StoreError::io(d, e))?;
            let p = e.path();
            if e.file_name().to_string_lossy().starts_with('.') {
                continue;
            }
            if p.is_dir() {
                walk(&p, out)?;
            } else {
                out.push(p);
            }
        }
        Ok(())
    }
    let mut v = Vec::new();
    walk(dir, &mut v)?;
    v.sort();
    Ok(v)
}

/// A record, written beside derived outputs, of the digest of the inputs
/// they were made from and the SHA-256 of each output. A stage whose work
/// is a pure function of its inputs (`yah embed`, `yah eval`) checks it to
/// reuse complete outputs on a rerun, and rewrites it after a fresh run.
pub struct ReuseRecord {
    path: PathBuf,
}

impl ReuseRecord {
    /// The record at `path`.
    pub fn at(path: impl Into<PathBuf>) -> Self {
        ReuseRecord { path: path.into() }
    }

    /// Whether the record says `outputs` were made from `inputs` and each
    /// still has the bytes recorded (so nothing was corrupted or removed).
    pub fn is_current(&self, inputs: &str, outputs: &[PathBuf]) -> bool {
        let Ok(text) = fs::read_to_string(&self.path) else {
            return false;
        };
        let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) else {
            return false;
        };
        let Some(recorded) = v["outputs"].as_object() else {
            return false;
        };
        v["inputs"].as_str() == Some(inputs)
            && !outputs.is_empty()
            && recorded.len() == outputs.len()
            && outputs.iter().all(|o| {
                let sha = sha256_file(o).ok();
                recorded.get(&self.key(o)).and_then(|s| s.as_str()) == sha.as_deref()
            })
    }

    /// An output's name in the record: its path from the record's folder
    /// when it lies below it, so that the record survives a change of the
    /// working directory.
    fn key(&self, o: &Path) -> String {
        let base = self.path.parent().unwrap_or(Path::new(""));
        o.strip_prefix(base)
            .unwrap_or(o)
            .to_string_lossy()
            .into_owned()
    }

    /// Records that `outputs` (as they are now) were made from `inputs`.
    pub fn write(&self, inputs: &str, outputs: &[PathBuf]) -> Result<(), StoreError> {
        let mut m = serde_json::Map::new();
        for o in outputs {
            m.insert(self.key(o), sha256_file(o)?.into());
        }
        let v = serde_json::json!({ "inputs": inputs, "outputs": m });
        write_bytes_atomic(&self.path, format!("{v:#}\n").as_bytes())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reuse_record_tracks_inputs_and_output_bytes() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out.bin");
        write_bytes_atomic(&out, b"made").unwrap();
        let rec = ReuseRecord::at(dir.path().join("out.inputs.json"));
        let outs = vec![out.clone()];
        assert!(!rec.is_current("in-1", &outs), "no record yet");
        rec.write("in-1", &outs).unwrap();
        assert!(rec.is_current("in-1", &outs));
        assert!(!rec.is_current("in-2", &outs), "other inputs");
        write_bytes_atomic(&out, b"corrupt").unwrap();
        assert!(!rec.is_current("in-1", &outs), "changed output");
        let more = vec![out.clone(), dir.path().join("other")];
        assert!(!rec.is_current("in-1", &more), "an output not recorded");
    }

    #[test]
    fn failed_write_leaves_previous_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.txt");
        write_bytes_atomic(&p, b"old").unwrap();
        let r = write_atomic(&p, |w| {
            w.write_all(b"partial")?;
            Err(io::Error::other("disk full"))
        });
        assert!(r.is_err());
        assert_eq!(fs::read(&p).unwrap(), b"old");
        let leftovers: Vec<_> = fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(leftovers.len(), 1, "temporary file was not cleaned up");
    }

    #[test]
    fn checksum_matches_known_value() {
        assert_eq!(
            sha256_bytes(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }
}

/// Errors reading or writing Parquet, naming the file.
#[derive(Debug, thiserror::Error)]
pub enum ParquetError {
    /// An I/O failure.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// The Parquet or Arrow layer failed (corrupt file, wrong schema).
    #[error("{path}: {message}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What went wrong, and what to do.
        message: String,
    },
}

impl ParquetError {
    /// A format error on `path`.
    pub fn format(path: &Path, message: impl std::fmt::Display) -> Self {
        ParquetError::Format {
            path: path.to_path_buf(),
            message: message.to_string(),
        }
    }
}

/// Writer settings shared by every Parquet file yah writes: Snappy, one row
/// group per 64k rows, and no wall-clock metadata, so the same rows give
/// byte-identical files.
pub fn parquet_properties() -> parquet::file::properties::WriterProperties {
    parquet::file::properties::WriterProperties::builder()
        .set_compression(parquet::basic::Compression::SNAPPY)
        .set_max_row_group_row_count(Some(65_536))
        .set_created_by(format!("yah {}", env!("CARGO_PKG_VERSION")))
        .build()
}

/// Writes record batches (all of one schema) to `path` atomically.
pub fn write_parquet(
    path: &Path,
    schema: arrow::datatypes::SchemaRef,
    batches: &[arrow::record_batch::RecordBatch],
) -> Result<(), ParquetError> {
    let mut fmt_err = None;
    let r = write_atomic(path, |w| {
        let res = (|| {
            let mut writer = parquet::arrow::ArrowWriter::try_new(
                w,
                schema.clone(),
                Some(parquet_properties()),
            )?;
            for b in batches {
                writer.write(b)?;
            }
            writer.close()?;
            Ok::<_, parquet::errors::ParquetError>(())
        })();
        res.map_err(|e| {
            // A failed write underneath (a full disk) stays an I/O error,
            // so it is reported as one, with its advice.
            if let parquet::errors::ParquetError::External(b) = e {
                match b.downcast::<io::Error>() {
                    Ok(io) => return *io,
                    Err(b) => {
                        fmt_err = Some(b.to_string());
                        return io::Error::other(b.to_string());
                    }
                }
            }
            let m = e.to_string();
            fmt_err = Some(m.clone());
            io::Error::other(m)
        })
    });
    match (r, fmt_err) {
        (Ok(()), _) => Ok(()),
        (Err(_), Some(m)) => Err(ParquetError::format(path, m)),
        (Err(e), None) => Err(e.into()),
    }
}

/// Reads every record batch of a Parquet file.
pub fn read_parquet(path: &Path) -> Result<Vec<arrow::record_batch::RecordBatch>, ParquetError> {
    let f = fs::File::open(path).map_err(|e| StoreError::io(path, e))?;
    let reader = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(f)
        .map_err(|e| ParquetError::format(path, format!("not a readable Parquet file ({e}); delete it and rerun the stage that writes it")))?
        .build()
        .map_err(|e| ParquetError::format(path, e))?;
    reader
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| ParquetError::format(path, e))
}
