//! The `[tiles]` section of a pipeline file.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

/// How map tiles are drawn.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct TileConfig {
    /// The style file.
    pub style: PathBuf,
    /// Tile side in pixels.
    pub size_px: u32,
    /// Ground width of each scale, metres: S1 (the paper's z18) and S2 (z19).
    pub scales_m: Vec<f64>,
}

impl Default for TileConfig {
    fn default() -> Self {
        TileConfig {
            style: PathBuf::from("styles/carto.toml"),
            size_px: 256,
            scales_m: vec![152.87, 76.44],
        }
    }
}
