//! Step-cost models: how a query step is scored against each map location.

use super::golden::{FeaturePair, Metric};
use super::search::{CostModel, RowBounds};
use super::simd;

/// One descriptor pair: Euclidean (ES) or Hamming (BSD) distance between the
/// query's image descriptor and each map descriptor. The authors' method.
pub struct DescriptorCost<'a> {
    /// The descriptors.
    pub features: &'a FeaturePair,
    /// The map descriptors as columns ([`simd::map_columns`]): whole rows
    /// (the tree engine's early steps) are then vectorised and need no
    /// transposition of their own. Empty if the two sides' dimensions differ.
    columns: Vec<f32>,
    /// Per query location, the first with the same image descriptor
    /// ([`CostModel::query_class`]).
    classes: Vec<u32>,
}

impl<'a> DescriptorCost<'a> {
    /// The cost model of `features`.
    pub fn new(features: &'a FeaturePair) -> Self {
        let columns = if features.image.dim == features.map.dim {
            simd::map_columns(&features.map.data, features.map.dim)
        } else {
            Vec::new()
        };
        let classes = first_of_equal((0..features.image.rows()).map(|q| {
            let row = features.image.row(q);
            row.iter().map(|x| x.to_bits()).collect::<Vec<u32>>()
        }));
        DescriptorCost {
            features,
            columns,
            classes,
        }
    }
}

/// For each key in order, the index of the first equal one.
fn first_of_equal<K: std::hash::Hash + Eq>(keys: impl Iterator<Item = K>) -> Vec<u32> {
    let mut first = std::collections::HashMap::new();
    keys.enumerate()
        .map(|(i, k)| *first.entry(k).or_insert(i as u32))
        .collect()
}

impl CostModel for DescriptorCost<'_> {
    fn cost(&self, _step: usize, q: u32, v: u32) -> f64 {
        self.features.cost(q, v)
    }

    fn step_free(&self) -> bool {
        true
    }

    fn query_class(&self, q: u32) -> u32 {
        self.classes.get(q as usize).copied().unwrap_or(q)
    }

    fn cost_row(&self, _step: usize, q: u32, out: &mut Vec<f64>, n: usize) {
        if self.columns.is_empty() {
            self.features.cost_row(q, out);
        } else {
            // (No clearing first: the kernels write every value.)
            out.resize(self.features.map.rows(), 0.0);
            let x = self.features.image.row(q as usize);
            match self.features.metric {
                Metric::Euclidean => simd::euclid_exact_cols(x, &self.columns, out),
                Metric::Hamming => simd::hamming_exact_cols(x, &self.columns, out),
            }
        }
        debug_assert_eq!(out.len(), n);
    }

    fn costs(&self, _step: usize, q: u32, locs: &[u32], out: &mut [f64]) {
        self.features.costs(q, locs, out);
    }

    fn bounds<'s>(&'s self, order: &[u32]) -> Box<dyn RowBounds + 's> {
        pair_bounds(self.features, order)
    }
}

/// Fast row bounds of one descriptor pair: [`simd::EuclidRows`] or
/// [`simd::HammingRows`] (exact), else exact costs.
fn pair_bounds<'s>(f: &'s FeaturePair, order: &[u32]) -> Box<dyn RowBounds + 's> {
    match f.metric {
        Metric::Euclidean => Box::new(simd::EuclidRows::new(&f.image, &f.map, order)),
        Metric::Hamming => match simd::HammingRows::new(&f.image, &f.map, order) {
            Some(h) => Box::new(h),
            None => Box::new(ExactPairRows {
                pair: f,
                order: order.to_vec(),
            }),
        },
    }
}

/// Exact costs of one pair as row bounds (rounded down to `f32`).
struct ExactPairRows<'a> {
    pair: &'a FeaturePair,
    order: Vec<u32>,
}

impl RowBounds for ExactPairRows<'_> {
    fn row(&self, _step: usize, q: u32, out: &mut [f32]) {
        for (o, &v) in out.iter_mut().zip(&self.order) {
            *o = super::search::down_f32(self.pair.cost(q, v));
        }
    }

    fn step_free(&self) -> bool {
        true
    }
}

