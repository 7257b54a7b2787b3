//! Training throughput on this machine, both presets:
//!
//! * `data/<preset>`: the data pipeline alone (decode + augment one batch of
//!   N_B × K pairs on rayon threads), in samples/s;
//! * `fwd_bwd_ready/<preset>`: forward + backward on tensors already built;
//! * `step_ready/<preset>`: a whole optimiser step on a batch already made;
//! * `step_loader/<preset>`: a whole step fed by the prefetching [`Loader`]
//!   (the real loop). It should cost at most ~1.1× `fwd_bwd_ready`
//!   (`benches/loader_overhead.rs` measures that ratio in interleaved
//!   rounds, which this machine's drift between benches cannot blur);
//! * `step_loader_1thread/<preset>`: the same with the loader on one thread
//!   of its own rather than fanned out over the global rayon pool.
//!
//! `tiny` uses the paper's batch (10 × 5 at 64 px). `paper` on a CPU uses
//! N_B = 2, K = 2 at 128 px by default (a full 10 × 5 step takes tens of
//! seconds on 2 cores); set YAH_BENCH_PAPER_NB / YAH_BENCH_PAPER_K to change
//! it (e.g. 10 and 5 on a GPU, with YAH_BENCH_DEVICE=cuda).

mod common;

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use yah_train::batch::{Loader, LoaderOptions, make_batch};
use yah_train::model::ModelSpec;
use yah_train::trainer::batch_tensors;
use yah_train::{TrainConfig, Trainer, parse_device};

fn bench_preset(c: &mut Criterion, spec: ModelSpec, nb: usize, k: usize) {
    let device =
        parse_device(&std::env::var("YAH_BENCH_DEVICE").unwrap_or("cpu".into())).expect("device");
    let name = spec.name.clone();
    let (source, aug) = common::source_and_augment(&spec);
    let locs: Vec<usize> = (0..nb).collect();
    let samples = (nb * k) as u64;
    let mut g = c.benchmark_group(format!("train_{name}_{nb}x{k}"));
    g.sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(8));
    g.throughput(Throughput::Elements(samples));
    let mut seed = 0u64;
    g.bench_function("data", |b| {
        b.iter(|| {
            seed += 1;
            black_box(make_batch(source.as_ref(), &locs, k, &aug, seed).unwrap())
        })
    });
    let cfg = TrainConfig::default();
    let mut tr = Trainer::new(spec, &cfg, 1, device);
    let batch = make_batch(source.as_ref(), &locs, k, &aug, 1).unwrap();
    let (t, v, l) = batch_tensors(&batch, device);
    g.bench_function("fwd_bwd_ready", |b| {
        b.iter(|| black_box(tr.forward_backward(&t, &v, &l).terms))
    });
    g.bench_function("step_ready", |b| {
        b.iter(|| black_box(tr.step(&batch, 1e-5).terms))
    });
    let plan = common::plan(nb, 100_000);
    let mut loader = Loader::spawn(source.clone(), plan.clone(), k, aug, 2);
    g.bench_function("step_loader", |b| {
        b.iter(|| {
            let batch = loader.next().unwrap().unwrap();
            black_box(tr.step(&batch, 1e-5).terms)
        })
    });
    drop(loader);
    // The loader on one thread of its own instead of the global pool.
    let one = LoaderOptions {
        threads: 1,
        ..LoaderOptions::default()
    };
    let mut loader = Loader::spawn_with(source.clone(), plan, k, aug, one);
    g.bench_function("step_loader_1thread", |b| {
        b.iter(|| {
            let batch = loader.next().unwrap().unwrap();
            black_box(tr.step(&batch, 1e-5).terms)
        })
    });
    g.finish();
}

fn benches(c: &mut Criterion) {
    bench_preset(c, ModelSpec::tiny(), 10, 5);
    let nb = common::env_usize("YAH_BENCH_PAPER_NB", 2);
    let k = common::env_usize("YAH_BENCH_PAPER_K", 2);
    bench_preset(c, ModelSpec::paper(), nb, k);
}

criterion_group!(train, benches);
criterion_main!(train);
