//! Cropping an equirectangular panorama into the four perspective views of a
//! 4-image: front, left, right and back of the direction of travel.
//!
//! # The heading convention
//!
//! A panorama's **centre column faces its own heading**. That is how
//! StreetLearn stores its panoramas (the centre faces the pano's yaw), and
//! the synthetic renderer ([`super::synth`]) draws its panoramas the same
//! way. The views are therefore cropped at azimuth offsets 0, −90, +90 and
//! 180 degrees *from the centre column* (negative is left, i.e.
//! anticlockwise seen from above), and are never rotated by the heading
//! itself: the heading is used only for tiles and turns. Rotating by it a
//! second time would silently break the image/map correspondence.
//!
//! Travelling the other way ([`Direction::Backward`]) is the same panorama
//! cropped 180° further round, so one stored panorama gives both 4-images.
//!
//! # Camera model
//!
//! Each view is a square pinhole camera, `view_px` pixels wide with a
//! horizontal (and vertical) field of view `fov_deg`, looking at the view's
//! azimuth with an optional pitch. Pixel `(i, j)` (column, row, centres at
//! `+0.5`) sees the ray `((i + ½ − s/2)/f, (s/2 − j − ½)/f, 1)` with
//! `f = (s/2) / tan(fov/2)`. Panorama pixel `(u, v)` (centres at integers)
//! looks at azimuth `(u + ½)/W·360 − 180` degrees right of the centre and
//! elevation `90 − (v + ½)/H·180`. Sampling is bilinear, wrapping
//! horizontally and clamping at the poles.
//!
//! Speed: the sampling of each view (the two source columns, rows and
//! weights of every output pixel) is computed once per panorama size and
//! jitter, in a [`Cropper`], and applied to any number of panoramas.

use image::RgbImage;
use rand::Rng;

use super::random::standard_normal;

use crate::graph::Direction;

/// One of the four views of a 4-image.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum View {
    /// Straight ahead.
    Front,
    /// 90° to the left (anticlockwise).
    Left,
    /// 90° to the right (clockwise).
    Right,
    /// Straight behind.
    Back,
}

impl View {
    /// The four views in the order of a 4-image (F, L, R, B).
    pub const ALL: [View; 4] = [View::Front, View::Left, View::Right, View::Back];

    /// Azimuth of the view's centre relative to the direction of travel,
    /// degrees clockwise (negative is left).
    pub fn offset_deg(self) -> f64 {
        match self {
            View::Front => 0.0,
            View::Left => -90.0,
            View::Right => 90.0,
            View::Back => 180.0,
        }
    }

    /// A one-letter name (`F`, `L`, `R`, `B`).
    pub fn letter(self) -> char {
        match self {
            View::Front => 'F',
            View::Left => 'L',
            View::Right => 'R',
            View::Back => 'B',
        }
    }
}

/// The fixed settings of every crop: view size and field of view.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CropSpec {
    /// Side of each square view, pixels (the authors use 128).
    pub view_px: u32,
    /// Field of view of each view, degrees (the authors use 100).
    pub fov_deg: f64,
}

impl CropSpec {
    /// The narrowest panorama that still gives every view at least one
    /// panorama column per view pixel (461 for 128 px over 100°): decoding
    /// a wider panorama at reduced scale down to this loses no detail.
    pub fn min_pano_width(&self) -> u32 {
        (self.view_px as f64 * 360.0 / self.fov_deg).ceil() as u32
    }
}

impl Default for CropSpec {
    fn default() -> Self {
        CropSpec {
            view_px: 128,
            fov_deg: 100.0,
        }
    }
}

/// Augmentation of one 4-image: a rotation of the whole rig, a pitch and a
/// change of field of view, shared by its four views.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Jitter {
    /// Extra azimuth, degrees clockwise.
    pub yaw_deg: f64,
    /// Pitch, degrees up.
    pub pitch_deg: f64,
    /// Added to the field of view, degrees.
    pub fov_deg: f64,
}

impl Jitter {
    /// No augmentation.
    pub const NONE: Jitter = Jitter {
        yaw_deg: 0.0,
        pitch_deg: 0.0,
        fov_deg: 0.0,
    };

    /// Draws yaw, pitch and FOV changes from N(0, σ²) each (the authors use
    /// σ = 10° in training). The FOV is kept within ±3σ so it stays valid.
    pub fn sample<R: Rng + ?Sized>(rng: &mut R, sigma_deg: f64) -> Jitter {
        let mut n = || standard_normal(rng) * sigma_deg;
        let yaw_deg = n();
        let pitch_deg = n();
        let fov_deg = n().clamp(-3.0 * sigma_deg, 3.0 * sigma_deg);
        Jitter {
            yaw_deg,
            pitch_deg,
            fov_deg,
        }
    }
}

/// Four perspective views, in the order F, L, R, B.
#[derive(Debug, Clone, PartialEq)]
pub struct FourImage {
    /// The views, indexed like [`View::ALL`].
    pub views: [RgbImage; 4],
}

impl FourImage {
    /// The view `v`.
    pub fn view(&self, v: View) -> &RgbImage {
        &self.views[View::ALL.iter().position(|&w| w == v).expect("all views")]
    }

    /// The four views side by side (F, L, R, B), for previews.
    pub fn strip(&self) -> RgbImage {
        let s = self.views[0].width();
        let h = self.views[0].height();
        let mut out = RgbImage::new(4 * s, h);
        for (k, v) in self.views.iter().enumerate() {
            image::imageops::replace(&mut out, v, (k as u32 * s) as i64, 0);
        }
        out
    }
}

