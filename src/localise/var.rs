//! Beyond the paper: a vector-autoregressive (VAR(1)) Gaussian model of the
//! image–map residuals along a route, over all descriptor pairs jointly.
//!
//! With `r_i = image[q_i] − map[v_i]` (the pairs' descriptors concatenated,
//! dimension `D`), the model is
//!
//! ```text
//! r_0 ~ N(0, Σ_r),      r_i = A r_{i−1} + e_i,   e_i ~ N(0, Σ_e)
//! ```
//!
//! so a candidate path's score is `−log p(images | path)` up to a constant:
//! `½ r_0ᵀ Σ_r⁻¹ r_0 + Σ_i ½ e_iᵀ Σ_e⁻¹ e_i` (a Gaussian HMM whose emission
//! depends on the previous state). Consecutive residuals of a true route
//! are strongly correlated (neighbouring tiles and panoramas look alike),
//! so summing independent distances, as the authors do, counts the same
//! evidence several times; this model counts only what is new at each
//! step. The full matrices also weigh correlated descriptor dimensions
//! once. (An earlier scalar version, one `ρ` and `σ` per pair, reached
//! 83.0 % top-1 at 10 locations on Union Square; this one 84.4 %.)
//!
//! Several pairs are modelled jointly (their descriptors concatenated).
//! That is only meaningful when their image descriptors differ: with one
//! image branch for both scales (the authors' S1 and S2, and yah's own) the
//! difference of the two residuals does not depend on the query at all,
//! and the model would score map locations by it. [`VarCost::calibrate`]
//! leaves that check to its callers; `yah localise` refuses such input.
//!
//! Nothing is tuned: [`VarCost::calibrate`] estimates `A`, `Σ_e`, `Σ_r` by
//! least squares from pseudo-matches (top-1 paths of a search on the same
//! queries), never from the ground truth.
//!
//! Scoring stays as cheap as a plain distance: the model is linear, so with
//! `Σ_e⁻¹ = WᵀW` the innovation `W e_i = (W q_i − WA q_{i−1}) − (W m_v − WA m_u)`
//! is a difference of descriptors transformed once up front. Its map side
//! depends on the edge `u → v` alone, so the bounded engine's rows of every
//! edge's cost ([`VarEdgeRows`]) compute it once per edge.
//!
//! The transformed descriptors are stored in `f32` and the costs summed in
//! `f32` (each difference, square and sum rounded, in dimension order, as
//! [`simd::fused_sq`]), then widened: this localiser is yah's own, so its
//! arithmetic is ours to fix, and `f32` kernels do about twice the work
//! per instruction of `f64` ones. The model itself is estimated in `f64`.

use super::golden::FeaturePair;
use super::search::{CostModel, EdgeRows, RowBounds};
use super::simd::{self, dispatch};

/// Relative ridge added to the diagonal of every estimated matrix, so that
/// few or degenerate pseudo-matches still give a well-posed model.
const RIDGE: f64 = 1e-3;

/// The VAR(1) residual model with its descriptors pre-transformed.
pub struct VarCost {
    /// Joint dimension `D`.
    dim: usize,
    /// `V q` and `V m` (rows of `D`), `Σ_r⁻¹ = VᵀV`: the first step.
    q_first: Vec<f32>,
    m_first: Vec<f32>,
    /// `m_first` as columns ([`simd::sq_dist32_cols`]): the tree engine's
    /// first step scores every location.
    first_cols: Vec<f32>,
    /// `W q` and `W m`, `Σ_e⁻¹ = WᵀW`: the current step of an innovation.
    q_now: Vec<f32>,
    m_now: Vec<f32>,
    /// `W A q` and `W A m`: the previous step's prediction.
    q_prev: Vec<f32>,
    m_prev: Vec<f32>,
    /// The estimated transition matrix `A` (`D × D`, row-major).
    pub transition: Vec<f64>,
    /// The estimated innovation covariance `Σ_e` (`D × D`, row-major,
    /// before the ridge).
    pub innovation_cov: Vec<f64>,
}

