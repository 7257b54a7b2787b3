//! PBF framing: the file is a sequence of `(u32 length, BlobHeader, Blob)`
//! frames. yah reads the frames itself, so that a truncated or foreign file
//! gets a precise error, and hands each whole frame to `osmpbf` for decoding
//! on a worker thread.

use std::fs::File;
use std::io::{BufReader, Read};
use std::path::{Path, PathBuf};

use super::OsmError;

/// Largest BlobHeader the format allows (64 KiB).
const MAX_HEADER: u64 = 64 * 1024;
/// Largest compressed Blob the format allows (32 MiB).
const MAX_BLOB: u64 = 32 * 1024 * 1024;

/// One raw frame: its index, byte offset and bytes (length prefix included).
#[derive(Debug)]
pub struct Frame {
    /// Index in the file (0 is the header blob).
    pub index: usize,
    /// Byte offset of the frame.
    pub offset: u64,
    /// The frame's bytes, ready for `osmpbf::BlobReader`.
    pub bytes: Vec<u8>,
}

/// Streams the frames of a PBF file.
pub struct Frames {
    path: PathBuf,
    reader: BufReader<File>,
    len: u64,
    offset: u64,
    index: usize,
    failed: bool,
}

impl Frames {
    /// Opens `path` and checks that it starts like a PBF file.
    pub fn open(path: &Path) -> Result<Frames, OsmError> {
        let file = File::open(path).map_err(|e| match e.kind() {
            std::io::ErrorKind::NotFound => OsmError::NotFound {
                path: path.to_path_buf(),
            },
            _ => OsmError::Io {
                path: path.to_path_buf(),
                source: e,
            },
        })?;
        let io = |source| OsmError::Io {
            path: path.to_path_buf(),
            source,
        };
        let len = file.metadata().map_err(io)?.len();
        let mut reader = BufReader::with_capacity(1 << 20, file);
        let head = reader.fill_buf_head().map_err(io)?;
        sniff(path, &head)?;
        Ok(Frames {
            path: path.to_path_buf(),
            reader,
            len,
            offset: 0,
            index: 0,
            failed: false,
        })
    }

    /// The file's length in bytes.
    pub fn len(&self) -> u64 {
        self.len
    }

    fn truncated(&self, needed: u64) -> OsmError {
        OsmError::Truncated {
            path: self.path.clone(),
            blob: self.index,
            offset: self.offset,
            needed,
            len: self.len,
        }
    }

    fn corrupt(&self, detail: String) -> OsmError {
        OsmError::Corrupt {
            path: self.path.clone(),
            blob: self.index,
            offset: self.offset,
            detail,
        }
    }

    fn next_frame(&mut self) -> Result<Option<Frame>, OsmError> {
        let left = self.len - self.offset;
        if left == 0 {
            return Ok(None);
        }
        if left < 4 {
            return Err(self.truncated(4));
        }
        let mut bytes = vec![0u8; 4];
        self.read_exact(&mut bytes)?;
        let header_len = u32::from_be_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]) as u64;
        if header_len > MAX_HEADER {
            return Err(self.corrupt(format!("blob header length {header_len} is too large")));
        }
        if 4 + header_len > left {
            return Err(self.truncated(4 + header_len));
        }
        bytes.resize(4 + header_len as usize, 0);
        self.read_exact(&mut bytes[4..])?;
        let data_len = blob_data_size(&bytes[4..])
            .ok_or_else(|| self.corrupt("unreadable blob header".to_string()))?;
        if data_len > MAX_BLOB {
            return Err(self.corrupt(format!("blob size {data_len} is too large")));
        }
        let total = 4 + header_len + data_len;
        if total > left {
            return Err(self.truncated(total));
        }
        let start = bytes.len();
        bytes.resize(total as usize, 0);
        self.read_exact(&mut bytes[start..])?;
        let frame = Frame {
            index: self.index,
            offset: self.offset,
            bytes,
        };
        self.offset += total;
        self.index += 1;
        Ok(Some(frame))
    }

    fn read_exact(&mut self, buf: &mut [u8]) -> Result<(), OsmError> {
        self.reader.read_exact(buf).map_err(|source| OsmError::Io {
            path: self.path.clone(),
            source,
        })
    }
}

