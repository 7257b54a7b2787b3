//! Augmentation of one location pair, keeping tile and 4-image matched.
//!
//! Geometry. A tile is heading-aligned: up is the direction of travel, and
//! the views F, L, R, B look forward, left, right and back of it.
//!
//! * Rotating the tile content a quarter turn counter-clockwise is the same
//!   as the vehicle turning right by 90°: what was on the right is now in
//!   front. The views cycle (F, L, R, B) → (R, F, B, L).
//! * Mirroring the tile left–right mirrors the world about the heading: each
//!   view is mirrored and L and R swap: (F, L, R, B) → (F', R', L', B').
//! * Travelling the other way (the tile rotated 180°) is two quarter turns:
//!   (F, L, R, B) → (B, R, L, F).
//!
//! [`Orientation`] applies the mirror first, then the turns, to both.

use image::RgbImage;
use image::imageops;
use rand::Rng;

use super::data::LocationPair;

/// A rotation by quarter turns (counter-clockwise, of the tile content) after
/// an optional left–right mirror.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Orientation {
    /// Quarter turns counter-clockwise, 0..4.
    pub quarter_turns: u8,
    /// Mirror left–right first.
    pub mirror: bool,
}

impl Orientation {
    /// The reverse direction of travel (180°).
    pub const REVERSE: Orientation = Orientation {
        quarter_turns: 2,
        mirror: false,
    };

    /// A uniformly random one of the eight.
    pub fn random(rng: &mut impl Rng) -> Self {
        Orientation {
            quarter_turns: rng.random_range(0..4),
            mirror: rng.random_bool(0.5),
        }
    }

    /// Applies it to a tile.
    pub fn tile(self, tile: &RgbImage) -> RgbImage {
        let mut t = if self.mirror {
            imageops::flip_horizontal(tile)
        } else {
            tile.clone()
        };
        for _ in 0..self.quarter_turns {
            t = imageops::rotate270(&t); // 270° clockwise = 90° counter-clockwise
        }
        t
    }

    /// Applies it to a 4-image (F, L, R, B).
    pub fn views(self, views: &[RgbImage; 4]) -> [RgbImage; 4] {
        let [f, l, r, b] = if self.mirror {
            let m = |v: &RgbImage| imageops::flip_horizontal(v);
            [m(&views[0]), m(&views[2]), m(&views[1]), m(&views[3])]
        } else {
            views.clone()
        };
        let mut v = [f, l, r, b];
        for _ in 0..self.quarter_turns {
            let [f, l, r, b] = v;
            v = [r, f, b, l];
        }
        v
    }
}

/// How samples are turned into network inputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AugmentSpec {
    /// Input side of tiles and views.
    pub input_px: u32,
    /// Random erasing probability per image.
    pub erase_p: f64,
}

/// One augmented (or plain) sample: CHW floats, colour-normalised.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// `[3, s, s]`.
    pub tile: Vec<f32>,
    /// `[4, 3, s, s]` in F, L, R, B order.
    pub views: Vec<f32>,
}

/// A crop of a source image: left, top, width, height.
type Rect = (u32, u32, u32, u32);

/// Centre square of side `side` (clamped to the image; the location stays
/// at the centre).
fn centre_square(img: &RgbImage, side: u32) -> Rect {
    let (w, h) = img.dimensions();
    let side = side.min(w).min(h);
    ((w - side) / 2, (h - side) / 2, side, side)
}

/// The taps of a 1-D triangle (linear) resampling of `n_in` samples to
/// `n_out`, computed as `image::imageops::resize` with
/// `FilterType::Triangle` computes them (same centres, support and
/// normalisation): per output sample its first input and its weights, all
/// `width` long (zero-padded).
struct Taps {
    first: Vec<usize>,
    weights: Vec<f32>,
    width: usize,
}

impl Taps {
    fn new(n_in: u32, n_out: u32) -> Taps {
        let ratio = n_in as f32 / n_out as f32;
        let sratio = ratio.max(1.0);
        let support = sratio; // the triangle's support is 1
        let width = (2.0 * support).ceil() as usize + 2;
        let mut first = Vec::with_capacity(n_out as usize);
        let mut weights = vec![0.0; n_out as usize * width];
        for o in 0..n_out {
            let centre = (o as f32 + 0.5) * ratio;
            let left = ((centre - support).floor() as i64).clamp(0, n_in as i64 - 1);
            let right = ((centre + support).ceil() as i64).clamp(left + 1, n_in as i64);
            let centre = centre - 0.5;
            let ws = &mut weights[o as usize * width..][..width];
            let mut sum = 0.0;
            for (w, i) in ws.iter_mut().zip(left..right) {
                let x = ((i as f32 - centre) / sratio).abs();
                *w = if x < 1.0 { 1.0 - x } else { 0.0 };
                sum += *w;
            }
            ws.iter_mut().for_each(|w| *w /= sum);
            first.push(left as usize);
        }
        Taps {
            first,
            weights,
            width,
        }
    }

