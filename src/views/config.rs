//! The `[views]` section of a pipeline file.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

/// Where 4-images come from and how they are cropped.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ViewConfig {
    /// `synthetic` (rendered from OSM) or `streetlearn` (imported panoramas).
    pub source: String,
    /// The StreetLearn folder, for `source = "streetlearn"`.
    pub streetlearn: Option<PathBuf>,
    /// Side of each cropped view, pixels (the authors use 128).
    pub view_px: u32,
    /// Horizontal field of view of each view, degrees (the authors use 100).
    pub fov_deg: f64,
}

impl Default for ViewConfig {
    fn default() -> Self {
        ViewConfig {
            source: "synthetic".into(),
            streetlearn: None,
            view_px: 128,
            fov_deg: 100.0,
        }
    }
}
