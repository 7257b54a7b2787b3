//! StreetLearn import: panoramas become the locations, in place of points
//! sampled along OSM roads.
//!
//! Two layouts are read from a directory:
//! - the 2019 JPEG release: headerless `nodes.txt` (`pano_id,yaw,lat,lon`;
//!   yaw may be negative) and `links.txt` (`pano_id,bearing,neighbor`);
//! - Touchdown: `nodes.txt` with the header
//!   `panoid,pano_yaw_angle,latitude,longitude` and `links.txt` with
//!   `start_panoid,heading,end_panoid`.
//!
//! A header line is recognised by its first field (`panoid`,
//! `start_panoid`), so either file may come from either layout.
//!
//! Each panorama is a location, in `nodes.txt` order: its own lat/lon
//! (projected into the OSM extract's frame), its yaw as the forward heading
//! (normalised to [0, 360)). The directed graph is `links.txt`: state
//! `(pano, dir)` travelling at heading θ has as successors the linked
//! neighbours whose link bearing is within 90° of θ (so there is no
//! reversal), entered in the direction of theirs closest to the bearing.
//! Road class and tunnel/bridge flags come from the nearest drivable OSM
//! road within [`ROAD_MATCH_M`] (else `unclassified`). A junction is a
//! panorama with three or more distinct neighbours; the distances to the
//! nearest junction ahead/behind are searched along successors up to
//! [`JUNCTION_SEARCH_M`]. Turn and BSD labels are then computed exactly as
//! for OSM-sampled locations, with building gaps from the extract's
//! buildings.

use std::collections::{BTreeSet, BinaryHeap, HashMap};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow::array::{ArrayRef, StringArray, UInt32Array};
use arrow::datatypes::{DataType, Field, Schema};
use arrow::record_batch::RecordBatch;
use rayon::prelude::*;
use rstar::RTree;
use rstar::primitives::{GeomWithData, Line};

use super::build::{GraphStats, check_config};
use super::labels::{BuildingIndex, bsd_pair};
use super::{Direction, GraphConfig, GraphError, Location, LocationGraph};
use crate::osm::{Extract, RoadClass};
use crate::pipeline::TestAreaSpec;
use crate::projection::{Xy, distance, heading_change_deg};
use crate::store::{ParquetError, write_parquet};

/// A panorama takes the attributes of the nearest drivable road within this
/// distance, metres.
pub const ROAD_MATCH_M: f64 = 25.0;
/// Junctions further than this along the graph are not looked for, metres.
pub const JUNCTION_SEARCH_M: f64 = 100.0;
/// Name of the table mapping location ids to panorama ids.
pub const PANOS_FILE: &str = "streetlearn_panos.parquet";

/// One panorama of `nodes.txt`.
#[derive(Debug, Clone, PartialEq)]
pub struct Pano {
    /// The panorama id (`<pano_id>.jpg` in the 2019 release).
    pub id: String,
    /// Heading of the panorama's centre column, degrees clockwise from north.
    pub yaw_deg: f64,
    /// Latitude, degrees.
    pub lat: f64,
    /// Longitude, degrees.
    pub lon: f64,
}

/// One link of `links.txt`.
#[derive(Debug, Clone, PartialEq)]
pub struct Link {
    /// Index of the panorama the link leaves.
    pub from: u32,
    /// Bearing of the link, degrees clockwise from north.
    pub bearing_deg: f64,
    /// Index of the neighbour.
    pub to: u32,
}

/// The panoramas and links of a StreetLearn directory.
#[derive(Debug, Clone)]
pub struct StreetLearn {
    /// Panoramas in file order; location `i` is `panos[i]`.
    pub panos: Vec<Pano>,
    /// Links in file order.
    pub links: Vec<Link>,
}

fn malformed(path: &Path, line: usize, message: impl Into<String>) -> GraphError {
    GraphError::StreetLearn {
        path: path.to_path_buf(),
        line,
        message: message.into(),
    }
}

