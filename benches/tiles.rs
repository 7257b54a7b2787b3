//! Tiles per second, PNG encoding included, on 1 and 2 cores (rayon pool
//! sizes), on 1,000 seeded random points of lower Manhattan at S1 and S2.
//!
//! The points are the Mapnik anchor's (`scripts/bench_mapnik.sh` writes
//! `target/bench-mapnik/points.csv` and Mapnik's tiles); without them the
//! bench draws its own seeded points on drivable roads. When Mapnik's tiles
//! are there, it also prints the mean per-channel difference between yah's
//! carto tiles and Mapnik's.

use std::path::{Path, PathBuf};

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use yah::osm::{Extract, read_extract};
use yah::projection::heading_deg;
use yah::render::encode::{decode_png, encode_png, to_rgb};
use yah::render::{Renderer, Scene, Scratch, Style, TileView};

const N: usize = 1000;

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

fn tile_png(r: &Renderer, v: &TileView, s: &mut Scratch, out: &mut Vec<u8>) {
    let pm = r.render(v, s);
    encode_png(&to_rgb(&pm), out);
}

/// Mean per-channel |yah − Mapnik| (0..255) over the anchor's tiles.
fn compare_with_mapnik(r: &Renderer, views: &[TileView]) {
    let dir = anchor_dir().join("tiles");
    let mut sum = 0u64;
    let mut count = 0u64;
    let mut s = Scratch::default();
    for (i, v) in views.iter().enumerate() {
        let Ok(bytes) = std::fs::read(dir.join(format!("tile_{i:05}.png"))) else {
            continue;
        };
        let theirs = decode_png(&bytes).expect("Mapnik tile decodes");
        let ours = to_rgb(&r.render(v, &mut s));
        sum += ours
            .as_raw()
            .iter()
            .zip(theirs.as_raw())
            .map(|(a, b)| (*a as i32 - *b as i32).unsigned_abs() as u64)
            .sum::<u64>();
        count += ours.as_raw().len() as u64;
    }
    if count > 0 {
        println!(
            "yah vs Mapnik (carto): mean per-channel |diff| = {:.2} of 255 over {} tiles",
            sum as f64 / count as f64,
            count / (256 * 256 * 3)
        );
    } else {
        println!(
            "no Mapnik tiles in {}: run scripts/bench_mapnik.sh",
            dir.display()
        );
    }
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
    compare_with_mapnik(&r, &views);

    let mut g = c.benchmark_group("tiles");
    // Each iteration is 1,000 tiles (seconds), so few samples suffice.
    g.sample_size(10);
    g.warm_up_time(std::time::Duration::from_secs(1));
    g.measurement_time(std::time::Duration::from_secs(10));
    g.throughput(Throughput::Elements(N as u64));
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        g.bench_function(format!("render+png/{threads}core"), |b| {
            b.iter(|| {
                pool.install(|| {
                    views
                        .par_iter()
                        .map_init(
                            || (Scratch::default(), Vec::new()),
                            |(s, out), v| {
                                tile_png(&r, v, s, out);
                                out.len()
                            },
                        )
                        .sum::<usize>()
                })
            })
        });
    }
    let mut s = Scratch::default();
    g.bench_function("render-only/1core", |b| {
        b.iter(|| {
            views
                .iter()
                .map(|v| r.render(v, &mut s).width())
                .sum::<u32>()
        })
    });
    let rgb: Vec<_> = views
        .iter()
        .take(N)
        .map(|v| to_rgb(&r.render(v, &mut s)))
        .collect();
    g.bench_function("png-only/1core", |b| {
        let mut out = Vec::new();
        b.iter(|| {
            rgb.iter()
                .map(|img| {
                    encode_png(img, &mut out);
                    out.len()
                })
                .sum::<usize>()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
