//! `edges.parquet`: the directed successor edges, one row per edge.
//!
//! Columns: `from` u32, `from_direction` u8 (0 forward, 1 backward), `to`
//! u32, `to_direction` u8, `heading_change_deg` f32 (signed, clockwise
//! positive), `turn` bool. Rows are sorted by `(from, from_direction, to,
//! to_direction)`.

use std::path::Path;
use std::sync::Arc;

use arrow::array::{ArrayRef, BooleanArray, Float32Array, UInt8Array, UInt32Array};
use arrow::datatypes::{DataType, Field, Schema, SchemaRef};
use arrow::record_batch::RecordBatch;

use super::Direction;
use super::build::Edge;
use crate::store::{ParquetError, read_parquet, write_parquet};

/// The Arrow schema of `edges.parquet`.
pub fn edges_schema() -> SchemaRef {
    Arc::new(Schema::new(vec![
        Field::new("from", DataType::UInt32, false),
        Field::new("from_direction", DataType::UInt8, false),
        Field::new("to", DataType::UInt32, false),
        Field::new("to_direction", DataType::UInt8, false),
        Field::new("heading_change_deg", DataType::Float32, false),
        Field::new("turn", DataType::Boolean, false),
    ]))
}

/// Writes `edges.parquet` atomically.
pub fn write_edges(path: &Path, edges: &[Edge]) -> Result<(), ParquetError> {
    let columns: Vec<ArrayRef> = vec![
        Arc::new(UInt32Array::from_iter_values(edges.iter().map(|e| e.from))),
        Arc::new(UInt8Array::from_iter_values(
            edges.iter().map(|e| e.from_direction.index()),
        )),
        Arc::new(UInt32Array::from_iter_values(edges.iter().map(|e| e.to))),
        Arc::new(UInt8Array::from_iter_values(
            edges.iter().map(|e| e.to_direction.index()),
        )),
        Arc::new(Float32Array::from_iter_values(
            edges.iter().map(|e| e.heading_change_deg),
        )),
        Arc::new(BooleanArray::from_iter(edges.iter().map(|e| Some(e.turn)))),
    ];
    let schema = edges_schema();
    let batch =
        RecordBatch::try_new(schema.clone(), columns).map_err(|e| ParquetError::format(path, e))?;
    write_parquet(path, schema, &[batch])
}

/// Reads `edges.parquet` back, checking its schema.
pub fn read_edges(path: &Path) -> Result<Vec<Edge>, ParquetError> {
    let mut out = Vec::new();
    for batch in read_parquet(path)? {
        macro_rules! column {
            ($name:literal, $ty:ty) => {
                batch
                    .column_by_name($name)
                    .and_then(|c| c.as_any().downcast_ref::<$ty>())
                    .ok_or_else(|| {
                        ParquetError::format(
                            path,
                            concat!(
                                "column `",
                                $name,
                                "` is missing or has the wrong type; rebuild it with `yah graph`"
                            ),
                        )
                    })?
            };
        }
        let from = column!("from", UInt32Array);
        let from_dir = column!("from_direction", UInt8Array);
        let to = column!("to", UInt32Array);
        let to_dir = column!("to_direction", UInt8Array);
        let dh = column!("heading_change_deg", Float32Array);
        let turn = column!("turn", BooleanArray);
        let dir = |v: u8, i: usize| {
            Direction::from_index(v).ok_or_else(|| {
                ParquetError::format(path, format!("row {i}: direction {v} is not 0 or 1"))
            })
        };
        for i in 0..batch.num_rows() {
            out.push(Edge {
                from: from.value(i),
                from_direction: dir(from_dir.value(i), i)?,
                to: to.value(i),
                to_direction: dir(to_dir.value(i), i)?,
                heading_change_deg: dh.value(i),
                turn: turn.value(i),
            });
        }
    }
    Ok(out)
}
