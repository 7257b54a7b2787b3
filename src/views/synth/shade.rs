//! Lighting, haze, noise and the cheap arithmetic the ray caster's inner
//! loops use in place of libm calls.

use std::f64::consts::{PI, TAU};

use super::render::Look;

/// `floor(x)` for `|x| < 2^63`. On baseline x86-64 (no SSE4.1 `roundsd`)
/// `f64::floor` is a libm call; the renderer takes several per pixel.
#[inline]
pub(super) fn floor_fast(x: f64) -> f64 {
    // `as` truncates towards zero: one below it for negative non-integers.
    let t = x as i64 as f64;
    if t > x { t - 1.0 } else { t }
}

/// `x - floor(x)`, in `[0, 1)`: `rem_euclid(1.0)` without the `fmod` call.
#[inline]
pub(super) fn fract_floor(x: f64) -> f64 {
    x - floor_fast(x)
}

/// Entries per period of the table of [`wave`].
const WAVE_N: usize = 1024;

/// One period of sine, for [`wave`]: a constant, so that the hot loops
/// index it with no lazy initialisation check.
static WAVE: [f32; WAVE_N] = {
    let mut t = [0.0f32; WAVE_N];
    let mut i = 0;
    while i < WAVE_N {
        // sin(x) = −sin(x − π), and x − π ∈ [−π, π), where the Taylor
        // series to x¹⁹ is within 1e-8 (`f64::sin` is not `const`).
        let x = i as f64 * TAU / WAVE_N as f64 - PI;
        let (mut term, mut sum, mut k) = (x, 0.0, 1.0);
        while k < 20.0 {
            sum += term;
            term *= -x * x / ((k + 1.0) * (k + 2.0));
            k += 2.0;
        }
        t[i] = -sum as f32;
        i += 1;
    }
    t
};

/// sin(x) from a table, within 2π/1024 of it: for textures, where a call
/// to libm's sin per ground pixel was a quarter of the renderer's time,
/// and even a polynomial another quarter.
#[inline]
pub(super) fn wave(x: f64) -> f64 {
    // The offset, a multiple of the period in table steps, makes the index
    // positive (for |x| < 10⁹ rad, metres times a few), so that truncation
    // is floor and the mask is the remainder. (Cast via i64: x86-64 has a
    // single instruction for f64 → i64, none for f64 → u64.)
    const OFFSET: f64 = (1u64 << 40) as f64;
    let i = (x * (WAVE_N as f64 / TAU) + OFFSET) as i64 as usize;
    WAVE[i & (WAVE_N - 1)] as f64
}

/// The share of horizon haze at distance `t` of `max`.
pub(super) fn haze_k(t: f64, max: f64) -> f64 {
    (t / max).clamp(0.0, 1.0).powi(2) * 0.75
}

/// Precomputed lighting terms of one look.
pub(super) struct Shading {
    sun: [f64; 2],
    sun_el_sin: f64,
    sun_el_cos: f64,
    ambient: f64,
    /// Sky colour at the horizon (also the haze) and at the zenith.
    pub sky: [[f64; 3]; 2],
    noise: f64,
    /// `2 noise / 65535`: the hash's 16 bits to ±`noise` by a product,
    /// not a division per pixel.
    noise_scale: f64,
    noise_seed: u64,
}

impl Shading {
    pub(super) fn new(l: &Look) -> Shading {
        let (s, c) = l.sun_azimuth_deg.to_radians().sin_cos();
        let (es, ec) = l.sun_elevation_deg.to_radians().sin_cos();
        Shading {
            sun: [s, c],
            sun_el_sin: es,
            sun_el_cos: ec,
            ambient: l.ambient,
            sky: l.sky,
            noise: l.noise,
            noise_scale: 2.0 * l.noise / 65535.0,
            noise_seed: l.noise_seed,
        }
    }

    /// Brightness of a vertical face with horizontal normal `n`.
    pub(super) fn wall(&self, n: [f64; 2]) -> f64 {
        let lambert = (n[0] * self.sun[0] + n[1] * self.sun[1]).max(0.0) * self.sun_el_cos;
        self.ambient + (1.0 - self.ambient) * (0.25 + 0.75 * lambert)
    }

    /// Brightness of a horizontal surface.
    pub(super) fn flat(&self) -> f64 {
        self.ambient + (1.0 - self.ambient) * self.sun_el_sin
    }

    /// The sky at elevation `tan_e` (≥ 0).
    pub(super) fn sky(&self, tan_e: f64) -> [f64; 3] {
        let t = (tan_e.atan() / std::f64::consts::FRAC_PI_2)
            .clamp(0.0, 1.0)
            .sqrt();
        std::array::from_fn(|k| self.sky[0][k] * (1.0 - t) + self.sky[1][k] * t)
    }

    /// Uniform noise in ±`noise` for pixel `i`, from a hash (no state).
    #[inline]
    pub(super) fn noise(&self, i: usize) -> f64 {
        if self.noise == 0.0 {
            return 0.0;
        }
        let mut z = (i as u64 ^ self.noise_seed).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 29)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z ^= z >> 32;
        (z & 0xFFFF) as f64 * self.noise_scale - self.noise
    }
}

#[cfg(test)]
mod tests {
    use super::{floor_fast, fract_floor, wave};

    #[test]
    fn wave_follows_sine() {
        for i in -2000..2000 {
            let x = i as f64 * 0.01;
            assert!((wave(x) - x.sin()).abs() < 7e-3, "x = {x}");
        }
        for (i, &v) in super::WAVE.iter().enumerate() {
            let x = i as f64 * std::f64::consts::TAU / super::WAVE_N as f64;
            assert!((v as f64 - x.sin()).abs() < 1e-6, "entry {i}");
        }
    }

    #[test]
    fn floor_fast_is_floor() {
        for x in [-2.5, -2.0, -1e-9, 0.0, 1e-9, 0.5, 2.0, 2.999, 1e12 + 0.5] {
            assert_eq!(floor_fast(x), x.floor(), "x = {x}");
            assert!((0.0..1.0).contains(&fract_floor(x)), "x = {x}");
        }
    }
}
