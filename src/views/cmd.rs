//! `yah views`: the command-line face of the views stage.

use std::path::PathBuf;

use anyhow::{Context, bail};
use clap::Args;

use super::stage::{PanoSource, ViewsRun, fingerprint, write_views};
use super::{preview, streetlearn, synth};
use crate::pipeline::Pipeline;
use crate::shards::ShardPart;
use crate::store::sha256_file;

/// Arguments of `yah views`.
#[derive(Debug, Args)]
pub struct ViewsArgs {
    /// Pipeline file (TOML); flags below override its values.
    #[arg(long)]
    pub pipeline: PathBuf,
    /// Output directory (default: the pipeline's `dataset.out`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The OSM extract, for synthetic views (default: `dataset.osm`).
    #[arg(long)]
    pub osm: Option<PathBuf>,
    /// The StreetLearn folder of `<pano_id>.jpg`; implies `source = "streetlearn"`.
    #[arg(long)]
    pub streetlearn: Option<PathBuf>,
    /// Build only block i of n of the shards (e.g. `0/4`), for clusters.
    #[arg(long)]
    pub shard: Option<ShardPart>,
    /// Instead of building, write a contact sheet of N random locations
    /// (`<out>/views-preview.png`) from the built views and tiles.
    #[arg(long, value_name = "N")]
    pub preview: Option<usize>,
}

/// Runs the views stage (or its preview).
pub fn run(args: ViewsArgs) -> anyhow::Result<()> {
    let p = Pipeline::load(&args.pipeline)?;
    let out = args.out.clone().unwrap_or_else(|| p.dataset.out.clone());
    let mut cfg = p.views.clone();
    if let Some(dir) = &args.streetlearn {
        cfg.source = "streetlearn".into();
        cfg.streetlearn = Some(dir.clone());
    }
    let loc_path = out.join("locations.parquet");
    let locations = crate::graph::read_locations(&loc_path).with_context(|| {
        format!(
            "reading the locations (run `yah graph --pipeline {}` first)",
            args.pipeline.display()
        )
    })?;
    let seed = p.dataset.seed;
    if let Some(n) = args.preview {
        let png = out.join("views-preview.png");
        let pv = preview::write_preview(&out, &locations, n, seed, cfg.crop_spec(), &png)?;
        eprintln!(
            "views: wrote {} ({} locations; columns F L R B{})",
            png.display(),
            pv.location_ids.len(),
            if pv.tiles {
                " | S1 S2 tiles"
            } else {
                "; no complete tiles set in the output directory, so 4-images only"
            }
        );
        return Ok(());
    }
    let mut inputs = vec![sha256_file(&loc_path)?];
    let scene;
    let pano_ids;
    let sl_dir;
    let source = match cfg.source.as_str() {
        "synthetic" => {
            let osm = args.osm.clone().unwrap_or_else(|| p.dataset.osm.clone());
            inputs.push(sha256_file(&osm)?);
            let extract = crate::osm::read_extract(&osm)?;
            let sp = crate::progress::spinner("building the synthetic scene");
            scene = synth::scene_for(&extract, &cfg, seed);
            sp.finish_and_clear();
            PanoSource::Synthetic(&scene)
        }
        "streetlearn" => {
            sl_dir = cfg
                .streetlearn
                .clone()
                .context("views.source is \"streetlearn\" but no folder is given: set views.streetlearn or pass --streetlearn DIR")?;
            let table = out.join(streetlearn::PANOS_FILE);
            inputs.push(
                sha256_file(&table)
                    .with_context(|| "run `yah graph --streetlearn DIR` first".to_string())?,
            );
            pano_ids = streetlearn::read_pano_ids(&table, locations.len())?;
            // The JPEGs' sizes stand in for their contents (hashing every
            // panorama would cost as much as the stage).
            for id in &pano_ids {
                let f = streetlearn::panorama_path(&sl_dir, id);
                let len = std::fs::metadata(&f).map(|m| m.len()).unwrap_or(0);
                inputs.push(format!("{id}:{len}"));
            }
            PanoSource::StreetLearn {
                dir: &sl_dir,
                pano_ids: &pano_ids,
            }
        }
        other => bail!(
            "{}: views.source = \"{other}\": expected \"synthetic\" or \"streetlearn\"",
            args.pipeline.display()
        ),
    };
    let run = ViewsRun {
        dir: out.clone(),
        locations: &locations,
        source,
        cfg: &cfg,
        seed,
        shard_size: p.dataset.shard_size.max(1) as u32,
        fingerprint: fingerprint(&inputs, &cfg, seed),
        part: args.shard,
    };
    let bar = crate::progress::bar(locations.len() as u64, "views");
    let t = std::time::Instant::now();
    let (manifest, reused) = write_views(&run, &bar)?;
    bar.finish_and_clear();
    if args.shard.is_some() {
        let merged = crate::shards::merge_parts(&out, super::table::KIND)?;
        if merged.is_complete() {
            log::info!(
                "all {} views shards present after merging the parts",
                merged.n_shards
            );
        }
    }
    if crate::progress::verbosity() >= 0 {
        eprintln!(
            "views: {} locations ({}), {} shards ({} reused) in {} in {:.1} s",
            locations.len(),
            cfg.source,
            manifest.shards.len(),
            reused,
            out.display(),
            t.elapsed().as_secs_f64()
        );
    }
    Ok(())
}
