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
use image::imageops::{self, FilterType};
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

/// Centre crop of side `side` (the location stays at the centre).
fn centre_crop(img: &RgbImage, side: u32) -> RgbImage {
    let (w, h) = img.dimensions();
    let side = side.min(w).min(h);
    imageops::crop_imm(img, (w - side) / 2, (h - side) / 2, side, side).to_image()
}

fn resize(img: &RgbImage, s: u32) -> RgbImage {
    if img.dimensions() == (s, s) {
        img.clone()
    } else {
        imageops::resize(img, s, s, FilterType::Triangle)
    }
}

/// Appends an image as CHW floats with the colour normalisation
/// (x/255 − 0.5)/0.5 of the authors' code.
fn push_chw(img: &RgbImage, out: &mut Vec<f32>) {
    let (w, h) = img.dimensions();
    let n = (w * h) as usize;
    let start = out.len();
    out.resize(start + 3 * n, 0.0);
    for (i, p) in img.pixels().enumerate() {
        for c in 0..3 {
            out[start + c * n + i] = p[c] as f32 / 127.5 - 1.0;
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
    let tile = orientation.tile(&resize(&pair.tiles[scale], input_px));
    let views = orientation.views(&pair.views.clone().map(|v| resize(&v, input_px)));
    to_sample(&tile, &views)
}

fn to_sample(tile: &RgbImage, views: &[RgbImage; 4]) -> Sample {
    let mut t = Vec::new();
    push_chw(tile, &mut t);
    let mut v = Vec::new();
    for view in views {
        push_chw(view, &mut v);
    }
    Sample { tile: t, views: v }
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
pub fn geometric(pair: &LocationPair, d: &Draw, input_px: u32) -> (RgbImage, [RgbImage; 4]) {
    let t = &pair.tiles[d.scale];
    let side = (t.width().min(t.height()) as f64 * d.crop).round() as u32;
    let tile = d.orientation.tile(&resize(&centre_crop(t, side), input_px));
    let mut views = pair.views.clone();
    for (v, &(frac, ox, oy)) in views.iter_mut().zip(&d.jitter) {
        let (w, h) = v.dimensions();
        let (cw, ch) = ((w as f64 * frac) as u32, (h as f64 * frac) as u32);
        let x0 = ((w - cw) as f64 * ox) as u32;
        let y0 = ((h - ch) as f64 * oy) as u32;
        *v = resize(&imageops::crop_imm(v, x0, y0, cw, ch).to_image(), input_px);
    }
    (tile, d.orientation.views(&views))
}

/// A full training augmentation of a pair.
pub fn augment(pair: &LocationPair, spec: &AugmentSpec, rng: &mut impl Rng) -> Sample {
    let draw = Draw::random(rng);
    let (tile, views) = geometric(pair, &draw, spec.input_px);
    let mut s = to_sample(&tile, &views);
    let n = (3 * spec.input_px * spec.input_px) as usize;
    if rng.random_bool(spec.erase_p) {
        erase(&mut s.tile, spec.input_px, rng);
    }
    for v in s.views.chunks_mut(n) {
        if rng.random_bool(spec.erase_p) {
            erase(v, spec.input_px, rng);
        }
    }
    s
}
