//! yah's own datasets in the authors' golden layout, so that they and the
//! authors' data run through one localisation and report code path.
//!
//! Each test area becomes a folder `<out>/golden/<area>/`. One golden
//! "location" is one **directed state** of yah's graph (a location and a
//! direction of travel), indexed in (location id, forward before backward)
//! order, because the authors' graph is directed the same way: a successor
//! lies ahead along the heading. Per state:
//!
//! - `yaw_deg`: the heading of travel, rounded to integer degrees (the
//!   layout's type; the rounding moves a turn bit only within 0.5° of the
//!   threshold);
//! - `highway_flag`: tunnel or motorway (excluded from simulated routes);
//! - successors: the graph's directed edges that stay inside the area;
//! - `es_s{1,2}_map.npy`: the tile descriptor of that scale, the rotated
//!   tile for backward travel; `es_s{1,2}_image.npy`: the 4-image
//!   descriptor of that direction (the same for both scales, as in the
//!   authors' release);
//! - `bsd_map.npy`: the graph's BSD bits of that direction, in the order
//!   junction ahead, junction behind, gap left, gap right. There is no
//!   image-side BSD classifier for synthetic views, so BSD rows of the
//!   report appear only for data that ships `bsd_image_<net>.npy`.
//!
//! Routes are simulated with [`crate::localise::simulate`] (seeded, no
//! revisits, no highway states) and written as `test_routes.csv` and
//! `test_turns_{30,45,60}.csv`.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use arrow::array::{Array, FixedSizeListArray, Float32Array, UInt64Array};

use crate::graph::{Direction, Location, read_edges, read_locations};
use crate::localise::golden::{AreaGraph, Location as GoldenLocation, write_graph};
use crate::localise::npy::{encode_npy_f32, encode_npy_u8};
use crate::localise::simulate::{simulate_routes, write_routes};
use crate::pipeline::Pipeline;
use crate::store::{read_parquet, write_bytes_atomic};

/// The six descriptors of one location, as `yah embed` writes them.
#[derive(Debug, Clone, Copy)]
struct LocationDescriptors {
    tile: [[[f32; 16]; 2]; 2],
    image: [[f32; 16]; 2],
}

/// Reads `descriptors.parquet` (see `train::descriptors`) by location id.
fn read_descriptors(path: &Path) -> anyhow::Result<HashMap<u32, LocationDescriptors>> {
    let mut out = HashMap::new();
    for batch in read_parquet(path)? {
        let ids = batch
            .column_by_name("location")
            .and_then(|c| c.as_any().downcast_ref::<UInt64Array>())
            .ok_or_else(|| {
                anyhow::anyhow!(
                    "{}: no `location` column; rerun `yah embed`",
                    path.display()
                )
            })?;
        let col = |name: &str| -> anyhow::Result<&Float32Array> {
            batch
                .column_by_name(name)
                .and_then(|c| c.as_any().downcast_ref::<FixedSizeListArray>())
                .and_then(|l| l.values().as_any().downcast_ref::<Float32Array>())
                .ok_or_else(|| {
                    anyhow::anyhow!(
                        "{}: no 16-D `{name}` column; rerun `yah embed`",
                        path.display()
                    )
                })
        };
        let cols = [
            col("tile_s1")?,
            col("tile_s1_rev")?,
            col("tile_s2")?,
            col("tile_s2_rev")?,
            col("image")?,
            col("image_rev")?,
        ];
        for r in 0..batch.num_rows() {
            let v = |c: usize| -> [f32; 16] {
                let mut a = [0f32; 16];
                a.copy_from_slice(&cols[c].values()[r * 16..r * 16 + 16]);
                a
            };
            out.insert(
                ids.value(r) as u32,
                LocationDescriptors {
                    tile: [[v(0), v(1)], [v(2), v(3)]],
                    image: [v(4), v(5)],
                },
            );
        }
    }
    Ok(out)
}

/// A test area written in the golden layout.
#[derive(Debug, Clone)]
pub struct ExportedArea {
    /// The area's name.
    pub name: String,
    /// Its golden-layout folder.
    pub folder: PathBuf,
    /// Per golden state (row of the descriptor arrays), in order: its
    /// location and direction of travel.
    pub states: Vec<(u32, Direction)>,
}