/// The non-empty data lines of a CSV file, 1-based, with its header (a first
/// line whose first field is `header`) skipped.
fn data_lines(path: &Path, header: &str) -> Result<Vec<(usize, Vec<String>)>, GraphError> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        malformed(
            path,
            0,
            format!("cannot read ({e}): a StreetLearn directory holds nodes.txt and links.txt"),
        )
    })?;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        let fields: Vec<String> = line.split(',').map(|f| f.trim().to_string()).collect();
        if i == 0 && fields[0].eq_ignore_ascii_case(header) {
            continue;
        }
        out.push((i + 1, fields));
    }
    Ok(out)
}

fn number(path: &Path, line: usize, what: &str, v: &str) -> Result<f64, GraphError> {
    v.parse::<f64>()
        .ok()
        .filter(|x| x.is_finite())
        .ok_or_else(|| malformed(path, line, format!("{what} `{v}` is not a number")))
}

impl StreetLearn {
    /// Reads `nodes.txt` and `links.txt` of `dir` (either layout).
    pub fn read(dir: &Path) -> Result<StreetLearn, GraphError> {
        let nodes_path = dir.join("nodes.txt");
        let links_path = dir.join("links.txt");
        let mut panos = Vec::new();
        let mut index: HashMap<String, u32> = HashMap::new();
        for (line, f) in data_lines(&nodes_path, "panoid")? {
            if f.len() != 4 {
                return Err(malformed(
                    &nodes_path,
                    line,
                    format!("expected 4 fields `pano_id,yaw,lat,lon`, found {}", f.len()),
                ));
            }
            let p = Pano {
                id: f[0].clone(),
                yaw_deg: number(&nodes_path, line, "yaw", &f[1])?,
                lat: number(&nodes_path, line, "latitude", &f[2])?,
                lon: number(&nodes_path, line, "longitude", &f[3])?,
            };
            if !(-90.0..=90.0).contains(&p.lat) || !(-180.0..=180.0).contains(&p.lon) {
                return Err(malformed(
                    &nodes_path,
                    line,
                    "latitude/longitude out of range (is the column order pano_id,yaw,lat,lon?)",
                ));
            }
            if index.insert(p.id.clone(), panos.len() as u32).is_some() {
                return Err(malformed(
                    &nodes_path,
                    line,
                    format!("panorama `{}` is listed twice", p.id),
                ));
            }
            panos.push(p);
        }
        if panos.is_empty() {
            return Err(malformed(&nodes_path, 0, "holds no panoramas"));
        }
        let mut links = Vec::new();
        for (line, f) in data_lines(&links_path, "start_panoid")? {
            if f.len() != 3 {
                return Err(malformed(
                    &links_path,
                    line,
                    format!(
                        "expected 3 fields `pano_id,bearing,neighbor`, found {}",
                        f.len()
                    ),
                ));
            }
            let id = |s: &str| {
                index.get(s).copied().ok_or_else(|| {
                    malformed(
                        &links_path,
                        line,
                        format!("unknown panorama id `{s}`: it is not in nodes.txt"),
                    )
                })
            };
            let (from, to) = (id(&f[0])?, id(&f[2])?);
            let bearing_deg = number(&links_path, line, "bearing", &f[1])?;
            if from != to {
                links.push(Link {
                    from,
                    bearing_deg,
                    to,
                });
            }
        }
        Ok(StreetLearn { panos, links })
    }

    /// The files this import reads, for the manifest.
    pub fn files(dir: &Path) -> [PathBuf; 2] {
        [dir.join("nodes.txt"), dir.join("links.txt")]
    }

