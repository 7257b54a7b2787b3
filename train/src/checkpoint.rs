//! Checkpoints: one safetensors file with the model, the Adam moments and
//! the run position, written atomically.
//!
//! Tensor names: `model.<variable>` (every variable, running BN statistics
//! included), `adam.m.<i>` and `adam.v.<i>` (the i-th trainable variable, in
//! creation order), and `state` = int64 `[step, epochs_done, adam_t, seed]`.

use std::path::Path;

use rayon::prelude::*;
use tch::{Device, Kind, Tensor, nn};

use super::TrainError;

/// The run position saved with the weights.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RunState {
    /// Optimiser steps taken.
    pub step: u64,
    /// Epochs finished.
    pub epochs_done: usize,
    /// Adam's bias-correction step count.
    pub adam_t: u64,
    /// The run's seed.
    pub seed: u64,
}

/// Adam (Kingma & Ba) with the state kept here, so checkpoints hold it.
///
/// The update of parameter p with gradient g at step t is
///
/// ```text
/// m ← β1·m + (1 − β1)·g
/// v ← β2·v + (1 − β2)·g²
/// p ← p − lr · (m / (1 − β1^t)) / (√(v / (1 − β2^t)) + ε)
/// ```
///
/// On the CPU, for contiguous f32 tensors (the usual case), each parameter
/// is updated in one fused pass over its raw data, split across the rayon
/// pool; otherwise (CUDA, other kinds, odd strides) by in-place tensor ops.
/// Both compute the formula above in f32 and agree to rounding.
#[derive(Debug)]
pub struct Adam {
    /// β1 (paper: 0.5).
    pub beta1: f64,
    /// β2.
    pub beta2: f64,
    /// ε.
    pub eps: f64,
    /// Steps taken.
    pub t: u64,
    m: Vec<Tensor>,
    v: Vec<Tensor>,
}

/// Elements per rayon task of the fused update. Large, so that the pool
/// (shared with the batch loader) sees few tasks and each one streams a
/// megabyte of every array; small parameters are one task each.
const FUSED_CHUNK: usize = 1 << 18;

/// The step's scalars, in f32 as the tensor ops would use them.
#[derive(Debug, Clone, Copy)]
struct Coeffs {
    beta1: f32,
    one_minus_beta1: f32,
    beta2: f32,
    one_minus_beta2: f32,
    bc1: f32,
    bc2: f32,
    eps: f32,
    lr: f32,
}

/// The fused update of one chunk: a single pass over p, g, m and v.
fn fused_chunk(c: Coeffs, p: &mut [f32], g: &[f32], m: &mut [f32], v: &mut [f32]) {
    let n = p.len();
    // Equal lengths up front let the compiler drop the bounds checks and
    // vectorise the loop.
    let (g, m, v) = (&g[..n], &mut m[..n], &mut v[..n]);
    for i in 0..n {
        let gi = g[i];
        let mi = m[i] * c.beta1 + gi * c.one_minus_beta1;
        let vi = v[i] * c.beta2 + gi * gi * c.one_minus_beta2;
        m[i] = mi;
        v[i] = vi;
        p[i] -= (mi / c.bc1) / ((vi / c.bc2).sqrt() + c.eps) * c.lr;
    }
}

/// Whether `t` is a CPU f32 tensor with `numel` elements laid out densely.
fn is_dense_cpu_f32(t: &Tensor, numel: usize) -> bool {
    t.defined()
        && t.device() == Device::Cpu
        && t.kind() == Kind::Float
        && t.is_contiguous()
        && t.numel() == numel
}

/// One task of the fused update: matching runs of p, g, m and v.
type Chunk<'a> = (&'a mut [f32], &'a [f32], &'a mut [f32], &'a mut [f32]);

