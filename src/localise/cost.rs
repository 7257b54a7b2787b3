//! Step-cost models: how a query step is scored against each map location.

use super::golden::FeaturePair;
use super::search::CostModel;

/// One descriptor pair: Euclidean (ES) or Hamming (BSD) distance between the
/// query's image descriptor and each map descriptor. The authors' method.
pub struct DescriptorCost<'a> {
    /// The descriptors.
    pub features: &'a FeaturePair,
}

impl CostModel for DescriptorCost<'_> {
    fn cost(&self, _step: usize, q: u32, v: u32) -> f64 {
        self.features.cost(q, v)
    }
}

/// Several descriptor pairs, each divided by its own scale and summed:
/// `Σ_k d_k(q, v) / σ_k`, where `σ_k` is the mean distance of pair `k`
/// between a query and the map (so each term is unit-free and no weight is
/// tuned). Used to fuse S1 and S2 map descriptors.
pub struct FusedCost<'a> {
    /// The descriptor pairs.
    pub parts: Vec<&'a FeaturePair>,
    /// Per-pair divisors.
    pub scales: Vec<f64>,
}

impl<'a> FusedCost<'a> {
    /// Fuses `parts`, each normalised by its mean query-to-map distance
    /// (estimated on a fixed, evenly spaced sample of query locations).
    pub fn new(parts: Vec<&'a FeaturePair>) -> Self {
        let mut row = Vec::new();
        let scales = parts
            .iter()
            .map(|p| {
                let n = p.image.rows();
                let step = (n / 64).max(1);
                let (mut sum, mut count) = (0.0, 0usize);
                for q in (0..n).step_by(step) {
                    p.cost_row(q as u32, &mut row);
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
        FusedCost { parts, scales }
    }
}

impl CostModel for FusedCost<'_> {
    fn cost(&self, _step: usize, q: u32, v: u32) -> f64 {
        self.parts
            .iter()
            .zip(&self.scales)
            .map(|(p, s)| p.cost(q, v) / s)
            .sum()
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
}
