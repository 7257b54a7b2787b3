//! Errors of the views stage; each names the file, the location and what to
//! do next.

use std::path::PathBuf;

use crate::shards::ShardError;
use crate::store::{ParquetError, StoreError};

/// What can go wrong reading panoramas or writing and reading views.
#[derive(Debug, thiserror::Error)]
pub enum ViewsError {
    /// A StreetLearn panorama listed for a location has no JPEG.
    #[error(
        "{file}: missing panorama `{pano_id}` of location {location_id}; put the StreetLearn `<pano_id>.jpg` files in the folder given by --streetlearn or `views.streetlearn`"
    )]
    MissingPanorama {
        /// The JPEG that was looked for.
        file: PathBuf,
        /// The location it belongs to.
        location_id: u32,
        /// Its StreetLearn pano id.
        pano_id: String,
    },
    /// A panorama that cannot be used (unreadable, not JPEG, not 2:1).
    #[error("{file}: panorama of location {location_id}: {message}")]
    BadPanorama {
        /// The JPEG.
        file: PathBuf,
        /// The location it belongs to.
        location_id: u32,
        /// What is wrong and what to do.
        message: String,
    },
    /// A table (pano list or views shard) with a wrong schema or content.
    #[error("{path}: {message}")]
    BadTable {
        /// The Parquet file.
        path: PathBuf,
        /// What is wrong and what to do.
        message: String,
    },
    /// Reading or writing Parquet.
    #[error(transparent)]
    Parquet(#[from] ParquetError),
    /// I/O.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// The shard set.
    #[error(transparent)]
    Shard(#[from] ShardError),
}
