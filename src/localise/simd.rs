//! Vectorised lower bounds of descriptor cost rows for the bounded engine
//! ([`super::bounded`]): one query descriptor against every map descriptor;
//! and exact rows, bit for bit the single costs, for the tree engine
//! ([`euclid_exact_cols`], [`hamming_exact_cols`] over [`map_columns`]).
//!
//! The map descriptors are stored transposed (dimension-major) in the
//! engine's position order, so the inner loops run over positions and
//! vectorise. Each kernel has a portable body and, on x86-64, an AVX2 copy
//! chosen at run time.

use super::golden::{Descriptors, Metric, step_cost};
use super::search::RowBounds;

/// Whether the AVX2+FMA copies can run on this CPU.
#[cfg(target_arch = "x86_64")]
pub(crate) fn has_avx2() -> bool {
    std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma")
}

/// Defines `$name`, which runs `$body` (an `#[inline(always)]` portable
/// function) through an AVX2+FMA copy `$avx` when the CPU has them. Used by
/// this module's kernels and the bounded engine's dense passes.
macro_rules! dispatch {
    ($name:ident, $avx:ident, $body:ident, ($($arg:ident: $ty:ty),*)) => {
        fn $name($($arg: $ty),*) {
            #[cfg(target_arch = "x86_64")]
            if $crate::localise::simd::has_avx2() {
                // SAFETY: the CPU supports AVX2 and FMA (checked just above),
                // which is all `$avx` requires.
                unsafe { $avx($($arg),*) };
                return;
            }
            $body($($arg),*)
        }
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2,fma")]
        fn $avx($($arg: $ty),*) {
            $body($($arg),*)
        }
    };
    // A body generic over `const AVX2: bool`, told which copy it is in (so
    // that it may call intrinsics in the AVX2 one).
    ($name:ident, $avx:ident, $body:ident::<AVX2>, ($($arg:ident: $ty:ty),*)) => {
        fn $name($($arg: $ty),*) {
            #[cfg(target_arch = "x86_64")]
            if $crate::localise::simd::has_avx2() {
                // SAFETY: the CPU supports AVX2 and FMA (checked just above),
                // which is all `$avx` requires.
                unsafe { $avx($($arg),*) };
                return;
            }
            $body::<false>($($arg),*)
        }
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2,fma")]
        fn $avx($($arg: $ty),*) {
            $body::<true>($($arg),*)
        }
    };
}
pub(crate) use dispatch;

/// Euclidean distance lower bounds from `f32` dot products:
/// `d² = |x|² + |y|² − 2x·y`. In `f32` the dot product of `D ≤ 64` terms
/// errs by at most `γ_D·Σ|x_k y_k| ≤ γ_D·(|x|²+|y|²)/2` (`γ_D ≈ D·2⁻²⁴`),
/// the sums by a few `2⁻²⁴(|x|²+|y|²)`; subtracting `10⁻⁵(|x|²+|y|²)`
/// before the square root and shrinking by `10⁻⁶` after it leaves a bound
/// that is never above the exact `f64` distance.
pub struct EuclidRows<'a> {
    image: &'a Descriptors,
    n: usize,
    /// `dim × n`, position-major within each dimension.
    tmap: Vec<f32>,
    /// `|y|²` per position.
    norms: Vec<f32>,
}

impl<'a> EuclidRows<'a> {
    /// Transposes `map` into the position order `order`.
    pub fn new(image: &'a Descriptors, map: &Descriptors, order: &[u32]) -> EuclidRows<'a> {
        let n = order.len();
        let dim = map.dim;
        let mut tmap = vec![0f32; dim * n];
        let mut norms = Vec::with_capacity(n);
        for (p, &v) in order.iter().enumerate() {
            let row = map.row(v as usize);
            for (d, &x) in row.iter().enumerate() {
                tmap[d * n + p] = x;
            }
            norms.push(
                row.iter()
                    .map(|&x| f64::from(x) * f64::from(x))
                    .sum::<f64>() as f32,
            );
        }
        EuclidRows {
            image,
            n,
            tmap,
            norms,
        }
    }
}

/// `|x|²` in `f64`, rounded to `f32`.
fn sq_norm(x: &[f32]) -> f32 {
    x.iter().map(|&a| f64::from(a) * f64::from(a)).sum::<f64>() as f32
}

impl RowBounds for EuclidRows<'_> {
    fn row(&self, _step: usize, q: u32, out: &mut [f32]) {
        let x = self.image.row(q as usize);
        let map = (&self.tmap[..], &self.norms[..]);
        euclid(x, sq_norm(x), map, self.n, out, (margin(x.len()), true));
    }

    fn rows(&self, _step: usize, qs: &[u32], out: &mut [f32]) {
        let xs: Vec<&[f32]> = qs.iter().map(|&q| self.image.row(q as usize)).collect();
        let nxs: Vec<f32> = xs.iter().map(|x| sq_norm(x)).collect();
        let map = (&self.tmap[..], &self.norms[..]);
        let rel = margin(self.image.dim);
        euclid_many(&xs, &nxs, map, self.n, out, (rel, true));
    }

    fn step_free(&self) -> bool {
        true
    }
}

/// The relative margin of [`euclid`] for `dim` dimensions (proven above
/// for up to 64).
pub(crate) fn margin(dim: usize) -> f32 {
    if dim > 64 {
        1e-5 * dim as f32 / 64.0 + 1e-5
    } else {
        1e-5
    }
}

dispatch!(euclid_rows, euclid_avx2, euclid_body::<AVX2>, (x: &[f32], nx: f32, map: (&[f32], &[f32]), n: usize, span: (usize, usize), out: &mut [f32], bound: (f32, bool)));

