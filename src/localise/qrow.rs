//! Lower-bound rows in 16-bit fixed point, for the bounded engine's dense
//! passes.
//!
//! The passes read one row of `n` bounds per step and route (20 000 rows on
//! Union Square), and they wait on memory, not on arithmetic: a row that
//! comes from the shared cache costs about three times as much as one in
//! the core's own cache. Half the bytes per bound means half the wait.
//!
//! Each row has its own unit, a power of two, so a quantised value times
//! the unit is exact in `f32`. Values are rounded *down* to a multiple of
//! the unit, so a quantised lower bound is still a lower bound; integers
//! (Hamming costs) stay exact. An infinite bound (a location with no way in
//! at that step) becomes the top code: a finite value, but still a lower
//! bound, and no candidate or walk ever reaches such a location anyway.

use super::simd::dispatch;

/// The top code.
const TOP: f32 = u16::MAX as f32;

/// One quantised row: `value(p) = q[p] · unit`.
#[derive(Clone, Copy)]
pub(crate) struct QRow<'x> {
    pub(crate) q: &'x [u16],
    pub(crate) unit: f32,
}

impl QRow<'_> {
    /// The bound at position `p`.
    #[inline(always)]
    pub(crate) fn at(&self, p: usize) -> f32 {
        decode(self.q[p], self.unit)
    }
}

/// `q · unit` (exact). Nothing else, so that the loops over it vectorise.
#[inline(always)]
pub(crate) fn decode(q: u16, unit: f32) -> f32 {
    f32::from(q) * unit
}

/// Quantises `row` (non-negative lower bounds, or `+∞`) into `out`, rounding
/// down, and returns the unit: the least power of two that puts the largest
/// finite value at or below the top code. NaN and negative values become 0
/// (a bound below any non-negative cost).
pub(crate) fn quantise(row: &[f32], out: &mut [u16]) -> f32 {
    let most = largest_finite(row);
    let unit = unit_for(most);
    encode(row, 1.0 / unit, out);
    unit
}

dispatch!(largest_finite_rows, largest_finite_avx2, largest_finite_body, (row: &[f32], most: &mut f32));

fn largest_finite(row: &[f32]) -> f32 {
    let mut most = 0.0;
    largest_finite_rows(row, &mut most);
    most
}

#[inline(always)]
fn largest_finite_body(row: &[f32], most: &mut f32) {
    // Eight running maxima, so the loop vectorises.
    let mut acc = [0.0f32; 8];
    let mut it = row.chunks_exact(8);
    for c in &mut it {
        for j in 0..8 {
            let x = if c[j] < f32::INFINITY { c[j] } else { 0.0 };
            acc[j] = if x > acc[j] { x } else { acc[j] };
        }
    }
    for &x in it.remainder() {
        if x < f32::INFINITY && x > acc[0] {
            acc[0] = x;
        }
    }
    *most = acc.iter().fold(0.0f32, |a, &x| if x > a { x } else { a });
}

dispatch!(encode, encode_avx2, encode_body, (row: &[f32], inv: f32, out: &mut [u16]));

#[inline(always)]
fn encode_body(row: &[f32], inv: f32, out: &mut [u16]) {
    for (o, &x) in out.iter_mut().zip(row) {
        // `inv` is a power of two, so the product is exact; NaN and
        // negative values go to 0, `+∞` to the top code; truncating a value
        // in [0, TOP] rounds it down.
        let y = if x > 0.0 { x * inv } else { 0.0 };
        let y = if y < TOP { y } else { TOP };
        // SAFETY: `y` is in [0, TOP], so it fits an `i32`. (The checked
        // `as` cast is not vectorised.)
        *o = unsafe { y.to_int_unchecked::<i32>() } as u16;
    }
}

/// The least power of two `u` (a normal `f32`) with `most / u ≤ TOP`.
fn unit_for(most: f32) -> f32 {
    let mut unit = f32::MIN_POSITIVE;
    while most / unit > TOP {
        unit *= 2.0;
    }
    unit
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn integers_stay_exact_and_infinity_becomes_the_top() {
        let row = [0.0, 1.0, 4.0, f32::INFINITY, 3.0];
        let mut q = [0u16; 5];
        let unit = quantise(&row, &mut q);
        let back: Vec<f32> = q.iter().map(|&c| decode(c, unit)).collect();
        assert_eq!(back, [0.0, 1.0, 4.0, 65535.0 * unit, 3.0]);
        assert!(65535.0 * unit >= 4.0);
    }

    #[test]
    fn units_are_powers_of_two_that_fit() {
        for most in [0.0f32, 1e-30, 0.7, 1.0, 2.0, 65534.0, 65535.0, 1e9] {
            let u = unit_for(most);
            assert_eq!(
                u.to_bits() & 0x007f_ffff,
                0,
                "{most}: {u} is not a power of two"
            );
            assert!(most / u <= TOP, "{most}: {u} too small");
            assert!(
                u == f32::MIN_POSITIVE || most / (u / 2.0) > TOP,
                "{most}: {u} not least"
            );
        }
    }

    proptest! {
        /// Every decoded value is at most the original and within one unit.
        #[test]
        fn decoded_values_are_lower_bounds(row in prop::collection::vec(
            prop_oneof![0.0f32..3.0, Just(f32::INFINITY), Just(0.0)], 1..200)) {
            let mut q = vec![0u16; row.len()];
            let unit = quantise(&row, &mut q);
            for (&x, &c) in row.iter().zip(&q) {
                let y = decode(c, unit);
                prop_assert!(y <= x, "{y} > {x}");
                prop_assert!(x == f32::INFINITY || x - y < unit, "{x} − {y} ≥ {unit}");
                prop_assert!(x != f32::INFINITY || c == u16::MAX);
            }
        }
    }
}
