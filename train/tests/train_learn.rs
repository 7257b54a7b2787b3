//! The tiny model learns the synthetic geometry: it fits 20 locations
//! near-perfectly, and a full `train` run lowers the loss and beats chance on
//! held-out locations (with checkpoints, metrics, resume).
//!
//! libtorch's seed is process-global, so the two tests take a lock: run in
//! parallel they would draw from one generator in a racy order and give
//! different figures from run to run.

use std::sync::{Arc, Mutex};

static TORCH_SEED: Mutex<()> = Mutex::new(());

use tch::Device;
use yah_train::augment::AugmentSpec;
use yah_train::batch::{epoch_plan, make_batch, mix_seed};
use yah_train::descriptors::{embed_locations, topk_recall};
use yah_train::model::ModelSpec;
use yah_train::synthetic::SyntheticSource;
use yah_train::{TrainConfig, Trainer, train};

#[test]
fn tiny_model_overfits_twenty_locations() {
    let _seed = TORCH_SEED.lock().unwrap_or_else(|e| e.into_inner());
    tch::set_num_threads(1);
    let src = SyntheticSource::new(20, 21, 128, 64);
    let cfg = TrainConfig::default();
    let mut tr = Trainer::new(ModelSpec::tiny(), &cfg, 1, Device::Cpu);
    let ids: Vec<usize> = (0..20).collect();
    // Memorising is the point here, so nothing hides the content: no random
    // erasing (crops, rotations and flips still vary every draw).
    let spec = AugmentSpec {
        input_px: 64,
        erase_p: 0.0,
    };
    let (t0, y0) = embed_locations(&tr.model, &src, &ids, Device::Cpu, 32).unwrap();
    let before = topk_recall(&y0, &t0, 0.05).0; // top-1 of 20
    let mut first = None;
    let mut last = 0.0;
    for epoch in 0..EPOCHS {
        for (b, locs) in epoch_plan(&ids, 10, 1, epoch).iter().enumerate() {
            let batch =
                make_batch(&src, locs, 5, &spec, mix_seed(&[epoch as u64, b as u64])).unwrap();
            let l = tr.step(&batch, LR).terms.iter().sum::<f64>();
            first.get_or_insert(l);
            last = l;
        }
    }
    let (t, y) = embed_locations(&tr.model, &src, &ids, Device::Cpu, 32).unwrap();
    let (recall, chance) = topk_recall(&y, &t, 0.05);
    eprintln!(
        "overfit 20: loss {:.4} -> {last:.4}, top-1 recall {before:.2} -> {recall:.2} (chance {chance:.2})",
        first.unwrap()
    );
    assert!(
        last < first.unwrap() * 0.5,
        "loss must fall: {first:?} -> {last}"
    );
    // Near-perfect retrieval of what it was trained on. 200 steps at 2e-3
    // without erasing measured 20 of 20 (loss 3.45 -> 0.04; 117 s on the
    // loaded 2-core machine); 100 steps at 3e-3 gave 18 of 20, 60 steps at
    // 1e-3 12 of 20. The bar is 18 of 20.
    assert!(
        recall >= 0.9,
        "top-1 recall on the training locations: {recall} (chance {chance})"
    );
}

const EPOCHS: usize = 100;
const LR: f64 = 2e-3;

#[test]
fn full_run_learns_beats_chance_on_held_out_and_resumes() {
    let _seed = TORCH_SEED.lock().unwrap_or_else(|e| e.into_inner());
    tch::set_num_threads(1);
    let src = Arc::new(SyntheticSource::new(250, 7, 128, 64));
    let cfg = TrainConfig {
        epochs: Some(5),
        decay_epochs: Some(2),
        lr: Some(2e-3),
        val_fraction: 0.2,
        ..TrainConfig::default()
    };
    let dir = tempfile::tempdir().unwrap();
    let s = train(src.clone(), &cfg, 3, dir.path(), false).unwrap();
    let v = s.val.last().unwrap();
    eprintln!(
        "held-out: {} steps, loss {:.4} -> {:.4}, top-1% recall {:.3} (chance {:.3})",
        s.steps, s.first_epoch_loss, s.last_epoch_loss, v.recall_top1pct, v.chance
    );
    assert_eq!(s.steps, 5 * 20);
    assert!(s.last_epoch_loss < s.first_epoch_loss, "loss must fall");
    assert!(
        v.recall_top1pct >= 3.0 * v.chance,
        "held-out recall {} vs chance {}",
        v.recall_top1pct,
        v.chance
    );
    for f in [
        "checkpoint-epoch01.safetensors",
        "checkpoint-epoch05.safetensors",
        "last.safetensors",
        "model.safetensors",
        "metrics.csv",
        "val.csv",
        "loss.png",
    ] {
        assert!(dir.path().join(f).exists(), "{f} missing");
    }
    // Resume for one more epoch: steps continue, the metrics keep all rows.
    let more = TrainConfig {
        epochs: Some(6),
        ..cfg
    };
    let r = train(src, &more, 3, dir.path(), true).unwrap();
    assert_eq!(r.steps, 6 * 20);
    let csv = std::fs::read_to_string(dir.path().join("metrics.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 120);
    let val = std::fs::read_to_string(dir.path().join("val.csv")).unwrap();
    assert_eq!(val.lines().count(), 1 + 6);
}
