//! What training reads: a source of matched map-tile / 4-image pairs.
//!
//! The dataset stages (tiles, views, shards) plug in through [`PairSource`]:
//! for location `i` it gives the two map tiles (S1, S2; RGB, heading-aligned
//! so that "up" is the direction of travel, 256×256 in the paper) and the
//! 4-image (views F, L, R, B relative to the heading; RGB, 128×128 in the
//! paper). Sizes are not fixed: tiles are centre-cropped and resized, views
//! resized, to the model's input side.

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
