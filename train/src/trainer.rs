//! The training run: split, schedule, steps, validation, checkpoints.
//!
//! Output directory layout:
//!
//! * `checkpoint-epochNN.safetensors` after each epoch, `last.safetensors`
//!   (the newest) and `model.safetensors` at the end (see
//!   [`super::checkpoint`] for the contents);
//! * `metrics.csv` (step, epoch, loss, lr, samples/s), `val.csv` (epoch,
//!   held-out top-1% recall, chance) and `loss.png`.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use tch::{Device, Tensor, nn};

use super::augment::AugmentSpec;
use super::batch::{Batch, Loader, epoch_plan, mix_seed};
use super::checkpoint::{self, Adam, RunState};
use super::data::PairSource;
use super::descriptors::{embed_locations, topk_recall};
use super::loss::{LossTerms, SoftMarginLoss};
use super::metrics::{self, StepRow, ValRow};
use super::model::{Embedder, ModelSpec};
use super::{TrainConfig, TrainError, parse_device};

/// Default learning rate of a preset: the paper's 4e-5 (pretrained trunks),
/// 1e-3 for `tiny`, which trains from scratch.
pub fn default_lr(preset: &str) -> f64 {
    if preset == "tiny" { 1e-3 } else { 4e-5 }
}

/// The learning rate at `step` (0-based) of a run of `epochs` epochs of
/// `steps_per_epoch` steps whose last `decay` epochs decay linearly to zero.
pub fn lr_at(base: f64, step: u64, steps_per_epoch: u64, epochs: usize, decay: usize) -> f64 {
    let start = (epochs - decay) as u64 * steps_per_epoch;
    let len = decay as u64 * steps_per_epoch;
    if step < start || len == 0 {
        base
    } else {
        base * (1.0 - (step - start) as f64 / len as f64)
    }
}

/// Held-out split: a seeded shuffle; the first `fraction` of it (at least
/// one location when `fraction` > 0) is validation. Returns (train, val).
pub fn split(n: usize, fraction: f64, seed: u64) -> (Vec<usize>, Vec<usize>) {
    let mut ids: Vec<usize> = (0..n).collect();
    ids.shuffle(&mut ChaCha8Rng::seed_from_u64(mix_seed(&[seed, 0x5917])));
    let nv = if fraction > 0.0 {
        ((n as f64 * fraction).round() as usize).clamp(1, n)
    } else {
        0
    };
    let val = ids[..nv].to_vec();
    let mut train = ids[nv..].to_vec();
    train.sort_unstable();
    (train, val)
}

/// A model, its optimiser and the run position.
#[derive(Debug)]
pub struct Trainer {
    /// The variables.
    pub vs: nn::VarStore,
    /// The network.
    pub model: Embedder,
    /// Adam with its moments.
    pub adam: Adam,
    /// The loss.
    pub loss: SoftMarginLoss,
    /// The run position.
    pub state: RunState,
    vars: Vec<Tensor>,
}

impl Trainer {
    /// A freshly initialised model (libtorch seeded by `seed`).
    pub fn new(spec: ModelSpec, cfg: &TrainConfig, seed: u64, device: Device) -> Self {
        tch::manual_seed(seed as i64);
        let vs = nn::VarStore::new(device);
        let model = Embedder::new(&vs.root(), spec);
        let vars = vs.trainable_variables();
        let adam = Adam::new(&vars, cfg.beta1);
        Trainer {
            vs,
            model,
            adam,
            loss: SoftMarginLoss {
                alpha: cfg.alpha,
                lambdas: cfg.lambdas,
            },
            state: RunState {
                seed,
                ..Default::default()
            },
            vars,
        }
    }

    /// Forward, loss and backward of one batch (no update); returns the loss.
    pub fn forward_backward(
        &mut self,
        tiles: &Tensor,
        views: &Tensor,
        labels: &Tensor,
    ) -> LossTerms {
        checkpoint::zero_grad(&self.vars);
        let x = self.model.embed_tiles(tiles, true);
        let y = self.model.embed_images(views, true);
        let l = self.loss.compute(&x, &y, labels);
        l.total.backward();
        l
    }

    /// One optimiser step on a batch at learning rate `lr`.
    pub fn step(&mut self, batch: &Batch, lr: f64) -> LossTerms {
        let (t, v, l) = batch_tensors(batch, self.vs.device());
        let out = self.forward_backward(&t, &v, &l);
        self.adam.step(&self.vars, lr);
        self.state.step += 1;
        self.state.adam_t = self.adam.t;
        out
    }

