//! Augmentation keeps tile and 4-image geometrically matched: turning or
//! mirroring both equals rendering the turned or mirrored world.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use yah_train::augment::{AugmentSpec, Draw, Orientation, augment, geometric, plain};
use yah_train::batch::{epoch_plan, make_batch};
use yah_train::synthetic::{Scene, SyntheticSource};

/// Moves a world point the way `o` moves tile content: mirror x first,
/// then quarter turns counter-clockwise.
fn world(o: Orientation) -> impl Fn((i32, i32)) -> (i32, i32) {
    move |(mut x, mut y)| {
        if o.mirror {
            x = -x;
        }
        for _ in 0..o.quarter_turns {
            (x, y) = (-y, x);
        }
        (x, y)
    }
}

fn all_orientations() -> Vec<Orientation> {
    (0..4)
        .flat_map(|q| {
            [false, true].map(|mirror| Orientation {
                quarter_turns: q,
                mirror,
            })
        })
        .collect()
}

#[test]
fn turned_or_mirrored_pair_equals_the_turned_or_mirrored_world() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for _ in 0..5 {
        let scene = Scene::random(&mut rng);
        for o in all_orientations() {
            let moved = scene.transformed(world(o));
            for zoom in [1, 2] {
                assert_eq!(
                    o.tile(&scene.tile(256, zoom)),
                    moved.tile(256, zoom),
                    "tile, {o:?}, zoom {zoom}"
                );
            }
            assert_eq!(o.views(&scene.views(128)), moved.views(128), "views, {o:?}");
        }
    }
}

#[test]
fn reverse_direction_is_views_b_r_l_f() {
    let scene = Scene::random(&mut ChaCha8Rng::seed_from_u64(5));
    let v = scene.views(32);
    let r = Orientation::REVERSE.views(&v);
    assert_eq!(r, [v[3].clone(), v[2].clone(), v[1].clone(), v[0].clone()]);
    // And a quarter turn cycles (F, L, R, B) -> (R, F, B, L).
    let q = Orientation {
        quarter_turns: 1,
        mirror: false,
    }
    .views(&v);
    assert_eq!(q, [v[2].clone(), v[0].clone(), v[3].clone(), v[1].clone()]);
}

#[test]
fn full_crop_without_jitter_is_the_plain_turned_pair() {
    let scene = Scene::random(&mut ChaCha8Rng::seed_from_u64(9));
    let pair = scene.pair(256, 128);
    for o in all_orientations() {
        let d = Draw {
            scale: 1,
            crop: 1.0,
            orientation: o,
            jitter: [(1.0, 0.0, 0.0); 4],
        };
        assert_eq!(geometric(&pair, &d, 64), plain(&pair, 1, o, 64), "{o:?}");
    }
}

#[test]
fn at_the_input_size_samples_are_the_turned_images_normalised() {
    // No resampling at the input size: exactly the turned images' pixels.
    let scene = Scene::random(&mut ChaCha8Rng::seed_from_u64(9));
    let pair = scene.pair(64, 64);
    for o in all_orientations() {
        let p = plain(&pair, 0, o, 64);
        assert_eq!(p.tile, yah_chw(&o.tile(&pair.tiles[0])), "tile {o:?}");
        let views: Vec<f32> = o.views(&pair.views).iter().flat_map(yah_chw).collect();
        assert_eq!(p.views, views, "views {o:?}");
    }
}

#[test]
fn resampling_is_image_triangle_resize_without_the_byte_rounding() {
    use image::imageops::{FilterType, resize};
    let scene = Scene::random(&mut ChaCha8Rng::seed_from_u64(12));
    let pair = scene.pair(256, 128);
    for s in [64, 128, 200] {
        let p = plain(&pair, 1, Orientation::default(), s);
        let want = yah_chw(&resize(&pair.tiles[1], s, s, FilterType::Triangle));
        let views: Vec<f32> = pair
            .views
            .iter()
            .flat_map(|v| yah_chw(&resize(v, s, s, FilterType::Triangle)))
            .collect();
        // Rounding to bytes moves a value by at most half a level.
        for (got, want) in p.tile.iter().chain(&p.views).zip(want.iter().chain(&views)) {
            assert!(
                (got - want).abs() <= 0.5 / 127.5 + 1e-6,
                "{s}: {got} vs {want}"
            );
        }
    }
}

