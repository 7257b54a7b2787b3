//! Tiles per second, PNG encoding included, on 1 and 2 cores (rayon pool
//! sizes), on 1,000 seeded random points of lower Manhattan at S1 and S2,
//! with the Mapnik anchor timed in the same run.
//!
//! The points are the Mapnik anchor's (`scripts/bench_mapnik.sh` writes
//! `target/bench-mapnik/points.csv`, the anchor's data and Mapnik's tiles);
//! without them the bench draws its own seeded points on drivable roads.
//! When Mapnik's tiles are there, it prints the mean per-channel difference
//! between yah's carto tiles and Mapnik's (S1 and S2 apart), and when the
//! anchor's data and python3-mapnik are there it runs the anchor's
//! `render.py` on the same points right after timing yah (`BENCH_MAPNIK=0`
//! skips that), so both are measured under the same load. A summary table
//! follows (median of 3 passes over the 1,000 tiles), then criterion's own
//! measurements. `BENCH_PROFILE=N` only draws and encodes the first N tiles
//! once (all with `BENCH_PROFILE=all`), for perf or callgrind.

use std::path::{Path, PathBuf};
use std::time::Instant;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use tiny_skia::Pixmap;
use yah::osm::{Extract, read_extract};
use yah::projection::heading_deg;
use yah::render::encode::{decode_png, encode_rgb, pixmap_rgb, to_rgb};
use yah::render::{Renderer, Scene, Scratch, Style, TileView};

const N: usize = 1000;

/// The paper's full set: 113,767 locations × 2 scales.
const PAPER_TILES: f64 = 227_534.0;

fn shared() -> PathBuf {
    std::env::var_os("YAH_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared"))
}

fn anchor_dir() -> PathBuf {
    std::env::var_os("BENCH_MAPNIK_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("target/bench-mapnik"))
}

fn loadavg() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "?".into())
}

/// The anchor's points (lat, lon, heading, metres across), if present.
fn anchor_points(e: &Extract) -> Option<Vec<TileView>> {
    let text = std::fs::read_to_string(anchor_dir().join("points.csv")).ok()?;
    let views: Vec<TileView> = text
        .lines()
        .skip(1)
        .filter_map(|l| {
            let v: Vec<f64> = l.split(',').filter_map(|x| x.parse().ok()).collect();
            (v.len() == 4).then(|| TileView {
                centre: e.frame.to_xy(v[0], v[1]),
                heading_deg: v[2],
                metres_across: v[3],
                size_px: 256,
            })
        })
        .collect();
    (views.len() == N).then_some(views)
}

/// Seeded random points on drivable, non-tunnel roads, uniform along their
/// length, alternating S1 and S2.
fn own_points(e: &Extract) -> Vec<TileView> {
    let segs: Vec<([f64; 2], [f64; 2])> = e
        .roads
        .iter()
        .filter(|r| r.class.is_drivable() && !r.tunnel)
        .flat_map(|r| {
            r.line
                .lines()
                .map(|l| ([l.start.x, l.start.y], [l.end.x, l.end.y]))
        })
        .collect();
    let cum: Vec<f64> = segs
        .iter()
        .scan(0.0, |s, (a, b)| {
            *s += yah::projection::distance(*a, *b);
            Some(*s)
        })
        .collect();
    let total = *cum.last().expect("extract has drivable roads");
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    (0..N)
        .map(|i| {
            let t = rng.random::<f64>() * total;
            let k = cum.partition_point(|&c| c < t).min(segs.len() - 1);
            let (a, b) = segs[k];
            let f = rng.random::<f64>();
            TileView {
                centre: [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])],
                heading_deg: heading_deg(a, b),
                metres_across: if i % 2 == 0 { 152.87 } else { 76.44 },
                size_px: 256,
            }
        })
        .collect()
}

/// Mean per-channel |yah − Mapnik| (0..255) over the anchor's tiles, for S1
/// and S2 apart and together.
fn compare_with_mapnik(r: &Renderer, views: &[TileView]) {
    let dir = anchor_dir().join("tiles");
    // (sum, channels) for S1, S2.
    let mut acc = [(0u64, 0u64); 2];
    let mut s = Scratch::default();
    for (i, v) in views.iter().enumerate() {
        let Ok(bytes) = std::fs::read(dir.join(format!("tile_{i:05}.png"))) else {
            continue;
        };
        let theirs = decode_png(&bytes).expect("Mapnik tile decodes");
        let ours = to_rgb(&r.render(v, &mut s));
        let a = &mut acc[usize::from(v.metres_across < 100.0)];
        a.0 += ours
            .as_raw()
            .iter()
            .zip(theirs.as_raw())
            .map(|(a, b)| (*a as i32 - *b as i32).unsigned_abs() as u64)
            .sum::<u64>();
        a.1 += ours.as_raw().len() as u64;
    }
    let mean = |(s, n): (u64, u64)| s as f64 / n.max(1) as f64;
    let all = (acc[0].0 + acc[1].0, acc[0].1 + acc[1].1);
    if all.1 > 0 {
        println!(
            "yah vs Mapnik (carto): mean per-channel |diff| = {:.2} of 255 over {} tiles \
             (S1 {:.2}, S2 {:.2})",
            mean(all),
            all.1 / (256 * 256 * 3),
            mean(acc[0]),
            mean(acc[1]),
        );
    } else {
        println!(
            "no Mapnik tiles in {}: run scripts/bench_mapnik.sh",
            dir.display()
        );
    }
}

