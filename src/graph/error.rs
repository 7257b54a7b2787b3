//! Why a location graph could not be built or written.

use std::path::PathBuf;

/// Errors of the graph stage. Each says what is wrong and what to do next.
#[derive(Debug, thiserror::Error)]
pub enum GraphError {
    /// The extract holds no road of the configured classes.
    #[error(
        "the extract has no drivable roads of the configured classes ({classes}): pass an extract that covers streets, or widen `[graph] road_classes`"
    )]
    NoDrivableRoads {
        /// The configured classes, comma-separated.
        classes: String,
    },
    /// A configuration value is out of range.
    #[error("invalid graph setting `{key}` = {value}: {why}")]
    BadConfig {
        /// The `[graph]` key.
        key: &'static str,
        /// The value given.
        value: String,
        /// What is allowed.
        why: &'static str,
    },
    /// A test-area centre lies too far outside the extract.
    #[error(
        "test area `{name}`: centre ({lat}, {lon}) is {outside_m:.0} m outside the extract's bounding box (at most {limit_m:.0} m allowed): move the centre inside the extract or use a larger extract"
    )]
    CentreOutside {
        /// The area's name.
        name: String,
        /// Centre latitude.
        lat: f64,
        /// Centre longitude.
        lon: f64,
        /// Distance from the bounding box, metres.
        outside_m: f64,
        /// The allowed distance, metres.
        limit_m: f64,
    },
    /// Two test areas share a name.
    #[error("test area name `{0}` is used twice: give each [[test_area]] its own name")]
    DuplicateArea(String),
    /// A StreetLearn file is malformed.
    #[error("{path}:{line}: {message}")]
    StreetLearn {
        /// The file.
        path: PathBuf,
        /// 1-based line (0: the file as a whole).
        line: usize,
        /// What is wrong and what to do.
        message: String,
    },
    /// Writing an output failed.
    #[error(transparent)]
    Parquet(#[from] crate::store::ParquetError),
    /// Writing or hashing a file failed.
    #[error(transparent)]
    Store(#[from] crate::store::StoreError),
}
