//! The whole 500-route evaluation of one configuration on the golden Union
//! Square data (`$YAH_SHARED/golden/unionsquare5k`, default ../shared), with
//! the default engine (`auto`: bounded where it applies) and, for the
//! before/after comparison, the plain tree engine (`tree`); the authors'
//! configurations, the turn-only baseline, the fused S1+S2 localiser
//! (`--method fused`), then the VAR(1) localiser (`--method ar`).
//!
//! `YAH_BENCH_ENGINES=auto` skips the tree engine runs.
//!
//! Under `cargo bench`, each bench also prints the process CPU time per
//! evaluation (both cores together, over every iteration criterion ran).
//! It leaves out the time a shared machine gives to other processes, though
//! their cache and memory traffic still slow it; compare builds by both.

mod cpu_time;

use std::cell::Cell;
use std::path::PathBuf;
use std::time::Instant;

use criterion::{Criterion, criterion_group, criterion_main};

use yah::localise::cost::{DescriptorCost, FusedCost, ZeroCost};
use yah::localise::golden::GoldenArea;
use yah::localise::search::{SearchConfig, SearchGraph, TurnMode};
use yah::localise::{Engine, calibrated_ar, localise_engine};

fn golden_dir() -> Option<PathBuf> {
    let shared = std::env::var_os("YAH_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared"));
    let dir = shared.join("golden/unionsquare5k");
    dir.join("metadata.csv").is_file().then_some(dir)
}

fn bench(c: &mut Criterion) {
    let Some(dir) = golden_dir() else {
        eprintln!("!!!!!!!! SKIPPED: golden data not found (set YAH_SHARED) !!!!!!!!");
        return;
    };
    yah::progress::set_verbosity(-1);
    let area = GoldenArea::read(&dir).expect("golden area");
    let turns = area.turns(30).expect("turns");
    let sg = SearchGraph::new(&area.graph, area.routes.route_len());
    let mut g = c.benchmark_group("localise_500_routes");
    g.sample_size(10);
    for (features, hard, keep) in [
        ("es_s1", false, 100.0),
        ("es_s1", true, 100.0),
        ("es_s1", false, 50.0),
        ("es_s1", true, 50.0),
        ("bsd_resnet18", true, 50.0),
        ("bsd_resnet18", false, 100.0),
        ("bsd_resnet18", false, 50.0),
        ("bsd_resnet18", true, 100.0),
    ] {
        let f = area.features(features).expect("features");
        let cfg = SearchConfig {
            keep_pct: keep,
            turns: if hard { TurnMode::Hard } else { TurnMode::Off },
            ..SearchConfig::default()
        };
        let name = format!(
            "{features}{}_keep{keep}",
            if hard { "_turns30" } else { "" }
        );
        let cost = DescriptorCost::new(&f);
        engines(&mut g, &name, &|engine| {
            localise_engine(&sg, &area.routes, Some(&turns), &cost, &cfg, &name, engine);
        });
    }
    // The turn-only baseline of `yah eval` (every step costs 0: all ties)
    // and the fused S1+S2 localiser (`--method fused`).
    let es = area.features("es_s1").expect("features");
    let es2 = area.features("es_s2").expect("features");
    let fused = FusedCost::new(vec![&es, &es2]);
    for (name, cost, hard) in [
        (
            "turns_only_turns30_keep100",
            &ZeroCost as &dyn yah::localise::search::CostModel,
            true,
        ),
        ("fused_s1s2_keep100", &fused, false),
        ("fused_s1s2_turns30_keep100", &fused, true),
    ] {
        let cfg = SearchConfig {
            turns: if hard { TurnMode::Hard } else { TurnMode::Off },
            ..SearchConfig::default()
        };
        let t = hard.then_some(&turns);
        engines(&mut g, name, &|engine| {
            localise_engine(&sg, &area.routes, t, cost, &cfg, name, engine);
        });
    }
    // The VAR(1) localiser (`--method ar`): edge costs, calibrated once on
    // the authors' top-1 paths (not timed).
    for (name, hard) in [
        ("ar_es_s1_keep100", false),
        ("ar_es_s1_turns30_keep100", true),
    ] {
        let cfg = SearchConfig {
            turns: if hard { TurnMode::Hard } else { TurnMode::Off },
            ..SearchConfig::default()
        };
        let t = hard.then_some(&turns);
        let ar = calibrated_ar(&sg, &area, &[&es], t, &cfg);
        engines(&mut g, name, &|engine| {
            localise_engine(&sg, &area.routes, t, &ar, &cfg, "ar", engine);
        });
    }
    g.finish();
}

/// Benches `run` with the default engine (`auto`) and, unless
/// `YAH_BENCH_ENGINES=auto`, the tree engine.
fn engines(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    name: &str,
    run: &dyn Fn(Engine),
) {
    let only_auto = std::env::var("YAH_BENCH_ENGINES").is_ok_and(|v| v == "auto");
    // `cargo bench` passes `--bench`; `cargo test --all-targets` does not.
    let measure = std::env::args().any(|a| a == "--bench");
    for (tag, engine) in [("auto", Engine::Auto), ("tree", Engine::Tree)] {
        if only_auto && engine == Engine::Tree {
            continue;
        }
        // (CPU seconds, evaluations) over every iteration, warm-up included.
        let cpu = Cell::new((0.0f64, 0u64));
        g.bench_function(format!("{name}/{tag}"), |b| {
            b.iter_custom(|iters| {
                let (t, c) = (Instant::now(), cpu_time::process_cpu_secs());
                for _ in 0..iters {
                    run(engine);
                }
                let wall = t.elapsed();
                let (s, k) = cpu.get();
                cpu.set((s + cpu_time::process_cpu_secs() - c, k + iters));
                wall
            })
        });
        let (s, k) = cpu.get();
        if measure && k > 0 {
            println!(
                "localise_500_routes/{name}/{tag}: CPU time {:.1} ms per evaluation (mean of {k})",
                s * 1e3 / k as f64
            );
        }
    }
}

// No plots: plotters needs system fonts, which headless machines may lack.
criterion_group! {
    name = benches;
    config = Criterion::default().without_plots();
    targets = bench
}
criterion_main!(benches);
