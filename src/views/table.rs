//! The rows of the `views` shard set (`views-00000.parquet`, …), one per
//! location.
//!
//! Columns: `location_id` u32, `source` utf8 (`synthetic` | `streetlearn`),
//! `pano_id` utf8 (StreetLearn's id; null for synthetic), `heading_deg` f32
//! (the heading the panorama's centre column faces: the location's forward
//! heading), `pano_width` `pano_height` u32, and `pano_jpeg` binary.
//!
//! **Why the panorama, not crops.** Training needs, per location, the
//! 4-image for travel forward *and* backward (the same panorama cropped
//! 180° further round) and seeded yaw/pitch/FOV jitter of every crop (the
//! authors' N(0, 10°)). Only the panorama allows all three; eight fixed
//! crops would freeze the augmentation. So each row holds one
//! equirectangular JPEG (quality `views.jpeg_quality`, 90 by default):
//! synthetic panoramas at `views.pano_width` × half (512 × 256), StreetLearn
//! ones resampled to `views.streetlearn_width` (832 × 416; 0 keeps the
//! original bytes). [`ViewRecord::four_image`] crops any direction and
//! jitter from it.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow::array::{Array, ArrayRef, BinaryArray, Float32Array, StringArray, UInt32Array};
use arrow::datatypes::{DataType, Field, Schema, SchemaRef};
use arrow::record_batch::RecordBatch;
use image::RgbImage;

use super::crop::{CropSpec, Cropper, FourImage, Jitter};
use super::error::ViewsError;
use crate::graph::Direction;

/// The kind of rows, file prefix and stage name of the set.
pub const KIND: &str = "views";

/// The Arrow schema of a views shard.
pub fn views_schema() -> SchemaRef {
    let f = |n: &str, t: DataType, null: bool| Field::new(n, t, null);
    Arc::new(Schema::new(vec![
        f("location_id", DataType::UInt32, false),
        f("source", DataType::Utf8, false),
        f("pano_id", DataType::Utf8, true),
        f("heading_deg", DataType::Float32, false),
        f("pano_width", DataType::UInt32, false),
        f("pano_height", DataType::UInt32, false),
        f("pano_jpeg", DataType::Binary, false),
    ]))
}

/// One location's stored panorama.
#[derive(Debug, Clone, PartialEq)]
pub struct ViewRecord {
    /// The location.
    pub location_id: u32,
    /// `synthetic` or `streetlearn`.
    pub source: String,
    /// StreetLearn's pano id, if imported.
    pub pano_id: Option<String>,
    /// The heading the centre column faces, degrees clockwise from north.
    pub heading_deg: f32,
    /// Panorama width, pixels.
    pub width: u32,
    /// Panorama height, pixels.
    pub height: u32,
    /// The panorama, JPEG.
    pub jpeg: Vec<u8>,
}

impl ViewRecord {
    /// Decodes the panorama.
    pub fn panorama(&self) -> Result<RgbImage, image::ImageError> {
        Ok(image::load_from_memory_with_format(&self.jpeg, image::ImageFormat::Jpeg)?.into_rgb8())
    }

    /// The 4-image for travel in `direction`, with `jitter`.
    pub fn four_image(
        &self,
        spec: CropSpec,
        direction: Direction,
        jitter: Jitter,
    ) -> Result<FourImage, image::ImageError> {
        let pano = self.panorama()?;
        Ok(Cropper::new(spec, pano.width(), pano.height(), direction, jitter).crop(&pano))
    }
}

/// Encodes an RGB image as JPEG at `quality` (deterministic).
pub fn encode_jpeg(img: &RgbImage, quality: u8) -> Vec<u8> {
    let mut out = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, quality.clamp(1, 100))
        .encode_image(img)
        .expect("encoding an RGB buffer to memory cannot fail");
    out
}