/// Lower bounds of the Euclidean distances (`root`) or squared distances
/// from `x` (squared norm `nx`) to the `n` columns of `tmap` (dimension-major;
/// squared norms `norms`), with relative margin `rel` ([`margin`]).
pub(crate) fn euclid(
    x: &[f32],
    nx: f32,
    map: (&[f32], &[f32]),
    n: usize,
    out: &mut [f32],
    (rel, root): (f32, bool),
) {
    euclid_rows(x, nx, map, n, (0, n), out, (rel, root));
}

/// Positions per block of [`euclid_many`]: the block's columns (16 kB at 16
/// dimensions) stay in the core's first cache while every query reads them.
const EUCLID_BLOCK: usize = 256;

/// [`euclid`] of several queries `xs` (squared norms `nxs`), each into its
/// `n` values of `out`, bit for bit. The positions go in blocks, each read
/// for all queries at once: one query at a time streams the whole map
/// (320 kB at 16 dimensions on Union Square) from the second cache per row.
pub(crate) fn euclid_many(
    xs: &[&[f32]],
    nxs: &[f32],
    map: (&[f32], &[f32]),
    n: usize,
    out: &mut [f32],
    bound: (f32, bool),
) {
    for lo in (0..n).step_by(EUCLID_BLOCK) {
        let hi = (lo + EUCLID_BLOCK).min(n);
        for ((x, &nx), o) in xs.iter().zip(nxs).zip(out.chunks_mut(n)) {
            euclid_rows(x, nx, map, n, (lo, hi), &mut o[lo..hi], bound);
        }
    }
}

/// Positions per block of [`euclid_body`]: their dot products stay in
/// registers over every dimension (four AVX2 registers).
const DOT_LANES: usize = 32;

/// `Σ_d x_d · tmap[d][p + k]` for the [`DOT_LANES`] positions `p + k`, in
/// dimension order (fused in the AVX2 copy, whose accumulators the
/// compiler would otherwise keep in memory).
#[inline(always)]
fn dot_block<const AVX2: bool>(x: &[f32], tmap: &[f32], n: usize, p: usize) -> [f32; DOT_LANES] {
    let mut acc = [0f32; DOT_LANES];
    assert!(x.is_empty() || (x.len() - 1) * n + p + DOT_LANES <= tmap.len());
    #[cfg(target_arch = "x86_64")]
    if AVX2 {
        use std::arch::x86_64::{
            _mm256_fmadd_ps, _mm256_loadu_ps, _mm256_set1_ps, _mm256_setzero_ps, _mm256_storeu_ps,
        };
        // SAFETY: this copy runs only where the CPU has AVX2 and FMA; each
        // load reads `tmap[d·n + p + 8k ..][..8]`, within bounds (asserted).
        unsafe {
            let mut a = [_mm256_setzero_ps(); DOT_LANES / 8];
            for (d, &xd) in x.iter().enumerate() {
                let (xv, col) = (_mm256_set1_ps(xd), tmap.as_ptr().add(d * n + p));
                for (k, a) in a.iter_mut().enumerate() {
                    *a = _mm256_fmadd_ps(xv, _mm256_loadu_ps(col.add(8 * k)), *a);
                }
            }
            for (k, a) in a.iter().enumerate() {
                _mm256_storeu_ps(acc.as_mut_ptr().add(8 * k), *a);
            }
        }
        return acc;
    }
    for (d, &xd) in x.iter().enumerate() {
        let col = &tmap[d * n + p..d * n + p + DOT_LANES];
        for (a, &y) in acc.iter_mut().zip(col) {
            *a += xd * y;
        }
    }
    acc
}

/// [`euclid`] of the positions `span` (`lo..hi`) into `out` (`hi − lo`
/// values). Each dot product sums in dimension order, fused in the AVX2
/// copy (which only narrows its error), so a position's bound does not
/// depend on `span`.
#[inline(always)]
fn euclid_body<const AVX2: bool>(
    x: &[f32],
    nx: f32,
    (tmap, norms): (&[f32], &[f32]),
    n: usize,
    (lo, hi): (usize, usize),
    out: &mut [f32],
    (rel, root): (f32, bool),
) {
    let madd = |a: f32, x: f32, y: f32| if AVX2 { x.mul_add(y, a) } else { a + x * y };
    let lower = |dot: f32, ny: f32| {
        let s = nx + ny;
        let t = s - 2.0 * dot - rel * s;
        if root {
            (if t > 0.0 { t } else { 0.0 }).sqrt() * (1.0 - 1e-6)
        } else if t > 0.0 {
            t * (1.0 - 1e-6)
        } else {
            0.0
        }
    };
    let mut p = lo;
    while p + DOT_LANES <= hi {
        let acc = dot_block::<AVX2>(x, tmap, n, p);
        let ny = &norms[p..p + DOT_LANES];
        for ((o, &a), &ny) in out[p - lo..p - lo + DOT_LANES].iter_mut().zip(&acc).zip(ny) {
            *o = lower(a, ny);
        }
        p += DOT_LANES;
    }
    for p in p..hi {
        let mut a = 0f32;
        for (d, &xd) in x.iter().enumerate() {
            a = madd(a, xd, tmap[d * n + p]);
        }
        out[p - lo] = lower(a, norms[p]);
    }
}

/// Exact Hamming costs of `{0, 1}` descriptors with at most 64 bits, by
/// XOR and bit count (exact, so also a bound).
pub struct HammingRows<'a> {
    image: &'a Descriptors,
    /// Bits of each map row by position, when they fit a byte.
    bytes: Vec<u8>,
    /// Bits of each map row by position (more than 8 bits).
    words: Vec<u64>,
}

fn pack(row: &[f32]) -> u64 {
    row.iter()
        .enumerate()
        .fold(0u64, |w, (k, &x)| w | (u64::from(x == 1.0) << k))
}

