//! The soft-margin ranking loss: a hand-computed value, a naive reference
//! on a batch with K > 1, and a finite-difference gradient check.

use tch::{Kind, Tensor};
use yah_train::loss::SoftMarginLoss;

fn t(rows: &[&[f64]]) -> Tensor {
    let flat: Vec<f64> = rows.iter().flat_map(|r| r.iter().copied()).collect();
    Tensor::from_slice(&flat).view([rows.len() as i64, -1])
}

fn j(d: f64) -> f64 {
    (1.0 + (0.2 * d).exp()).ln()
}

#[test]
fn hand_computed_value_two_locations_one_augmentation() {
    tch::set_num_threads(1);
    // 1-D descriptors. Location 0: tile 0, image 1. Location 1: tile 3, image 5.
    let tiles = t(&[&[0.0], &[3.0]]);
    let images = t(&[&[1.0], &[5.0]]);
    let labels = Tensor::from_slice(&[0i64, 1]);
    let l = SoftMarginLoss::default().compute(&tiles, &images, &labels);
    // image→tile: y0=1 (pos 1, neg 2), y1=5 (pos 2, neg 5).
    let t1 = (j(1.0 - 2.0) + j(2.0 - 5.0)) / 2.0;
    // tile→image: x0=0 (pos 1, neg 5), x1=3 (pos 2, neg 2).
    let t2 = (j(1.0 - 5.0) + j(2.0 - 2.0)) / 2.0;
    // With K = 1 there is no intra-domain positive (k ≠ l): terms 3, 4 are 0.
    assert!((t1 - 0.517_813).abs() < 1e-6, "t1 = {t1}");
    assert!((t2 - 0.532_124).abs() < 1e-6, "t2 = {t2}");
    let want = [t1, t2, 0.0, 0.0];
    for (got, want) in l.terms.iter().zip(want) {
        assert!(
            (got - want).abs() < 1e-6,
            "terms {:?}, want {want:?}",
            l.terms
        );
    }
    assert!((l.total.double_value(&[]) - (t1 + t2)).abs() < 1e-6);
}

/// The paper's sums written out with loops over i, j, k, l, m.
fn naive(x: &[Vec<f64>], y: &[Vec<f64>], lab: &[i64], lambdas: [f64; 4]) -> f64 {
    let d = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .map(|(p, q)| (p - q) * (p - q))
            .sum::<f64>()
            .sqrt()
    };
    let n = lab.len();
    let mut sums = [0.0; 4];
    let mut counts = [0.0; 4];
    for a in 0..n {
        for p in 0..n {
            for q in 0..n {
                if lab[a] != lab[p] || lab[a] == lab[q] {
                    continue;
                }
                let cross = [(&y, &x), (&x, &y)];
                for (t, (anc, cand)) in cross.iter().enumerate() {
                    sums[t] += j(d(&anc[a], &cand[p]) - d(&anc[a], &cand[q]));
                    counts[t] += 1.0;
                }
                if a != p {
                    for (t, set) in [(2, &x), (3, &y)] {
                        sums[t] += j(d(&set[a], &set[p]) - d(&set[a], &set[q]));
                        counts[t] += 1.0;
                    }
                }
            }
        }
    }
    (0..4).map(|t| lambdas[t] * sums[t] / counts[t]).sum()
}

fn random_batch(seed: i64, n: i64, dim: i64) -> (Tensor, Tensor) {
    tch::manual_seed(seed);
    let x = Tensor::randn([n, dim], (Kind::Double, tch::Device::Cpu)) * 4.0;
    let y = Tensor::randn([n, dim], (Kind::Double, tch::Device::Cpu)) * 4.0;
    (x, y)
}

fn rows(t: &Tensor) -> Vec<Vec<f64>> {
    let n = t.size()[0];
    (0..n)
        .map(|i| Vec::<f64>::try_from(t.get(i)).unwrap())
        .collect()
}

#[test]
fn matches_naive_sums_with_k_augmentations() {
    tch::set_num_threads(1);
    // 3 locations × K = 2, 4-D, unequal λ so each term is checked.
    let labels = [0i64, 0, 1, 1, 2, 2];
    let (x, y) = random_batch(7, 6, 4);
    let loss = SoftMarginLoss {
        alpha: 0.2,
        lambdas: [1.0, 0.5, 0.25, 2.0],
    };
    let got = loss
        .compute(&x, &y, &Tensor::from_slice(&labels))
        .total
        .double_value(&[]);
    let want = naive(&rows(&x), &rows(&y), &labels, loss.lambdas);
    assert!((got - want).abs() < 1e-9, "{got} vs {want}");
}

#[test]
fn gradient_matches_finite_differences() {
    tch::set_num_threads(1);
    let labels = Tensor::from_slice(&[0i64, 0, 1, 1, 2, 2]);
    let (x0, y0) = random_batch(11, 6, 3);
    let loss = SoftMarginLoss::default();
    let x = x0.copy().set_requires_grad(true);
    let y = y0.copy().set_requires_grad(true);
    loss.compute(&x, &y, &labels).total.backward();
    let (gx, gy) = (x.grad(), y.grad());
    let f = |x: &Tensor, y: &Tensor| loss.compute(x, y, &labels).total.double_value(&[]);
    let eps = 1e-6;
    let mut checked = 0;
    for (which, grad) in [(0, &gx), (1, &gy)] {
        for i in 0..6 {
            for k in 0..3 {
                let bump = |s: f64| {
                    let (mut xa, mut ya) = (x0.copy(), y0.copy());
                    let target = if which == 0 { &mut xa } else { &mut ya };
                    let v = target.double_value(&[i, k]);
                    let _ = target.get(i).get(k).fill_(v + s);
                    f(&xa, &ya)
                };
                let numeric = (bump(eps) - bump(-eps)) / (2.0 * eps);
                let analytic = grad.double_value(&[i, k]);
                assert!(
                    (numeric - analytic).abs() < 1e-6 * (1.0 + analytic.abs()),
                    "d/d{}[{i},{k}]: numeric {numeric}, analytic {analytic}",
                    ["x", "y"][which]
                );
                checked += 1;
            }
        }
    }
    assert_eq!(checked, 36);
    assert!(
        gx.abs().sum(Kind::Double).double_value(&[]) > 0.0,
        "gradient must not vanish"
    );
}
