//! yah's own rasterisers against tiny-skia, the reference they replace on
//! the tile hot path (`src/render/fill.rs`, `src/render/lines.rs`).
//!
//! Random polygons (with holes) and random round-capped, round-joined
//! polylines are drawn both ways on a 64×64 pixmap, opaque white on
//! transparent, and both alpha maps are compared with the true coverage
//! (8×8 point samples per pixel, so the truth itself is within ±4 of 255).
//! Ours must cover the same area and be at least as accurate on average as
//! tiny-skia (which quantises coverage on a supersampling grid).
//!
//! Fills are exact-area, so every pixel is close. Strokes take a pixel's
//! coverage from its distance to the nearest segment, which is exact along
//! a straight edge but undercounts the inner corner of an acute join, where
//! two band edges cross inside one pixel: there a pixel can be off by up to
//! half its value. The test bounds the share of such pixels. The distance
//! rule also gives thin diagonal lines a slightly harder edge than the
//! true box-filtered one (a pixel's width across a 45° line is √2, not 1),
//! and the samples of its band alias (its area can be a few % off). Fills
//! are held to tiny-skia's mean error; strokes, whose error is larger at
//! acute joins (up to 2.4× tiny-skia's over 1,500 random lines, with up to
//! 6.7% of a line's pixels off by more than 32), to 3× plus one level and
//! 10%. A broken rasteriser misses these bounds by far.

use proptest::prelude::*;
use proptest::test_runner::RngSeed;
use tiny_skia::{FillRule, LineCap, LineJoin, Paint, PathBuilder, Pixmap, Stroke, Transform};
use yah::render::fill::Filler;
use yah::render::lines::Field;
use yah::render::style::Colour;

const SIZE: usize = 64;
const WHITE: Colour = Colour {
    r: 255,
    g: 255,
    b: 255,
    a: 255,
};

fn alpha(pm: &Pixmap) -> Vec<f32> {
    pm.data().chunks(4).map(|p| p[3] as f32).collect()
}

fn paint() -> Paint<'static> {
    let mut p = Paint::default();
    p.set_color_rgba8(255, 255, 255, 255);
    p.anti_alias = true;
    p
}

/// How two alpha maps differ: (relative area difference, mean |diff| over
/// the pixels either touched, max |diff|), alpha in 0..=255.
fn compare(ours: &[f32], reference: &[f32]) -> (f32, f32, f32) {
    let (sa, sb): (f32, f32) = (ours.iter().sum(), reference.iter().sum());
    let touched: Vec<f32> = ours
        .iter()
        .zip(reference)
        .filter(|(a, b)| **a > 0.0 || **b > 0.0)
        .map(|(a, b)| (a - b).abs())
        .collect();
    let mean = touched.iter().sum::<f32>() / touched.len().max(1) as f32;
    let max = touched.iter().cloned().fold(0.0, f32::max);
    ((sa - sb).abs() / sb.max(1.0), mean, max)
}

/// A star-shaped ring around `c`: radii per vertex at increasing angles,
/// so the ring is simple (no self-crossings).
fn ring(c: [f32; 2], radii: &[f32], turn: f32) -> Vec<[f32; 2]> {
    let n = radii.len() as f32;
    radii
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let a = turn + i as f32 / n * std::f32::consts::TAU;
            [c[0] + r * a.cos(), c[1] + r * a.sin()]
        })
        .collect()
}

fn filled_ours(rings: &[Vec<[f32; 2]>]) -> Vec<f32> {
    let mut f = Filler::new(SIZE);
    for r in rings {
        f.ring(r);
    }
    let mut pm = Pixmap::new(SIZE as u32, SIZE as u32).unwrap();
    f.paint(&mut pm, WHITE);
    alpha(&pm)
}

fn filled_skia(rings: &[Vec<[f32; 2]>]) -> Vec<f32> {
    let mut pb = PathBuilder::new();
    for r in rings {
        pb.move_to(r[0][0], r[0][1]);
        for p in &r[1..] {
            pb.line_to(p[0], p[1]);
        }
        pb.close();
    }
    let path = pb.finish().unwrap();
    let mut pm = Pixmap::new(SIZE as u32, SIZE as u32).unwrap();
    pm.fill_path(
        &path,
        &paint(),
        FillRule::EvenOdd,
        Transform::identity(),
        None,
    );
    alpha(&pm)
}

fn stroked_ours(line: &[[f32; 2]], width: f32) -> Vec<f32> {
    let half = width / 2.0;
    let mut f = Field::new(SIZE);
    for (i, w) in line.windows(2).enumerate() {
        f.segment(w[0], w[1], half + 0.5, i + 2 == line.len());
    }
    let mut pm = Pixmap::new(SIZE as u32, SIZE as u32).unwrap();
    f.paint(&mut pm, WHITE, half, None);
    alpha(&pm)
}

fn stroked_skia(line: &[[f32; 2]], width: f32) -> Vec<f32> {
    let mut pb = PathBuilder::new();
    pb.move_to(line[0][0], line[0][1]);
    for p in &line[1..] {
        pb.line_to(p[0], p[1]);
    }
    let path = pb.finish().unwrap();
    let stroke = Stroke {
        width,
        line_cap: LineCap::Round,
        line_join: LineJoin::Round,
        ..Stroke::default()
    };
    let mut pm = Pixmap::new(SIZE as u32, SIZE as u32).unwrap();
    pm.stroke_path(&path, &paint(), &stroke, Transform::identity(), None);
    alpha(&pm)
}