impl<'a> HammingRows<'a> {
    /// `None` unless every value is 0 or 1 and there are at most 64 bits.
    pub fn new(
        image: &'a Descriptors,
        map: &Descriptors,
        order: &[u32],
    ) -> Option<HammingRows<'a>> {
        let binary = |d: &Descriptors| d.data.iter().all(|&x| x == 0.0 || x == 1.0);
        if map.dim > 64 || image.dim != map.dim || !binary(image) || !binary(map) {
            return None;
        }
        let words: Vec<u64> = order.iter().map(|&v| pack(map.row(v as usize))).collect();
        if map.dim <= 8 {
            Some(HammingRows {
                image,
                bytes: words.iter().map(|&w| w as u8).collect(),
                words: Vec::new(),
            })
        } else {
            Some(HammingRows {
                image,
                bytes: Vec::new(),
                words,
            })
        }
    }
}

impl RowBounds for HammingRows<'_> {
    fn row(&self, _step: usize, q: u32, out: &mut [f32]) {
        let x = pack(self.image.row(q as usize));
        if self.words.is_empty() {
            hamming8(x as u8, &self.bytes, out);
        } else {
            for (o, &w) in out.iter_mut().zip(&self.words) {
                *o = (x ^ w).count_ones() as f32;
            }
        }
    }

    fn exact(&self) -> bool {
        // Bit counts are integers below 2^24: exact in f32, and equal to
        // the Hamming cost of `FeaturePair::cost`.
        true
    }

    fn step_free(&self) -> bool {
        true
    }
}

dispatch!(hamming8, hamming8_avx2, hamming8_body, (x: u8, bytes: &[u8], out: &mut [f32]));

#[inline(always)]
fn hamming8_body(x: u8, bytes: &[u8], out: &mut [f32]) {
    for (o, &w) in out.iter_mut().zip(bytes) {
        *o = f32::from((x ^ w).count_ones() as u8);
    }
}

/// Exact Euclidean costs of one query descriptor `x` against every row of
/// `map` (`dim` values per row), in `f64`: bit for bit
/// [`super::golden::step_cost`]. Transposes the map first
/// ([`map_columns`]); a caller with many rows to compute keeps the columns
/// and calls [`euclid_exact_cols`].
pub fn euclid_exact_row(x: &[f32], map: &[f32], out: &mut [f64]) {
    euclid_exact_cols(x, &map_columns(map, x.len()), out);
}

/// Map descriptors (`dim` values per row) as columns, dimension-major
/// (`dim × rows`): the layout in which [`euclid_exact_cols`] runs over
/// contiguous rows. Kept in `f32` (widened exactly to `f64` as they are
/// read): a whole row of costs streams the columns from the cache, half
/// as many bytes as in `f64`.
pub fn map_columns(map: &[f32], dim: usize) -> Vec<f32> {
    let rows = map.len().checked_div(dim).unwrap_or(0);
    let mut cols = vec![0.0; dim * rows];
    for (r, row) in map.chunks_exact(dim.max(1)).take(rows).enumerate() {
        for (d, &y) in row.iter().enumerate() {
            cols[d * rows + r] = y;
        }
    }
    cols
}

/// [`euclid_exact_row`] against map columns ([`map_columns`]); `out` is as
/// long as the map has rows. Each lane sums its squared differences in the
/// same order as [`super::golden::step_cost`], so the bits are the same; 32
/// rows at a time, so the additions of different rows overlap instead of
/// waiting on one another.
pub fn euclid_exact_cols(x: &[f32], cols: &[f32], out: &mut [f64]) {
    euclid_exact(x, cols, out);
}

/// [`euclid_exact_row`] at the map rows `locs` only (`map` row-major, `dim
/// = x.len()` values per row), into `out` (as long as `locs`). Eight rows
/// at a time, each summing in [`super::golden::step_cost`]'s order (the same
/// bits), so that eight chains of dependent additions overlap.
pub fn euclid_exact_gather(x: &[f32], map: &[f32], locs: &[u32], out: &mut [f64]) {
    euclid_gather(x, map, locs, out);
}

dispatch!(euclid_gather, euclid_gather_avx2, euclid_gather_body::<AVX2>, (x: &[f32], map: &[f32], locs: &[u32], out: &mut [f64]));

/// Rows per block of the gathering kernels.
const GATHER_ROWS: usize = 8;

#[inline(always)]
fn euclid_gather_body<const AVX2: bool>(x: &[f32], map: &[f32], locs: &[u32], out: &mut [f64]) {
    let dim = x.len();
    let row = |v: u32| &map[v as usize * dim..(v as usize + 1) * dim];
    let mut ls = locs.chunks_exact(GATHER_ROWS);
    let mut os = out.chunks_exact_mut(GATHER_ROWS);
    for (l, o) in (&mut ls).zip(&mut os) {
        for (o, a) in o.iter_mut().zip(gather_block::<f64, AVX2>(x, map, l)) {
            *o = a.sqrt();
        }
    }
    for (o, &v) in os.into_remainder().iter_mut().zip(ls.remainder()) {
        *o = step_cost(Metric::Euclidean, x, row(v));
    }
}

/// How the gathering kernels sum a block of map rows against `x`: in
/// `f64`, in [`super::golden::step_cost`]'s order (the authors' costs), or
/// as [`fused_sq`] in `f32` (yah's own localisers).
trait GatherSum: Copy {
    /// Four rows' sums with vector instructions (`x.len()` a multiple of
    /// four). Safety: the CPU must have AVX2.
    #[cfg(target_arch = "x86_64")]
    unsafe fn quad(x: &[f32], rows: [&[f32]; 4]) -> [Self; 4];

    /// The block's sums without vector instructions.
    fn plain(x: &[f32], rows: &[&[f32]; GATHER_ROWS]) -> [Self; GATHER_ROWS];
}

impl GatherSum for f64 {
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    unsafe fn quad(x: &[f32], rows: [&[f32]; 4]) -> [f64; 4] {
        // SAFETY: the caller checked that the CPU has AVX2.
        unsafe { gather_quad(x, rows) }
    }