    /// Output `o`'s first input and weights; the weights may run past the
    /// input's end, but only with zeros.
    fn get(&self, o: usize) -> (usize, &[f32]) {
        (self.first[o], &self.weights[o * self.width..][..self.width])
    }
}

/// Resamples `crop` of `img` to `s`×`s` (triangle filter, as
/// [`imageops::resize`]), normalises colours to (x/255 − 0.5)/0.5 and writes
/// CHW floats into `out` (`3·s·s`) turned by `o`, all in one go: no
/// intermediate images, no rounding to bytes in between.
fn resample_into(img: &RgbImage, crop: Rect, s: u32, o: Orientation, out: &mut [f32]) {
    let (x0, y0, cw, ch) = crop;
    let (s_us, cw_us) = (s as usize, cw as usize);
    let n = s_us * s_us;
    assert_eq!(out.len(), 3 * n);
    let stride = img.width() as usize * 3;
    let raw = img.as_raw();
    let (vt, ht) = (Taps::new(ch, s), Taps::new(cw, s));
    // Vertical pass first (as `imageops::resize`): rows of the crop, 3·cw
    // interleaved floats each, a contiguous multiply-add per tap.
    let mut rows = vec![0.0f32; s_us * 3 * cw_us];
    for (oy, acc) in rows.chunks_exact_mut(3 * cw_us).enumerate() {
        let (top, ws) = vt.get(oy);
        for (i, &w) in ws.iter().enumerate() {
            if w == 0.0 {
                continue;
            }
            let start = (y0 as usize + top + i) * stride + x0 as usize * 3;
            for (a, &p) in acc.iter_mut().zip(&raw[start..start + 3 * cw_us]) {
                *a += p as f32 * w;
            }
        }
    }
    // Where output pixel (x, y) of the unturned image goes: an affine map
    // of x and y, found by turning the corners.
    let place = |x: i64, y: i64| -> i64 {
        let (mut x, mut y) = (x, y);
        let last = s as i64 - 1;
        if o.mirror {
            x = last - x;
        }
        for _ in 0..o.quarter_turns {
            (x, y) = (y, last - x); // as imageops::rotate270
        }
        y * s as i64 + x
    };
    let base = place(0, 0);
    let (dx, dy) = (place(1, 0) - base, place(0, 1) - base);
    let (r, rest) = out.split_at_mut(n);
    let (g, b) = rest.split_at_mut(n);
    for (oy, row) in rows.chunks_exact(3 * cw_us).enumerate() {
        let line = base + oy as i64 * dy;
        for ox in 0..s_us {
            let (left, ws) = ht.get(ox);
            let (mut t0, mut t1, mut t2) = (0.0f32, 0.0f32, 0.0f32);
            for (i, &w) in ws.iter().enumerate().take(cw_us - left) {
                let p = &row[3 * (left + i)..][..3];
                t0 += p[0] * w;
                t1 += p[1] * w;
                t2 += p[2] * w;
            }
            let at = (line + ox as i64 * dx) as usize;
            // The byte path would clamp to 0..=255 before normalising.
            r[at] = t0.clamp(0.0, 255.0) / 127.5 - 1.0;
            g[at] = t1.clamp(0.0, 255.0) / 127.5 - 1.0;
            b[at] = t2.clamp(0.0, 255.0) / 127.5 - 1.0;
        }
    }
}

/// Random erasing (torchvision defaults: area 2–33 %, aspect 0.3–3.3,
/// value 0) on one CHW image.
fn erase(chw: &mut [f32], side: u32, rng: &mut impl Rng) {
    let s = side as f64;
    for _ in 0..10 {
        let area = rng.random_range(0.02..0.33) * s * s;
        let ratio = rng.random_range(0.3f64.ln()..3.3f64.ln()).exp();
        let h = (area * ratio).sqrt().round() as u32;
        let w = (area / ratio).sqrt().round() as u32;
        if h == 0 || w == 0 || h >= side || w >= side {
            continue;
        }
        let y0 = rng.random_range(0..=side - h);
        let x0 = rng.random_range(0..=side - w);
        let n = (side * side) as usize;
        for c in 0..3 {
            for y in y0..y0 + h {
                let row = c * n + (y * side) as usize;
                chw[row + x0 as usize..row + (x0 + w) as usize].fill(0.0);
            }
        }
        return;
    }
}

/// The un-augmented inputs of a pair: tile `scale` (0 = S1, 1 = S2) whole,
/// views whole, both turned by `orientation` (e.g. [`Orientation::REVERSE`]).
pub fn plain(pair: &LocationPair, scale: usize, orientation: Orientation, input_px: u32) -> Sample {
    let whole = |img: &RgbImage| (0, 0, img.width(), img.height());
    let t = &pair.tiles[scale];
    let crops = Crops {
        tile: whole(t),
        views: pair.views.each_ref().map(whole),
    };
    let mut out = empty_sample(input_px);
    build_into(
        t,
        &pair.views,
        &crops,
        orientation,
        input_px,
        &mut out.tile,
        &mut out.views,
    );
    out
}