/// The concatenated descriptors of `parts` (image side or map side).
fn joint(parts: &[&FeaturePair], image: bool) -> (usize, Vec<f64>) {
    let dim: usize = parts.iter().map(|p| p.map.dim).sum();
    let rows = parts
        .first()
        .map_or(0, |p| if image { p.image.rows() } else { p.map.rows() });
    let mut out = Vec::with_capacity(rows * dim);
    for i in 0..rows {
        for p in parts {
            let d = if image { &p.image } else { &p.map };
            out.extend(d.row(i).iter().map(|&x| f64::from(x)));
        }
    }
    (dim, out)
}

/// Lower Cholesky factor of the symmetric positive definite `a` (`d × d`).
fn cholesky(a: &[f64], d: usize) -> Option<Vec<f64>> {
    let mut l = vec![0.0; d * d];
    for i in 0..d {
        for j in 0..=i {
            let s: f64 = (0..j).map(|k| l[i * d + k] * l[j * d + k]).sum();
            if i == j {
                let v = a[i * d + i] - s;
                if !(v > 0.0 && v.is_finite()) {
                    return None;
                }
                l[i * d + i] = v.sqrt();
            } else {
                l[i * d + j] = (a[i * d + j] - s) / l[j * d + j];
            }
        }
    }
    Some(l)
}

/// Inverse of a lower triangular matrix (forward substitution per column).
fn inv_lower(l: &[f64], d: usize) -> Vec<f64> {
    let mut x = vec![0.0; d * d];
    for c in 0..d {
        for i in c..d {
            let s: f64 = (c..i).map(|k| l[i * d + k] * x[k * d + c]).sum();
            let rhs = if i == c { 1.0 } else { 0.0 };
            x[i * d + c] = (rhs - s) / l[i * d + i];
        }
    }
    x
}

/// `a · b` for `d × d` matrices.
fn matmul(a: &[f64], b: &[f64], d: usize) -> Vec<f64> {
    let mut c = vec![0.0; d * d];
    for i in 0..d {
        for k in 0..d {
            let x = a[i * d + k];
            for j in 0..d {
                c[i * d + j] += x * b[k * d + j];
            }
        }
    }
    c
}

fn transpose(a: &[f64], d: usize) -> Vec<f64> {
    (0..d * d).map(|k| a[(k % d) * d + k / d]).collect()
}

/// Adds the relative ridge to a covariance-like matrix.
fn ridge(a: &mut [f64], d: usize) {
    let tr: f64 = (0..d).map(|i| a[i * d + i]).sum::<f64>() / d.max(1) as f64;
    let eps = RIDGE * tr.max(1e-12);
    for i in 0..d {
        a[i * d + i] += eps;
    }
}

/// A whitening matrix `W` with `WᵀW = cov⁻¹` (the inverse Cholesky
/// factor), or the identity scaled by the mean variance if `cov` is not
/// positive definite even after the ridge.
fn whitening(mut cov: Vec<f64>, d: usize) -> Vec<f64> {
    ridge(&mut cov, d);
    match cholesky(&cov, d) {
        Some(l) => inv_lower(&l, d),
        None => {
            let tr: f64 = (0..d).map(|i| cov[i * d + i]).sum::<f64>() / d as f64;
            let s = if tr > 0.0 { 1.0 / tr.sqrt() } else { 1.0 };
            (0..d * d)
                .map(|k| if k % d == k / d { s } else { 0.0 })
                .collect()
        }
    }
}

/// Every row of `x` (`D` wide) multiplied by `m`: `m · x_row`.
fn transform(m: &[f64], x: &[f64], d: usize) -> Vec<f64> {
    let mut out = vec![0.0; x.len()];
    for (row, o) in x.chunks_exact(d).zip(out.chunks_exact_mut(d)) {
        for (i, oi) in o.iter_mut().enumerate() {
            *oi = m[i * d..(i + 1) * d]
                .iter()
                .zip(row)
                .map(|(a, b)| a * b)
                .sum();
        }
    }
    out
}

/// [`transform`] rounded to `f32`, the costs' arithmetic.
fn transform32(m: &[f64], x: &[f64], d: usize) -> Vec<f32> {
    transform(m, x, d).into_iter().map(|v| v as f32).collect()
}