/// Renders and encodes every view on a pool of `threads`; total PNG bytes.
fn pass(r: &Renderer, views: &[TileView], pool: &rayon::ThreadPool) -> usize {
    pool.install(|| {
        views
            .par_iter()
            .map_init(
                || (Scratch::default(), Vec::new()),
                |(s, out), v| {
                    r.render_png(v, s, out);
                    out.len()
                },
            )
            .sum::<usize>()
    })
}

/// CPU time of the calling thread, seconds (Linux; 0 elsewhere).
fn thread_cpu_s() -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse::<f64>().ok())
        .map_or(0.0, |ns| ns * 1e-9)
}

/// The median of three timings of `f`, seconds.
fn median3(mut f: impl FnMut()) -> f64 {
    let mut t: Vec<f64> = (0..3)
        .map(|_| {
            let a = Instant::now();
            f();
            a.elapsed().as_secs_f64()
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[1]
}

/// The median of three runs of `f`, timed by `clock` (seconds).
fn median3_by(clock: impl Fn() -> f64, mut f: impl FnMut()) -> f64 {
    let mut t: Vec<f64> = (0..3)
        .map(|_| {
            let a = clock();
            f();
            clock() - a
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[1]
}

/// What the anchor's render.py printed for the same points, if it can run.
fn run_mapnik() -> Option<String> {
    if std::env::var("BENCH_MAPNIK").as_deref() == Ok("0") {
        return None;
    }
    let kit = shared().join("anchors/mapnik/render.py");
    let data = anchor_dir().join("data");
    let points = anchor_dir().join("points.csv");
    if !(kit.exists() && data.join("srs.txt").exists() && points.exists()) {
        return None;
    }
    let out = tempfile::tempdir().ok()?;
    let o = std::process::Command::new("/usr/bin/python3")
        .arg(kit)
        .arg("--data")
        .arg(data)
        .arg("--points")
        .arg(points)
        .arg("--out")
        .arg(out.path())
        .args(["--save", "0"])
        .output()
        .ok()?;
    o.status
        .success()
        .then(|| String::from_utf8_lossy(&o.stdout).trim().to_string())
}

/// `key=value` of render.py's line.
fn field(line: &str, key: &str) -> Option<f64> {
    line.split_whitespace()
        .find_map(|w| {
            w.trim_start_matches('(')
                .strip_prefix(key)?
                .strip_prefix('=')
        })
        .and_then(|v| v.parse().ok())
}

/// The table of the issue: yah on 1 and 2 cores, the render/encode split,
/// Mapnik on the same points in the same run, and the paper's full set.
fn summary(r: &Renderer, views: &[TileView]) {
    println!("load average before: {}", loadavg());
    let mut rate = [0.0; 2];
    // By CPU time: tiles over the busiest worker's CPU seconds, i.e. the
    // rate if each worker had a core to itself.
    let mut cpu_rate_pool = [0.0; 2];
    for (i, threads) in [1, 2].into_iter().enumerate() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        pass(r, views, &pool); // warm-up
        rate[i] = views.len() as f64
            / median3(|| {
                pass(r, views, &pool);
            });
        let mut t: Vec<f64> = (0..3)
            .map(|_| {
                let a = pool.broadcast(|_| thread_cpu_s());
                pass(r, views, &pool);
                let b = pool.broadcast(|_| thread_cpu_s());
                a.iter().zip(&b).map(|(a, b)| b - a).fold(0.0, f64::max)
            })
            .collect();
        t.sort_by(f64::total_cmp);
        cpu_rate_pool[i] = views.len() as f64 / t[1];
    }
    // One core by CPU time (what a busy machine's wall clock overstates):
    // the same work on this thread, timed by the thread's CPU clock.
    let mut s = Scratch::default();
    let mut out = Vec::new();
    let cpu_rate = views.len() as f64
        / median3_by(thread_cpu_s, || {
            for v in views {
                r.render_png(v, &mut s, &mut out);
            }
        });
    let mut pm = Pixmap::new(256, 256).expect("size");
    let render_s = median3(|| {
        for v in views {
            r.render_into(v, &mut s, &mut pm);
        }
    });
    let rgbs: Vec<Vec<u8>> = views
        .iter()
        .map(|v| {
            r.render_into(v, &mut s, &mut pm);
            let mut rgb = Vec::new();
            pixmap_rgb(&pm, &mut rgb);
            rgb
        })
        .collect();
    let encode_s = median3(|| {
        for rgb in &rgbs {
            encode_rgb(rgb, 256, 256, &mut out);
        }
    });
    let n = views.len() as f64;
    println!("load average after yah: {}", loadavg());
    let mapnik = run_mapnik();
    println!("load average after Mapnik: {}", loadavg());
    println!("| what | value |\n| --- | --- |");
    println!("| yah tiles/s, 1 core (render + PNG) | {:.0} |", rate[0]);
    println!(
        "| yah tiles/s, 1 core by CPU time (render + PNG) | {:.0} |",
        cpu_rate
    );
    println!("| yah tiles/s, 2 cores | {:.0} |", rate[1]);
    println!(
        "| yah tiles/s, 1 / 2 workers by the busiest worker's CPU time | {:.0} / {:.0} |",
        cpu_rate_pool[0], cpu_rate_pool[1]
    );
    println!(
        "| yah ms per tile, render / encode (1 core) | {:.3} / {:.3} |",
        render_s / n * 1e3,
        encode_s / n * 1e3
    );
    match mapnik
        .as_deref()
        .and_then(|l| Some((l, field(l, "tiles_per_s")?)))
    {
        Some((line, m)) => {
            let cpu = field(line, "cpu_s").map(|c| n / c);
            println!(
                "| Mapnik tiles/s, 1 core (render + png32; by CPU time) | {m:.0} ({}) |",
                cpu.map_or("?".into(), |c| format!("{c:.0}"))
            );
            println!(
                "| ratio yah/Mapnik per core, wall (CPU) | {:.2} ({}) |",
                rate[0] / m,
                cpu.map_or("?".into(), |c| format!("{:.2}", cpu_rate / c))
            );
            println!("| Mapnik: {line} |  |");
        }
        None => println!("| Mapnik | not run (see scripts/bench_mapnik.sh) |"),
    }
    println!(
        "| projected time for {PAPER_TILES} tiles on 2 cores, wall (CPU) | {:.0} s ({:.0} s) |",
        PAPER_TILES / rate[1],
        PAPER_TILES / cpu_rate_pool[1]
    );
}

fn bench(c: &mut Criterion) {
    let pbf = shared().join("osm/manhattan_lower_brooklyn.osm.pbf");
    if !pbf.exists() {
        assert!(
            std::env::var("CI").as_deref() != Ok("true"),
            "{} missing",
            pbf.display()
        );
        eprintln!(
            "WARNING: {} missing (set YAH_SHARED); skipping",
            pbf.display()
        );
        return;
    }
    let extract = read_extract(&pbf).expect("extract reads");
    let style_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("styles/carto.toml");
    let (style, _) = Style::load(&style_path).expect("style loads");
    let scene = Scene::new(&extract, &style);
    let r = Renderer::new(&scene, &style);
    let views = match anchor_points(&extract) {
        Some(v) => {
            println!(
                "points: Mapnik anchor's {}",
                anchor_dir().join("points.csv").display()
            );
            v
        }
        None => {
            println!("points: own seeded points (no anchor points.csv)");
            own_points(&extract)
        }
    };
    if let Ok(n) = std::env::var("BENCH_PROFILE") {
        // For profilers: render and encode each tile (or the first n) once,
        // nothing else.
        let n = n.parse().unwrap_or(N).clamp(1, N);
        let mut s = Scratch::default();
        let mut out = Vec::new();
        let t = Instant::now();
        let bytes: usize = views[..n]
            .iter()
            .map(|v| {
                r.render_png(v, &mut s, &mut out);
                out.len()
            })
            .sum();
        println!("profile pass: {bytes} PNG bytes in {:?}", t.elapsed());
        return;
    }
    compare_with_mapnik(&r, &views);
    summary(&r, &views);

    let mut g = c.benchmark_group("tiles");
    // Each iteration is 1,000 tiles (seconds), so few samples suffice.
    g.sample_size(10);
    g.warm_up_time(std::time::Duration::from_secs(1));
    g.measurement_time(std::time::Duration::from_secs(12));
    g.throughput(Throughput::Elements(N as u64));
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        g.bench_function(format!("render+png/{threads}core"), |b| {
            b.iter(|| pass(&r, &views, &pool))
        });
    }
    let mut s = Scratch::default();
    let mut pm = Pixmap::new(256, 256).expect("size");
    g.bench_function("render-only/1core", |b| {
        b.iter(|| {
            for v in &views {
                r.render_into(v, &mut s, &mut pm);
            }
        })
    });
    let rgbs: Vec<Vec<u8>> = views
        .iter()
        .map(|v| {
            r.render_into(v, &mut s, &mut pm);
            let mut rgb = Vec::new();
            pixmap_rgb(&pm, &mut rgb);
            rgb
        })
        .collect();
    g.bench_function("png-only/1core", |b| {
        let mut out = Vec::new();
        b.iter(|| {
            rgbs.iter()
                .map(|rgb| {
                    encode_rgb(rgb, 256, 256, &mut out);
                    out.len()
                })
                .sum::<usize>()
        })
    });
    g.finish();
}

// No plots: criterion's plotters backend needs fonts that a bare machine
// lacks (it panics with FontUnavailable when gnuplot is absent).
criterion_group! {
    name = benches;
    config = Criterion::default().without_plots();
    targets = bench
}
criterion_main!(benches);
