//! Single-image retrieval metrics of an embedding: each location's image
//! descriptor queried against every map descriptor.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::localise::golden::{Descriptors, Metric, step_cost};
use crate::localise::simd;

/// Retrieval results of one embedding.
#[derive(Debug, Clone, PartialEq)]
pub struct EmbeddingMetrics {
    /// Number of locations N.
    pub n: usize,
    /// `ranks[i]` = 1 + the number of map tiles strictly closer to image `i`
    /// than its own tile.
    pub ranks: Vec<usize>,
    /// Matched distances `d(image_i, map_i)`.
    pub matched: Vec<f64>,
    /// Unmatched distances `d(image_i, map_j)`, one seeded random `j ≠ i` per `i`.
    pub unmatched: Vec<f64>,
}

/// One point of a precision–recall curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PrPoint {
    /// Distance threshold: a pair is called a match when `d ≤ threshold`.
    pub threshold: f64,
    /// TP / (TP + FP).
    pub precision: f64,
    /// TP / matched pairs.
    pub recall: f64,
}

impl EmbeddingMetrics {
    /// Computes ranks and the balanced matched/unmatched pairs.
    pub fn compute(image: &Descriptors, map: &Descriptors, seed: u64) -> EmbeddingMetrics {
        let n = image.rows().min(map.rows());
        let metric = Metric::Euclidean;
        // Whole rows of exact distances, vectorised over the map's columns
        // and bit-identical to `step_cost` (the route search's rows): the
        // N² single distances were most of `yah eval`'s time outside the
        // route search.
        let cols = (image.dim == map.dim).then(|| simd::map_columns(&map.data, map.dim));
        let ranks: Vec<usize> = (0..n)
            .into_par_iter()
            .map_init(Vec::new, |row, i| {
                let q = image.row(i);
                match &cols {
                    Some(cols) => {
                        row.clear();
                        row.resize(map.rows(), 0.0);
                        simd::euclid_exact_cols(q, cols, row);
                        let own = row[i];
                        1 + row[..n].iter().filter(|&&d| d < own).count()
                    }
                    None => {
                        let own = step_cost(metric, q, map.row(i));
                        1 + (0..n)
                            .filter(|&j| step_cost(metric, q, map.row(j)) < own)
                            .count()
                    }
                }
            })
            .collect();
        let matched = (0..n)
            .map(|i| step_cost(metric, image.row(i), map.row(i)))
            .collect();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let unmatched = (0..n)
            .map(|i| {
                // Uniform over j ≠ i.
                let mut j = rng.random_range(0..n.max(2) - 1);
                if j >= i {
                    j += 1;
                }
                step_cost(metric, image.row(i), map.row(j.min(n - 1)))
            })
            .collect();
        EmbeddingMetrics {
            n,
            ranks,
            matched,
            unmatched,
        }
    }

    /// Percentage of queries with rank ≤ `k`.
    pub fn top_k(&self, k: usize) -> f64 {
        100.0 * self.ranks.iter().filter(|&&r| r <= k).count() as f64 / self.n.max(1) as f64
    }

    /// Top-k% recall (the authors' definition): rank ≤ round(k/100 · N).
    pub fn top_pct(&self, k_pct: f64) -> f64 {
        self.top_k((k_pct / 100.0 * self.n as f64).round() as usize)
    }

    /// The recall curve at k = 0, 1, …, 100 %.
    pub fn recall_curve(&self) -> Vec<(f64, f64)> {
        (0..=100)
            .map(|k| (f64::from(k), self.top_pct(f64::from(k))))
            .collect()
    }

    /// The median rank.
    pub fn median_rank(&self) -> usize {
        let mut r = self.ranks.clone();
        r.sort_unstable();
        r.get(r.len() / 2).copied().unwrap_or(0)
    }

    /// Precision–recall over thresholds at every distinct pair distance
    /// (balanced: as many unmatched pairs as matched ones).
    pub fn precision_recall(&self) -> Vec<PrPoint> {
        let mut pairs: Vec<(f64, bool)> = self
            .matched
            .iter()
            .map(|&d| (d, true))
            .chain(self.unmatched.iter().map(|&d| (d, false)))
            .collect();
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let total = self.matched.len().max(1) as f64;
        let (mut tp, mut fp) = (0usize, 0usize);
        let mut out = Vec::new();
        for (i, &(d, m)) in pairs.iter().enumerate() {
            if m {
                tp += 1;
            } else {
                fp += 1;
            }
            // Emit once per distinct threshold.
            if pairs.get(i + 1).is_none_or(|p| p.0 > d) {
                out.push(PrPoint {
                    threshold: d,
                    precision: tp as f64 / (tp + fp) as f64,
                    recall: tp as f64 / total,
                });
            }
        }
        out
    }

    /// Average precision (area under the PR curve, step-wise).
    pub fn average_precision(&self) -> f64 {
        let mut prev_r = 0.0;
        let mut ap = 0.0;
        for p in self.precision_recall() {
            ap += (p.recall - prev_r) * p.precision;
            prev_r = p.recall;
        }
        ap
    }

    /// Histograms of matched and unmatched distances over `bins` equal bins
    /// on [0, max distance]: (bin lower edges, matched counts, unmatched counts).
    pub fn histograms(&self, bins: usize) -> (Vec<f64>, Vec<usize>, Vec<usize>) {
        let max = self
            .matched
            .iter()
            .chain(&self.unmatched)
            .fold(0.0f64, |a, &b| a.max(b));
        let width = if max > 0.0 { max / bins as f64 } else { 1.0 };
        let count = |v: &[f64]| {
            let mut h = vec![0usize; bins];
            for &d in v {
                h[((d / width) as usize).min(bins - 1)] += 1;
            }
            h
        };
        let edges = (0..bins).map(|b| b as f64 * width).collect();
        (edges, count(&self.matched), count(&self.unmatched))
    }
}
