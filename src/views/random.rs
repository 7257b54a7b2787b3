//! Small seeded helpers: normal deviates and order-independent per-item
//! seeds, so that the same seed gives the same scene and the same images
//! whatever the order or parallelism of the work.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// One N(0, 1) sample by the Box–Muller transform (no `rand_distr` needed).
pub fn standard_normal<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    // 1 − u keeps the argument of ln in (0, 1].
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// A 64-bit mix of a seed, a stream tag and an item key (SplitMix64 steps).
pub fn mix(seed: u64, stream: u64, key: u64) -> u64 {
    let mut z = seed ^ stream.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ key.rotate_left(29);
    for _ in 0..2 {
        z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
    }
    z
}

/// A generator for one item (`key`) of one stream, independent of the others.
pub fn item_rng(seed: u64, stream: u64, key: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(mix(seed, stream, key))
}

/// A uniform number in [0, 1) from a hash, for per-cell decisions.
pub fn unit(h: u64) -> f64 {
    (h >> 11) as f64 / (1u64 << 53) as f64
}