/// Several descriptor pairs, each weighed by its own scale and summed:
/// `Σ_k d_k(q, v) · w_k`, `w_k = 1 / σ_k`, where `σ_k` is the mean distance
/// of pair `k` between a query and the map (so each term is unit-free and
/// no weight is tuned). Used to fuse S1 and S2 map descriptors. (A product
/// rather than a quotient: with a square root per term, divisions kept the
/// CPU's divider busy for as long as the distances took to sum.)
///
/// A Euclidean `d_k` is the `f32` root of [`simd::fused_sq`], the distance
/// summed in `f32`: this localiser is yah's own, and `f32` kernels do
/// about twice the work per instruction of the authors' `f64` sums (on
/// Union Square, `--method fused --turns 30` took 248 → 205 ms on one
/// thread with the whole rows alone in `f32`). A Hamming `d_k` is the
/// authors' count, exact either way.
pub struct FusedCost<'a> {
    /// The descriptor pairs.
    pub parts: Vec<&'a FeaturePair>,
    /// Per-pair scales `σ_k`.
    pub scales: Vec<f64>,
    /// Per-pair weights `1 / σ_k`.
    weights: Vec<f64>,
    /// Each pair's cost model, for whole rows ([`CostModel::cost_row`]).
    rows: Vec<DescriptorCost<'a>>,
    /// Per query location, the first whose descriptors are all the same
    /// ([`CostModel::query_class`]).
    classes: Vec<u32>,
}

impl<'a> FusedCost<'a> {
    /// Fuses `parts`, each normalised by its mean query-to-map distance
    /// (estimated on a fixed, evenly spaced sample of query locations).
    pub fn new(parts: Vec<&'a FeaturePair>) -> Self {
        let mut row = Vec::new();
        let rows: Vec<DescriptorCost<'a>> = parts.iter().map(|p| DescriptorCost::new(p)).collect();
        let scales: Vec<f64> = parts
            .iter()
            .zip(&rows)
            .map(|(p, rows)| {
                let n = p.image.rows();
                let step = (n / 64).max(1);
                let (mut sum, mut count) = (0.0, 0usize);
                for q in (0..n).step_by(step) {
                    rows.cost_row(0, q as u32, &mut row, p.map.rows());
                    sum += row.iter().sum::<f64>();
                    count += row.len();
                }
                if count == 0 || sum == 0.0 {
                    1.0
                } else {
                    sum / count as f64
                }
            })
            .collect();
        let queries = parts.iter().map(|p| p.image.rows()).min().unwrap_or(0);
        let classes = first_of_equal(
            (0..queries as u32)
                .map(|q| rows.iter().map(|r| r.query_class(q)).collect::<Vec<u32>>()),
        );
        let weights = scales.iter().map(|s| 1.0 / s).collect();
        FusedCost {
            parts,
            scales,
            weights,
            rows,
            classes,
        }
    }
}

impl FusedCost<'_> {
    /// Query location `q`'s parts for the fused kernels
    /// ([`simd::fused_euclid_exact_cols`] and its gathering copy), each
    /// part's map from `map(k)`; `None` unless every pair is Euclidean with
    /// map columns (equal dimensions on both sides).
    fn euclid_parts<'s>(
        &'s self,
        q: u32,
        map: impl Fn(usize) -> &'s [f32],
    ) -> Option<Vec<simd::FusedPart<'s>>> {
        let fast = !self.parts.is_empty()
            && self
                .parts
                .iter()
                .zip(&self.rows)
                .all(|(p, r)| p.metric == Metric::Euclidean && !r.columns.is_empty());
        fast.then(|| {
            self.parts
                .iter()
                .zip(&self.weights)
                .enumerate()
                .map(|(k, (p, &weight))| simd::FusedPart {
                    x: p.image.row(q as usize),
                    map: map(k),
                    weight,
                })
                .collect()
        })
    }

    /// Pair `k`'s whole row of terms ([`fused_part`]) for query location
    /// `q` into `out` (`n` values): one part of the fused kernel (weight 1,
    /// so the same bits) where the pair has map columns.
    fn part_row(&self, k: usize, step: usize, q: u32, out: &mut Vec<f64>, n: usize) {
        let (p, rows) = (self.parts[k], &self.rows[k]);
        if p.metric != Metric::Euclidean {
            rows.cost_row(step, q, out, n);
        } else if rows.columns.is_empty() {
            out.clear();
            out.extend((0..n as u32).map(|v| fused_part(p, q, v)));
        } else {
            out.resize(n, 0.0);
            let part = simd::FusedPart {
                x: p.image.row(q as usize),
                map: &rows.columns,
                weight: 1.0,
            };
            simd::fused_euclid_exact_cols(&[part], out);
        }
    }

    /// Fuses `len` costs of every pair, each pair's written by `part(k,
    /// buffer)`, into `out`: weighed and summed in [`CostModel::cost`]'s
    /// order. The sum starts from the first term itself, which is what
    /// `Sum`'s `+0.0` or `−0.0` start gives too, since no distance is
    /// `−0.0`; a property test holds the two bit for bit.
    fn fuse(&self, out: &mut Vec<f64>, len: usize, mut part: impl FnMut(usize, &mut Vec<f64>)) {
        if self.parts.is_empty() {
            out.clear();
            out.resize(len, std::iter::empty::<f64>().sum());
            return;
        }
        part(0, out);
        let w0 = self.weights[0];
        for o in out.iter_mut() {
            *o *= w0;
        }
        let mut buf = Vec::new();
        for (k, &w) in self.weights.iter().enumerate().skip(1) {
            part(k, &mut buf);
            for (o, &x) in out.iter_mut().zip(&buf) {
                *o += x * w;
            }
        }
    }
}

