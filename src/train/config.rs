//! The `[train]` section of a pipeline file.

use serde::{Deserialize, Serialize};

/// Training settings; the preset fills everything not given here.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct TrainConfig {
    /// `paper` (ResNet50/ResNet18 at 128 px) or `tiny` (CPU-sized).
    pub preset: String,
    /// Total epochs (the paper: 5 constant + 5 linear decay).
    pub epochs: Option<usize>,
    /// Device: `cpu` or `cuda`.
    pub device: String,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            preset: "tiny".into(),
            epochs: None,
            device: "cpu".into(),
        }
    }
}