impl VarCost {
    /// Estimates the model of `parts` (Euclidean descriptor pairs of one
    /// area) from `matches`: per route, the (query location, map location)
    /// pairs along a path believed correct.
    ///
    /// `A` is the least-squares regression of `r_i` on `r_{i−1}`, `Σ_e` the
    /// covariance of its innovations, `Σ_r` the covariance of all residuals
    /// (each with a small relative ridge).
    pub fn calibrate(parts: &[&FeaturePair], matches: &[Vec<(u32, u32)>]) -> VarCost {
        let (d, img) = joint(parts, true);
        let (_, map) = joint(parts, false);
        let resid = |q: u32, v: u32| -> Vec<f64> {
            let (a, b) = (&img[q as usize * d..][..d], &map[v as usize * d..][..d]);
            a.iter().zip(b).map(|(x, y)| x - y).collect()
        };
        let outer_add = |acc: &mut [f64], x: &[f64], y: &[f64]| {
            for i in 0..d {
                for j in 0..d {
                    acc[i * d + j] += x[i] * y[j];
                }
            }
        };
        let (mut s_aa, mut s_ba, mut s_rr) = (vec![0.0; d * d], vec![0.0; d * d], vec![0.0; d * d]);
        // Per route, the residual along its path (used twice below).
        let routes: Vec<Vec<Vec<f64>>> = matches
            .iter()
            .map(|m| m.iter().map(|&(q, v)| resid(q, v)).collect())
            .collect();
        let (mut pairs, mut singles) = (0usize, 0usize);
        for rs in &routes {
            for r in rs {
                outer_add(&mut s_rr, r, r);
                singles += 1;
            }
            for w in rs.windows(2) {
                outer_add(&mut s_aa, &w[0], &w[0]);
                outer_add(&mut s_ba, &w[1], &w[0]);
                pairs += 1;
            }
        }
        let identity: Vec<f64> = (0..d * d)
            .map(|k| if k % d == k / d { 1.0 } else { 0.0 })
            .collect();
        // A = S_ba S_aa⁻¹ (S_aa⁻¹ = L⁻ᵀ L⁻¹); no pairs: no dynamics.
        let a = if pairs > 0 {
            let mut s = s_aa.clone();
            ridge(&mut s, d);
            match cholesky(&s, d) {
                Some(l) => {
                    let li = inv_lower(&l, d);
                    matmul(&s_ba, &matmul(&transpose(&li, d), &li, d), d)
                }
                None => vec![0.0; d * d],
            }
        } else {
            vec![0.0; d * d]
        };
        // Σ_e from the innovations e = b − A a, summed directly over the
        // pairs (clearer than expanding S_bb − A S_ab − …).
        let mut s_ee = vec![0.0; d * d];
        for rs in &routes {
            for w in rs.windows(2) {
                let pred = transform(&a, &w[0], d);
                let e: Vec<f64> = w[1].iter().zip(&pred).map(|(x, p)| x - p).collect();
                outer_add(&mut s_ee, &e, &e);
            }
        }
        let scale = |s: &mut Vec<f64>, n: usize| {
            if n > 0 {
                s.iter_mut().for_each(|x| *x /= n as f64);
            }
        };
        scale(&mut s_ee, pairs);
        scale(&mut s_rr, singles);
        let (cov_e, cov_r) = if pairs == 0 {
            (identity.clone(), identity)
        } else {
            (s_ee, s_rr)
        };
        // ½|W e|² = ½ eᵀΣ⁻¹e: fold the ½ into the transforms.
        let half = std::f64::consts::FRAC_1_SQRT_2;
        let w: Vec<f64> = whitening(cov_e.clone(), d)
            .iter()
            .map(|x| x * half)
            .collect();
        let v: Vec<f64> = whitening(cov_r, d).iter().map(|x| x * half).collect();
        let wa = matmul(&w, &a, d);
        let m_first = transform32(&v, &map, d);
        VarCost {
            dim: d,
            q_first: transform32(&v, &img, d),
            first_cols: columns(&m_first, d),
            m_first,
            q_now: transform32(&w, &img, d),
            m_now: transform32(&w, &map, d),
            q_prev: transform32(&wa, &img, d),
            m_prev: transform32(&wa, &map, d),
            transition: a,
            innovation_cov: cov_e,
        }
    }