/// Pair `p`'s term of a fused cost ([`FusedCost`]) between query location
/// `q` and map location `v`.
fn fused_part(p: &FeaturePair, q: u32, v: u32) -> f64 {
    match p.metric {
        Metric::Euclidean if p.image.dim == p.map.dim => {
            let (x, y) = (p.image.row(q as usize), p.map.row(v as usize));
            f64::from(simd::fused_sq(x, y).sqrt())
        }
        _ => p.cost(q, v),
    }
}

impl CostModel for FusedCost<'_> {
    fn cost(&self, _step: usize, q: u32, v: u32) -> f64 {
        self.parts
            .iter()
            .zip(&self.weights)
            .map(|(p, w)| fused_part(p, q, v) * w)
            .sum()
    }

    fn step_free(&self) -> bool {
        true
    }

    fn query_class(&self, q: u32) -> u32 {
        self.classes.get(q as usize).copied().unwrap_or(q)
    }

    /// Each pair's whole exact row (vectorised, bit-identical to its single
    /// costs), fused as in [`Self::cost`] ([`FusedCost::fuse`]): the tree
    /// engine scores whole rows at its dense steps, and one location at a
    /// time took about twice as long under the hard turn constraint.
    fn cost_row(&self, step: usize, q: u32, out: &mut Vec<f64>, n: usize) {
        if let Some(parts) = self.euclid_parts(q, |k| &self.rows[k].columns) {
            // (No clearing first: the kernel writes every value.)
            out.resize(n, 0.0);
            simd::fused_euclid_exact_cols(&parts, out);
            return;
        }
        self.fuse(out, n, |k, part| self.part_row(k, step, q, part, n));
    }

    /// Each pair's costs together ([`FeaturePair::costs`]), fused as in
    /// [`Self::cost`].
    fn costs(&self, _step: usize, q: u32, locs: &[u32], out: &mut [f64]) {
        if let Some(parts) = self.euclid_parts(q, |k| &self.parts[k].map.data) {
            simd::fused_euclid_exact_gather(&parts, locs, out);
            return;
        }
        let mut sum = Vec::new();
        self.fuse(&mut sum, locs.len(), |k, part| {
            part.clear();
            part.extend(locs.iter().map(|&v| fused_part(self.parts[k], q, v)));
        });
        out.copy_from_slice(&sum);
    }

    fn bounds<'s>(&'s self, order: &[u32]) -> Box<dyn RowBounds + 's> {
        Box::new(FusedRows {
            parts: self.parts.iter().map(|p| pair_bounds(p, order)).collect(),
            scales: self.scales.clone(),
            dims: self.parts.iter().map(|p| p.image.dim).collect(),
        })
    }
}

thread_local! {
    /// [`FusedRows::rows`]' scratch row for the parts after the first.
    static FUSED_PART: std::cell::RefCell<Vec<f32>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Row bounds of a fused cost: the parts' bounds, weighed and summed in
/// `f32` with a relative margin for the roundings.
struct FusedRows<'a> {
    parts: Vec<Box<dyn RowBounds + 'a>>,
    scales: Vec<f64>,
    /// The pairs' dimensions.
    dims: Vec<usize>,
}

impl RowBounds for FusedRows<'_> {
    fn row(&self, step: usize, q: u32, out: &mut [f32]) {
        self.rows(step, &[q], out);
    }

    fn rows(&self, step: usize, qs: &[u32], out: &mut [f32]) {
        // (And the `f32` sums of the Euclidean terms ([`simd::fused_sq`]):
        // each loses under `(dim + 2) · 2⁻²⁴` of the squared distance, so
        // at most half that of a distance.)
        let dim = self.dims.iter().max().copied().unwrap_or(0) as f32;
        let shrink = 1.0 - 1e-6 * self.parts.len() as f32 - (dim + 2.0) * f32::EPSILON;
        // Every term is ≥ 0; each f32 step loses at most 2^-24 relative,
        // so (1 - 1e-6) per term keeps a lower bound for up to dozens of parts.
        let weight = |s: f64| (1.0 / s) as f32 * (1.0 - 1e-6);
        let last = self.parts.len().saturating_sub(1);
        // The first part's bounds go straight into `out`, the others through
        // a scratch row kept per thread: a fresh, zeroed one per call was
        // half the cost of the shared rows' preparation (a memset of 80 kB
        // per group of rows on Union Square).
        FUSED_PART.with_borrow_mut(|part| {
            for (k, (p, &s)) in self.parts.iter().zip(&self.scales).enumerate() {
                let w = weight(s);
                let scale = if k == last { shrink } else { 1.0 };
                if k == 0 {
                    p.rows(step, qs, out);
                    // (`0 + t`, as the sum from zero this replaces.)
                    for o in out.iter_mut() {
                        *o = (0.0 + o.max(0.0) * w) * scale;
                    }
                    continue;
                }
                part.resize(out.len(), 0.0);
                p.rows(step, qs, part);
                for (o, &x) in out.iter_mut().zip(part.iter()) {
                    *o = (*o + x.max(0.0) * w) * scale;
                }
            }
        });
        if self.parts.is_empty() {
            out.fill(0.0);
        }
    }

    fn step_free(&self) -> bool {
        self.parts.iter().all(|p| p.step_free())
    }
}