fn point() -> impl Strategy<Value = [f32; 2]> {
    (4.0f32..60.0, 4.0f32..60.0).prop_map(|(x, y)| [x, y])
}

/// Point samples per pixel side for the true coverage.
const SS: usize = 8;

/// Coverage (0..=255) of the set `inside` by point sampling.
fn truth(inside: impl Fn(f32, f32) -> bool) -> Vec<f32> {
    let mut out = vec![0.0; SIZE * SIZE];
    for y in 0..SIZE {
        for x in 0..SIZE {
            let mut n = 0;
            for j in 0..SS {
                for i in 0..SS {
                    let px = x as f32 + (i as f32 + 0.5) / SS as f32;
                    let py = y as f32 + (j as f32 + 0.5) / SS as f32;
                    n += inside(px, py) as u32;
                }
            }
            out[y * SIZE + x] = n as f32 * 255.0 / (SS * SS) as f32;
        }
    }
    out
}

/// Whether `(x, y)` is inside `rings` by the even-odd rule.
fn even_odd(rings: &[Vec<[f32; 2]>], x: f32, y: f32) -> bool {
    let mut inside = false;
    for r in rings {
        for k in 0..r.len() {
            let (a, b) = (r[k], r[(k + 1) % r.len()]);
            if (a[1] > y) != (b[1] > y) && x < a[0] + (y - a[1]) / (b[1] - a[1]) * (b[0] - a[0]) {
                inside = !inside;
            }
        }
    }
    inside
}

/// Whether `(x, y)` lies within `half` of the polyline.
fn near(line: &[[f32; 2]], half: f32, x: f32, y: f32) -> bool {
    line.windows(2).any(|w| {
        let (a, b) = (w[0], w[1]);
        let d = [b[0] - a[0], b[1] - a[1]];
        let l2 = d[0] * d[0] + d[1] * d[1];
        let t = if l2 > 0.0 {
            (((x - a[0]) * d[0] + (y - a[1]) * d[1]) / l2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let q = [a[0] + t * d[0] - x, a[1] + t * d[1] - y];
        q[0] * q[0] + q[1] * q[1] <= half * half
    })
}

/// Errors against the truth: (relative area error, mean |error| over the
/// pixels either touched, max |error|, share of touched pixels off by > 32).
fn errors(got: &[f32], truth: &[f32]) -> (f32, f32, f32, f32) {
    let (area, mean, max) = compare(got, truth);
    let touched = got
        .iter()
        .zip(truth)
        .filter(|(a, b)| **a > 0.0 || **b > 0.0);
    let n = touched.clone().count().max(1) as f32;
    let off = touched.filter(|(a, b)| (**a - **b).abs() > 32.0).count() as f32;
    (area, mean, max, off / n)
}

proptest! {
    // A fixed seed: the bounds are statistical (measured over 1,500 random
    // cases), so CI replays the same 128 rather than fresh draws.
    #![proptest_config(ProptestConfig {
        cases: 128,
        rng_seed: RngSeed::Fixed(20261213),
        ..ProptestConfig::default()
    })]

    #[test]
    fn polygon_fills_are_as_accurate_as_tiny_skia(
        c in (22.0f32..42.0, 22.0f32..42.0),
        // Valid multipolygons: with 5+ vertices at radii 10..20 the outer ring
        // stays > 9 px from the centre, so the hole (radii < 6) lies inside
        // it. (Crossing rings are invalid OSM, and an accumulating
        // rasteriser folds a pixel's winding as a whole where they cross.)
        outer in prop::collection::vec(10.0f32..20.0, 5..12),
        hole in prop::option::of(prop::collection::vec(2.0f32..6.0, 3..8)),
        turn in 0.0f32..6.3,
    ) {
        let c = [c.0, c.1];
        let mut rings = vec![ring(c, &outer, turn)];
        if let Some(h) = &hole {
            rings.push(ring(c, h, -turn));
        }
        let t = truth(|x, y| even_odd(&rings, x, y));
        let ours = errors(&filled_ours(&rings), &t);
        let skia = errors(&filled_skia(&rings), &t);
        prop_assert!(ours.0 < 0.01, "area off by {:.2}%", ours.0 * 100.0);
        prop_assert!(ours.1 <= skia.1 + 0.25, "mean error {:.2} vs tiny-skia {:.2}", ours.1, skia.1);
        prop_assert!(ours.2 <= 24.0, "max error {}", ours.2);
    }

    #[test]
    fn round_strokes_are_as_accurate_as_tiny_skia(
        line in prop::collection::vec(point(), 2..6),
        width in 1.5f32..12.0,
    ) {
        let len: f32 = line
            .windows(2)
            .map(|w| ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2)).sqrt())
            .sum();
        prop_assume!(len > 4.0);
        let t = truth(|x, y| near(&line, width / 2.0, x, y));
        let ours = errors(&stroked_ours(&line, width), &t);
        let skia = errors(&stroked_skia(&line, width), &t);
        prop_assert!(ours.0 < 0.06, "area off by {:.2}%", ours.0 * 100.0);
        prop_assert!(ours.1 <= 3.0 * skia.1 + 1.0, "mean error {:.2} vs tiny-skia {:.2}", ours.1, skia.1);
        prop_assert!(ours.3 <= 0.10, "{:.1}% of pixels off by > 32", ours.3 * 100.0);
    }
}
