//! Batches of N_B locations × K augmentations, prepared ahead of the
//! training step on rayon threads and handed over through a bounded channel.
//!
//! Every augmentation draws from its own ChaCha stream seeded by (run seed,
//! epoch, batch, slot), so the batches are the same whatever the thread
//! count or timing, and a resumed run sees exactly the batches it would
//! have seen.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering as AtOrd};
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, TryRecvError, sync_channel};
use std::thread::JoinHandle;
use std::time::Duration;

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
    /// Set while the consumer waits for a batch (see
    /// [`LoaderOptions::low_priority`]).
    waiting: Arc<AtomicBool>,
}

impl Loader {
    /// Starts producing the batches of `plan` (each: its locations and its
    /// seed), with `k` augmentations per location, `ahead` batches ahead, on
    /// a background pool with one thread per core at low priority.
    pub fn spawn(
        source: Arc<dyn PairSource>,
        plan: Vec<(Vec<usize>, u64)>,
        k: usize,
        spec: AugmentSpec,
        ahead: usize,
    ) -> Self {
        let opts = LoaderOptions {
            ahead,
            ..LoaderOptions::default()
        };
        Self::spawn_with(source, plan, k, spec, opts)
    }

    /// [`Loader::spawn`] with every option. The batches are the same
    /// whatever the options.
    pub fn spawn_with(
        source: Arc<dyn PairSource>,
        plan: Vec<(Vec<usize>, u64)>,
        k: usize,
        spec: AugmentSpec,
        opts: LoaderOptions,
    ) -> Self {
        let (tx, rx): (SyncSender<_>, _) = sync_channel(opts.ahead.max(1));
        let waiting = Arc::new(AtomicBool::new(false));
        let flag = waiting.clone();
        let handle = std::thread::spawn(move || produce(source, plan, k, spec, opts, tx, &flag));
        Loader {
            rx,
            handle: Some(handle),
            waiting,
        }
    }
}

/// How often a producer waiting on an idle-priority batch checks whether
/// the consumer is waiting too.
const POLL: Duration = Duration::from_millis(2);

/// Batches built at normal priority after the consumer had to wait for an
/// idle-priority one.
const BOOSTED: usize = 4;

/// The loader's producer: builds the batches of `plan` in order and sends
/// them to `tx` until the plan ends, an error is sent, or the consumer
/// hangs up.
///
/// With `opts.low_priority`, each batch is built on the idle-priority pool;
/// if the consumer starts waiting before it is done (the cores are busy
/// with other work, so idle threads get almost nothing), the same batch is
/// built again on a normal pool and that copy is sent (batches are
/// deterministic, so the two are equal; the idle copy finishes in the
/// background, in cycles nobody wanted), and the next [`BOOSTED`] batches
/// go straight to the normal pool (and so do all while the idle copy still
/// runs, so idle jobs never pile up).
fn produce(
    source: Arc<dyn PairSource>,
    plan: Vec<(Vec<usize>, u64)>,
    k: usize,
    spec: AugmentSpec,
    opts: LoaderOptions,
    tx: SyncSender<Result<Batch, TrainError>>,
    waiting: &AtomicBool,
) {
    let idle = if opts.low_priority {
        loader_pool(opts.threads, true)
    } else {
        None
    };
    let mut normal: Option<Option<rayon::ThreadPool>> = None;
    let mut boosted = 0usize;
    // An idle-priority batch given up on and still being built: while it
    // runs, a new idle job would only queue behind it.
    let mut abandoned: Option<Receiver<Result<Batch, TrainError>>> = None;
    for (locations, seed) in plan {
        if abandoned
            .as_ref()
            .is_some_and(|r| matches!(r.try_recv(), Err(TryRecvError::Empty)))
        {
            boosted = boosted.max(1);
        } else {
            abandoned = None;
        }
        let mut on_normal = || {
            let make = || make_batch(source.as_ref(), &locations, k, &spec, seed);
            match normal.get_or_insert_with(|| loader_pool(opts.threads, false)) {
                Some(p) => p.install(make),
                None => make(),
            }
        };
        let b = match &idle {
            Some(idle) if boosted == 0 => {
                let (otx, orx) = sync_channel(1);
                let (src, locs) = (source.clone(), locations.clone());
                idle.spawn(move || {
                    let _ = otx.send(make_batch(src.as_ref(), &locs, k, &spec, seed));
                });
                loop {
                    match orx.recv_timeout(POLL) {
                        Ok(b) => break b,
                        Err(RecvTimeoutError::Timeout) if !waiting.load(AtOrd::Relaxed) => {}
                        // The consumer waits (or the idle job died): build it now.
                        Err(_) => {
                            boosted = BOOSTED;
                            abandoned = Some(orx);
                            break on_normal();
                        }
                    }
                }
            }
            _ => {
                boosted = boosted.saturating_sub(1);
                on_normal()
            }
        };
        let failed = b.is_err();
        if tx.send(b).is_err() || failed {
            return; // the consumer stopped, or we reported an error
        }
    }
}

/// A rayon pool for the loader, its threads at idle priority if `low`.
fn loader_pool(threads: usize, low: bool) -> Option<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(move |i| format!("yah-loader-{}{i}", if low { "idle-" } else { "" }))
        .start_handler(move |_| {
            if low {
                lower_priority()
            }
        })
        .build()
        .ok()
}

/// How a [`Loader`] runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LoaderOptions {
    /// Batches made ahead of the consumer (at least 1).
    pub ahead: usize,
    /// Threads of the loader's pool (0: one per core).
    pub threads: usize,
    /// Build batches on threads of the lowest scheduling priority (Linux)
    /// while the loader keeps ahead of the consumer.
    ///
    /// Where training is CPU-bound (a CPU device, few cores), the loader
    /// then takes only the cycles that the training step leaves idle
    /// (libtorch's threads sleeping between operators, its single-threaded
    /// dispatch) instead of pre-empting libtorch's threads in the middle of
    /// a parallel operator, which stalls all of them. Idle-priority threads
    /// get almost nothing while other work keeps the cores busy (other
    /// processes, parallel tests), so whenever the consumer has to wait,
    /// the batch is built again at normal priority (see [`produce`]).
    pub low_priority: bool,
}

impl Default for LoaderOptions {
    fn default() -> Self {
        LoaderOptions {
            ahead: 2,
            threads: 0,
            low_priority: true,
        }
    }
}

/// Gives the calling thread the lowest scheduling priority: Linux's
/// `SCHED_IDLE` class, which any normal thread pre-empts at once on waking
/// (nice 19 still gets time slices against them, and measured no better
/// than normal priority here). Only Linux schedules threads apart; elsewhere
/// nothing is done.
fn lower_priority() {
    #[cfg(target_os = "linux")]
    // SAFETY: a plain system call on the calling thread (pid 0); a failure
    // (e.g. a sandbox that forbids it) only leaves the priority as it was.
    unsafe {
        let param = libc::sched_param { sched_priority: 0 };
        libc::sched_setscheduler(0, libc::SCHED_IDLE, &param);
    }
}

impl Iterator for Loader {
    type Item = Result<Batch, TrainError>;
    fn next(&mut self) -> Option<Self::Item> {
        match self.rx.try_recv() {
            Ok(b) => Some(b),
            Err(TryRecvError::Disconnected) => None,
            Err(TryRecvError::Empty) => {
                self.waiting.store(true, AtOrd::Relaxed);
                let b = self.rx.recv().ok();
                self.waiting.store(false, AtOrd::Relaxed);
                b
            }
        }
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
