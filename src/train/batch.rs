//! Batches of N_B locations × K augmentations, prepared ahead of the
//! training step on rayon threads and handed over through a bounded channel.
//!
//! Every augmentation draws from its own ChaCha stream seeded by (run seed,
//! epoch, batch, slot), so the batches are the same whatever the thread
//! count or timing, and a resumed run sees exactly the batches it would
//! have seen.

use std::sync::Arc;
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::thread::JoinHandle;

use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::TrainError;
use super::augment::{AugmentSpec, augment_into};
use super::data::PairSource;

/// One batch, as flat CHW floats ready for `Tensor::from_slice`.
#[derive(Debug, Clone, PartialEq)]
pub struct Batch {
    /// `[n, 3, s, s]`.
    pub tiles: Vec<f32>,
    /// `[n, 4, 3, s, s]`.
    pub views: Vec<f32>,
    /// `[n]`: the location (source index) of each row.
    pub labels: Vec<i64>,
    /// Input side s.
    pub side: u32,
}

impl Batch {
    /// Rows (N_B × K).
    pub fn len(&self) -> usize {
        self.labels.len()
    }
    /// Whether it has no rows.
    pub fn is_empty(&self) -> bool {
        self.labels.is_empty()
    }
}

/// Mixes integers into one seed (splitmix64 steps).
pub fn mix_seed(parts: &[u64]) -> u64 {
    let mut z = 0x9E37_79B9_7F4A_7C15u64;
    for &p in parts {
        z ^= p
            .wrapping_add(0x9E37_79B9_7F4A_7C15)
            .wrapping_add(z << 6)
            .wrapping_add(z >> 2);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
    }
    z
}

/// The batches of one epoch: the training locations shuffled by (seed,
/// epoch), cut into groups of `per_batch`; a short last group is dropped
/// (a batch needs at least two locations to have negatives).
pub fn epoch_plan(train: &[usize], per_batch: usize, seed: u64, epoch: usize) -> Vec<Vec<usize>> {
    let mut ids = train.to_vec();
    ids.shuffle(&mut ChaCha8Rng::seed_from_u64(mix_seed(&[
        seed,
        epoch as u64,
    ])));
    ids.chunks_exact(per_batch.max(2))
        .map(|c| c.to_vec())
        .collect()
}

/// Decodes and augments one batch (in parallel over its N_B × K slots).
pub fn make_batch(
    source: &dyn PairSource,
    locations: &[usize],
    k: usize,
    spec: &AugmentSpec,
    seed: u64,
) -> Result<Batch, TrainError> {
    let slots: Vec<(usize, usize)> = locations
        .iter()
        .flat_map(|&l| (0..k).map(move |j| (l, j)))
        .collect();
    let samples: Vec<_> = locations
        .par_iter()
        .map(|&l| source.pair(l))
        .collect::<Result<Vec<_>, _>>()?;
    let s = spec.input_px as usize;
    let n = 3 * s * s;
    // Each slot writes its rows of the batch in place.
    let mut batch = Batch {
        tiles: vec![0.0; slots.len() * n],
        views: vec![0.0; slots.len() * 4 * n],
        labels: slots.iter().map(|&(l, _)| l as i64).collect(),
        side: spec.input_px,
    };
    batch
        .tiles
        .par_chunks_mut(n)
        .zip(batch.views.par_chunks_mut(4 * n))
        .enumerate()
        .for_each(|(slot, (tile, views))| {
            let mut rng = ChaCha8Rng::seed_from_u64(mix_seed(&[seed, slot as u64]));
            augment_into(&samples[slot / k], spec, &mut rng, tile, views);
        });
    Ok(batch)
}

/// A background producer of batches: a thread walks the plan, builds each
/// batch with [`make_batch`] and blocks once `ahead` batches wait
/// unconsumed.
#[derive(Debug)]
pub struct Loader {
    rx: Receiver<Result<Batch, TrainError>>,
    handle: Option<JoinHandle<()>>,
}

impl Loader {
    /// Starts producing the batches of `plan` (each: its locations and its
    /// seed), with `k` augmentations per location, on the global rayon pool.
    pub fn spawn(
        source: Arc<dyn PairSource>,
        plan: Vec<(Vec<usize>, u64)>,
        k: usize,
        spec: AugmentSpec,
        ahead: usize,
    ) -> Self {
        Self::spawn_with_threads(source, plan, k, spec, ahead, 0)
    }

    /// [`Loader::spawn`] on a rayon pool of its own with `threads` threads
    /// (0: the global pool), e.g. 1 to keep the loader off the cores
    /// libtorch's threads use. The batches are the same either way.
    pub fn spawn_with_threads(
        source: Arc<dyn PairSource>,
        plan: Vec<(Vec<usize>, u64)>,
        k: usize,
        spec: AugmentSpec,
        ahead: usize,
        threads: usize,
    ) -> Self {
        let (tx, rx): (SyncSender<_>, _) = sync_channel(ahead.max(1));
        let handle = std::thread::spawn(move || {
            let pool = (threads > 0)
                .then(|| rayon::ThreadPoolBuilder::new().num_threads(threads).build())
                .and_then(Result::ok);
            for (locations, seed) in plan {
                let make = || make_batch(source.as_ref(), &locations, k, &spec, seed);
                let b = match &pool {
                    Some(p) => p.install(make),
                    None => make(),
                };
                let failed = b.is_err();
                if tx.send(b).is_err() || failed {
                    return; // the consumer stopped, or we reported an error
                }
            }
        });
        Loader {
            rx,
            handle: Some(handle),
        }
    }
}

impl Iterator for Loader {
    type Item = Result<Batch, TrainError>;
    fn next(&mut self) -> Option<Self::Item> {
        self.rx.recv().ok()
    }
}

impl Drop for Loader {
    fn drop(&mut self) {
        // Drain so a producer blocked on a full channel can finish.
        while self.rx.try_recv().is_ok() {}
        if let Some(h) = self.handle.take() {
            drop(std::mem::replace(&mut self.rx, sync_channel(1).1));
            let _ = h.join();
        }
    }
}
