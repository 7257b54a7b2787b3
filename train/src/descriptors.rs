//! Descriptors of a whole pair source, retrieval recall, and the Parquet
//! file `yah embed` writes.
//!
//! # `descriptors.parquet` schema
//!
//! One row per location, in source order:
//!
//! | column          | type                          | what |
//! |-----------------|-------------------------------|------|
//! | `location`      | UInt64                        | [`PairSource::location_id`] |
//! | `tile_s1`       | FixedSizeList<Float32, 16>    | S1 tile, direction of travel |
//! | `tile_s1_rev`   | FixedSizeList<Float32, 16>    | S1 tile rotated 180° (reverse direction) |
//! | `tile_s2`       | FixedSizeList<Float32, 16>    | S2 tile, direction of travel |
//! | `tile_s2_rev`   | FixedSizeList<Float32, 16>    | S2 tile rotated 180° |
//! | `image`         | FixedSizeList<Float32, 16>    | 4-image (F, L, R, B) |
//! | `image_rev`     | FixedSizeList<Float32, 16>    | 4-image of the reverse direction: the views taken 180° further round, (B, R, L, F) |
//!
//! All descriptors are L2-normalised ×32 (Euclidean distance ranks them).
//! Key-value metadata: `yah.preset`, `yah.embed_dim`.

use std::path::Path;
use std::sync::Arc;

use arrow::array::{ArrayRef, FixedSizeListArray, Float32Array, UInt64Array};
use arrow::datatypes::{DataType, Field, Schema};
use arrow::record_batch::RecordBatch;
use parquet::arrow::ArrowWriter;
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use rayon::prelude::*;
use tch::{Device, Kind, Tensor};

use super::TrainError;
use super::augment::{Orientation, Sample, plain};
use super::data::PairSource;
use super::model::{EMBED_DIM, Embedder};

/// The descriptor columns, in schema order.
pub const COLUMNS: [&str; 6] = [
    "tile_s1",
    "tile_s1_rev",
    "tile_s2",
    "tile_s2_rev",
    "image",
    "image_rev",
];

/// Descriptors, one 16-D row each.
pub type Rows = Vec<[f32; 16]>;

/// One location's six descriptors (see [`COLUMNS`]).
pub type LocationDescriptors = [[f32; 16]; 6];

fn to_rows(t: &Tensor) -> Result<Vec<[f32; 16]>, TrainError> {
    let flat: Vec<f32> =
        Vec::try_from(t.to_device(Device::Cpu).to_kind(Kind::Float).flatten(0, -1))?;
    Ok(flat
        .chunks_exact(EMBED_DIM as usize)
        .map(|c| c.try_into().expect("16 values"))
        .collect())
}

/// Embeds plain (un-augmented) samples: `(tiles, images)` descriptors.
pub fn embed_samples(
    model: &Embedder,
    samples: &[Sample],
    device: Device,
) -> Result<(Rows, Rows), TrainError> {
    let s = model.spec.input_px;
    let n = samples.len() as i64;
    let tiles: Vec<f32> = samples
        .iter()
        .flat_map(|x| x.tile.iter().copied())
        .collect();
    let views: Vec<f32> = samples
        .iter()
        .flat_map(|x| x.views.iter().copied())
        .collect();
    tch::no_grad(|| {
        let t = Tensor::from_slice(&tiles)
            .view([n, 3, s, s])
            .to_device(device);
        let v = Tensor::from_slice(&views)
            .view([n, 4, 3, s, s])
            .to_device(device);
        Ok((
            to_rows(&model.embed_tiles(&t, false))?,
            to_rows(&model.embed_images(&v, false))?,
        ))
    })
}

/// Descriptors of locations `ids` (tile at S1 and 4-image, direction of
/// travel), in chunks of `chunk` locations.
pub fn embed_locations(
    model: &Embedder,
    source: &dyn PairSource,
    ids: &[usize],
    device: Device,
    chunk: usize,
) -> Result<(Rows, Rows), TrainError> {
    let px = model.spec.input_px as u32;
    let (mut tiles, mut images) = (Vec::new(), Vec::new());
    for c in ids.chunks(chunk.max(1)) {
        let samples = c
            .par_iter()
            .map(|&i| Ok(plain(&source.pair(i)?, 0, Orientation::default(), px)))
            .collect::<Result<Vec<_>, TrainError>>()?;
        let (t, y) = embed_samples(model, &samples, device)?;
        tiles.extend(t);
        images.extend(y);
    }
    Ok((tiles, images))
}