/// The record batch of `records`.
pub fn records_to_batch(records: &[ViewRecord]) -> Result<RecordBatch, arrow::error::ArrowError> {
    let columns: Vec<ArrayRef> = vec![
        Arc::new(UInt32Array::from_iter_values(
            records.iter().map(|r| r.location_id),
        )),
        Arc::new(StringArray::from_iter_values(
            records.iter().map(|r| r.source.as_str()),
        )),
        Arc::new(StringArray::from_iter(
            records.iter().map(|r| r.pano_id.as_deref()),
        )),
        Arc::new(Float32Array::from_iter_values(
            records.iter().map(|r| r.heading_deg),
        )),
        Arc::new(UInt32Array::from_iter_values(
            records.iter().map(|r| r.width),
        )),
        Arc::new(UInt32Array::from_iter_values(
            records.iter().map(|r| r.height),
        )),
        Arc::new(BinaryArray::from_iter_values(
            records.iter().map(|r| r.jpeg.as_slice()),
        )),
    ];
    RecordBatch::try_new(views_schema(), columns)
}

/// The records of one batch read from `path` (named in errors).
pub fn batch_to_records(batch: &RecordBatch, path: &Path) -> Result<Vec<ViewRecord>, ViewsError> {
    let bad = |what: &str| ViewsError::BadTable {
        path: path.to_path_buf(),
        message: format!("column `{what}` is missing or has the wrong type; rerun `yah views`"),
    };
    let id = column::<UInt32Array>(batch, "location_id").ok_or_else(|| bad("location_id"))?;
    let source = column::<StringArray>(batch, "source").ok_or_else(|| bad("source"))?;
    let pano = column::<StringArray>(batch, "pano_id").ok_or_else(|| bad("pano_id"))?;
    let heading = column::<Float32Array>(batch, "heading_deg").ok_or_else(|| bad("heading_deg"))?;
    let w = column::<UInt32Array>(batch, "pano_width").ok_or_else(|| bad("pano_width"))?;
    let h = column::<UInt32Array>(batch, "pano_height").ok_or_else(|| bad("pano_height"))?;
    let jpeg = column::<BinaryArray>(batch, "pano_jpeg").ok_or_else(|| bad("pano_jpeg"))?;
    Ok((0..batch.num_rows())
        .map(|i| ViewRecord {
            location_id: id.value(i),
            source: source.value(i).to_string(),
            pano_id: (!pano.is_null(i)).then(|| pano.value(i).to_string()),
            heading_deg: heading.value(i),
            width: w.value(i),
            height: h.value(i),
            jpeg: jpeg.value(i).to_vec(),
        })
        .collect())
}

/// Reads the records of the given locations from a complete, verified set
/// in `dir`, opening only the shards that hold them. Missing ids are absent
/// from the result, which is in id order.
pub fn read_records(dir: &Path, ids: &[u32]) -> Result<Vec<ViewRecord>, ViewsError> {
    let m = crate::shards::verify(dir, KIND)?;
    let mut out = Vec::new();
    for path in shards_holding(dir, &m, ids) {
        for b in crate::store::read_parquet(&path)? {
            out.extend(
                batch_to_records(&b, &path)?
                    .into_iter()
                    .filter(|r| ids.contains(&r.location_id)),
            );
        }
    }
    out.sort_by_key(|r| r.location_id);
    Ok(out)
}

/// The files of the shards of `m` (in `dir`) that hold any of `ids`.
pub fn shards_holding(dir: &Path, m: &crate::shards::Manifest, ids: &[u32]) -> Vec<PathBuf> {
    m.shards
        .iter()
        .filter(|s| {
            ids.iter()
                .any(|&i| (s.first_location..s.end_location).contains(&i))
        })
        .map(|s| dir.join(&s.file))
        .collect()
}

/// The column `name` of `batch` as an array of type `T`, if it is one.
pub fn column<'a, T: Array + 'static>(batch: &'a RecordBatch, name: &str) -> Option<&'a T> {
    batch
        .column_by_name(name)
        .and_then(|c| c.as_any().downcast_ref::<T>())
}