    /// Saves a checkpoint.
    pub fn save(&self, path: &Path) -> Result<(), TrainError> {
        checkpoint::save(path, &self.vs, &self.adam, self.state)
    }

    /// Restores a checkpoint (weights, Adam moments, position).
    pub fn load(&mut self, path: &Path) -> Result<(), TrainError> {
        self.state = checkpoint::load(path, &self.vs, &mut self.adam)?;
        Ok(())
    }
}

/// A batch as tensors on `device`: tiles, views, labels.
pub fn batch_tensors(b: &Batch, device: Device) -> (Tensor, Tensor, Tensor) {
    let (n, s) = (b.len() as i64, b.side as i64);
    (
        Tensor::from_slice(&b.tiles)
            .view([n, 3, s, s])
            .to_device(device),
        Tensor::from_slice(&b.views)
            .view([n, 4, 3, s, s])
            .to_device(device),
        Tensor::from_slice(&b.labels).to_device(device),
    )
}

/// What a run did.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainSummary {
    /// Steps of this and earlier (resumed) sessions.
    pub steps: u64,
    /// Mean loss of the first epoch's steps and of the last epoch's.
    pub first_epoch_loss: f64,
    /// See `first_epoch_loss`.
    pub last_epoch_loss: f64,
    /// Validation after each epoch.
    pub val: Vec<ValRow>,
    /// The final model file.
    pub model: PathBuf,
}

/// The checkpoint `--resume` continues from: `out/last.safetensors`, or
/// where a run was stopped before writing it, the newest
/// `checkpoint-epochNN.safetensors` (else `last`, whose absence the load
/// then reports).
fn resume_point(out: &Path) -> PathBuf {
    let last = out.join("last.safetensors");
    if last.exists() {
        return last;
    }
    std::fs::read_dir(out)
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().into_string().ok()?;
            let epoch: u32 = name
                .strip_prefix("checkpoint-epoch")?
                .strip_suffix(".safetensors")?
                .parse()
                .ok()?;
            Some((epoch, e.path()))
        })
        .max()
        .map_or(last, |(_, p)| p)
}