fn dist2(a: &[f32; 16], b: &[f32; 16]) -> f32 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// Top-k% recall of image→tile retrieval: the fraction of images whose
/// own tile (same row) ranks within the best `ceil(frac · n)` of all `n`
/// tiles. Returns (recall, chance = k / n).
pub fn topk_recall(images: &[[f32; 16]], tiles: &[[f32; 16]], frac: f64) -> (f64, f64) {
    let n = tiles.len();
    if n == 0 {
        return (0.0, 0.0);
    }
    let k = ((frac * n as f64).ceil() as usize).clamp(1, n);
    let hits = images
        .par_iter()
        .enumerate()
        .filter(|&(i, y)| {
            let own = dist2(y, &tiles[i]);
            // Rank = number of other tiles strictly closer.
            tiles.iter().filter(|t| dist2(y, t) < own).count() < k
        })
        .count();
    (hits as f64 / images.len() as f64, k as f64 / n as f64)
}

/// All six descriptors of every location of `source` (see the schema).
pub fn embed_all(
    model: &Embedder,
    source: &dyn PairSource,
    device: Device,
    chunk: usize,
    bar: &indicatif::ProgressBar,
) -> Result<Vec<LocationDescriptors>, TrainError> {
    let px = model.spec.input_px as u32;
    let ids: Vec<usize> = (0..source.len()).collect();
    let mut out = Vec::with_capacity(ids.len());
    for c in ids.chunks(chunk.max(1)) {
        // Per location: (S1 fwd, S1 rev, S2 fwd, S2 rev); the images come
        // with the S1 samples (fwd, rev).
        let samples = c
            .par_iter()
            .map(|&i| {
                let p = source.pair(i)?;
                let fwd = Orientation::default();
                let rev = Orientation::REVERSE;
                Ok([
                    plain(&p, 0, fwd, px),
                    plain(&p, 0, rev, px),
                    plain(&p, 1, fwd, px),
                    plain(&p, 1, rev, px),
                ])
            })
            .collect::<Result<Vec<_>, TrainError>>()?;
        let flat: Vec<Sample> = samples.into_iter().flatten().collect();
        let (tiles, images) = embed_samples(model, &flat, device)?;
        for j in 0..c.len() {
            let t = &tiles[4 * j..4 * j + 4];
            out.push([t[0], t[1], t[2], t[3], images[4 * j], images[4 * j + 1]]);
        }
        bar.inc(c.len() as u64);
    }
    Ok(out)
}

/// Writes descriptors to Parquet atomically (schema in the module docs).
pub fn write_parquet(
    path: &Path,
    ids: &[u64],
    rows: &[LocationDescriptors],
    preset: &str,
) -> Result<(), TrainError> {
    let item = Arc::new(Field::new("item", DataType::Float32, false));
    let mut fields = vec![Field::new("location", DataType::UInt64, false)];
    let mut cols: Vec<ArrayRef> = vec![Arc::new(UInt64Array::from(ids.to_vec()))];
    for (c, name) in COLUMNS.iter().enumerate() {
        fields.push(Field::new(
            *name,
            DataType::FixedSizeList(item.clone(), EMBED_DIM as i32),
            false,
        ));
        let values = Float32Array::from_iter_values(rows.iter().flat_map(|r| r[c]));
        cols.push(Arc::new(FixedSizeListArray::new(
            item.clone(),
            EMBED_DIM as i32,
            Arc::new(values),
            None,
        )));
    }
    let pq = |e: &dyn std::fmt::Display| TrainError::Parquet {
        path: path.to_path_buf(),
        reason: e.to_string(),
    };
    let batch = RecordBatch::try_new(Arc::new(Schema::new(fields)), cols).map_err(|e| pq(&e))?;
    let props = WriterProperties::builder()
        .set_key_value_metadata(Some(vec![
            KeyValue::new("yah.preset".into(), preset.to_string()),
            KeyValue::new("yah.embed_dim".into(), EMBED_DIM.to_string()),
        ]))
        .build();
    let mut buf = Vec::new();
    {
        let mut w =
            ArrowWriter::try_new(&mut buf, batch.schema(), Some(props)).map_err(|e| pq(&e))?;
        w.write(&batch).map_err(|e| pq(&e))?;
        w.close().map_err(|e| pq(&e))?;
    }
    yah::store::write_bytes_atomic(path, &buf)?;
    Ok(())
}
