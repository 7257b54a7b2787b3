//! A small reader and writer for NumPy `.npy` files: 2-D, C order,
//! little-endian `float32`, `float64` or `uint8`. That is all the golden
//! layout uses, so a hand-written reader is smaller than a dependency.

use std::path::{Path, PathBuf};

/// The element types we read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NpyDtype {
    /// `<f4`
    F32,
    /// `<f8`
    F64,
    /// `|u1`
    U8,
}

/// Errors reading a `.npy` file; each names the file.
#[derive(Debug, thiserror::Error)]
pub enum NpyError {
    /// The file could not be read.
    #[error("{path}: {source} (is the golden folder complete?)")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The header or payload does not describe a 2-D C-order array we read.
    #[error(
        "{path}: not a supported .npy file: {why} (expected a 2-D C-order <f4, <f8 or |u1 array)"
    )]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        why: String,
    },
}

/// A 2-D array read from a `.npy` file, converted to `f32` row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct NpyMatrix {
    /// Rows.
    pub rows: usize,
    /// Columns.
    pub cols: usize,
    /// The type on disk.
    pub dtype: NpyDtype,
    /// Values, row-major. `f64` on disk is rounded to `f32`; `u8` is exact.
    pub data: Vec<f32>,
}

fn format_err(path: &Path, why: impl Into<String>) -> NpyError {
    NpyError::Format {
        path: path.to_path_buf(),
        why: why.into(),
    }
}

/// Parses the value that follows `'key':` in a NumPy header dict.
fn header_field<'a>(header: &'a str, key: &str) -> Option<&'a str> {
    let pat = format!("'{key}':");
    let start = header.find(&pat)? + pat.len();
    Some(header[start..].trim_start())
}

/// Reads a 2-D `.npy` file.
pub fn read_npy(path: &Path) -> Result<NpyMatrix, NpyError> {
    let bytes = std::fs::read(path).map_err(|source| NpyError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_npy(path, &bytes)
}

/// Parses the bytes of a 2-D `.npy` file; `path` is only used in errors.
pub fn parse_npy(path: &Path, bytes: &[u8]) -> Result<NpyMatrix, NpyError> {
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err(format_err(path, "missing the \\x93NUMPY magic"));
    }
    let major = bytes[6];
    let (hlen, hstart) = match major {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 if bytes.len() >= 12 => (
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
            12,
        ),
        _ => return Err(format_err(path, format!("unknown version {major}"))),
    };
    let header = bytes
        .get(hstart..hstart + hlen)
        .ok_or_else(|| format_err(path, "header is truncated"))?;
    let header = std::str::from_utf8(header).map_err(|_| format_err(path, "header is not text"))?;
    let descr = header_field(header, "descr").ok_or_else(|| format_err(path, "no 'descr'"))?;
    let dtype = if descr.starts_with("'<f4'") {
        NpyDtype::F32
    } else if descr.starts_with("'<f8'") {
        NpyDtype::F64
    } else if descr.starts_with("'|u1'") || descr.starts_with("'<u1'") {
        NpyDtype::U8
    } else {
        return Err(format_err(path, format!("dtype {descr:.8}")));
    };
    let fortran = header_field(header, "fortran_order")
        .ok_or_else(|| format_err(path, "no 'fortran_order'"))?;
    if !fortran.starts_with("False") {
        return Err(format_err(path, "Fortran order"));
    }
    let shape = header_field(header, "shape").ok_or_else(|| format_err(path, "no 'shape'"))?;
    let inner = shape
        .strip_prefix('(')
        .and_then(|s| s.split(')').next())
        .ok_or_else(|| format_err(path, "unreadable shape"))?;
    let dims: Vec<usize> = inner
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| s.parse::<usize>())
        .collect::<Result<_, _>>()
        .map_err(|_| format_err(path, format!("unreadable shape ({inner})")))?;
    let (rows, cols) = match dims[..] {
        [r, c] => (r, c),
        [r] => (r, 1),
        _ => return Err(format_err(path, format!("{}-D shape", dims.len()))),
    };
    let payload = &bytes[hstart + hlen..];
    let width = match dtype {
        NpyDtype::F32 => 4,
        NpyDtype::F64 => 8,
        NpyDtype::U8 => 1,
    };
    let n = rows * cols;
    if payload.len() != n * width {
        return Err(format_err(
            path,
            format!(
                "payload has {} bytes, shape ({rows}, {cols}) needs {}",
                payload.len(),
                n * width
            ),
        ));
    }
    let data: Vec<f32> = match dtype {
        NpyDtype::F32 => payload
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect(),
        NpyDtype::F64 => payload
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")) as f32)
            .collect(),
        NpyDtype::U8 => payload.iter().map(|&b| f32::from(b)).collect(),
    };
    Ok(NpyMatrix {
        rows,
        cols,
        dtype,
        data,
    })
}

/// Encodes a row-major `f32` matrix as `.npy` bytes (`<f4`, C order).
pub fn encode_npy_f32(rows: usize, cols: usize, data: &[f32]) -> Vec<u8> {
    encode(rows, cols, "<f4", |out| {
        for v in data {
            out.extend_from_slice(&v.to_le_bytes());
        }
    })
}

/// Encodes a row-major `u8` matrix as `.npy` bytes (`|u1`, C order).
pub fn encode_npy_u8(rows: usize, cols: usize, data: &[u8]) -> Vec<u8> {
    encode(rows, cols, "|u1", |out| out.extend_from_slice(data))
}

fn encode(rows: usize, cols: usize, descr: &str, body: impl FnOnce(&mut Vec<u8>)) -> Vec<u8> {
    let mut header =
        format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': ({rows}, {cols}), }}");
    // Pad so that the payload starts on a 64-byte boundary, as NumPy does.
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    body(&mut out);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_f32_and_u8() {
        let p = Path::new("x.npy");
        let m = parse_npy(p, &encode_npy_f32(2, 3, &[1.0, 2.0, 3.0, 4.0, 5.0, -6.5])).unwrap();
        assert_eq!((m.rows, m.cols, m.dtype), (2, 3, NpyDtype::F32));
        assert_eq!(m.data, vec![1.0, 2.0, 3.0, 4.0, 5.0, -6.5]);
        let m = parse_npy(p, &encode_npy_u8(1, 2, &[0, 1])).unwrap();
        assert_eq!((m.dtype, m.data), (NpyDtype::U8, vec![0.0, 1.0]));
    }

    #[test]
    fn rejects_truncated_payload() {
        let mut b = encode_npy_f32(2, 2, &[1.0, 2.0, 3.0, 4.0]);
        b.pop();
        let e = parse_npy(Path::new("bad.npy"), &b).unwrap_err().to_string();
        assert!(e.contains("bad.npy") && e.contains("payload"), "{e}");
    }
}