/// The fused update of every parameter of `params` (p, g, m, v); each one
/// must pass [`is_dense_cpu_f32`] with p's element count, and the four
/// tensors of a parameter must not overlap.
fn fused_step(c: Coeffs, params: &[(&Tensor, Tensor, &Tensor, &Tensor)]) {
    let mut work: Vec<Chunk> = Vec::new();
    for (p, g, m, v) in params {
        let n = p.numel();
        if n == 0 {
            continue;
        }
        let ptrs = [p, g, m, v].map(|t| t.data_ptr() as *mut f32);
        assert!(
            [p, g, m, v].iter().all(|t| is_dense_cpu_f32(t, n)),
            "fused Adam needs dense CPU f32 tensors"
        );
        // No two of the four may overlap (each is n elements, dense).
        for i in 0..4 {
            for j in i + 1..4 {
                let (a, b) = (ptrs[i] as usize, ptrs[j] as usize);
                assert!(
                    a.abs_diff(b) >= n * 4,
                    "fused Adam: parameter, gradient and moments overlap"
                );
            }
        }
        // SAFETY: each pointer is the first element of a dense CPU f32
        // tensor of exactly n elements (checked above), the four ranges are
        // disjoint (checked above), and the tensors outlive `work` (they
        // are borrowed from `params`; the gradient is held there). Nothing
        // else touches them during the step: it runs on the caller's
        // thread between backward and the next forward.
        let (ps, gs, ms, vs) = unsafe {
            (
                std::slice::from_raw_parts_mut(ptrs[0], n),
                std::slice::from_raw_parts(ptrs[1] as *const f32, n),
                std::slice::from_raw_parts_mut(ptrs[2], n),
                std::slice::from_raw_parts_mut(ptrs[3], n),
            )
        };
        work.extend(
            ps.chunks_mut(FUSED_CHUNK)
                .zip(gs.chunks(FUSED_CHUNK))
                .zip(ms.chunks_mut(FUSED_CHUNK))
                .zip(vs.chunks_mut(FUSED_CHUNK))
                .map(|(((p, g), m), v)| (p, g, m, v)),
        );
    }
    work.into_par_iter()
        .for_each(|(p, g, m, v)| fused_chunk(c, p, g, m, v));
}

/// The step's scalars for the tensor-op path (in f64, as tensor-op
/// scalars are given).
#[derive(Debug, Clone, Copy)]
struct Hyper {
    beta1: f64,
    beta2: f64,
    eps: f64,
    lr: f64,
    bc1: f64,
    bc2: f64,
}

/// The same update by in-place tensor ops (any device, kind or layout,
/// e.g. CUDA): eight passes and two temporaries per parameter.
fn tensor_ops_step(h: Hyper, p: &Tensor, g: &Tensor, m: &Tensor, v: &Tensor) {
    let Hyper { lr, bc1, bc2, .. } = h;
    let _ = m.shallow_clone().lerp_(g, 1.0 - h.beta1);
    let _ = v.shallow_clone().lerp_(&g.square(), 1.0 - h.beta2);
    if lr == 0.0 {
        return; // the moments still advance; p stays
    }
    // p − lr·(m/bc1)/d = p + m / (d·(−bc1/lr)), d = √(v/bc2) + ε.
    let mut d = v / bc2;
    let _ = d.sqrt_().g_add_scalar_(h.eps).g_mul_scalar_(-bc1 / lr);
    let _ = p.shallow_clone().addcdiv_(m, &d);
}

impl Adam {
    /// Fresh moments for `vars`.
    pub fn new(vars: &[Tensor], beta1: f64) -> Self {
        Adam {
            beta1,
            beta2: 0.999,
            eps: 1e-8,
            t: 0,
            m: vars.iter().map(|v| v.zeros_like()).collect(),
            v: vars.iter().map(|v| v.zeros_like()).collect(),
        }
    }

    /// One update of `vars` from their gradients at learning rate `lr`
    /// (variables without a gradient are left as they are).
    pub fn step(&mut self, vars: &[Tensor], lr: f64) {
        self.step_with(vars, lr, true);
    }

    /// [`Adam::step`], with the fused CPU path allowed or not (tests).
    fn step_with(&mut self, vars: &[Tensor], lr: f64, allow_fused: bool) {
        self.t += 1;
        let bc1 = 1.0 - self.beta1.powi(self.t as i32);
        let bc2 = 1.0 - self.beta2.powi(self.t as i32);
        let c = Coeffs {
            beta1: self.beta1 as f32,
            one_minus_beta1: (1.0 - self.beta1) as f32,
            beta2: self.beta2 as f32,
            one_minus_beta2: (1.0 - self.beta2) as f32,
            bc1: bc1 as f32,
            bc2: bc2 as f32,
            eps: self.eps as f32,
            lr: lr as f32,
        };
        let h = Hyper {
            beta1: self.beta1,
            beta2: self.beta2,
            eps: self.eps,
            lr,
            bc1,
            bc2,
        };
        tch::no_grad(|| {
            let mut fused = Vec::new();
            for ((p, m), v) in vars.iter().zip(&self.m).zip(&self.v) {
                let g = p.grad();
                if !g.defined() {
                    continue;
                }
                let n = p.numel();
                if allow_fused && [p, &g, m, v].iter().all(|t| is_dense_cpu_f32(t, n)) {
                    fused.push((p, g, m, v));
                } else {
                    tensor_ops_step(h, p, &g, m, v);
                }
            }
            fused_step(c, &fused);
        });
    }
}