/// No descriptors at all: every step costs 0, so only the turn constraint
/// separates candidates (the turn-only baseline; ties resolve in the stable
/// generation order).
pub struct ZeroCost;

impl CostModel for ZeroCost {
    fn cost(&self, _step: usize, _q: u32, _v: u32) -> f64 {
        0.0
    }

    fn all_zero(&self) -> bool {
        true
    }

    fn bounds<'s>(&'s self, _order: &[u32]) -> Box<dyn RowBounds + 's> {
        Box::new(ZeroRows)
    }
}

struct ZeroRows;

impl RowBounds for ZeroRows {
    fn row(&self, _step: usize, _q: u32, out: &mut [f32]) {
        out.fill(0.0);
    }

    fn exact(&self) -> bool {
        true
    }

    fn step_free(&self) -> bool {
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::localise::golden::Descriptors;

    fn pair(image: &[f32], metric: Metric) -> FeaturePair {
        FeaturePair {
            name: "t".into(),
            image: Descriptors {
                dim: 2,
                data: image.to_vec(),
            },
            map: Descriptors {
                dim: 2,
                data: vec![0.0, 1.0, 1.0, 0.0],
            },
            metric,
        }
    }

    /// Costs at a list of locations are bit for bit the single costs, for
    /// Euclidean and Hamming pairs and their fusion.
    #[test]
    fn listed_costs_are_the_single_costs() {
        let image = [0.3, -1.5, 2.0, 0.25, 1.0, 0.0, -0.0, 7.5];
        let es = pair(&image, Metric::Euclidean);
        let bsd = pair(&image, Metric::Hamming);
        let (d_es, d_bsd) = (DescriptorCost::new(&es), DescriptorCost::new(&bsd));
        let fused = FusedCost::new(vec![&es, &bsd]);
        let locs: Vec<u32> = (0..19).map(|k| (k * 7 % 3) % 2).collect();
        for model in [&d_es as &dyn CostModel, &d_bsd, &fused] {
            for q in 0..4 {
                let mut out = vec![f64::NAN; locs.len()];
                model.costs(0, q, &locs, &mut out);
                for (&o, &v) in out.iter().zip(&locs) {
                    assert_eq!(o.to_bits(), model.cost(0, q, v).to_bits(), "q {q} v {v}");
                }
            }
        }
    }

    /// Query locations with bit-identical image descriptors share a class
    /// (its first member), and no others do: `−0.0` is not `+0.0`. A fused
    /// cost groups locations only where every part does.
    #[test]
    fn query_classes_group_identical_descriptors() {
        let a = pair(
            &[1.0, 0.0, 2.0, 2.0, 1.0, 0.0, -0.0, 0.0, 0.0, 0.0],
            Metric::Hamming,
        );
        let b = pair(
            &[5.0, 5.0, 5.0, 5.0, 5.0, 5.0, 7.0, 7.0, 7.0, 7.0],
            Metric::Euclidean,
        );
        let da = DescriptorCost::new(&a);
        let classes: Vec<u32> = (0..5).map(|q| da.query_class(q)).collect();
        assert_eq!(classes, [0, 1, 0, 3, 4]);
        let fused = FusedCost::new(vec![&a, &b]);
        let classes: Vec<u32> = (0..5).map(|q| fused.query_class(q)).collect();
        assert_eq!(classes, [0, 1, 0, 3, 4]);
        let db = DescriptorCost::new(&b);
        let classes: Vec<u32> = (0..5).map(|q| db.query_class(q)).collect();
        assert_eq!(classes, [0, 0, 0, 3, 3]);
        for q in 0..5 {
            for v in 0..2 {
                let c = fused.query_class(q);
                assert_eq!(fused.cost(0, q, v).to_bits(), fused.cost(0, c, v).to_bits());
            }
        }
    }
}