    #[inline(always)]
    fn plain(x: &[f32], rows: &[&[f32]; GATHER_ROWS]) -> [f64; GATHER_ROWS] {
        // (`-0.0`, the start of `Sum`, so that even an empty sum is the same.)
        let mut acc = [-0.0f64; GATHER_ROWS];
        for (d, &a) in x.iter().enumerate() {
            let a = f64::from(a);
            for j in 0..GATHER_ROWS {
                let t = a - f64::from(rows[j][d]);
                acc[j] += t * t;
            }
        }
        acc
    }
}

impl GatherSum for f32 {
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    unsafe fn quad(x: &[f32], rows: [&[f32]; 4]) -> [f32; 4] {
        // SAFETY: the caller checked that the CPU has AVX2.
        unsafe { gather_quad32(x, rows) }
    }

    #[inline(always)]
    fn plain(x: &[f32], rows: &[&[f32]; GATHER_ROWS]) -> [f32; GATHER_ROWS] {
        rows.map(|r| fused_sq(x, r))
    }
}

/// The sums ([`GatherSum`]) of `x` against the [`GATHER_ROWS`] map rows
/// `locs` (`map` row-major). In the AVX2 copy of a kernel (`AVX2`), four
/// rows at a time with vector instructions where the dimension allows.
#[inline(always)]
fn gather_block<T: GatherSum, const AVX2: bool>(
    x: &[f32],
    map: &[f32],
    locs: &[u32],
) -> [T; GATHER_ROWS] {
    let dim = x.len();
    let rows: [&[f32]; GATHER_ROWS] =
        std::array::from_fn(|j| &map[locs[j] as usize * dim..(locs[j] as usize + 1) * dim]);
    #[cfg(target_arch = "x86_64")]
    if AVX2 && dim.is_multiple_of(4) {
        // SAFETY: `AVX2` is set only in the copies of the kernels that run
        // where the CPU has AVX2 (`dispatch!`).
        let (lo, hi) = unsafe {
            (
                T::quad(x, [rows[0], rows[1], rows[2], rows[3]]),
                T::quad(x, [rows[4], rows[5], rows[6], rows[7]]),
            )
        };
        return std::array::from_fn(|j| if j < 4 { lo[j] } else { hi[j - 4] });
    }
    T::plain(x, &rows)
}

/// The squared distances from `x` (a multiple of four dimensions) to four
/// map rows, each lane summing in [`super::golden::step_cost`]'s order.
/// Four dimensions of the four rows are loaded and transposed at a time,
/// so each lane's subtraction, product and sum are vector instructions
/// (the compiler leaves the plain loop scalar: a row's dimensions lie
/// along it, the lanes across rows).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn gather_quad(x: &[f32], rows: [&[f32]; 4]) -> [f64; 4] {
    use std::arch::x86_64::{
        _mm256_add_pd, _mm256_cvtps_pd, _mm256_mul_pd, _mm256_set1_pd, _mm256_storeu_pd,
        _mm256_sub_pd,
    };
    let dim = x.len();
    assert!(dim.is_multiple_of(4) && rows.iter().all(|r| r.len() == dim));
    // (`-0.0`, the start of `Sum`.)
    let mut acc = _mm256_set1_pd(-0.0);
    for d in (0..dim).step_by(4) {
        for (k, y) in quad_dims(&rows, d).into_iter().enumerate() {
            let u = _mm256_sub_pd(_mm256_set1_pd(f64::from(x[d + k])), _mm256_cvtps_pd(y));
            acc = _mm256_add_pd(acc, _mm256_mul_pd(u, u));
        }
    }
    let mut out = [0.0; 4];
    // SAFETY: `out` holds four values.
    unsafe { _mm256_storeu_pd(out.as_mut_ptr(), acc) };
    out
}

/// Dimensions `d..d + 4` of four rows, transposed: item `k` holds
/// dimension `d + k` of each row. Each row must hold `d + 4` values.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn quad_dims(rows: &[&[f32]; 4], d: usize) -> [std::arch::x86_64::__m128; 4] {
    use std::arch::x86_64::_mm_loadu_ps;
    assert!(rows.iter().all(|r| r.len() >= d + 4));
    // SAFETY: each row holds `d + 4` values (asserted).
    transpose4(rows.map(|r| unsafe { _mm_loadu_ps(r.as_ptr().add(d)) }))
}

/// The 4 × 4 transpose of four vectors: item `k` holds lane `k` of each.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
pub(crate) fn transpose4(
    [a, b, c, e]: [std::arch::x86_64::__m128; 4],
) -> [std::arch::x86_64::__m128; 4] {
    use std::arch::x86_64::{_mm_movehl_ps, _mm_movelh_ps, _mm_unpackhi_ps, _mm_unpacklo_ps};
    let (ab_lo, ab_hi) = (_mm_unpacklo_ps(a, b), _mm_unpackhi_ps(a, b));
    let (ce_lo, ce_hi) = (_mm_unpacklo_ps(c, e), _mm_unpackhi_ps(c, e));
    [
        _mm_movelh_ps(ab_lo, ce_lo),
        _mm_movehl_ps(ce_lo, ab_lo),
        _mm_movelh_ps(ab_hi, ce_hi),
        _mm_movehl_ps(ce_hi, ab_hi),
    ]
}