/// Trains on `source` per `cfg`, writing to `out` (layout in the module
/// docs). With `resume`, continues from `out/last.safetensors` (or, if a
/// stopped run left none, the newest epoch checkpoint: [`resume_point`]).
pub fn train(
    source: Arc<dyn PairSource>,
    cfg: &TrainConfig,
    seed: u64,
    out: &Path,
    resume: bool,
) -> Result<TrainSummary, TrainError> {
    let spec = ModelSpec::preset(&cfg.preset)?;
    let device = parse_device(&cfg.device)?;
    if cfg.threads > 0 {
        tch::set_num_threads(cfg.threads as i32);
    }
    let nb = cfg.batch_locations;
    let (train_ids, val_ids) = split(source.len(), cfg.val_fraction, seed);
    if nb < 2 || cfg.augmentations < 1 || train_ids.len() < nb {
        return Err(TrainError::Config(format!(
            "need batch_locations ≥ 2, augmentations ≥ 1 and at least batch_locations training locations; have {} locations ({} for training), N_B = {nb}, K = {}",
            source.len(),
            train_ids.len(),
            cfg.augmentations
        )));
    }
    let mut tr = Trainer::new(spec.clone(), cfg, seed, device);
    if let Some(w) = &cfg.image_weights {
        let n = Embedder::load_trunk_weights(&tr.vs, "image.trunk", w)?;
        log::info!("image trunk: {n} tensors from {}", w.display());
    }
    if let Some(w) = &cfg.tile_weights {
        let n = Embedder::load_trunk_weights(&tr.vs, "tile.trunk", w)?;
        log::info!("tile trunk: {n} tensors from {}", w.display());
    }
    let last = out.join("last.safetensors");
    let metrics_csv = out.join("metrics.csv");
    let val_csv = out.join("val.csv");
    let mut rows: Vec<StepRow> = Vec::new();
    let mut val_rows: Vec<ValRow> = Vec::new();
    if resume {
        let from = resume_point(out);
        tr.load(&from)?;
        if from != last {
            log::warn!(
                "{} is missing; resuming from {}",
                last.display(),
                from.display()
            );
        }
        if tr.state.seed != seed {
            return Err(TrainError::Checkpoint {
                path: from,
                reason: format!(
                    "written with seed {}, this run has seed {seed}; pass the same seed to resume",
                    tr.state.seed
                ),
            });
        }
        if metrics_csv.exists() {
            rows = metrics::read_steps(&metrics_csv)?;
            rows.retain(|r| r.step <= tr.state.step);
        }
        if val_csv.exists() {
            val_rows = metrics::read_val(&val_csv)?;
            val_rows.retain(|r| r.epoch <= tr.state.epochs_done);
        }
    }
    let epochs = cfg.total_epochs();
    let decay = cfg.decay();
    let spe = (train_ids.len() / nb) as u64;
    let base_lr = cfg.lr.unwrap_or_else(|| default_lr(&cfg.preset));
    let aug = AugmentSpec {
        input_px: spec.input_px as u32,
        erase_p: cfg.erase_p,
    };
    let total = (epochs as u64).saturating_sub(tr.state.epochs_done as u64) * spe;
    let bar = yah::progress::bar(total, "train");
    for epoch in tr.state.epochs_done..epochs {
        let plan: Vec<(Vec<usize>, u64)> = epoch_plan(&train_ids, nb, seed, epoch)
            .into_iter()
            .enumerate()
            .map(|(b, locs)| (locs, mix_seed(&[seed, epoch as u64, b as u64, 0xa])))
            .collect();
        let loader = Loader::spawn(source.clone(), plan, cfg.augmentations, aug, cfg.prefetch);
        let mut tick = Instant::now();
        for batch in loader {
            let batch = batch?;
            let lr = lr_at(base_lr, tr.state.step, spe, epochs, decay);
            let l = tr.step(&batch, lr);
            let dt = tick.elapsed().as_secs_f64();
            tick = Instant::now();
            rows.push(StepRow {
                step: tr.state.step,
                epoch,
                loss: l.terms.iter().zip(cfg.lambdas).map(|(t, w)| t * w).sum(),
                lr,
                samples_per_s: batch.len() as f64 / dt.max(1e-9),
            });
            bar.inc(1);
        }
        tr.state.epochs_done = epoch + 1;
        if !val_ids.is_empty() {
            let (t, y) = embed_locations(&tr.model, source.as_ref(), &val_ids, device, 32)?;
            let (recall, chance) = topk_recall(&y, &t, 0.01);
            log::info!(
                "epoch {}: held-out top-1% recall {recall:.3} (chance {chance:.3})",
                epoch + 1
            );
            val_rows.push(ValRow {
                epoch: epoch + 1,
                recall_top1pct: recall,
                chance,
            });
        }
        // `last` first: a run stopped between the two writes then still
        // resumes from the newest state.
        tr.save(&last)?;
        tr.save(&out.join(format!("checkpoint-epoch{:02}.safetensors", epoch + 1)))?;
        metrics::write_steps(&metrics_csv, &rows)?;
        metrics::write_val(&val_csv, &val_rows)?;
        metrics::plot_loss(&out.join("loss.png"), &rows)?;
    }
    bar.finish_and_clear();
    let model = out.join("model.safetensors");
    tr.save(&model)?;
    let mean = |e: usize| {
        let v: Vec<f64> = rows
            .iter()
            .filter(|r| r.epoch == e)
            .map(|r| r.loss)
            .collect();
        v.iter().sum::<f64>() / v.len().max(1) as f64
    };
    Ok(TrainSummary {
        steps: tr.state.step,
        first_epoch_loss: mean(0),
        last_epoch_loss: mean(epochs.saturating_sub(1)),
        val: val_rows,
        model,
    })
}

#[cfg(test)]
mod tests {
    use super::resume_point;

    #[test]
    fn resume_point_prefers_last_then_the_newest_epoch() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path();
        assert_eq!(resume_point(out), out.join("last.safetensors"));
        for name in [
            "checkpoint-epoch01.safetensors",
            "checkpoint-epoch03.safetensors",
            "checkpoint-epoch02.safetensors",
            "notes.txt",
        ] {
            std::fs::write(out.join(name), b"x").unwrap();
        }
        assert_eq!(
            resume_point(out),
            out.join("checkpoint-epoch03.safetensors")
        );
        std::fs::write(out.join("last.safetensors"), b"x").unwrap();
        assert_eq!(resume_point(out), out.join("last.safetensors"));
    }
}