    /// The mean of `A`'s diagonal: the residuals' mean autocorrelation
    /// from one location to the next (for logs and reports).
    pub fn mean_rho(&self) -> f64 {
        let d = self.dim;
        (0..d).map(|i| self.transition[i * d + i]).sum::<f64>() / d.max(1) as f64
    }

    fn row(x: &[f32], i: u32, d: usize) -> &[f32] {
        &x[i as usize * d..(i as usize + 1) * d]
    }
}

/// Rows of `d` values as columns, dimension-major.
fn columns(rows: &[f32], d: usize) -> Vec<f32> {
    let n = rows.len().checked_div(d).unwrap_or(0);
    let mut cols = vec![0.0; d * n];
    for (r, row) in rows.chunks_exact(d.max(1)).take(n).enumerate() {
        for (k, &x) in row.iter().enumerate() {
            cols[k * n + r] = x;
        }
    }
    cols
}

impl CostModel for VarCost {
    fn cost(&self, _step: usize, q: u32, v: u32) -> f64 {
        let d = self.dim;
        let (a, b) = (
            Self::row(&self.q_first, q, d),
            Self::row(&self.m_first, v, d),
        );
        f64::from(simd::fused_sq(a, b))
    }

    /// The first step's costs of every location at once, vectorised and
    /// bit-identical to [`Self::cost`] (one lane per location, summing in
    /// its order): the scalar row was 8 % of `--method ar --turns 30`.
    fn cost_row(&self, _step: usize, q: u32, out: &mut Vec<f64>, n: usize) {
        let rows = self.m_first.len().checked_div(self.dim).unwrap_or(0);
        // (No clearing first: the kernel writes every value.)
        out.resize(rows, 0.0);
        let x = Self::row(&self.q_first, q, self.dim);
        simd::sq_dist32_cols(x, &self.first_cols, out);
        debug_assert_eq!(out.len(), n);
    }

    fn edge_costs(&self) -> bool {
        true
    }

    fn edge_cost(&self, _step: usize, q_prev: u32, q: u32, u: u32, v: u32) -> f64 {
        let d = self.dim;
        let (qn, qp) = (
            Self::row(&self.q_now, q, d),
            Self::row(&self.q_prev, q_prev, d),
        );
        let (mn, mp) = (Self::row(&self.m_now, v, d), Self::row(&self.m_prev, u, d));
        let mut s = 0f32;
        for k in 0..d {
            // The query's change less the map's: each difference depends
            // on one side only, so [`VarEdgeRows`] precomputes the map's.
            let e = (qn[k] - qp[k]) - (mn[k] - mp[k]);
            s += e * e;
        }
        f64::from(s)
    }

    /// The listed edges' costs together, each summed in
    /// [`Self::edge_cost`]'s order (the same bits): the tree engine's
    /// memoised steps list their new edges, and the AVX2 copy does four
    /// edges' sums as vector instructions ([`var_edge_quad`]).
    fn edge_cost_row(
        &self,
        _step: usize,
        q_prev: u32,
        q: u32,
        (from, to): (&[u32], &[u32]),
        out: &mut [f64],
    ) {
        var_edge_list(self, (q_prev, q), (from, to), out);
    }

    fn edge_rows<'s>(&'s self, from: &[u32], to: &[u32]) -> Box<dyn EdgeRows + 's> {
        Box::new(VarEdgeRows::new(self, from, to))
    }

    fn bounds<'s>(&'s self, order: &[u32]) -> Box<dyn RowBounds + 's> {
        let d = self.dim;
        let map = Columns32::new(d, order.len(), |p, out| {
            out.copy_from_slice(Self::row(&self.m_first, order[p], d));
        });
        Box::new(VarFirstRows { var: self, map })
    }
}

/// Vectors, dimension-major, with their squared norms: the map side of
/// [`simd::euclid`]'s bounds of squared distances. Those bound the real
/// distance of the `f32` vectors; the costs' `f32` sums lose less than
/// `(D + 2)·2⁻²⁴` of it, so the bounds shrink by twice that.
struct Columns32 {
    n: usize,
    tmap: Vec<f32>,
    norms: Vec<f32>,
}

