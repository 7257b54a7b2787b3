//! 4-images per second on 2 cores (a 2-thread rayon pool):
//!
//! - `synthetic/render+crop`: ray-cast a 512×256 panorama through the
//!   Helsinki scene (`data/Helsinki.osm.pbf`; the fixture street when it is
//!   absent) and crop its 4-image; `synthetic/render+jpeg` is the stage's
//!   per-row work (render and encode at quality 90).
//! - `streetlearn/decode+crop`: decode a 1664×832 JPEG panorama (StreetLearn's
//!   size) at half size by DCT scaling (all 128 px views need) and crop its
//!   4-image with a precomputed `Cropper`.
//!
//! Run with `cargo bench --bench views`; each iteration makes a batch of
//! 4-images, so criterion's throughput is 4-images per second.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rayon::prelude::*;
use yah::graph::Direction;
use yah::views::fixture::{location, street_extract};
use yah::views::streetlearn::decode_panorama_at_least;
use yah::views::synth::{render_location, scene_for};
use yah::views::table::encode_jpeg;
use yah::views::{CropSpec, Cropper, Jitter, ViewConfig};

const BATCH: usize = 64;

fn extract() -> yah::osm::Extract {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data/Helsinki.osm.pbf");
    match yah::osm::read_extract(&p) {
        Ok(e) => e,
        Err(e) => {
            eprintln!("WARNING: {e}; benchmarking on the fixture street instead");
            street_extract()
        }
    }
}

fn benches(c: &mut Criterion) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let cfg = ViewConfig::default();
    let ex = extract();
    let scene = scene_for(&ex, &cfg, 42);
    // Cameras at the midpoints of drivable road segments, facing along them.
    let locs: Vec<_> = ex
        .roads
        .iter()
        .filter(|r| r.class != yah::osm::RoadClass::Path)
        .flat_map(|r| r.line.lines())
        .filter(|s| (s.end.x - s.start.x).hypot(s.end.y - s.start.y) > 5.0)
        .take(BATCH)
        .enumerate()
        .map(|(i, s)| {
            let h = yah::projection::heading_deg([s.start.x, s.start.y], [s.end.x, s.end.y]);
            let (x, y) = ((s.start.x + s.end.x) / 2.0, (s.start.y + s.end.y) / 2.0);
            location(i as u32, x, y, h as f32)
        })
        .collect();
    let spec = CropSpec::default();
    let (w, h) = (cfg.pano_width, cfg.pano_width / 2);
    let synth_crop = Cropper::new(spec, w, h, Direction::Forward, Jitter::NONE);
    let mut g = c.benchmark_group("synthetic");
    g.throughput(Throughput::Elements(locs.len() as u64));
    g.bench_function("render+crop", |b| {
        b.iter(|| {
            pool.install(|| {
                locs.par_iter()
                    .map(|l| synth_crop.crop(&render_location(&scene, l, &cfg, 42)))
                    .collect::<Vec<_>>()
            })
        })
    });
    g.bench_function("render+jpeg", |b| {
        b.iter(|| {
            pool.install(|| {
                locs.par_iter()
                    .map(|l| encode_jpeg(&render_location(&scene, l, &cfg, 42), cfg.jpeg_quality))
                    .collect::<Vec<_>>()
            })
        })
    });
    g.finish();

    // 1664×832 panoramas with street-like content: synthetic renders at
    // StreetLearn's size, JPEG quality 90.
    let big = ViewConfig {
        pano_width: 1664,
        ..cfg.clone()
    };
    let jpegs: Vec<Vec<u8>> = locs
        .iter()
        .take(16)
        .map(|l| encode_jpeg(&render_location(&scene, l, &big, 42), 90))
        .collect();
    // Decoded at half size by DCT scaling (832 × 416 still gives 128 px
    // views one column per pixel; `CropSpec::min_pano_width`).
    let sl_crop = Cropper::new(spec, 832, 416, Direction::Forward, Jitter::NONE);
    let file = std::path::Path::new("bench.jpg");
    let mut g = c.benchmark_group("streetlearn");
    g.throughput(Throughput::Elements(BATCH as u64));
    g.sample_size(20);
    g.bench_function("decode+crop", |b| {
        b.iter(|| {
            pool.install(|| {
                (0..BATCH)
                    .into_par_iter()
                    .map(|i| {
                        let bytes = &jpegs[i % jpegs.len()];
                        let (img, _) =
                            decode_panorama_at_least(bytes, file, i as u32, spec.min_pano_width())
                                .unwrap();
                        sl_crop.crop(&img)
                    })
                    .collect::<Vec<_>>()
            })
        })
    });
    g.finish();
}

criterion_group!(views, benches);
criterion_main!(views);
