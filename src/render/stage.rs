//! The tiles stage: every location at every scale into a Parquet shard set
//! (`tiles-00000.parquet`, …, `tiles-manifest.json`).
//!
//! One row per (location, scale): `location_id` u32, `scale` utf8 (`s1`,
//! `s2`, …), `metres_across` f32, `heading_deg` f32 (the location's forward
//! heading, which points up) and `png` binary (RGB PNG). The backward
//! direction's tile is the same image turned 180°
//! ([`super::encode::rotate_180`]).

use std::ops::Range;
use std::sync::Arc;

use arrow::array::{ArrayRef, BinaryArray, Float32Array, StringArray, UInt32Array};
use arrow::datatypes::{DataType, Field, Schema, SchemaRef};
use arrow::record_batch::RecordBatch;
use indicatif::ProgressBar;
use rayon::prelude::*;

use super::config::TileConfig;
use super::draw::{Renderer, Scratch, TileView};
use crate::projection::Xy;

/// The Arrow schema of a tiles shard.
pub fn tiles_schema() -> SchemaRef {
    Arc::new(Schema::new(vec![
        Field::new("location_id", DataType::UInt32, false),
        Field::new("scale", DataType::Utf8, false),
        Field::new("metres_across", DataType::Float32, false),
        Field::new("heading_deg", DataType::Float32, false),
        Field::new("png", DataType::Binary, false),
    ]))
}

/// The name of scale `i`: `s1`, `s2`, …
pub fn scale_name(i: usize) -> String {
    format!("s{}", i + 1)
}

/// What the tiles stage needs of one location.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TileSite {
    /// Location id.
    pub id: u32,
    /// Position in the extract's frame.
    pub xy: Xy,
    /// The heading that points up.
    pub heading_deg: f32,
}

/// Renders and encodes the tiles of `sites` (ids in `range`, looked up as
/// `sites[id]`) at every scale of `cfg`, in parallel; rows are ordered by
/// location, then scale.
pub fn tiles_batch(
    renderer: &Renderer,
    cfg: &TileConfig,
    sites: &[TileSite],
    range: Range<u32>,
    progress: &ProgressBar,
) -> Result<RecordBatch, String> {
    let rows: Vec<Vec<(u32, usize, Vec<u8>)>> = sites[range.start as usize..range.end as usize]
        .par_iter()
        .map_init(Scratch::default, |scratch, site| {
            let row = cfg
                .scales_m
                .iter()
                .enumerate()
                .map(|(si, &m)| {
                    let view = TileView {
                        centre: site.xy,
                        heading_deg: site.heading_deg as f64,
                        metres_across: m,
                        size_px: cfg.size_px,
                    };
                    let mut png = Vec::new();
                    renderer.render_png(&view, scratch, &mut png);
                    (site.id, si, png)
                })
                .collect();
            progress.inc(1);
            row
        })
        .collect();
    let rows: Vec<(u32, usize, Vec<u8>)> = rows.into_iter().flatten().collect();
    let heading = |id: u32| sites[id as usize].heading_deg;
    let cols: Vec<ArrayRef> = vec![
        Arc::new(UInt32Array::from_iter_values(rows.iter().map(|r| r.0))),
        Arc::new(StringArray::from_iter_values(
            rows.iter().map(|r| scale_name(r.1)),
        )),
        Arc::new(Float32Array::from_iter_values(
            rows.iter().map(|r| cfg.scales_m[r.1] as f32),
        )),
        Arc::new(Float32Array::from_iter_values(
            rows.iter().map(|r| heading(r.0)),
        )),
        Arc::new(BinaryArray::from_iter_values(
            rows.iter().map(|r| r.2.as_slice()),
        )),
    ];
    RecordBatch::try_new(tiles_schema(), cols).map_err(|e| e.to_string())
}