impl Columns32 {
    /// `n` vectors of dimension `d`; `vector(p, out)` writes the `p`-th.
    fn new(d: usize, n: usize, mut vector: impl FnMut(usize, &mut [f32])) -> Self {
        let mut tmap = vec![0f32; d * n];
        let mut norms = vec![0f32; n];
        let mut v = vec![0.0; d];
        for (p, norm) in norms.iter_mut().enumerate() {
            vector(p, &mut v);
            let mut sq = 0.0;
            for (k, &m) in v.iter().enumerate() {
                tmap[k * n + p] = m;
                sq += f64::from(m) * f64::from(m);
            }
            *norm = sq as f32;
        }
        Columns32 { n, tmap, norms }
    }

    /// Lower bounds of the `f32` cost `|x − y_p|²` for every vector `y_p`,
    /// into `out`.
    fn bounds(&self, x: impl Iterator<Item = f32>, out: &mut [f32]) {
        let x: Vec<f32> = x.collect();
        let nx = x.iter().map(|&a| f64::from(a) * f64::from(a)).sum::<f64>() as f32;
        let map = (&self.tmap[..], &self.norms[..]);
        simd::euclid(&x, nx, map, self.n, out, (simd::margin(x.len()), false));
        let shrink = 1.0 - (x.len() as f32 + 2.0) * f32::EPSILON;
        for o in out.iter_mut() {
            *o *= shrink;
        }
    }
}

/// Lower bounds of [`VarCost`]'s first-step costs `|V q − V m|²`.
struct VarFirstRows<'a> {
    var: &'a VarCost,
    /// `V m` by position.
    map: Columns32,
}

impl RowBounds for VarFirstRows<'_> {
    fn row(&self, _step: usize, q: u32, out: &mut [f32]) {
        let x = VarCost::row(&self.var.q_first, q, self.var.dim);
        self.map.bounds(x.iter().copied(), out);
    }

    fn step_free(&self) -> bool {
        true
    }
}

/// [`VarCost`]'s edge costs over a fixed edge list: the map side of each
/// innovation, `W m_v − WA m_u`, is computed once per edge, and a step's
/// row is then one subtraction, product and sum per edge and dimension,
/// 32 edges at a time (each lane summing in [`VarCost::edge_cost`]'s
/// order, so the same bits).
struct VarEdgeRows<'a> {
    var: &'a VarCost,
    edges: usize,
    /// Per block of [`EDGE_BLOCK`] edges, dimension-major within the block
    /// (zero past the last edge).
    map_side: Vec<f32>,
    /// The map sides again, for lower bounds ([`EdgeRows::bounds`]).
    bound_side: Columns32,
}

/// Edges per block of [`VarEdgeRows`]: four AVX2 registers of sums.
const EDGE_BLOCK: usize = 32;

impl<'a> VarEdgeRows<'a> {
    fn new(var: &'a VarCost, from: &[u32], to: &[u32]) -> Self {
        let d = var.dim;
        let edges = from.len();
        let mut map_side = vec![0.0; edges.div_ceil(EDGE_BLOCK) * EDGE_BLOCK * d];
        // Each edge's map side, once: into its block, and for the bounds.
        let bound_side = Columns32::new(d, edges, |e, out| {
            let (mn, mp) = (
                VarCost::row(&var.m_now, to[e], d),
                VarCost::row(&var.m_prev, from[e], d),
            );
            let (b, j) = (e / EDGE_BLOCK, e % EDGE_BLOCK);
            for k in 0..d {
                out[k] = mn[k] - mp[k];
                map_side[(b * d + k) * EDGE_BLOCK + j] = out[k];
            }
        });
        VarEdgeRows {
            var,
            edges,
            map_side,
            bound_side,
        }
    }
}

impl EdgeRows for VarEdgeRows<'_> {
    fn row(&self, _step: usize, q_prev: u32, q: u32, out: &mut [f64]) {
        let d = self.var.dim;
        let (qn, qp) = (
            VarCost::row(&self.var.q_now, q, d),
            VarCost::row(&self.var.q_prev, q_prev, d),
        );
        let change: Vec<f32> = qn.iter().zip(qp).map(|(a, b)| a - b).collect();
        var_edge_row(&change, &self.map_side, &mut out[..self.edges]);
    }

    /// The innovation's squared norm `|c − m_e|²`, bounded ([`Columns32`]).
    fn bounds(&self, _step: usize, q_prev: u32, q: u32, out: &mut [f32]) {
        let d = self.var.dim;
        let (qn, qp) = (
            VarCost::row(&self.var.q_now, q, d),
            VarCost::row(&self.var.q_prev, q_prev, d),
        );
        self.bound_side
            .bounds(qn.iter().zip(qp).map(|(a, b)| a - b), out);
    }

    fn step_free(&self) -> bool {
        true
    }
}