/// [`gather_quad`] in `f32` ([`fused_sq`]'s sums).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn gather_quad32(x: &[f32], rows: [&[f32]; 4]) -> [f32; 4] {
    use std::arch::x86_64::{
        _mm_add_ps, _mm_mul_ps, _mm_set1_ps, _mm_setzero_ps, _mm_storeu_ps, _mm_sub_ps,
    };
    let dim = x.len();
    assert!(dim.is_multiple_of(4) && rows.iter().all(|r| r.len() == dim));
    let mut acc = _mm_setzero_ps();
    for d in (0..dim).step_by(4) {
        for (k, y) in quad_dims(&rows, d).into_iter().enumerate() {
            let u = _mm_sub_ps(_mm_set1_ps(x[d + k]), y);
            acc = _mm_add_ps(acc, _mm_mul_ps(u, u));
        }
    }
    let mut out = [0.0; 4];
    // SAFETY: `out` holds four values.
    unsafe { _mm_storeu_ps(out.as_mut_ptr(), acc) };
    out
}

/// The squared distance of one fused Euclidean pair
/// ([`super::cost::FusedCost`]): `Σ_d (x_d − y_d)²` in `f32`, from `+0`
/// in dimension order, each difference, square and sum rounded to `f32`
/// (no fused multiply-add, so that every copy of every kernel gives these
/// bits). The fused localiser is yah's own, so its arithmetic is defined
/// here: `f32` lanes are twice as many per instruction as the authors'
/// `f64` sums and need no conversion, and 16 dimensions lose about 10⁻⁶
/// of a distance.
pub fn fused_sq(x: &[f32], y: &[f32]) -> f32 {
    let mut a = 0f32;
    for (&p, &q) in x.iter().zip(y) {
        let u = p - q;
        a += u * u;
    }
    a
}

/// One descriptor pair of a fused Euclidean cost
/// ([`super::cost::FusedCost`]): the query's descriptor `x`, the map's
/// descriptors `map` (columns ([`map_columns`]) for
/// [`fused_euclid_exact_cols`], rows for [`fused_euclid_exact_gather`]) and
/// the weight `weight`.
#[derive(Clone, Copy)]
pub struct FusedPart<'a> {
    /// The query's descriptor.
    pub x: &'a [f32],
    /// The map's descriptors.
    pub map: &'a [f32],
    /// The pair's weight.
    pub weight: f64,
}