/// One output pixel's bilinear taps into the panorama.
#[derive(Debug, Clone, Copy)]
struct Tap {
    /// Byte offsets of the rows `y0` and `y1`.
    row0: u32,
    row1: u32,
    /// Byte offsets of the columns `x0` and `x1` within a row.
    col0: u32,
    col1: u32,
    /// Weights of `x1` and `y1`, in 1/256.
    wx: u16,
    wy: u16,
}

/// The precomputed sampling of the four views for one panorama size,
/// direction of travel and jitter. Build once, apply to many panoramas.
#[derive(Debug, Clone)]
pub struct Cropper {
    spec: CropSpec,
    width: u32,
    height: u32,
    maps: [Vec<Tap>; 4],
}

impl Cropper {
    /// The sampling for `width × height` panoramas travelled in `direction`.
    pub fn new(spec: CropSpec, width: u32, height: u32, direction: Direction, j: Jitter) -> Self {
        let base = match direction {
            Direction::Forward => 0.0,
            Direction::Backward => 180.0,
        };
        let maps = View::ALL.map(|v| {
            view_map(
                spec.view_px,
                spec.fov_deg + j.fov_deg,
                base + v.offset_deg() + j.yaw_deg,
                j.pitch_deg,
                width,
                height,
            )
        });
        Cropper {
            spec,
            width,
            height,
            maps,
        }
    }

    /// The panorama size this sampling is for.
    pub fn panorama_size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// Crops the 4-image of `pano`, which must be of this cropper's size.
    pub fn crop(&self, pano: &RgbImage) -> FourImage {
        assert_eq!(
            pano.dimensions(),
            (self.width, self.height),
            "panorama size differs from the cropper's"
        );
        let src = pano.as_raw();
        let s = self.spec.view_px;
        FourImage {
            views: std::array::from_fn(|k| {
                let mut out = vec![0u8; (s * s * 3) as usize];
                for (px, t) in out.chunks_exact_mut(3).zip(&self.maps[k]) {
                    let (wx, wy) = (t.wx as u32, t.wy as u32);
                    let w00 = (256 - wx) * (256 - wy);
                    let w01 = wx * (256 - wy);
                    let w10 = (256 - wx) * wy;
                    let w11 = wx * wy;
                    let (a, b) = ((t.row0 + t.col0) as usize, (t.row0 + t.col1) as usize);
                    let (c, d) = ((t.row1 + t.col0) as usize, (t.row1 + t.col1) as usize);
                    for ch in 0..3 {
                        let v = src[a + ch] as u32 * w00
                            + src[b + ch] as u32 * w01
                            + src[c + ch] as u32 * w10
                            + src[d + ch] as u32 * w11;
                        px[ch] = ((v + (1 << 15)) >> 16) as u8;
                    }
                }
                RgbImage::from_raw(s, s, out).expect("sized buffer")
            }),
        }
    }
}

/// Where, in continuous panorama pixel coordinates `(u, v)`, the centre of
/// view pixel `(i, j)` looks, for a view at `azimuth_deg` right of the
/// panorama's centre column.
pub fn view_pixel_to_panorama(
    spec: CropSpec,
    azimuth_deg: f64,
    pitch_deg: f64,
    (i, j): (f64, f64),
    (width, height): (u32, u32),
) -> (f64, f64) {
    let s = spec.view_px as f64;
    let f = (s / 2.0) / (spec.fov_deg.to_radians() / 2.0).tan();
    let x = (i + 0.5 - s / 2.0) / f;
    let y = (s / 2.0 - j - 0.5) / f;
    let (sp, cp) = pitch_deg.to_radians().sin_cos();
    let (y1, z1) = (y * cp + sp, -y * sp + cp);
    let az = azimuth_deg + x.atan2(z1).to_degrees();
    let el = y1.atan2(x.hypot(z1)).to_degrees();
    let u = (az / 360.0 + 0.5) * width as f64 - 0.5;
    let v = (0.5 - el / 180.0) * height as f64 - 0.5;
    (u, v)
}

fn view_map(px: u32, fov_deg: f64, azimuth_deg: f64, pitch_deg: f64, w: u32, h: u32) -> Vec<Tap> {
    let spec = CropSpec {
        view_px: px,
        fov_deg,
    };
    let mut taps = Vec::with_capacity((px * px) as usize);
    for j in 0..px {
        for i in 0..px {
            let (u, v) =
                view_pixel_to_panorama(spec, azimuth_deg, pitch_deg, (i as f64, j as f64), (w, h));
            let x0 = u.floor();
            let fx = u - x0;
            let x0 = (x0 as i64).rem_euclid(w as i64) as u32;
            let x1 = (x0 + 1) % w;
            let v = v.clamp(0.0, (h - 1) as f64);
            let y0 = (v.floor() as u32).min(h - 1);
            let fy = v - y0 as f64;
            let y1 = (y0 + 1).min(h - 1);
            taps.push(Tap {
                row0: y0 * w * 3,
                row1: y1 * w * 3,
                col0: x0 * 3,
                col1: x1 * 3,
                wx: (fx * 256.0).round() as u16,
                wy: (fy * 256.0).round() as u16,
            });
        }
    }
    taps
}

/// The 4-image of `pano` for travel in `direction`, with `jitter`. For many
/// panoramas of one size, build a [`Cropper`] once instead.
pub fn four_image(pano: &RgbImage, spec: CropSpec, direction: Direction, j: Jitter) -> FourImage {
    Cropper::new(spec, pano.width(), pano.height(), direction, j).crop(pano)
}