fn yah_chw(img: &image::RgbImage) -> Vec<f32> {
    let n = (img.width() * img.height()) as usize;
    let mut out = vec![0.0; 3 * n];
    for (i, p) in img.pixels().enumerate() {
        for c in 0..3 {
            out[c * n + i] = p[c] as f32 / 127.5 - 1.0;
        }
    }
    out
}

#[test]
fn augmentation_is_seeded_and_normalised() {
    let pair = Scene::random(&mut ChaCha8Rng::seed_from_u64(1)).pair(256, 128);
    let spec = AugmentSpec {
        input_px: 64,
        erase_p: 0.75,
    };
    let a = augment(&pair, &spec, &mut ChaCha8Rng::seed_from_u64(4));
    let b = augment(&pair, &spec, &mut ChaCha8Rng::seed_from_u64(4));
    assert_eq!(a, b);
    assert_eq!(a.tile.len(), 3 * 64 * 64);
    assert_eq!(a.views.len(), 4 * 3 * 64 * 64);
    assert!(
        a.tile
            .iter()
            .chain(&a.views)
            .all(|v| (-1.0..=1.0).contains(v))
    );
}

#[test]
fn batches_are_reproducible_and_labelled_by_location() {
    let src = SyntheticSource::new(30, 2, 128, 64);
    let plan = epoch_plan(&(0..30).collect::<Vec<_>>(), 10, 8, 0);
    assert_eq!(plan.len(), 3);
    let spec = AugmentSpec {
        input_px: 32,
        erase_p: 0.75,
    };
    let a = make_batch(&src, &plan[0], 5, &spec, 99).unwrap();
    let b = make_batch(&src, &plan[0], 5, &spec, 99).unwrap();
    assert_eq!(a, b);
    assert_eq!(a.len(), 50);
    let want: Vec<i64> = plan[0].iter().flat_map(|&l| [l as i64; 5]).collect();
    assert_eq!(a.labels, want);
}

/// The loader's batches are `make_batch`'s, in plan order, whatever its
/// options, also while busy threads keep every core occupied (then its
/// idle-priority threads get almost no time, and the loader must notice
/// that the consumer waits and build at normal priority).
#[test]
fn loader_batches_are_make_batch_whatever_the_priority_and_load() {
    use std::sync::Arc;
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::time::Instant;
    use yah_train::PairSource;
    use yah_train::batch::{Loader, LoaderOptions};

    let src: Arc<dyn PairSource> = Arc::new(SyntheticSource::new(20, 3, 64, 32));
    let spec = AugmentSpec {
        input_px: 16,
        erase_p: 0.75,
    };
    let plan: Vec<(Vec<usize>, u64)> = (0..8)
        .map(|i| ((2 * i..2 * i + 4).collect(), i as u64))
        .collect();
    let want: Vec<_> = plan
        .iter()
        .map(|(locs, seed)| make_batch(src.as_ref(), locs, 3, &spec, *seed).unwrap())
        .collect();
    let stop = Arc::new(AtomicBool::new(false));
    let cores = std::thread::available_parallelism().map_or(2, |n| n.get());
    for busy in [false, true] {
        let spinners: Vec<_> = (0..if busy { cores } else { 0 })
            .map(|_| {
                let stop = stop.clone();
                std::thread::spawn(move || {
                    while !stop.load(Ordering::Relaxed) {
                        std::hint::spin_loop();
                    }
                })
            })
            .collect();
        for low_priority in [true, false] {
            let opts = LoaderOptions {
                ahead: 1,
                threads: 2,
                low_priority,
            };
            let t = Instant::now();
            let got: Vec<_> = Loader::spawn_with(src.clone(), plan.clone(), 3, spec, opts)
                .map(|b| b.unwrap())
                .collect();
            assert_eq!(got, want, "busy {busy}, low priority {low_priority}");
            eprintln!(
                "busy {busy}, low priority {low_priority}: {} batches in {:.2} s",
                got.len(),
                t.elapsed().as_secs_f64()
            );
        }
        stop.store(true, Ordering::Relaxed);
        for s in spinners {
            s.join().unwrap();
        }
        stop.store(false, Ordering::Relaxed);
    }
}
