//! Does the data loader slow training down? The training issue's criterion:
//! a whole step fed by the prefetching [`Loader`] may take at most 10 %
//! longer than forward + backward on tensors already built.
//!
//! Separate criterion benches of the two (`benches/train.rs`) drift apart
//! by ±15 % on a shared 2-core machine, which is more than the margin being
//! tested. So this bench interleaves them in rounds and reports the ratio
//! *within* each round, where the machine's state is nearly the same:
//!
//! 1. `fwd_bwd`: forward + backward on a ready batch, the loader idle (its
//!    queue full);
//! 2. `step_ready`: a whole optimiser step on a ready batch;
//! 3. `step_loader`: whole steps fed by the loader in steady state (the
//!    batches it had prefetched while idle are consumed untimed first, so
//!    every timed step pays for producing its own batch).
//!
//! It prints per-round means and the median, min and max over rounds of
//! `step_loader / fwd_bwd` and `step_ready / fwd_bwd`.
//!
//! Environment: `YAH_OVERHEAD_ROUNDS` (default 5), `YAH_OVERHEAD_PRESETS`
//! (default `tiny,paper`), `YAH_BENCH_PAPER_NB` / `YAH_BENCH_PAPER_K` (the
//! paper preset's batch on a CPU, default 2 × 2 as in `benches/train.rs`),
//! `YAH_BENCH_DEVICE` (default `cpu`).

mod common;

use std::hint::black_box;
use std::time::{Duration, Instant};

use yah::train::batch::{Loader, make_batch};
use yah::train::model::ModelSpec;
use yah::train::trainer::batch_tensors;
use yah::train::{TrainConfig, Trainer, parse_device};

/// Batches the loader may hold while the consumer is busy: the channel's
/// `ahead` plus the one its producer thread blocks on.
const AHEAD: usize = 2;
const BUFFERED: usize = AHEAD + 1;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

/// Mean seconds of `reps` calls of `f`.
fn mean_secs(reps: usize, mut f: impl FnMut()) -> f64 {
    let t = Instant::now();
    for _ in 0..reps {
        f();
    }
    t.elapsed().as_secs_f64() / reps as f64
}

fn run_preset(spec: ModelSpec, nb: usize, k: usize, reps: usize, rounds: usize) {
    let device =
        parse_device(&std::env::var("YAH_BENCH_DEVICE").unwrap_or("cpu".into())).expect("device");
    let name = spec.name.clone();
    let (source, aug) = common::source_and_augment(&spec);
    let locs: Vec<usize> = (0..nb).collect();
    let cfg = TrainConfig::default();
    let mut tr = Trainer::new(spec, &cfg, 1, device);
    let batch = make_batch(source.as_ref(), &locs, k, &aug, 1).expect("batch");
    let (t, v, l) = batch_tensors(&batch, device);
    // Time to make one batch alone: how long the idle loader needs to refill.
    let data = mean_secs(3, || {
        black_box(make_batch(source.as_ref(), &locs, k, &aug, 2).expect("batch"));
    });
    let plan = common::plan(nb, 1_000_000);
    let mut loader = Loader::spawn(source, plan, k, aug, AHEAD);
    // Warm-up: allocator, libtorch's kernels and thread pool.
    for _ in 0..2 {
        black_box(tr.forward_backward(&t, &v, &l).terms);
        let b = loader.next().expect("plan").expect("batch");
        black_box(tr.step(&b, 1e-5).terms);
    }
    println!(
        "{name} ({nb} x {k}): {rounds} rounds of {reps} timed calls each; one batch alone {:.1} ms",
        data * 1e3
    );
    println!("  round   fwd_bwd  step_ready  step_loader   loader/fb  ready/fb");
    let (mut r_loader, mut r_ready) = (Vec::new(), Vec::new());
    for round in 0..rounds {
        // Let the loader refill its queue, so it is idle while fwd_bwd runs.
        std::thread::sleep(Duration::from_secs_f64(
            (data * (BUFFERED + 1) as f64).max(0.05),
        ));
        let fb = mean_secs(reps, || {
            black_box(tr.forward_backward(&t, &v, &l).terms);
        });
        let ready = mean_secs(reps, || {
            black_box(tr.step(&batch, 1e-5).terms);
        });
        // Consume what was prefetched while idle, untimed (still training).
        for _ in 0..BUFFERED {
            let b = loader.next().expect("plan").expect("batch");
            black_box(tr.step(&b, 1e-5).terms);
        }
        let fed = mean_secs(reps, || {
            let b = loader.next().expect("plan").expect("batch");
            black_box(tr.step(&b, 1e-5).terms);
        });
        println!(
            "  {round:>5} {:>8.1}ms {:>9.1}ms {:>10.1}ms {:>10.3} {:>9.3}",
            fb * 1e3,
            ready * 1e3,
            fed * 1e3,
            fed / fb,
            ready / fb
        );
        r_loader.push(fed / fb);
        r_ready.push(ready / fb);
    }
    let lo = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = |v: &[f64]| v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    println!(
        "  {name}: step_loader / fwd_bwd median {:.3} (min {:.3}, max {:.3}); step_ready / fwd_bwd median {:.3} (min {:.3}, max {:.3})",
        median(r_loader.clone()),
        lo(&r_loader),
        hi(&r_loader),
        median(r_ready.clone()),
        lo(&r_ready),
        hi(&r_ready)
    );
}

fn main() {
    // `cargo bench` passes `--bench`; `cargo test --all-targets` does not,
    // and then, as criterion does, one quick round only checks that the
    // bench runs.
    let measure = std::env::args().any(|a| a == "--bench");
    let rounds = if measure {
        common::env_usize("YAH_OVERHEAD_ROUNDS", 5)
    } else {
        println!("loader_overhead: test mode, one quick round (cargo bench measures)");
        1
    };
    let presets = std::env::var("YAH_OVERHEAD_PRESETS").unwrap_or("tiny,paper".into());
    for p in presets.split(',') {
        match p.trim() {
            "tiny" => run_preset(
                ModelSpec::tiny(),
                10,
                5,
                if measure { 10 } else { 1 },
                rounds,
            ),
            "paper" => {
                let nb = common::env_usize("YAH_BENCH_PAPER_NB", 2);
                let k = common::env_usize("YAH_BENCH_PAPER_K", 2);
                run_preset(
                    ModelSpec::paper(),
                    nb,
                    k,
                    if measure { 4 } else { 1 },
                    rounds,
                );
            }
            other => eprintln!("loader_overhead: unknown preset {other:?} (tiny, paper)"),
        }
    }
}
