//! The weighted soft-margin ranking loss, batch-all, four terms.
//!
//! J(a, p, n) = ln(1 + e^{α (d(a,p) − d(a,n))}) on non-squared Euclidean
//! distances. For a batch of tiles X and 4-images Y with location labels:
//!
//! 1. image→tile: anchor y_ik, positive x_il, negative x_jm (all k, l);
//! 2. tile→image: anchor x_ik, positive y_il, negative y_jm (all k, l);
//! 3. tile→tile: anchor x_ik, positive x_il (k ≠ l), negative x_jm;
//! 4. image→image: anchor y_ik, positive y_il (k ≠ l), negative y_jm;
//!
//! with i ≠ j. As in the authors' code, each term is the mean over its
//! valid triplets, and the loss is Σ λ_t · term_t.

use tch::{Kind, Tensor};

/// The loss settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SoftMarginLoss {
    /// α (paper: 0.2).
    pub alpha: f64,
    /// λ1..λ4 for image→tile, tile→image, tile→tile, image→image.
    pub lambdas: [f64; 4],
}

/// The loss and its four terms.
#[derive(Debug)]
pub struct LossTerms {
    /// Σ λ_t · term_t (scalar, differentiable).
    pub total: Tensor,
    /// The four unweighted terms, in λ order.
    pub terms: [f64; 4],
}

impl Default for SoftMarginLoss {
    fn default() -> Self {
        SoftMarginLoss {
            alpha: 0.2,
            lambdas: [1.0; 4],
        }
    }
}

/// Non-squared Euclidean distances `[n, m]` between rows of `a` and `b`.
/// Computed from differences (not the |a|²−2ab+|b|² expansion, which loses
/// precision on the radius-32 sphere); the 1e-12 keeps the gradient finite
/// at zero distance.
pub fn distances(a: &Tensor, b: &Tensor) -> Tensor {
    let diff = a.unsqueeze(1) - b.unsqueeze(0);
    (diff
        .square()
        .sum_dim_intlist([2i64].as_slice(), false, a.kind())
        + 1e-12)
        .sqrt()
}

impl SoftMarginLoss {
    /// Mean of J over the valid triplets of anchors `a` against candidates
    /// `c` (both labelled by `labels`); `same_set` excludes a = p.
    fn term(&self, a: &Tensor, c: &Tensor, labels: &Tensor, same_set: bool) -> Tensor {
        let d = distances(a, c);
        let n = labels.size()[0];
        let same = labels.unsqueeze(1).eq_tensor(&labels.unsqueeze(0));
        let mut pos = same.shallow_clone();
        if same_set {
            let eye = Tensor::eye(n, (Kind::Bool, labels.device()));
            pos = pos.logical_and(&eye.logical_not());
        }
        let neg = same.logical_not();
        // mask[a, p, n] = pos[a, p] ∧ neg[a, n]
        let mask = pos
            .unsqueeze(2)
            .logical_and(&neg.unsqueeze(1))
            .to_kind(a.kind());
        let j = ((d.unsqueeze(2) - d.unsqueeze(1)) * self.alpha).softplus();
        (j * &mask).sum(a.kind()) / mask.sum(a.kind()).clamp_min(1.0)
    }

    /// The loss of tile descriptors `tiles` and image descriptors `images`
    /// (`[n, d]` each, row r of both from the same augmentation) with
    /// location `labels` (`[n]`, int64).
    pub fn compute(&self, tiles: &Tensor, images: &Tensor, labels: &Tensor) -> LossTerms {
        let t = [
            self.term(images, tiles, labels, false),
            self.term(tiles, images, labels, false),
            self.term(tiles, tiles, labels, true),
            self.term(images, images, labels, true),
        ];
        let terms = [0, 1, 2, 3].map(|i| t[i].double_value(&[]));
        let total = t
            .iter()
            .zip(self.lambdas)
            .map(|(x, l)| x * l)
            .reduce(|a, b| a + b)
            .expect("four terms");
        LossTerms { total, terms }
    }
}