/// Writes every test area of the pipeline's dataset in the golden layout
/// and returns them in configuration order, with the dataset's locations.
pub fn export_areas(p: &Pipeline) -> anyhow::Result<(Vec<Location>, Vec<ExportedArea>)> {
    let dir = &p.dataset.out;
    let locations = read_locations(&dir.join("locations.parquet"))?;
    let edges = read_edges(&dir.join("edges.parquet"))?;
    let desc_path = dir.join("descriptors.parquet");
    let descriptors = read_descriptors(&desc_path).map_err(|e| {
        e.context(format!(
            "run `yah embed --pipeline` first ({})",
            desc_path.display()
        ))
    })?;
    let mut out = Vec::new();
    for (a, spec) in p.test_areas.iter().enumerate() {
        let folder = dir.join("golden").join(&spec.name);
        let states = export_area(a as u16, &locations, &edges, &descriptors, p, &folder)?;
        out.push(ExportedArea {
            name: spec.name.clone(),
            folder,
            states,
        });
    }
    Ok((locations, out))
}

fn export_area(
    area: u16,
    locations: &[Location],
    edges: &[crate::graph::Edge],
    descriptors: &HashMap<u32, LocationDescriptors>,
    p: &Pipeline,
    folder: &Path,
) -> anyhow::Result<Vec<(u32, Direction)>> {
    let dirs = [Direction::Forward, Direction::Backward];
    let members: Vec<&Location> = locations.iter().filter(|l| l.area == Some(area)).collect();
    anyhow::ensure!(!members.is_empty(), "test area {area} has no locations");
    let index: HashMap<(u32, u8), u32> = members
        .iter()
        .flat_map(|l| dirs.map(|d| (l.id, d.index())))
        .enumerate()
        .map(|(i, k)| (k, i as u32))
        .collect();
    let n = members.len() * 2;
    let mut successors = vec![Vec::new(); n];
    for e in edges {
        if let (Some(&a), Some(&b)) = (
            index.get(&(e.from, e.from_direction.index())),
            index.get(&(e.to, e.to_direction.index())),
        ) {
            successors[a as usize].push(b);
        }
    }
    let mut states = Vec::with_capacity(n);
    let (mut map, mut image, mut bsd) = ([Vec::new(), Vec::new()], Vec::new(), Vec::new());
    for l in &members {
        let d = descriptors.get(&l.id).ok_or_else(|| {
            anyhow::anyhow!(
                "location {} has no descriptors; rerun `yah embed --pipeline`",
                l.id
            )
        })?;
        for dir in dirs {
            let k = dir.index() as usize;
            states.push(GoldenLocation {
                yaw_deg: (l.heading_towards(dir).round() as i32).rem_euclid(360),
                highway: l.is_tunnel || l.is_motorway,
                lat_lon: Some((l.lat, l.lon)),
            });
            map[0].extend_from_slice(&d.tile[0][k]);
            map[1].extend_from_slice(&d.tile[1][k]);
            image.extend_from_slice(&d.image[k]);
            let b = l.bsd[k];
            bsd.extend(
                [b.junction_ahead, b.junction_behind, b.gap_left, b.gap_right].map(u8::from),
            );
        }
    }
    let graph = AreaGraph::new(states, &successors);
    std::fs::create_dir_all(folder)?;
    write_graph(folder, &graph)?;
    for (s, m) in map.iter().enumerate() {
        let scale = s + 1;
        write_bytes_atomic(
            &folder.join(format!("es_s{scale}_map.npy")),
            &encode_npy_f32(n, 16, m),
        )?;
        write_bytes_atomic(
            &folder.join(format!("es_s{scale}_image.npy")),
            &encode_npy_f32(n, 16, &image),
        )?;
    }
    write_bytes_atomic(&folder.join("bsd_map.npy"), &encode_npy_u8(n, 4, &bsd))?;
    let routes = simulate_routes(
        &graph,
        p.eval.routes_per_area,
        p.eval.route_length,
        p.dataset.seed ^ area as u64,
    )?;
    write_routes(folder, &graph, &routes)?;
    Ok(members
        .iter()
        .flat_map(|l| dirs.map(|d| (l.id, d)))
        .collect())
}
