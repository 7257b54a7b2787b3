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
    /// Epochs of linear learning-rate decay to zero at the end of the run
    /// (the paper: 5 of 10). The remaining epochs use the constant rate.
    pub decay_epochs: Option<usize>,
    /// Adam learning rate (paper: 4e-5; the tiny preset trains from scratch
    /// and defaults to 1e-3).
    pub lr: Option<f64>,
    /// Adam β1 (paper: 0.5).
    pub beta1: f64,
    /// Locations per batch, N_B (paper: 10).
    pub batch_locations: usize,
    /// Augmentations per location, K (paper: 5).
    pub augmentations: usize,
    /// α of the soft-margin ranking loss ln(1 + e^{αd}).
    pub alpha: f64,
    /// λ1..λ4: image→tile, tile→image, tile→tile, image→image.
    pub lambdas: [f64; 4],
    /// Fraction of locations held out for the per-epoch validation recall.
    pub val_fraction: f64,
    /// Probability of random erasing, per image.
    pub erase_p: f64,
    /// Batches prepared ahead of the training step.
    pub prefetch: usize,
    /// libtorch intra-op threads (0: libtorch's default).
    pub threads: usize,
    /// Optional ImageNet ResNet18 weights (safetensors, torchvision names)
    /// for the tile trunk. Never downloaded.
    pub tile_weights: Option<std::path::PathBuf>,
    /// Optional Places365 ResNet50 weights (safetensors, torchvision names)
    /// for the image trunk. Never downloaded.
    pub image_weights: Option<std::path::PathBuf>,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            preset: "tiny".into(),
            epochs: None,
            device: "cpu".into(),
            decay_epochs: None,
            lr: None,
            beta1: 0.5,
            batch_locations: 10,
            augmentations: 5,
            alpha: 0.2,
            lambdas: [1.0; 4],
            val_fraction: 0.1,
            erase_p: 0.75,
            prefetch: 2,
            threads: 0,
            tile_weights: None,
            image_weights: None,
        }
    }
}

impl TrainConfig {
    /// Total epochs: the given value, else 10 (5 constant + 5 decay).
    pub fn total_epochs(&self) -> usize {
        self.epochs.unwrap_or(10)
    }

    /// Epochs of decay: the given value, else half the run.
    pub fn decay(&self) -> usize {
        self.decay_epochs
            .unwrap_or(self.total_epochs() / 2)
            .min(self.total_epochs())
    }
}
