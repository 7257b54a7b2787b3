//! What training reads: a source of matched map-tile / 4-image pairs.
//!
//! The dataset stages (tiles, views, shards) plug in through [`PairSource`]:
//! for location `i` it gives the two map tiles (S1, S2; RGB, heading-aligned
//! so that "up" is the direction of travel, 256×256 in the paper) and the
//! 4-image (views F, L, R, B relative to the heading; RGB, 128×128 in the
//! paper). Sizes are not fixed: tiles are centre-cropped and resized, views
//! resized, to the model's input side.
//!
//! Plugging in the dataset shards (for the integrator): implement
//! [`PairSource`] for a shard reader whose `pair(i)` reads row `i`'s two
//! tile images and four view images (e.g. PNG bytes decoded with
//! `image::load_from_memory(..)?.to_rgb8()`), and whose `location_id(i)`
//! returns the graph's location id. Then construct it in `resolve` in
//! `train/cmd.rs` where the `--synthetic` branch is chosen. Decoding
//! happens inside `pair`, on the loader's rayon threads; a panorama source
//! crops its four views (at headings 0°, −90°, +90°, 180°) inside `pair`.

use image::RgbImage;

use super::TrainError;

/// Index of each view in a 4-image.
pub const VIEW_ORDER: [&str; 4] = ["F", "L", "R", "B"];

/// One location's matched pair.
#[derive(Debug, Clone, PartialEq)]
pub struct LocationPair {
    /// Map tiles at scale S1 (≈152 m) and S2 (≈76 m), heading up.
    pub tiles: [RgbImage; 2],
    /// Views front, left, right, back (see [`VIEW_ORDER`]).
    pub views: [RgbImage; 4],
}

/// A random-access set of locations. Implementations must be cheap to call
/// from several rayon threads at once (decode inside `pair`).
pub trait PairSource: Send + Sync {
    /// Number of locations.
    fn len(&self) -> usize;
    /// Whether there are no locations.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// The stable id of location `i` (written to the descriptor Parquet).
    fn location_id(&self, i: usize) -> u64 {
        i as u64
    }
    /// Decodes location `i`'s tiles and views.
    fn pair(&self, i: usize) -> Result<LocationPair, TrainError>;
}

/// A [`PairSource`] of pairs already in memory.
#[derive(Debug, Clone, Default)]
pub struct MemorySource {
    /// (location id, pair).
    pub pairs: Vec<(u64, LocationPair)>,
}

impl PairSource for MemorySource {
    fn len(&self) -> usize {
        self.pairs.len()
    }
    fn location_id(&self, i: usize) -> u64 {
        self.pairs[i].0
    }
    fn pair(&self, i: usize) -> Result<LocationPair, TrainError> {
        self.pairs.get(i).map(|p| p.1.clone()).ok_or_else(|| {
            TrainError::Data(format!(
                "location {i} out of range (0..{})",
                self.pairs.len()
            ))
        })
    }
}
