//! `locations.parquet`: one row per location, the graph stage's main output
//! and the input of the tiles and views stages.
//!
//! Columns: `id` u32, `lat` `lon` `x` `y` f64, `heading_deg` f32,
//! `road_class` utf8, `is_tunnel` `is_bridge` `is_motorway` bool,
//! `junction_ahead_m` `junction_behind_m` f32 (null: no junction),
//! `bsd_forward` `bsd_backward` u8 (bits: junction ahead, behind, gap left,
//! right), `area_id` u16 (null: training) and `area` utf8 (the area's name).

use std::path::Path;
use std::sync::Arc;

use arrow::array::{
    Array, ArrayRef, BooleanArray, Float32Array, Float64Array, StringArray, UInt8Array,
    UInt16Array, UInt32Array,
};
use arrow::datatypes::{DataType, Field, Schema, SchemaRef};
use arrow::record_batch::RecordBatch;

use super::location::{Bsd, Location};
use crate::osm::RoadClass;
use crate::store::{ParquetError, read_parquet, write_parquet};

/// The Arrow schema of `locations.parquet`.
pub fn locations_schema() -> SchemaRef {
    let f = |n: &str, t: DataType, null: bool| Field::new(n, t, null);
    Arc::new(Schema::new(vec![
        f("id", DataType::UInt32, false),
        f("lat", DataType::Float64, false),
        f("lon", DataType::Float64, false),
        f("x", DataType::Float64, false),
        f("y", DataType::Float64, false),
        f("heading_deg", DataType::Float32, false),
        f("road_class", DataType::Utf8, false),
        f("is_tunnel", DataType::Boolean, false),
        f("is_bridge", DataType::Boolean, false),
        f("is_motorway", DataType::Boolean, false),
        f("junction_ahead_m", DataType::Float32, true),
        f("junction_behind_m", DataType::Float32, true),
        f("bsd_forward", DataType::UInt8, false),
        f("bsd_backward", DataType::UInt8, false),
        f("area_id", DataType::UInt16, true),
        f("area", DataType::Utf8, true),
    ]))
}

/// Writes `locations.parquet` atomically. `area_names[i]` names area `i`.
pub fn write_locations(
    path: &Path,
    locations: &[Location],
    area_names: &[String],
) -> Result<(), ParquetError> {
    let col = |a: ArrayRef| a;
    let area_name = |l: &Location| l.area.and_then(|a| area_names.get(a as usize).cloned());
    let columns: Vec<ArrayRef> = vec![
        col(Arc::new(UInt32Array::from_iter_values(
            locations.iter().map(|l| l.id),
        ))),
        col(Arc::new(Float64Array::from_iter_values(
            locations.iter().map(|l| l.lat),
        ))),
        col(Arc::new(Float64Array::from_iter_values(
            locations.iter().map(|l| l.lon),
        ))),
        col(Arc::new(Float64Array::from_iter_values(
            locations.iter().map(|l| l.x),
        ))),
        col(Arc::new(Float64Array::from_iter_values(
            locations.iter().map(|l| l.y),
        ))),
        col(Arc::new(Float32Array::from_iter_values(
            locations.iter().map(|l| l.heading_deg),
        ))),
        col(Arc::new(StringArray::from_iter_values(
            locations.iter().map(|l| l.road_class.as_str()),
        ))),
        col(Arc::new(BooleanArray::from_iter(
            locations.iter().map(|l| Some(l.is_tunnel)),
        ))),
        col(Arc::new(BooleanArray::from_iter(
            locations.iter().map(|l| Some(l.is_bridge)),
        ))),
        col(Arc::new(BooleanArray::from_iter(
            locations.iter().map(|l| Some(l.is_motorway)),
        ))),
        col(Arc::new(Float32Array::from_iter(
            locations.iter().map(|l| l.junction_ahead_m),
        ))),
        col(Arc::new(Float32Array::from_iter(
            locations.iter().map(|l| l.junction_behind_m),
        ))),
        col(Arc::new(UInt8Array::from_iter_values(
            locations.iter().map(|l| l.bsd[0].bits()),
        ))),
        col(Arc::new(UInt8Array::from_iter_values(
            locations.iter().map(|l| l.bsd[1].bits()),
        ))),
        col(Arc::new(UInt16Array::from_iter(
            locations.iter().map(|l| l.area),
        ))),
        col(Arc::new(StringArray::from_iter(
            locations.iter().map(area_name),
        ))),
    ];
    let schema = locations_schema();
    let batch =
        RecordBatch::try_new(schema.clone(), columns).map_err(|e| ParquetError::format(path, e))?;
    write_parquet(path, schema, &[batch])
}

