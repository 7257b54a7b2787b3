//! The views stage proper: one [`ViewRecord`] per location, rendered or
//! imported in parallel, written as a resumable shard set.

use std::path::PathBuf;

use indicatif::ProgressBar;
use rayon::prelude::*;

use super::ViewConfig;
use super::error::ViewsError;
use super::streetlearn;
use super::synth::{Scene, render_location};
use super::table::{KIND, ViewRecord, encode_jpeg, records_to_batch, views_schema};
use crate::graph::Location;
use crate::shards::{Manifest, ShardPart, ShardPlan, write_shards};

/// Where the panoramas come from.
#[derive(Debug, Clone, Copy)]
pub enum PanoSource<'a> {
    /// Rendered from the OSM scene.
    Synthetic(&'a Scene),
    /// StreetLearn JPEGs in `dir`, `pano_ids[location_id]`.
    StreetLearn {
        /// The folder of `<pano_id>.jpg`.
        dir: &'a std::path::Path,
        /// The pano of each location.
        pano_ids: &'a [String],
    },
}

/// The stored panorama of one location.
pub fn make_record(
    location: &Location,
    source: PanoSource<'_>,
    cfg: &ViewConfig,
    seed: u64,
) -> Result<ViewRecord, ViewsError> {
    let id = location.id;
    let heading_deg = location.heading_deg;
    match source {
        PanoSource::Synthetic(scene) => {
            let pano = render_location(scene, location, cfg, seed);
            Ok(ViewRecord {
                location_id: id,
                source: "synthetic".into(),
                pano_id: None,
                heading_deg,
                width: pano.width(),
                height: pano.height(),
                jpeg: encode_jpeg(&pano, cfg.jpeg_quality),
            })
        }
        PanoSource::StreetLearn { dir, pano_ids } => {
            let pano_id = &pano_ids[id as usize];
            let (jpeg, width, height) =
                streetlearn::prepare(dir, id, pano_id, cfg.streetlearn_width, cfg.jpeg_quality)?;
            Ok(ViewRecord {
                location_id: id,
                source: "streetlearn".into(),
                pano_id: Some(pano_id.clone()),
                heading_deg,
                width,
                height,
                jpeg,
            })
        }
    }
}

/// The digest of everything the rows depend on: the checksums of the
/// inputs, the `[views]` settings, the seed, the yah version and the
/// synthetic renderer's version ([`super::synth::RENDERER_VERSION`]).
pub fn fingerprint(input_checksums: &[String], cfg: &ViewConfig, seed: u64) -> String {
    let mut text = String::new();
    for c in input_checksums {
        text.push_str(c);
        text.push('\n');
    }
    text.push_str(&toml::to_string(cfg).expect("the views config serialises"));
    text.push_str(&format!(
        "\nseed={seed}\nyah={}\nsynth_renderer={}\n",
        env!("CARGO_PKG_VERSION"),
        super::synth::RENDERER_VERSION
    ));
    crate::store::sha256_bytes(text.as_bytes())
}

/// One run of the stage.
#[derive(Debug, Clone)]
pub struct ViewsRun<'a> {
    /// The output directory.
    pub dir: PathBuf,
    /// Every location, ids dense `0..n`.
    pub locations: &'a [Location],
    /// Where panoramas come from.
    pub source: PanoSource<'a>,
    /// The `[views]` settings.
    pub cfg: &'a ViewConfig,
    /// The dataset seed.
    pub seed: u64,
    /// Locations per shard.
    pub shard_size: u32,
    /// See [`fingerprint`].
    pub fingerprint: String,
    /// Only this block of shards (`--shard i/n`).
    pub part: Option<ShardPart>,
}

/// Builds the missing shards of the views set; returns the manifest and
/// how many shards were reused.
pub fn write_views(
    run: &ViewsRun<'_>,
    progress: &ProgressBar,
) -> Result<(Manifest, usize), ViewsError> {
    let plan = ShardPlan {
        kind: KIND.into(),
        dir: run.dir.clone(),
        n_locations: run.locations.len() as u32,
        shard_size: run.shard_size,
        fingerprint: run.fingerprint.clone(),
        part: run.part,
    };
    let out = write_shards(&plan, views_schema(), progress, |ids, pb| {
        let records: Vec<ViewRecord> = run.locations[ids.start as usize..ids.end as usize]
            .par_iter()
            .map(|l| {
                let r = make_record(l, run.source, run.cfg, run.seed);
                pb.inc(1);
                r
            })
            .collect::<Result<_, _>>()
            .map_err(|e| e.to_string())?;
        records_to_batch(&records).map_err(|e| e.to_string())
    })?;
    Ok(out)
}