    /// Builds the location graph of the panoramas, with labels from `extract`.
    pub fn to_graph(
        &self,
        extract: &Extract,
        config: &GraphConfig,
        test_areas: &[TestAreaSpec],
    ) -> Result<LocationGraph, GraphError> {
        check_config(config)?;
        let frame = extract.frame;
        let xy: Vec<Xy> = self
            .panos
            .iter()
            .map(|p| frame.to_xy(p.lat, p.lon))
            .collect();
        let heading: Vec<f64> = self
            .panos
            .iter()
            .map(|p| p.yaw_deg.rem_euclid(360.0))
            .collect();
        let n = self.panos.len();
        let mut out_links: Vec<Vec<(u32, f64)>> = vec![Vec::new(); n];
        let mut degree: Vec<BTreeSet<u32>> = vec![BTreeSet::new(); n];
        for l in &self.links {
            out_links[l.from as usize].push((l.to, l.bearing_deg.rem_euclid(360.0)));
            degree[l.from as usize].insert(l.to);
            degree[l.to as usize].insert(l.from);
        }
        let travel = |i: usize, d: Direction| match d {
            Direction::Forward => heading[i],
            Direction::Backward => (heading[i] + 180.0) % 360.0,
        };
        let successors: Vec<Vec<(u32, Direction)>> = (0..2 * n)
            .map(|s| {
                let (i, d) = (s / 2, state_direction(s));
                let mut v: Vec<(u32, Direction)> = out_links[i]
                    .iter()
                    .filter(|&&(_, b)| heading_change_deg(travel(i, d), b).abs() <= 90.0)
                    .map(|&(j, b)| {
                        let fwd = heading_change_deg(b, heading[j as usize]).abs() <= 90.0;
                        (
                            j,
                            if fwd {
                                Direction::Forward
                            } else {
                                Direction::Backward
                            },
                        )
                    })
                    .collect();
                v.sort_unstable();
                v.dedup();
                v
            })
            .collect();
        let junction: Vec<bool> = degree.iter().map(|d| d.len() >= 3).collect();
        let roads = RoadIndex::new(extract, config);
        let buildings = BuildingIndex::new(&extract.buildings);
        let locations: Vec<Location> = (0..n)
            .into_par_iter()
            .map(|i| {
                let ahead = nearest_junction(i, Direction::Forward, &successors, &xy, &junction);
                let behind = nearest_junction(i, Direction::Backward, &successors, &xy, &junction);
                let (class, tunnel, bridge) = roads.attributes(xy[i]);
                let gaps = buildings.gaps(xy[i], heading[i], &config.bsd);
                Location {
                    id: i as u32,
                    lat: self.panos[i].lat,
                    lon: self.panos[i].lon,
                    x: xy[i][0],
                    y: xy[i][1],
                    heading_deg: heading[i] as f32,
                    road_class: class,
                    is_tunnel: tunnel,
                    is_bridge: bridge,
                    is_motorway: class.is_motorway(),
                    junction_ahead_m: ahead,
                    junction_behind_m: behind,
                    bsd: bsd_pair(ahead, behind, gaps, &config.bsd),
                    area: None,
                }
            })
            .collect();
        let mut pairs = BTreeSet::new();
        for l in &self.links {
            pairs.insert((l.from.min(l.to), l.from.max(l.to)));
        }
        let stats = GraphStats {
            road_km: pairs
                .iter()
                .map(|&(a, b)| distance(xy[a as usize], xy[b as usize]))
                .sum::<f64>()
                / 1000.0,
            junctions: junction.iter().filter(|&&j| j).count(),
            ends: degree.iter().filter(|d| d.len() == 1).count(),
            chains: 0,
            ways_clipped: extract.stats.drivable_ways_clipped,
            ways_clipped_all: extract.stats.ways_clipped,
        };
        LocationGraph::assemble(
            frame,
            extract.bbox,
            locations,
            &successors,
            config,
            test_areas,
            stats,
        )
    }