/// `Σ_k d_k · w_k` over `parts` against every map row (`out` as long as the
/// map has rows), `d_k` the `f32` root of [`fused_sq`] widened to `f64`:
/// bit for bit the first term, then each further one added in order, as
/// the fused cost sums its single costs. One pass, so no part's row is
/// stored and read again.
pub fn fused_euclid_exact_cols(parts: &[FusedPart<'_>], out: &mut [f64]) {
    fused_exact(parts, out);
}

dispatch!(fused_exact, fused_exact_avx2, fused_exact_body::<AVX2>, (parts: &[FusedPart<'_>], out: &mut [f64]));

#[inline(always)]
fn fused_exact_body<const AVX2: bool>(parts: &[FusedPart<'_>], out: &mut [f64]) {
    let Some((first, rest)) = parts.split_first() else {
        out.fill(std::iter::empty::<f64>().sum());
        return;
    };
    let rows = out.len();
    let full = rows / EXACT_ROWS * EXACT_ROWS;
    for (b, o) in out[..full].chunks_exact_mut(EXACT_ROWS).enumerate() {
        let acc = col_block32::<AVX2>(first.x, first.map, rows, b);
        for (o, a) in o.iter_mut().zip(acc) {
            *o = f64::from(a.sqrt()) * first.weight;
        }
        for p in rest {
            let acc = col_block32::<AVX2>(p.x, p.map, rows, b);
            for (o, a) in o.iter_mut().zip(acc) {
                *o += f64::from(a.sqrt()) * p.weight;
            }
        }
    }
    let col_sum = |p: &FusedPart<'_>, j: usize| f64::from(col_sum32(p.x, p.map, rows, j).sqrt());
    for (j, o) in out.iter_mut().enumerate().skip(full) {
        *o = col_sum(first, j) * first.weight;
        for p in rest {
            *o += col_sum(p, j) * p.weight;
        }
    }
}

/// [`fused_sq`] of `x` against the single row `j` of `cols` (`x.len() ×
/// rows`): the column kernels' last rows.
#[inline(always)]
fn col_sum32(x: &[f32], cols: &[f32], rows: usize, j: usize) -> f32 {
    let mut a = 0f32;
    for (col, &xd) in cols[..x.len() * rows].chunks_exact(rows).zip(x) {
        let u = xd - col[j];
        a += u * u;
    }
    a
}

/// [`fused_sq`] of `x` against the [`EXACT_ROWS`] rows of block `b` of
/// `cols` (`x.len() × rows`), in vector registers in the AVX2 copy (the
/// compiler split the plain loop into narrower vectors).
#[inline(always)]
fn col_block32<const AVX2: bool>(
    x: &[f32],
    cols: &[f32],
    rows: usize,
    b: usize,
) -> [f32; EXACT_ROWS] {
    let mut acc = [0f32; EXACT_ROWS];
    let base = b * EXACT_ROWS;
    assert!(x.len() * rows <= cols.len() && base + EXACT_ROWS <= rows);
    #[cfg(target_arch = "x86_64")]
    if AVX2 {
        use std::arch::x86_64::{
            _mm256_add_ps, _mm256_loadu_ps, _mm256_mul_ps, _mm256_set1_ps, _mm256_setzero_ps,
            _mm256_storeu_ps, _mm256_sub_ps,
        };
        // SAFETY: this copy runs only where the CPU has AVX2; each load
        // reads `cols[d·rows + base + 8k ..][..8]`, within bounds (asserted).
        unsafe {
            let mut a = [_mm256_setzero_ps(); EXACT_ROWS / 8];
            for (d, &xd) in x.iter().enumerate() {
                let (xv, col) = (_mm256_set1_ps(xd), cols.as_ptr().add(d * rows + base));
                for (k, a) in a.iter_mut().enumerate() {
                    let u = _mm256_sub_ps(xv, _mm256_loadu_ps(col.add(8 * k)));
                    *a = _mm256_add_ps(*a, _mm256_mul_ps(u, u));
                }
            }
            for (k, a) in a.iter().enumerate() {
                _mm256_storeu_ps(acc.as_mut_ptr().add(8 * k), *a);
            }
        }
        return acc;
    }
    for (col, &xd) in cols[..x.len() * rows].chunks_exact(rows).zip(x) {
        for (a, &y) in acc.iter_mut().zip(&col[base..base + EXACT_ROWS]) {
            let u = xd - y;
            *a += u * u;
        }
    }
    acc
}

/// [`fused_sq`] of `x` against every column of `cols` (`x.len() ×
/// out.len()`, dimension-major), widened into `out`: the VAR localiser's
/// first step ([`super::var::VarCost`]).
pub fn sq_dist32_cols(x: &[f32], cols: &[f32], out: &mut [f64]) {
    sq_dist32(x, cols, out);
}

dispatch!(sq_dist32, sq_dist32_avx2, sq_dist32_body::<AVX2>, (x: &[f32], cols: &[f32], out: &mut [f64]));

#[inline(always)]
fn sq_dist32_body<const AVX2: bool>(x: &[f32], cols: &[f32], out: &mut [f64]) {
    let rows = out.len();
    let full = rows / EXACT_ROWS * EXACT_ROWS;
    for (b, o) in out[..full].chunks_exact_mut(EXACT_ROWS).enumerate() {
        for (o, a) in o.iter_mut().zip(col_block32::<AVX2>(x, cols, rows, b)) {
            *o = f64::from(a);
        }
    }
    for (j, o) in out.iter_mut().enumerate().skip(full) {
        *o = f64::from(col_sum32(x, cols, rows, j));
    }
}

/// [`fused_euclid_exact_cols`] at the map rows `locs` only (each part's
/// `map` row-major), into `out` (as long as `locs`).
pub fn fused_euclid_exact_gather(parts: &[FusedPart<'_>], locs: &[u32], out: &mut [f64]) {
    fused_gather(parts, locs, out);
}

dispatch!(fused_gather, fused_gather_avx2, fused_gather_body::<AVX2>, (parts: &[FusedPart<'_>], locs: &[u32], out: &mut [f64]));

#[inline(always)]
fn fused_gather_body<const AVX2: bool>(parts: &[FusedPart<'_>], locs: &[u32], out: &mut [f64]) {
    let Some((first, rest)) = parts.split_first() else {
        out.fill(std::iter::empty::<f64>().sum());
        return;
    };
    let mut ls = locs.chunks_exact(GATHER_ROWS);
    let mut os = out.chunks_exact_mut(GATHER_ROWS);
    for (l, o) in (&mut ls).zip(&mut os) {
        let acc = gather_block::<f32, AVX2>(first.x, first.map, l);
        for (o, a) in o.iter_mut().zip(acc) {
            *o = f64::from(a.sqrt()) * first.weight;
        }
        for p in rest {
            let acc = gather_block::<f32, AVX2>(p.x, p.map, l);
            for (o, a) in o.iter_mut().zip(acc) {
                *o += f64::from(a.sqrt()) * p.weight;
            }
        }
    }
    let cost = |p: &FusedPart<'_>, v: u32| {
        let dim = p.x.len();
        f64::from(fused_sq(p.x, &p.map[v as usize * dim..(v as usize + 1) * dim]).sqrt())
    };
    for (o, &v) in os.into_remainder().iter_mut().zip(ls.remainder()) {
        *o = cost(first, v) * first.weight;
        for p in rest {
            *o += cost(p, v) * p.weight;
        }
    }
}

/// Exact Hamming costs (differing values, as [`super::golden::step_cost`])
/// of one query descriptor `x` against map columns ([`map_columns`]); `out`
/// is as long as the map has rows. Counts are small integers, exact in any
/// order.
pub fn hamming_exact_cols(x: &[f32], cols: &[f32], out: &mut [f64]) {
    hamming_exact(x, cols, out);
}

dispatch!(hamming_exact, hamming_exact_avx2, hamming_exact_body, (x: &[f32], cols: &[f32], out: &mut [f64]));

#[inline(always)]
fn hamming_exact_body(x: &[f32], cols: &[f32], out: &mut [f64]) {
    let rows = out.len();
    out.fill(0.0);
    if rows == 0 {
        return;
    }
    for (col, &xd) in cols[..x.len() * rows].chunks_exact(rows).zip(x) {
        for (o, &y) in out.iter_mut().zip(col) {
            *o += f64::from(u8::from(xd != y));
        }
    }
}

dispatch!(euclid_exact, euclid_exact_avx2, euclid_exact_body, (x: &[f32], cols: &[f32], out: &mut [f64]));

#[inline(always)]
fn euclid_exact_body(x: &[f32], cols: &[f32], out: &mut [f64]) {
    lane_sums::<f32, f32, true>(x, cols, out);
}

/// Per row `r`, `Σ_d (x_d − cols[d][r])²` in `f64` (its root if `ROOT`),
/// each lane summing in dimension order from `−0.0`; 32 rows at a time, so
/// the additions of different rows overlap.
#[inline(always)]
fn lane_sums<X: Copy + Into<f64>, C: Copy + Into<f64>, const ROOT: bool>(
    x: &[X],
    cols: &[C],
    out: &mut [f64],
) {
    let (rows, dim) = (out.len(), x.len());
    let finish = |a: f64| if ROOT { a.sqrt() } else { a };
    if dim == 0 {
        // (An empty sum; the roots were always written as +0.)
        out.fill(if ROOT { 0.0 } else { -0.0 });
        return;
    }
    let full = rows / EXACT_ROWS * EXACT_ROWS;
    for (b, o) in out[..full].chunks_exact_mut(EXACT_ROWS).enumerate() {
        for (o, a) in o.iter_mut().zip(col_block(x, cols, rows, b)) {
            *o = finish(a);
        }
    }
    for (j, o) in out.iter_mut().enumerate().skip(full) {
        *o = finish(col_sum(x, cols, rows, j));
    }
}

/// Rows per block of the column kernels: 32 sums in flight.
const EXACT_ROWS: usize = 32;

/// `Σ_d (x_d − cols[d][r])²` for the [`EXACT_ROWS`] rows `r` of block `b`
/// (`cols`: `x.len() × rows`), each from `−0.0` in dimension order.
#[inline(always)]
fn col_block<X: Copy + Into<f64>, C: Copy + Into<f64>>(
    x: &[X],
    cols: &[C],
    rows: usize,
    b: usize,
) -> [f64; EXACT_ROWS] {
    let mut acc = [-0.0f64; EXACT_ROWS];
    for (col, &xd) in cols[..x.len() * rows].chunks_exact(rows).zip(x) {
        let xd: f64 = xd.into();
        for (a, &y) in acc
            .iter_mut()
            .zip(&col[b * EXACT_ROWS..(b + 1) * EXACT_ROWS])
        {
            let u = xd - y.into();
            *a += u * u;
        }
    }
    acc
}

/// [`col_block`] of the single row `j`.
#[inline(always)]
fn col_sum<X: Copy + Into<f64>, C: Copy + Into<f64>>(
    x: &[X],
    cols: &[C],
    rows: usize,
    j: usize,
) -> f64 {
    let mut a = -0.0f64;
    for (col, &xd) in cols[..x.len() * rows].chunks_exact(rows).zip(x) {
        let u = xd.into() - col[j].into();
        a += u * u;
    }
    a
}

#[cfg(test)]
mod exact_tests {
    use super::{
        EuclidRows, FusedPart, euclid_exact_cols, euclid_exact_gather, euclid_exact_row,
        fused_euclid_exact_cols, fused_euclid_exact_gather, fused_exact_body, fused_gather_body,
        fused_sq, hamming_exact_cols, lane_sums, map_columns, sq_dist32_body, sq_dist32_cols,
    };
    use crate::localise::golden::{Descriptors, Metric, step_cost};
    use crate::localise::search::RowBounds;
    use proptest::prelude::*;

    /// Values in [−3.5, 3.5) from a xorshift generator seeded by `seed`.
    fn values(seed: u64) -> impl FnMut() -> f32 {
        let mut s = seed | 1;
        move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            ((s >> 40) as f32 / (1u64 << 24) as f32 - 0.5) * 7.0
        }
    }

    proptest! {
        /// The fused kernels, whole rows and gathered, in their portable
        /// copies and in those this CPU runs, sum two weighed parts as the
        /// fused cost does from [`fused_sq`], bit for bit, across block
        /// ends and at dimensions that are not multiples of four; and the
        /// squared rows are [`fused_sq`] itself.
        #[test]
        fn fused_kernels_are_the_single_sums(
            dim in 1usize..20,
            n in 0usize..80,
            seed in any::<u64>(),
        ) {
            let mut next = values(seed);
            let map: Vec<f32> = (0..n * dim).map(|_| next()).collect();
            let (x, x2): (Vec<f32>, Vec<f32>) = ((0..dim).map(|_| next()).collect(), (0..dim).map(|_| next()).collect());
            let row = |v: usize| &map[v * dim..(v + 1) * dim];
            let want = |v: usize| {
                let d = |x: &[f32]| f64::from(fused_sq(x, row(v)).sqrt());
                d(&x) * 0.7 + d(&x2) * 1.3
            };
            let cols = map_columns(&map, dim);
            fn parts<'a>(x: &'a [f32], x2: &'a [f32], map: &'a [f32]) -> [FusedPart<'a>; 2] {
                [
                    FusedPart { x, map, weight: 0.7 },
                    FusedPart { x: x2, map, weight: 1.3 },
                ]
            }
            let (mut fast, mut plain) = (vec![f64::NAN; n], vec![f64::NAN; n]);
            fused_euclid_exact_cols(&parts(&x, &x2, &cols), &mut fast);
            fused_exact_body::<false>(&parts(&x, &x2, &cols), &mut plain);
            for v in 0..n {
                prop_assert_eq!(fast[v].to_bits(), want(v).to_bits(), "row {}", v);
                prop_assert_eq!(plain[v].to_bits(), want(v).to_bits(), "portable row {}", v);
            }
            // The squared sums alone (the VAR localiser's first step).
            sq_dist32_cols(&x, &cols, &mut fast);
            sq_dist32_body::<false>(&x, &cols, &mut plain);
            for v in 0..n {
                let want = f64::from(fused_sq(&x, row(v)));
                prop_assert_eq!(fast[v].to_bits(), want.to_bits(), "squared row {}", v);
                prop_assert_eq!(plain[v].to_bits(), want.to_bits(), "portable squared row {}", v);
            }
            let locs: Vec<u32> = (0..2 * n as u32).map(|k| (k * 7) % n.max(1) as u32).take(2 * n).collect();
            let (mut fast, mut plain) = (vec![f64::NAN; locs.len()], vec![f64::NAN; locs.len()]);
            fused_euclid_exact_gather(&parts(&x, &x2, &map), &locs, &mut fast);
            fused_gather_body::<false>(&parts(&x, &x2, &map), &locs, &mut plain);
            for (k, &v) in locs.iter().enumerate() {
                prop_assert_eq!(fast[k].to_bits(), want(v as usize).to_bits(), "gathered {}", v);
                prop_assert_eq!(plain[k].to_bits(), want(v as usize).to_bits(), "portable gathered {}", v);
            }
        }

        /// Several bound rows at once, by blocks of positions, are bit for
        /// bit the rows one at a time, across block ends, and are lower
        /// bounds of the exact costs.
        #[test]
        fn blocked_bound_rows_are_the_single_rows(
            dim in 1usize..20,
            n in 0usize..700,
            queries in 1usize..6,
            seed in any::<u64>(),
        ) {
            let mut next = values(seed);
            let map = Descriptors { dim, data: (0..n * dim).map(|_| next()).collect() };
            let image = Descriptors { dim, data: (0..queries * dim).map(|_| next()).collect() };
            // A shuffled position order, as the bounded engine's layout.
            let order: Vec<u32> = (0..n as u32).rev().collect();
            let rows = EuclidRows::new(&image, &map, &order);
            let qs: Vec<u32> = (0..queries as u32).collect();
            let mut many = vec![f32::NAN; queries * n];
            rows.rows(0, &qs, &mut many);
            let mut one = vec![f32::NAN; n];
            for (&q, got) in qs.iter().zip(many.chunks(n.max(1))) {
                rows.row(0, q, &mut one);
                for (p, (&g, &o)) in got.iter().zip(&one).enumerate() {
                    prop_assert_eq!(g.to_bits(), o.to_bits(), "query {} position {}", q, p);
                    let v = order[p] as usize;
                    let exact = step_cost(
                        Metric::Euclidean,
                        image.row(q as usize),
                        map.row(v),
                    );
                    prop_assert!(f64::from(g) <= exact, "{} > {}", g, exact);
                }
            }
        }

        /// Whole rows are bit for bit the single costs, for any number of
        /// rows (full 32-row blocks and the rest) and any dimension.
        #[test]
        fn rows_are_the_single_costs(
            dim in 1usize..24,
            rows in 0usize..80,
            seed in any::<u64>(),
        ) {
            let mut next = values(seed);
            let map: Vec<f32> = (0..rows * dim).map(|_| next()).collect();
            let x: Vec<f32> = (0..dim).map(|_| next()).collect();
            let cols = map_columns(&map, dim);
            let mut out = vec![f64::NAN; rows];
            euclid_exact_cols(&x, &cols, &mut out);
            let mut again = vec![f64::NAN; rows];
            euclid_exact_row(&x, &map, &mut again);
            for (r, (&o, &a)) in out.iter().zip(&again).enumerate() {
                let want = step_cost(Metric::Euclidean, &x, &map[r * dim..(r + 1) * dim]);
                prop_assert_eq!(o.to_bits(), want.to_bits(), "row {}", r);
                prop_assert_eq!(a.to_bits(), want.to_bits(), "row {}", r);
            }
        }

        /// Costs at a list of rows (repeats included; full groups of eight
        /// and the rest) are bit for bit the single costs.
        #[test]
        fn gathered_costs_are_the_single_costs(
            dim in 0usize..24,
            rows in 1usize..40,
            picks in proptest::collection::vec(any::<u32>(), 0..60),
            seed in any::<u64>(),
        ) {
            let mut next = values(seed);
            let map: Vec<f32> = (0..rows * dim).map(|_| next()).collect();
            let x: Vec<f32> = (0..dim).map(|_| next()).collect();
            let locs: Vec<u32> = picks.iter().map(|&k| k % rows as u32).collect();
            let mut out = vec![f64::NAN; locs.len()];
            euclid_exact_gather(&x, &map, &locs, &mut out);
            for (&o, &v) in out.iter().zip(&locs) {
                let v = v as usize;
                let want = step_cost(Metric::Euclidean, &x, &map[v * dim..(v + 1) * dim]);
                prop_assert_eq!(o.to_bits(), want.to_bits(), "row {}", v);
            }
        }

        /// The shared kernel's sums are bit for bit a plain sum of squares
        /// in dimension order. The tests above cannot see every change to
        /// it: from `f32` inputs each square is exact in `f64` (so a fused
        /// multiply-add gives the same bits), and a root often maps
        /// neighbouring sums to one value. Here `x` uses all of `f64`.
        #[test]
        fn squared_sums_are_the_plain_sums(
            dim in 1usize..24,
            rows in 0usize..80,
            seed in any::<u64>(),
        ) {
            let mut next = values(seed);
            let map: Vec<f32> = (0..rows * dim).map(|_| next()).collect();
            let x: Vec<f64> = (0..dim)
                .map(|_| f64::from(next()) + f64::from(next()) * 1e-7)
                .collect();
            let mut out = vec![f64::NAN; rows];
            let cols: Vec<f64> = map_columns(&map, dim).into_iter().map(f64::from).collect();
            lane_sums::<f64, f64, false>(&x, &cols, &mut out);
            for (r, &o) in out.iter().enumerate() {
                let want: f64 = x
                    .iter()
                    .zip(&map[r * dim..(r + 1) * dim])
                    .map(|(&a, &b)| {
                        let u = a - f64::from(b);
                        u * u
                    })
                    .sum();
                prop_assert_eq!(o.to_bits(), want.to_bits(), "row {}", r);
            }
        }

        /// Whole Hamming rows are the single costs (values drawn from a
        /// few, so that many are equal; zeros of both signs included).
        #[test]
        fn hamming_rows_are_the_single_costs(
            dim in 1usize..24,
            rows in 0usize..80,
            picks in proptest::collection::vec(0usize..4, 24 * 81),
        ) {
            let value = |k: usize| [0.0f32, -0.0, 1.0, 2.5][picks[k]];
            let map: Vec<f32> = (0..rows * dim).map(value).collect();
            let x: Vec<f32> = (0..dim).map(|d| value(rows * dim + d)).collect();
            let mut out = vec![f64::NAN; rows];
            hamming_exact_cols(&x, &map_columns(&map, dim), &mut out);
            for (r, &o) in out.iter().enumerate() {
                let want = step_cost(Metric::Hamming, &x, &map[r * dim..(r + 1) * dim]);
                prop_assert_eq!(o.to_bits(), want.to_bits(), "row {}", r);
            }
        }
    }
}