/// Which source view lands in each slot of the turned 4-image (see
/// [`Orientation::views`]; each is also mirrored when `o.mirror`).
fn view_sources(o: Orientation) -> [usize; 4] {
    let mut v = if o.mirror { [0, 2, 1, 3] } else { [0, 1, 2, 3] };
    for _ in 0..o.quarter_turns {
        v = [v[2], v[0], v[3], v[1]];
    }
    v
}

/// The crops of a sample: the tile's and each view's (in source order).
struct Crops {
    tile: Rect,
    views: [Rect; 4],
}

/// Writes a sample made from crops of a tile and of each view, turned by
/// `o`, into `tile_out` (`3·s·s`) and `views_out` (`4·3·s·s`).
fn build_into(
    tile: &RgbImage,
    views: &[RgbImage; 4],
    crops: &Crops,
    o: Orientation,
    s: u32,
    tile_out: &mut [f32],
    views_out: &mut [f32],
) {
    let n = 3 * (s * s) as usize;
    resample_into(tile, crops.tile, s, o, tile_out);
    // Views are mirrored, never turned: turning cycles them.
    let mirror = Orientation {
        quarter_turns: 0,
        mirror: o.mirror,
    };
    for (slot, src) in views_out.chunks_exact_mut(n).zip(view_sources(o)) {
        resample_into(&views[src], crops.views[src], s, mirror, slot);
    }
}

/// A zeroed sample of side `s`.
fn empty_sample(s: u32) -> Sample {
    let n = 3 * (s * s) as usize;
    Sample {
        tile: vec![0.0; n],
        views: vec![0.0; 4 * n],
    }
}

/// The geometric part of an augmentation: scale, crop and orientation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Draw {
    /// 0 = S1, 1 = S2.
    pub scale: usize,
    /// Tile crop side as a fraction of the tile (224/256 ..= 1).
    pub crop: f64,
    /// Shared by tile and 4-image.
    pub orientation: Orientation,
    /// Per view: crop fraction (0.9..=1) and offset fractions (0..=1).
    pub jitter: [(f64, f64, f64); 4],
}

impl Draw {
    /// A random draw.
    pub fn random(rng: &mut impl Rng) -> Self {
        Draw {
            scale: rng.random_range(0..2),
            crop: rng.random_range(224.0 / 256.0..=1.0),
            orientation: Orientation::random(rng),
            jitter: [(); 4].map(|_| (rng.random_range(0.9..=1.0), rng.random(), rng.random())),
        }
    }
}

/// Applies a draw: crop the tile, jitter each view (a slightly smaller
/// crop at a random offset), resize, orient both consistently.
pub fn geometric(pair: &LocationPair, d: &Draw, input_px: u32) -> Sample {
    let mut out = empty_sample(input_px);
    geometric_into(pair, d, input_px, &mut out.tile, &mut out.views);
    out
}

/// [`geometric`], written into `tile_out` and `views_out`.
fn geometric_into(
    pair: &LocationPair,
    d: &Draw,
    input_px: u32,
    tile_out: &mut [f32],
    views_out: &mut [f32],
) {
    let t = &pair.tiles[d.scale];
    let side = (t.width().min(t.height()) as f64 * d.crop).round() as u32;
    let mut crops = [(0, 0, 0, 0); 4];
    for ((c, v), &(frac, ox, oy)) in crops.iter_mut().zip(&pair.views).zip(&d.jitter) {
        let (w, h) = v.dimensions();
        let (cw, ch) = ((w as f64 * frac) as u32, (h as f64 * frac) as u32);
        let x0 = ((w - cw) as f64 * ox) as u32;
        let y0 = ((h - ch) as f64 * oy) as u32;
        *c = (x0, y0, cw, ch);
    }
    let crops = Crops {
        tile: centre_square(t, side),
        views: crops,
    };
    build_into(
        t,
        &pair.views,
        &crops,
        d.orientation,
        input_px,
        tile_out,
        views_out,
    );
}

/// A full training augmentation of a pair.
pub fn augment(pair: &LocationPair, spec: &AugmentSpec, rng: &mut impl Rng) -> Sample {
    let mut s = empty_sample(spec.input_px);
    augment_into(pair, spec, rng, &mut s.tile, &mut s.views);
    s
}

/// [`augment`], written into `tile_out` (`3·s·s`) and `views_out`
/// (`4·3·s·s`), e.g. a batch's rows.
pub fn augment_into(
    pair: &LocationPair,
    spec: &AugmentSpec,
    rng: &mut impl Rng,
    tile_out: &mut [f32],
    views_out: &mut [f32],
) {
    let draw = Draw::random(rng);
    geometric_into(pair, &draw, spec.input_px, tile_out, views_out);
    let n = (3 * spec.input_px * spec.input_px) as usize;
    if rng.random_bool(spec.erase_p) {
        erase(tile_out, spec.input_px, rng);
    }
    for v in views_out.chunks_mut(n) {
        if rng.random_bool(spec.erase_p) {
            erase(v, spec.input_px, rng);
        }
    }
}