/// Clears the gradients of `vars`.
pub fn zero_grad(vars: &[Tensor]) {
    for v in vars {
        let mut g = v.grad();
        if g.defined() {
            let _ = g.detach_().zero_();
        }
    }
}

/// Writes a checkpoint atomically (a temporary file beside it, renamed).
pub fn save(
    path: &Path,
    vs: &nn::VarStore,
    adam: &Adam,
    state: RunState,
) -> Result<(), TrainError> {
    let mut named: Vec<(String, Tensor)> = vs
        .variables()
        .into_iter()
        .map(|(k, t)| (format!("model.{k}"), t.to_device(Device::Cpu)))
        .collect();
    for (i, (m, v)) in adam.m.iter().zip(&adam.v).enumerate() {
        named.push((format!("adam.m.{i:05}"), m.to_device(Device::Cpu)));
        named.push((format!("adam.v.{i:05}"), v.to_device(Device::Cpu)));
    }
    let s = [
        state.step as i64,
        state.epochs_done as i64,
        state.adam_t as i64,
        state.seed as i64,
    ];
    named.push(("state".into(), Tensor::from_slice(&s)));
    // Sorted names: the same weights give the same bytes.
    named.sort_by(|a, b| a.0.cmp(&b.0));
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(|e| yah::store::StoreError::io(dir, e))?;
    let tmp = dir.join(format!(
        ".yah-tmp-{}.safetensors",
        path.file_name().and_then(|n| n.to_str()).unwrap_or("ckpt")
    ));
    Tensor::write_safetensors(&named, &tmp)?;
    std::fs::rename(&tmp, path).map_err(|e| yah::store::StoreError::io(path, e))?;
    Ok(())
}

/// Loads a checkpoint into `vs` and `adam`; every model variable must be
/// present with its shape.
pub fn load(path: &Path, vs: &nn::VarStore, adam: &mut Adam) -> Result<RunState, TrainError> {
    let bad = |reason: String| TrainError::Checkpoint {
        path: path.to_path_buf(),
        reason,
    };
    let tensors =
        Tensor::read_safetensors(path).map_err(|e| bad(format!("{e}; is it a yah checkpoint?")))?;
    let mut by_name: std::collections::HashMap<String, Tensor> = tensors.into_iter().collect();
    let mut take = |name: &str, like: &Tensor| -> Result<Tensor, TrainError> {
        let t = by_name.remove(name).ok_or_else(|| {
            bad(format!(
                "no tensor `{name}`; was it written by another preset?"
            ))
        })?;
        if t.size() != like.size() {
            return Err(bad(format!(
                "`{name}` has shape {:?}, the model wants {:?}; was it written by another preset?",
                t.size(),
                like.size()
            )));
        }
        Ok(t)
    };
    let mut vars: Vec<(String, Tensor)> = vs.variables().into_iter().collect();
    vars.sort_by(|a, b| a.0.cmp(&b.0));
    tch::no_grad(|| -> Result<(), TrainError> {
        for (name, var) in &vars {
            let t = take(&format!("model.{name}"), var)?;
            var.shallow_clone().copy_(&t);
        }
        for (i, (m, v)) in adam.m.iter_mut().zip(adam.v.iter_mut()).enumerate() {
            let tm = take(&format!("adam.m.{i:05}"), m)?;
            let tv = take(&format!("adam.v.{i:05}"), v)?;
            m.copy_(&tm);
            v.copy_(&tv);
        }
        Ok(())
    })?;
    let s = by_name
        .remove("state")
        .ok_or_else(|| bad("no `state` tensor".into()))?;
    let s: Vec<i64> = Vec::try_from(s.to_kind(Kind::Int64).flatten(0, -1))?;
    if s.len() != 4 {
        return Err(bad(format!("`state` has {} values, expected 4", s.len())));
    }
    adam.t = s[2] as u64;
    Ok(RunState {
        step: s[0] as u64,
        epochs_done: s[1] as usize,
        adam_t: s[2] as u64,
        seed: s[3] as u64,
    })
}

