//! `yah train` and `yah embed`: the command-line face of the train stage.

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::Context;
use clap::Args;

use super::data::PairSource;
use super::shard_source::{ShardSource, Split};
use super::synthetic::SyntheticSource;
use super::{TrainConfig, checkpoint, descriptors, model, parse_device};

/// Where training data comes from.
#[derive(Debug, Args)]
pub struct SourceArgs {
    /// Pipeline file (TOML); flags below override its `[train]` values.
    #[arg(long)]
    pub pipeline: Option<PathBuf>,
    /// Use N procedurally drawn locations instead of the dataset shards
    /// (a demo and a self-check: geometry decides what the views show).
    #[arg(long, value_name = "N")]
    pub synthetic: Option<usize>,
    /// Preset: `paper` or `tiny`.
    #[arg(long)]
    pub preset: Option<String>,
    /// Device: `cpu`, `cuda` or `cuda:N`.
    #[arg(long)]
    pub device: Option<String>,
    /// Seed (default: the pipeline's `[dataset] seed`, else 42).
    #[arg(long)]
    pub seed: Option<u64>,
    /// libtorch threads (0: libtorch's default).
    #[arg(long)]
    pub threads: Option<usize>,
}

/// Arguments of `yah train`.
#[derive(Debug, Args)]
pub struct TrainArgs {
    /// The data, preset and device.
    #[command(flatten)]
    pub source: SourceArgs,
    /// Output directory (default: `<dataset out>/train`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Total epochs.
    #[arg(long)]
    pub epochs: Option<usize>,
    /// Epochs of linear learning-rate decay at the end.
    #[arg(long)]
    pub decay_epochs: Option<usize>,
    /// Learning rate.
    #[arg(long)]
    pub lr: Option<f64>,
    /// Continue from `<out>/last.safetensors`.
    #[arg(long)]
    pub resume: bool,
    /// ImageNet ResNet18 weights (safetensors, torchvision names) for the tile trunk.
    #[arg(long)]
    pub tile_weights: Option<PathBuf>,
    /// Places365 ResNet50 weights (safetensors, torchvision names) for the image trunk.
    #[arg(long)]
    pub image_weights: Option<PathBuf>,
}

/// Arguments of `yah embed`.
#[derive(Debug, Args)]
pub struct EmbedArgs {
    /// The data, preset and device.
    #[command(flatten)]
    pub source: SourceArgs,
    /// The trained model (a yah checkpoint; default: `<dataset out>/train/model.safetensors`).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Output Parquet file (default: `<dataset out>/descriptors.parquet`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Embed even when the descriptors are up to date with the model and
    /// shards (the record `<out>.inputs.json` beside them says so).
    #[arg(long)]
    pub force: bool,
}

struct Resolved {
    cfg: TrainConfig,
    seed: u64,
    out_dir: PathBuf,
    source: Arc<dyn PairSource>,
}

fn resolve(a: &SourceArgs, split: Split) -> anyhow::Result<Resolved> {
    let pipeline = match &a.pipeline {
        Some(p) => Some(yah::pipeline::Pipeline::load(p)?),
        None => None,
    };
    let mut cfg = pipeline
        .as_ref()
        .map(|p| p.train.clone())
        .unwrap_or_default();
    if let Some(p) = &a.preset {
        cfg.preset = p.clone();
    }
    if let Some(d) = &a.device {
        cfg.device = d.clone();
    }
    if let Some(t) = a.threads {
        cfg.threads = t;
    }
    let seed = a
        .seed
        .or(pipeline.as_ref().map(|p| p.dataset.seed))
        .unwrap_or(42);
    let out_dir = pipeline
        .as_ref()
        .map_or(PathBuf::from("out"), |p| p.dataset.out.clone());
    let source: Arc<dyn PairSource> = match (a.synthetic, &pipeline) {
        (Some(n), _) => Arc::new(SyntheticSource::new(n, seed, 256, 128)),
        (None, Some(p)) => {
            let dir = &p.dataset.out;
            let locations = yah::graph::read_locations(&dir.join("locations.parquet"))
                .context("reading the graph (run `yah graph` with this pipeline first)")?;
            let spec = yah::views::CropSpec {
                view_px: p.views.view_px,
                fov_deg: p.views.fov_deg,
            };
            let s = ShardSource::open(dir, &locations, split, spec)
                .with_context(|| format!("opening the dataset shards in {}", dir.display()))?;
            anyhow::ensure!(
                !s.is_empty(),
                "{}: no locations to {} (every location is in a test area?)",
                dir.display(),
                if split == Split::Train {
                    "train on"
                } else {
                    "embed"
                }
            );
            Arc::new(s)
        }
        (None, None) => anyhow::bail!(
            "give --pipeline P (train on its dataset shards) or --synthetic N (procedural locations)"
        ),
    };
    Ok(Resolved {
        cfg,
        seed,
        out_dir,
        source,
    })
}

