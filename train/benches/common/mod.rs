//! Set-up shared by the training benches (`train.rs`, `loader_overhead.rs`).

use std::sync::Arc;

use yah_train::PairSource;
use yah_train::augment::AugmentSpec;
use yah_train::model::ModelSpec;
use yah_train::synthetic::SyntheticSource;

/// Locations of the benches' synthetic source.
pub const LOCATIONS: usize = 200;

/// `name` parsed as a number, else `default`.
pub fn env_usize(name: &str, default: usize) -> usize {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// The benches' pair source (seeded synthetic panoramas and tiles, no
/// files) and the training augmentation of `spec`.
pub fn source_and_augment(spec: &ModelSpec) -> (Arc<dyn PairSource>, AugmentSpec) {
    let source: Arc<dyn PairSource> = Arc::new(SyntheticSource::new(LOCATIONS, 1, 256, 128));
    let aug = AugmentSpec {
        input_px: spec.input_px as u32,
        erase_p: 0.75,
    };
    (source, aug)
}

/// A long loader plan: batch `i` takes `nb` consecutive locations
/// (wrapping) and seed `i`.
pub fn plan(nb: usize, batches: u64) -> Vec<(Vec<usize>, u64)> {
    (0..batches)
        .map(|i| {
            let start = (i as usize * nb) % LOCATIONS;
            ((start..start + nb).map(|x| x % LOCATIONS).collect(), i)
        })
        .collect()
}