dispatch!(var_edge_list, var_edge_list_avx2, var_edge_list_body::<AVX2>, (var: &VarCost, query: (u32, u32), edges: (&[u32], &[u32]), out: &mut [f64]));

#[inline(always)]
fn var_edge_list_body<const AVX2: bool>(
    var: &VarCost,
    (q_prev, q): (u32, u32),
    (from, to): (&[u32], &[u32]),
    out: &mut [f64],
) {
    let d = var.dim;
    let mut done = 0;
    #[cfg(target_arch = "x86_64")]
    if AVX2 && d.is_multiple_of(4) {
        let (qn, qp) = (
            VarCost::row(&var.q_now, q, d),
            VarCost::row(&var.q_prev, q_prev, d),
        );
        let change: Vec<f32> = qn.iter().zip(qp).map(|(a, b)| a - b).collect();
        let quads = from.chunks_exact(4).zip(to.chunks_exact(4));
        for ((u, v), o) in quads.zip(out.chunks_exact_mut(4)) {
            let map = |j: usize| {
                (
                    VarCost::row(&var.m_now, v[j], d),
                    VarCost::row(&var.m_prev, u[j], d),
                )
            };
            // SAFETY: `AVX2` is set only in the copy that runs where the
            // CPU has AVX2 (`dispatch!`).
            o.copy_from_slice(&unsafe { var_edge_quad(&change, [map(0), map(1), map(2), map(3)]) });
            done += 4;
        }
    }
    for ((o, &u), &v) in out.iter_mut().zip(from).zip(to).skip(done) {
        *o = var.edge_cost(1, q_prev, q, u, v);
    }
}

/// Four edges' [`VarCost::edge_cost`]: `Σ_k (c_k − (n_k − p_k))²` for the
/// query's change `c` (a multiple of four dimensions) and each edge's map
/// rows `(n, p)`, each lane summing in that order from `0`. Four
/// dimensions of the four edges are loaded and transposed at a time.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn var_edge_quad(change: &[f32], edges: [(&[f32], &[f32]); 4]) -> [f64; 4] {
    use std::arch::x86_64::{
        _mm_add_ps, _mm_loadu_ps, _mm_mul_ps, _mm_set1_ps, _mm_setzero_ps, _mm_storeu_ps,
        _mm_sub_ps,
    };
    let d = change.len();
    assert!(d.is_multiple_of(4) && edges.iter().all(|(n, p)| n.len() == d && p.len() == d));
    let mut acc = _mm_setzero_ps();
    for k in (0..d).step_by(4) {
        // Each edge's map side of dimensions k..k + 4, as in `edge_cost`.
        // SAFETY: each row holds `d` values (asserted) and `k + 4 ≤ d`.
        let sides = edges.map(|(n, p)| unsafe {
            _mm_sub_ps(
                _mm_loadu_ps(n.as_ptr().add(k)),
                _mm_loadu_ps(p.as_ptr().add(k)),
            )
        });
        // Dimension k + i of the four edges.
        for (i, m) in simd::transpose4(sides).into_iter().enumerate() {
            let u = _mm_sub_ps(_mm_set1_ps(change[k + i]), m);
            acc = _mm_add_ps(acc, _mm_mul_ps(u, u));
        }
    }
    let mut out = [0f32; 4];
    // SAFETY: `out` holds four values.
    unsafe { _mm_storeu_ps(out.as_mut_ptr(), acc) };
    out.map(f64::from)
}

dispatch!(var_edge_row, var_edge_row_avx2, var_edge_row_body, (change: &[f32], map_side: &[f32], out: &mut [f64]));

