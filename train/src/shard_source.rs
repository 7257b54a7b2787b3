//! The dataset's shards as a [`PairSource`]: tiles from `tiles-*.parquet`
//! and 4-images cropped from the panoramas in `views-*.parquet`.
//!
//! Only the compressed bytes are held in memory (PNG tiles, JPEG
//! panoramas); decoding and cropping happen in [`PairSource::pair`], on the
//! loader's rayon threads. Both shard sets are verified against their
//! manifests' checksums first, so a corrupt shard stops training with a
//! message that names it.

use std::collections::HashMap;
use std::path::Path;

use arrow::array::{Array, BinaryArray, StringArray, UInt32Array};

use super::TrainError;
use super::data::{LocationPair, PairSource};
use yah::graph::{Direction, Location};
use yah::views::table::ViewRecord;
use yah::views::{CropSpec, Cropper, Jitter, View};

/// Which locations a [`ShardSource`] serves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Split {
    /// Locations outside every test area (training).
    Train,
    /// Every location (for `yah embed`).
    All,
}

/// Pairs read from a dataset directory's tiles and views shards.
pub struct ShardSource {
    ids: Vec<u32>,
    tiles: Vec<[Vec<u8>; 2]>,
    panos: Vec<ViewRecord>,
    spec: CropSpec,
}

impl ShardSource {
    /// Opens the shards in `dir` for the locations of `split`.
    pub fn open(
        dir: &Path,
        locations: &[Location],
        split: Split,
        spec: CropSpec,
    ) -> Result<ShardSource, TrainError> {
        let data = |e: &dyn std::fmt::Display| TrainError::Data(e.to_string());
        let ids: Vec<u32> = locations
            .iter()
            .filter(|l| split == Split::All || l.area.is_none())
            .map(|l| l.id)
            .collect();
        let wanted: HashMap<u32, usize> = ids.iter().enumerate().map(|(i, &id)| (id, i)).collect();
        let mut tiles: Vec<[Option<Vec<u8>>; 2]> = vec![[None, None]; ids.len()];
        for batch in yah::shards::read_batches(dir, "tiles").map_err(|e| data(&e))? {
            let col = |n: &str| batch.column_by_name(n);
            let (Some(id), Some(scale), Some(png)) = (
                col("location_id").and_then(|c| c.as_any().downcast_ref::<UInt32Array>()),
                col("scale").and_then(|c| c.as_any().downcast_ref::<StringArray>()),
                col("png").and_then(|c| c.as_any().downcast_ref::<BinaryArray>()),
            ) else {
                return Err(TrainError::Data(format!(
                    "{}: tiles shards lack location_id/scale/png; rebuild them with `yah tiles`",
                    dir.display()
                )));
            };
            for r in 0..batch.num_rows() {
                let Some(&slot) = wanted.get(&id.value(r)) else {
                    continue;
                };
                let s = match scale.value(r) {
                    "s1" => 0,
                    "s2" => 1,
                    _ => continue,
                };
                tiles[slot][s] = Some(png.value(r).to_vec());
            }
        }
        let tiles = tiles
            .into_iter()
            .zip(&ids)
            .map(|([a, b], id)| match (a, b) {
                (Some(a), Some(b)) => Ok([a, b]),
                _ => Err(TrainError::Data(format!(
                    "{}: location {id} has no S1 and S2 tiles; rerun `yah tiles` for this pipeline",
                    dir.display()
                ))),
            })
            .collect::<Result<Vec<_>, _>>()?;
        let panos = yah::views::table::read_records(dir, &ids).map_err(|e| data(&e))?;
        if panos.len() != ids.len() {
            return Err(TrainError::Data(format!(
                "{}: {} of {} locations have panoramas; rerun `yah views` for this pipeline",
                dir.display(),
                panos.len(),
                ids.len()
            )));
        }
        Ok(ShardSource {
            ids,
            tiles,
            panos,
            spec,
        })
    }
}

impl PairSource for ShardSource {
    fn len(&self) -> usize {
        self.ids.len()
    }

    fn location_id(&self, i: usize) -> u64 {
        self.ids[i] as u64
    }

    fn pair(&self, i: usize) -> Result<LocationPair, TrainError> {
        let bad = |what: &str, e: &dyn std::fmt::Display| {
            TrainError::Data(format!("location {}: {what}: {e}", self.ids[i]))
        };
        let decode = |b: &[u8]| yah::render::encode::decode_png(b).map_err(|e| bad("tile PNG", &e));
        let [s1, s2] = &self.tiles[i];
        let pano = self.panos[i]
            .panorama()
            .map_err(|e| bad("panorama JPEG", &e))?;
        let four = Cropper::new(
            self.spec,
            pano.width(),
            pano.height(),
            Direction::Forward,
            Jitter::default(),
        )
        .crop(&pano);
        Ok(LocationPair {
            tiles: [decode(s1)?, decode(s2)?],
            views: View::ALL.map(|v| four.view(v).clone()),
        })
    }
}