impl Iterator for Frames {
    type Item = Result<Frame, OsmError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.failed {
            return None;
        }
        let r = self.next_frame().transpose();
        if matches!(r, Some(Err(_))) {
            self.failed = true;
        }
        r
    }
}

/// Peeks at the first bytes without consuming them.
trait FillHead {
    fn fill_buf_head(&mut self) -> std::io::Result<Vec<u8>>;
}

impl FillHead for BufReader<File> {
    fn fill_buf_head(&mut self) -> std::io::Result<Vec<u8>> {
        use std::io::BufRead;
        Ok(self.fill_buf()?.iter().take(64).copied().collect())
    }
}

/// Recognises XML, gzip and other non-PBF files by their first bytes. A PBF
/// file starts with a 4-byte length and a BlobHeader whose type is `OSMHeader`.
pub fn sniff(path: &Path, head: &[u8]) -> Result<(), OsmError> {
    let not_pbf = |reason: &str| OsmError::NotPbf {
        path: path.to_path_buf(),
        reason: reason.to_string(),
    };
    if head.is_empty() {
        return Err(not_pbf("the file is empty"));
    }
    if head.starts_with(&[0x1f, 0x8b]) {
        return Err(OsmError::Xml {
            path: path.to_path_buf(),
            gz: " (gzip)",
        });
    }
    if head.starts_with(&[0x42, 0x5a, 0x68]) {
        return Err(not_pbf("it is bzip2-compressed, probably OSM XML"));
    }
    let text = String::from_utf8_lossy(head);
    let trimmed = text.trim_start_matches('\u{feff}').trim_start();
    if trimmed.starts_with("<?xml") || trimmed.starts_with("<osm") {
        return Err(OsmError::Xml {
            path: path.to_path_buf(),
            gz: "",
        });
    }
    // BlobHeader field 1 (type, string): tag 0x0a, length 9, "OSMHeader".
    if head.len() >= 15 && head[4] == 0x0a && head[5] == 9 && &head[6..15] == b"OSMHeader" {
        return Ok(());
    }
    if head.len() < 15 {
        return Err(not_pbf("the file is too short"));
    }
    let looks_text = head
        .iter()
        .all(|b| b.is_ascii_graphic() || b.is_ascii_whitespace());
    Err(not_pbf(if looks_text {
        "it is a text file"
    } else {
        "it does not start with an OSMHeader blob"
    }))
}

/// Reads `datasize` (field 3, varint) from an encoded BlobHeader.
fn blob_data_size(mut b: &[u8]) -> Option<u64> {
    let mut size = None;
    while !b.is_empty() {
        let tag = varint(&mut b)?;
        match (tag >> 3, tag & 7) {
            (3, 0) => size = Some(varint(&mut b)?),
            (_, 0) => {
                varint(&mut b)?;
            }
            (_, 2) => {
                let n = varint(&mut b)? as usize;
                b = b.get(n..)?;
            }
            _ => return None,
        }
    }
    size
}

/// Decodes a protobuf varint, advancing the slice.
fn varint(b: &mut &[u8]) -> Option<u64> {
    let mut v = 0u64;
    for i in 0..10 {
        let byte = *b.first()?;
        *b = &b[1..];
        v |= u64::from(byte & 0x7f) << (7 * i);
        if byte & 0x80 == 0 {
            return Some(v);
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_datasize_from_a_blob_header() {
        // type "OSMData" (field 1), datasize 300 (field 3).
        let mut h = vec![0x0a, 7];
        h.extend_from_slice(b"OSMData");
        h.extend_from_slice(&[0x18, 0xac, 0x02]);
        assert_eq!(blob_data_size(&h), Some(300));
        assert_eq!(blob_data_size(&h[..h.len() - 1]), None);
    }

    #[test]
    fn sniffs_xml_gzip_and_text() {
        let p = Path::new("x");
        assert!(matches!(
            sniff(p, b"<?xml version"),
            Err(OsmError::Xml { .. })
        ));
        assert!(matches!(
            sniff(p, &[0x1f, 0x8b, 8, 0]),
            Err(OsmError::Xml { .. })
        ));
        assert!(matches!(
            sniff(p, b"hello world, this is text"),
            Err(OsmError::NotPbf { .. })
        ));
        assert!(matches!(sniff(p, b""), Err(OsmError::NotPbf { .. })));
    }
}