/// Reads `locations.parquet` back, checking its schema and dense ids.
pub fn read_locations(path: &Path) -> Result<Vec<Location>, ParquetError> {
    let mut out = Vec::new();
    for batch in read_parquet(path)? {
        let bad = |what: &str| {
            ParquetError::format(
                path,
                format!(
                    "column `{what}` is missing or has the wrong type; rebuild it with `yah graph`"
                ),
            )
        };
        macro_rules! column {
            ($name:literal, $ty:ty) => {
                batch
                    .column_by_name($name)
                    .and_then(|c| c.as_any().downcast_ref::<$ty>())
                    .ok_or_else(|| bad($name))?
            };
        }
        let id = column!("id", UInt32Array);
        let lat = column!("lat", Float64Array);
        let lon = column!("lon", Float64Array);
        let x = column!("x", Float64Array);
        let y = column!("y", Float64Array);
        let heading = column!("heading_deg", Float32Array);
        let class = column!("road_class", StringArray);
        let tunnel = column!("is_tunnel", BooleanArray);
        let bridge = column!("is_bridge", BooleanArray);
        let motorway = column!("is_motorway", BooleanArray);
        let ahead = column!("junction_ahead_m", Float32Array);
        let behind = column!("junction_behind_m", Float32Array);
        let bsd_f = column!("bsd_forward", UInt8Array);
        let bsd_b = column!("bsd_backward", UInt8Array);
        let area = column!("area_id", UInt16Array);
        let opt_f32 = |a: &Float32Array, i: usize| (!a.is_null(i)).then(|| a.value(i));
        for i in 0..batch.num_rows() {
            let road_class = RoadClass::ALL
                .into_iter()
                .find(|c| c.as_str() == class.value(i))
                .ok_or_else(|| {
                    ParquetError::format(
                        path,
                        format!("row {i}: unknown road_class `{}`", class.value(i)),
                    )
                })?;
            let l = Location {
                id: id.value(i),
                lat: lat.value(i),
                lon: lon.value(i),
                x: x.value(i),
                y: y.value(i),
                heading_deg: heading.value(i),
                road_class,
                is_tunnel: tunnel.value(i),
                is_bridge: bridge.value(i),
                is_motorway: motorway.value(i),
                junction_ahead_m: opt_f32(ahead, i),
                junction_behind_m: opt_f32(behind, i),
                bsd: [
                    Bsd::from_bits(bsd_f.value(i)),
                    Bsd::from_bits(bsd_b.value(i)),
                ],
                area: (!area.is_null(i)).then(|| area.value(i)),
            };
            if l.id as usize != out.len() {
                return Err(ParquetError::format(
                    path,
                    format!(
                        "row {}: id {} breaks the dense 0..n order; rebuild it with `yah graph`",
                        out.len(),
                        l.id
                    ),
                ));
            }
            out.push(l);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(id: u32, area: Option<u16>) -> Location {
        Location {
            id,
            lat: 60.17 + id as f64 * 1e-4,
            lon: 24.94,
            x: id as f64 * 10.0,
            y: -3.5,
            heading_deg: 91.5,
            road_class: RoadClass::Residential,
            is_tunnel: id.is_multiple_of(2),
            is_bridge: false,
            is_motorway: false,
            junction_ahead_m: if id == 0 { None } else { Some(12.0) },
            junction_behind_m: Some(3.0),
            bsd: [Bsd::from_bits(0b0101), Bsd::from_bits(0b1010)],
            area,
        }
    }

    #[test]
    fn locations_round_trip_byte_identically() {
        let dir = tempfile::tempdir().unwrap();
        let locs = vec![sample(0, Some(0)), sample(1, None), sample(2, Some(0))];
        let names = vec!["centre".to_string()];
        let p = dir.path().join("locations.parquet");
        write_locations(&p, &locs, &names).unwrap();
        assert_eq!(read_locations(&p).unwrap(), locs);
        let first = std::fs::read(&p).unwrap();
        write_locations(&p, &locs, &names).unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), first, "same rows, same bytes");
    }
}