#[inline(always)]
fn var_edge_row_body(change: &[f32], map_side: &[f32], out: &mut [f64]) {
    let d = change.len();
    let mut blocks = map_side.chunks_exact(d * EDGE_BLOCK);
    // Whole blocks apart from the last part: a copy of a fixed size is a
    // few stores, one of a size known only at run time a `memcpy` call
    // (measured: a twentieth of `--method ar --turns 30`).
    let mut whole = out.chunks_exact_mut(EDGE_BLOCK);
    // (`whole` first: a zip takes from its first side before it sees that
    // the second has ended.)
    for (o, blk) in (&mut whole).zip(&mut blocks) {
        o.copy_from_slice(&block_sums(change, blk));
    }
    let rest = whole.into_remainder();
    if let Some(blk) = blocks.next().filter(|_| !rest.is_empty()) {
        rest.copy_from_slice(&block_sums(change, blk)[..rest.len()]);
    }
}

/// One block's sums of [`var_edge_row`].
#[inline(always)]
fn block_sums(change: &[f32], blk: &[f32]) -> [f64; EDGE_BLOCK] {
    let mut acc = [0f32; EDGE_BLOCK];
    for (col, &c) in blk.chunks_exact(EDGE_BLOCK).zip(change) {
        for j in 0..EDGE_BLOCK {
            let e = c - col[j];
            acc[j] += e * e;
        }
    }
    acc.map(f64::from)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::localise::golden::{Descriptors, Metric};
    use proptest::prelude::*;

    /// A model of one Euclidean pair (`rows` descriptors of `dim` values on
    /// each side), calibrated on pseudo-matches along the identity in
    /// routes of 5.
    fn identity_model(dim: usize, rows: usize, image: &[f32], map: &[f32]) -> VarCost {
        let pair = FeaturePair {
            name: "t".into(),
            image: Descriptors {
                dim,
                data: image.to_vec(),
            },
            map: Descriptors {
                dim,
                data: map.to_vec(),
            },
            metric: Metric::Euclidean,
        };
        let ids: Vec<(u32, u32)> = (0..rows as u32).map(|i| (i, i)).collect();
        let matches: Vec<Vec<(u32, u32)>> = ids.chunks(5).map(<[_]>::to_vec).collect();
        VarCost::calibrate(&[&pair], &matches)
    }

    proptest! {
        /// The first step's whole rows are bit for bit the single costs,
        /// across full 32-location blocks and the rest.
        #[test]
        fn first_rows_are_the_single_costs(
            dim in 1usize..6,
            rows in 2usize..80,
            vals in proptest::collection::vec(-2.0f32..2.0, 2 * 80 * 6),
        ) {
            let var = identity_model(dim, rows, &vals[..rows * dim], &vals[80 * 6..80 * 6 + rows * dim]);
            let mut row = Vec::new();
            for q in 0..rows as u32 {
                var.cost_row(0, q, &mut row, rows);
                prop_assert_eq!(row.len(), rows);
                for (v, &c) in row.iter().enumerate() {
                    prop_assert_eq!(c.to_bits(), var.cost(0, q, v as u32).to_bits(), "q {} v {}", q, v);
                }
            }
        }

        /// Listed edges' costs (the tree engine's memoised steps; groups of
        /// four and the rest, at dimensions that are and are not a multiple
        /// of four) are bit for bit the single edge costs.
        #[test]
        fn listed_edge_costs_are_the_single_costs(
            dim in 1usize..10,
            rows in 2usize..40,
            vals in proptest::collection::vec(-2.0f32..2.0, 2 * 40 * 10),
            picks in proptest::collection::vec(any::<u32>(), 0..30),
        ) {
            let var = identity_model(dim, rows, &vals[..rows * dim], &vals[40 * 10..40 * 10 + rows * dim]);
            let from: Vec<u32> = picks.iter().map(|&k| k % rows as u32).collect();
            let to: Vec<u32> = picks.iter().map(|&k| (k / 7) % rows as u32).collect();
            let mut out = vec![f64::NAN; from.len()];
            var.edge_cost_row(2, 1, 0, (&from, &to), &mut out);
            for ((&c, &u), &v) in out.iter().zip(&from).zip(&to) {
                prop_assert_eq!(c.to_bits(), var.edge_cost(2, 1, 0, u, v).to_bits(), "{} -> {}", u, v);
            }
        }
    }
}
