//! Checkpoints: one safetensors file with the model, the Adam moments and
//! the run position, written atomically.
//!
//! Tensor names: `model.<variable>` (every variable, running BN statistics
//! included), `adam.m.<i>` and `adam.v.<i>` (the i-th trainable variable, in
//! creation order), and `state` = int64 `[step, epochs_done, adam_t, seed]`.

use std::path::Path;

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

    /// One update of `vars` from their gradients at learning rate `lr`.
    pub fn step(&mut self, vars: &[Tensor], lr: f64) {
        self.t += 1;
        let bc1 = 1.0 - self.beta1.powi(self.t as i32);
        let bc2 = 1.0 - self.beta2.powi(self.t as i32);
        tch::no_grad(|| {
            for ((p, m), v) in vars.iter().zip(&mut self.m).zip(&mut self.v) {
                let g = p.grad();
                if !g.defined() {
                    continue;
                }
                let m_new = &*m * self.beta1 + &g * (1.0 - self.beta1);
                let v_new = &*v * self.beta2 + g.square() * (1.0 - self.beta2);
                m.copy_(&m_new);
                v.copy_(&v_new);
                let update = (&m_new / bc1) / ((&v_new / bc2).sqrt() + self.eps) * lr;
                let mut p = p.shallow_clone();
                p -= update;
            }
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
    std::fs::create_dir_all(dir).map_err(|e| crate::store::StoreError::io(dir, e))?;
    let tmp = dir.join(format!(
        ".yah-tmp-{}.safetensors",
        path.file_name().and_then(|n| n.to_str()).unwrap_or("ckpt")
    ));
    Tensor::write_safetensors(&named, &tmp)?;
    std::fs::rename(&tmp, path).map_err(|e| crate::store::StoreError::io(path, e))?;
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