/// Loads only the model variables of a checkpoint (for `yah embed`).
pub fn load_model(path: &Path, vs: &nn::VarStore) -> Result<RunState, TrainError> {
    let mut adam = Adam::new(&[], 0.5);
    load(path, vs, &mut adam)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn values(t: &Tensor) -> Vec<f64> {
        Vec::<f64>::try_from(t.detach().to_kind(Kind::Double).contiguous().view(-1)).unwrap()
    }

    /// `got` is within 1e-6 of `want`, relative to each value or to the
    /// tensor's RMS (values near zero after a cancellation).
    fn assert_close(got: &[f64], want: &[f64], what: &str) {
        assert_eq!(got.len(), want.len());
        let rms = (want.iter().map(|w| w * w).sum::<f64>() / want.len() as f64).sqrt();
        for (i, (g, w)) in got.iter().zip(want).enumerate() {
            assert!(
                (g - w).abs() <= 1e-6 * (w.abs() + rms),
                "{what}[{i}]: {g} vs {w}"
            );
        }
    }

    /// Fused and tensor-op Adam against the formula, evaluated in f64, over
    /// several steps and a decaying learning rate; also a transposed
    /// (non-contiguous) parameter, which always takes the tensor-op path.
    #[test]
    fn fused_adam_matches_the_formula_and_the_tensor_op_path() {
        tch::manual_seed(11);
        let shapes: [&[i64]; 4] = [
            &[7],
            &[16, 3, 3, 3],
            &[2 * FUSED_CHUNK as i64 + 13],
            &[5, 4],
        ];
        let init: Vec<Tensor> = shapes
            .iter()
            .map(|s| Tensor::randn(*s, (Kind::Float, Device::Cpu)))
            .collect();
        let leaf = |t: &Tensor, i: usize| {
            let t = if i == 3 {
                t.tr().contiguous().tr()
            } else {
                t.copy()
            };
            t.set_requires_grad(true)
        };
        let fused_p: Vec<Tensor> = init.iter().enumerate().map(|(i, t)| leaf(t, i)).collect();
        let ops_p: Vec<Tensor> = init.iter().enumerate().map(|(i, t)| leaf(t, i)).collect();
        assert!(!fused_p[3].is_contiguous());
        let mut fused = Adam::new(&fused_p, 0.5);
        let mut ops = Adam::new(&ops_p, 0.5);
        let mut p: Vec<Vec<f64>> = init.iter().map(values).collect();
        let mut m: Vec<Vec<f64>> = p.iter().map(|x| vec![0.0; x.len()]).collect();
        let mut v = m.clone();
        let (b1, b2, eps) = (0.5f64, 0.999f64, 1e-8f64);
        for t in 1..=6u64 {
            let lr = 0.05 / t as f64;
            let grads: Vec<Tensor> = shapes
                .iter()
                .map(|s| Tensor::randn(*s, (Kind::Float, Device::Cpu)))
                .collect();
            for params in [&fused_p, &ops_p] {
                zero_grad(params);
                let loss: Tensor = params
                    .iter()
                    .zip(&grads)
                    .map(|(p, g)| (p * g).sum(Kind::Float))
                    .sum();
                loss.backward(); // each gradient is exactly `g`
            }
            // The dense parameters do take the fused path.
            for (i, q) in fused_p.iter().enumerate() {
                let dense = [q, &q.grad(), &fused.m[i], &fused.v[i]]
                    .iter()
                    .all(|x| is_dense_cpu_f32(x, q.numel()));
                assert_eq!(dense, i != 3, "parameter {i}");
            }
            fused.step_with(&fused_p, lr, true);
            ops.step_with(&ops_p, lr, false);
            let (bc1, bc2) = (1.0 - b1.powi(t as i32), 1.0 - b2.powi(t as i32));
            for (k, g) in grads.iter().enumerate() {
                for (j, g) in values(g).into_iter().enumerate() {
                    m[k][j] = b1 * m[k][j] + (1.0 - b1) * g;
                    v[k][j] = b2 * v[k][j] + (1.0 - b2) * g * g;
                    p[k][j] -= lr * (m[k][j] / bc1) / ((v[k][j] / bc2).sqrt() + eps);
                }
            }
            for k in 0..shapes.len() {
                for (name, a) in [("fused", &fused), ("tensor ops", &ops)] {
                    let params = if name == "fused" { &fused_p } else { &ops_p };
                    assert_close(&values(&params[k]), &p[k], &format!("{name} p{k} step {t}"));
                    assert_close(&values(&a.m[k]), &m[k], &format!("{name} m{k} step {t}"));
                    assert_close(&values(&a.v[k]), &v[k], &format!("{name} v{k} step {t}"));
                }
                let (fp, op) = (values(&fused_p[k]), values(&ops_p[k]));
                assert_close(&fp, &op, &format!("fused vs tensor ops p{k} step {t}"));
            }
        }
        assert_eq!((fused.t, ops.t), (6, 6));
    }
}