    /// Writes `streetlearn_panos.parquet` (`location_id` u32, `pano_id`
    /// utf8) atomically, so the views stage can find `<pano_id>.jpg`.
    pub fn write_panos(&self, path: &Path) -> Result<(), ParquetError> {
        let schema = Arc::new(Schema::new(vec![
            Field::new("location_id", DataType::UInt32, false),
            Field::new("pano_id", DataType::Utf8, false),
        ]));
        let columns: Vec<ArrayRef> = vec![
            Arc::new(UInt32Array::from_iter_values(0..self.panos.len() as u32)),
            Arc::new(StringArray::from_iter_values(
                self.panos.iter().map(|p| p.id.as_str()),
            )),
        ];
        let batch = RecordBatch::try_new(schema.clone(), columns)
            .map_err(|e| ParquetError::format(path, e))?;
        write_parquet(path, schema, &[batch])
    }
}

fn state_direction(s: usize) -> Direction {
    if s % 2 == 0 {
        Direction::Forward
    } else {
        Direction::Backward
    }
}

/// Along-graph distance from `(i, d)` to the nearest junction, by Dijkstra
/// over successors up to [`JUNCTION_SEARCH_M`]; 0 at a junction.
fn nearest_junction(
    i: usize,
    d: Direction,
    successors: &[Vec<(u32, Direction)>],
    xy: &[Xy],
    junction: &[bool],
) -> Option<f32> {
    #[derive(PartialEq)]
    struct Item(f64, usize, usize);
    impl Eq for Item {}
    impl PartialOrd for Item {
        fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
            Some(self.cmp(o))
        }
    }
    impl Ord for Item {
        fn cmp(&self, o: &Self) -> std::cmp::Ordering {
            o.0.total_cmp(&self.0).then(o.1.cmp(&self.1))
        }
    }
    let mut best: HashMap<usize, f64> = HashMap::new();
    let mut heap = BinaryHeap::from([Item(0.0, i, 2 * i + d.index() as usize)]);
    while let Some(Item(dist, loc, state)) = heap.pop() {
        if junction[loc] {
            return Some(dist as f32);
        }
        if best.get(&state).is_some_and(|&b| b < dist) {
            continue;
        }
        for &(j, dj) in &successors[state] {
            let nd = dist + distance(xy[loc], xy[j as usize]);
            let s2 = 2 * j as usize + dj.index() as usize;
            if nd <= JUNCTION_SEARCH_M && best.get(&s2).is_none_or(|&b| nd < b) {
                best.insert(s2, nd);
                heap.push(Item(nd, j as usize, s2));
            }
        }
    }
    None
}

/// Drivable road segments indexed for the nearest-road match.
struct RoadIndex<'a> {
    extract: &'a Extract,
    tree: RTree<GeomWithData<Line<[f64; 2]>, u32>>,
}

impl<'a> RoadIndex<'a> {
    fn new(extract: &'a Extract, config: &GraphConfig) -> RoadIndex<'a> {
        let mut segs = Vec::new();
        for (ri, r) in extract.roads.iter().enumerate() {
            if config.road_classes.contains(&r.class) {
                for w in r.line.0.windows(2) {
                    segs.push(GeomWithData::new(
                        Line::new([w[0].x, w[0].y], [w[1].x, w[1].y]),
                        ri as u32,
                    ));
                }
            }
        }
        RoadIndex {
            extract,
            tree: RTree::bulk_load(segs),
        }
    }

    /// Class, tunnel and bridge of the nearest road within [`ROAD_MATCH_M`].
    fn attributes(&self, xy: Xy) -> (RoadClass, bool, bool) {
        use rstar::PointDistance;
        match self.tree.nearest_neighbor(xy) {
            Some(s) if s.geom().distance_2(&xy) <= ROAD_MATCH_M * ROAD_MATCH_M => {
                let r = &self.extract.roads[s.data as usize];
                (r.class, r.tunnel, r.bridge)
            }
            _ => (RoadClass::Unclassified, false, false),
        }
    }
}