/// Runs `yah train`.
pub fn run_train(a: TrainArgs) -> anyhow::Result<()> {
    let mut r = resolve(&a.source, Split::Train)?;
    if a.epochs.is_some() {
        r.cfg.epochs = a.epochs;
    }
    if a.decay_epochs.is_some() {
        r.cfg.decay_epochs = a.decay_epochs;
    }
    if a.lr.is_some() {
        r.cfg.lr = a.lr;
    }
    if a.tile_weights.is_some() {
        r.cfg.tile_weights = a.tile_weights;
    }
    if a.image_weights.is_some() {
        r.cfg.image_weights = a.image_weights;
    }
    let out = a.out.unwrap_or_else(|| r.out_dir.join("train"));
    let s = super::train(r.source, &r.cfg, r.seed, &out, a.resume).context("yah train")?;
    let last = s.val.last();
    if yah::progress::verbosity() >= 0 {
        println!(
            "trained {} steps: mean loss {:.4} (first epoch) -> {:.4} (last epoch); held-out top-1% recall {} (chance {}); model {}",
            s.steps,
            s.first_epoch_loss,
            s.last_epoch_loss,
            last.map_or("n/a".into(), |v| format!("{:.3}", v.recall_top1pct)),
            last.map_or("n/a".into(), |v| format!("{:.3}", v.chance)),
            s.model.display()
        );
    }
    Ok(())
}

/// Runs `yah embed`.
pub fn run_embed(a: EmbedArgs) -> anyhow::Result<()> {
    let r = resolve(&a.source, Split::All)?;
    let device = parse_device(&r.cfg.device)?;
    if r.cfg.threads > 0 {
        tch::set_num_threads(r.cfg.threads as i32);
    }
    let spec = model::ModelSpec::preset(&r.cfg.preset)?;
    let vs = tch::nn::VarStore::new(device);
    let net = model::Embedder::new(&vs.root(), spec);
    let model_path = a
        .model
        .clone()
        .unwrap_or_else(|| r.out_dir.join("train").join("model.safetensors"));
    checkpoint::load_model(&model_path, &vs).with_context(|| {
        format!(
            "loading {} as a `{}` model (pass --preset if it is another)",
            model_path.display(),
            r.cfg.preset
        )
    })?;
    let ids: Vec<u64> = (0..r.source.len())
        .map(|i| r.source.location_id(i))
        .collect();
    let out = a
        .out
        .unwrap_or_else(|| r.out_dir.join("descriptors.parquet"));
    // Descriptors are a pure function of the model, the shards and the
    // preset: when the record beside them says they were made from exactly
    // these, and they are intact, a rerun (`make demo` again) reuses them.
    let inputs = embed_inputs(&model_path, &r.out_dir, &r.cfg.preset, &ids)?;
    let record = out.with_extension("inputs.json");
    let record = yah::store::ReuseRecord::at(record);
    if !a.force
        && let Some(inputs) = &inputs
        && record.is_current(inputs, std::slice::from_ref(&out))
    {
        if yah::progress::verbosity() >= 0 {
            println!(
                "{}: up to date with {} (--force re-embeds)",
                out.display(),
                model_path.display()
            );
        }
        return Ok(());
    }
    let bar = yah::progress::bar(r.source.len() as u64, "embed");
    let rows = descriptors::embed_all(&net, r.source.as_ref(), device, 32, &bar)?;
    bar.finish_and_clear();
    descriptors::write_parquet(&out, &ids, &rows, &r.cfg.preset)?;
    if let Some(inputs) = inputs {
        record.write(&inputs, std::slice::from_ref(&out))?;
    }
    if yah::progress::verbosity() >= 0 {
        println!("{} locations -> {}", rows.len(), out.display());
    }
    Ok(())
}

/// A digest of everything the descriptors depend on: the model's bytes, the
/// tiles and views manifests (which checksum every shard), the preset, the
/// locations embedded and yah's sources ([`yah::SOURCE_DIGEST`]). `None`
/// without shard manifests (the synthetic source), which is always
/// embedded afresh.
fn embed_inputs(
    model: &std::path::Path,
    dataset: &std::path::Path,
    preset: &str,
    ids: &[u64],
) -> anyhow::Result<Option<String>> {
    let mut parts = vec![
        yah::store::sha256_file(model)?,
        preset.to_string(),
        yah::SOURCE_DIGEST.to_string(),
    ];
    for kind in ["tiles", "views"] {
        let m = yah::shards::manifest::manifest_path(dataset, kind, None);
        if !m.exists() {
            return Ok(None);
        }
        parts.push(yah::store::sha256_file(&m)?);
    }
    let ids: Vec<String> = ids.iter().map(|i| i.to_string()).collect();
    parts.push(yah::store::sha256_bytes(ids.join(",").as_bytes()));
    Ok(Some(yah::store::sha256_bytes(parts.join("\n").as_bytes())))
}
