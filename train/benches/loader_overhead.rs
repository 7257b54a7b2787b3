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
//!    every timed step pays for producing its own batch);
//! 4. the same with a second loader whose threads run at normal priority
//!    (`LoaderOptions::low_priority` off), for comparison.
//!
//! It prints per-round means and the median, min and max over rounds of
//! `step_loader / fwd_bwd` and `step_ready / fwd_bwd`, and, from the
//! process's CPU time, how many cores forward + backward keeps busy and the
//! CPU-milliseconds per call it leaves idle: the room a loader has.
//!
//! Environment: `YAH_OVERHEAD_ROUNDS` (default 5), `YAH_OVERHEAD_PRESETS`
//! (default `tiny,paper`), `YAH_BENCH_PAPER_NB` / `YAH_BENCH_PAPER_K` (the
//! paper preset's batch on a CPU, default 2 × 2 as in `benches/train.rs`),
//! `YAH_BENCH_DEVICE` (default `cpu`).

mod common;
#[path = "../../benches/cpu_time/mod.rs"]
mod cpu_time;

use std::hint::black_box;
use std::time::{Duration, Instant};

use cpu_time::process_cpu_secs;

use yah_train::batch::{Loader, LoaderOptions, make_batch};
use yah_train::model::ModelSpec;
use yah_train::trainer::batch_tensors;
use yah_train::{TrainConfig, Trainer, parse_device};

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

/// Mean wall seconds and mean process CPU seconds of `reps` calls of `f`.
fn mean_secs_cpu(reps: usize, mut f: impl FnMut()) -> (f64, f64) {
    let (t, c) = (Instant::now(), process_cpu_secs());
    for _ in 0..reps {
        f();
    }
    let n = reps as f64;
    (t.elapsed().as_secs_f64() / n, (process_cpu_secs() - c) / n)
}

/// Mean wall seconds of `reps` calls of `f`.
fn mean_secs(reps: usize, f: impl FnMut()) -> f64 {
    mean_secs_cpu(reps, f).0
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
    let (data, data_cpu) = mean_secs_cpu(3, || {
        black_box(make_batch(source.as_ref(), &locs, k, &aug, 2).expect("batch"));
    });
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get()) as f64;
    let plan = common::plan(nb, 1_000_000);
    let mut loader = Loader::spawn(source.clone(), plan.clone(), k, aug, AHEAD);
    // The same loader at normal priority, for comparison.
    let normal = LoaderOptions {
        ahead: AHEAD,
        low_priority: false,
        ..LoaderOptions::default()
    };
    let mut loader_normal = Loader::spawn_with(source, plan, k, aug, normal);
    // Warm-up: allocator, libtorch's kernels and thread pool.
    for _ in 0..2 {
        black_box(tr.forward_backward(&t, &v, &l).terms);
        let b = loader.next().expect("plan").expect("batch");
        black_box(tr.step(&b, 1e-5).terms);
        let b = loader_normal.next().expect("plan").expect("batch");
        black_box(tr.step(&b, 1e-5).terms);
    }
    println!(
        "{name} ({nb} x {k}): {rounds} rounds of {reps} timed calls each; one batch alone {:.1} ms, {:.1} CPU-ms",
        data * 1e3,
        data_cpu * 1e3
    );
    // `idle`: CPU-ms per fwd_bwd that the machine's cores leave unused in
    // this process (cores × wall − CPU), the room a loader has without
    // slowing the step.
    println!(
        "  round   fwd_bwd  step_ready  step_loader   loader/fb  ready/fb   fb_cores  fb_idle  normal/fb"
    );
    let (mut r_loader, mut r_ready, mut r_normal) = (Vec::new(), Vec::new(), Vec::new());
    for round in 0..rounds {
        // Let the loader refill its queue, so it is idle while fwd_bwd runs.
        std::thread::sleep(Duration::from_secs_f64(
            (data * (BUFFERED + 1) as f64).max(0.05),
        ));
        let (fb, fb_cpu) = mean_secs_cpu(reps, || {
            black_box(tr.forward_backward(&t, &v, &l).terms);
        });
        let ready = mean_secs(reps, || {
            black_box(tr.step(&batch, 1e-5).terms);
        });
        let mut fed_by = |loader: &mut Loader| {
            // Consume what was prefetched while idle, untimed (still
            // training), then time steps that wait for their own batches.
            for _ in 0..BUFFERED {
                let b = loader.next().expect("plan").expect("batch");
                black_box(tr.step(&b, 1e-5).terms);
            }
            mean_secs(reps, || {
                let b = loader.next().expect("plan").expect("batch");
                black_box(tr.step(&b, 1e-5).terms);
            })
        };
        let fed = fed_by(&mut loader);
        let fed_normal = fed_by(&mut loader_normal);
        println!(
            "  {round:>5} {:>8.1}ms {:>9.1}ms {:>10.1}ms {:>10.3} {:>9.3} {:>10.2} {:>6.1}ms {:>10.3}",
            fb * 1e3,
            ready * 1e3,
            fed * 1e3,
            fed / fb,
            ready / fb,
            fb_cpu / fb,
            (cores * fb - fb_cpu) * 1e3,
            fed_normal / fb
        );
        r_loader.push(fed / fb);
        r_normal.push(fed_normal / fb);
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
    println!(
        "  {name}: step_loader at normal priority / fwd_bwd median {:.3} (min {:.3}, max {:.3})",
        median(r_normal.clone()),
        lo(&r_normal),
        hi(&r_normal)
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
