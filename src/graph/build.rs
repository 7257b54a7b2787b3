//! [`LocationGraph`]: the locations, their directed successor edges with
//! turn labels, BSD labels and test areas, built from an extract.
//!
//! The steps are [`network`](super::network) (chains between junctions),
//! [`sample`] (spacing and successors),
//! [`labels`](super::labels) (turns, BSD) and [`areas`].
//! Location ids follow chain discovery order, then distance along the chain,
//! so the same extract and settings give the same ids and bytes.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::areas::{self, TestArea};
use super::labels::{BuildingIndex, bsd_pair, turn_label};
use super::network::Network;
use super::sample::{self, Sampling};
use super::{Direction, GraphConfig, GraphError, Location};
use crate::osm::Extract;
use crate::pipeline::TestAreaSpec;
use crate::projection::LocalFrame;

/// A directed successor edge between two states.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Edge {
    /// The location travelled from.
    pub from: u32,
    /// The direction of travel at `from`.
    pub from_direction: Direction,
    /// The location reached.
    pub to: u32,
    /// The direction of travel at `to`.
    pub to_direction: Direction,
    /// Signed change of travel heading, degrees in (−180, 180], positive clockwise.
    pub heading_change_deg: f32,
    /// |heading change| exceeds the turn threshold.
    pub turn: bool,
}

/// Counters for the stage summary and manifest.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct GraphStats {
    /// Length of the drivable network, km.
    pub road_km: f64,
    /// Junctions (nodes with three or more drivable neighbours).
    pub junctions: usize,
    /// Dead ends and border cuts (nodes with one drivable neighbour).
    pub ends: usize,
    /// Chains (runs of road between vertices).
    pub chains: usize,
    /// Drivable ways the ingest cut at nodes missing from the extract.
    pub ways_clipped: u64,
    /// Ways of every kind the ingest cut at missing nodes.
    pub ways_clipped_all: u64,
}

/// The road location graph.
#[derive(Debug, Clone)]
pub struct LocationGraph {
    /// The local metric frame of `x`, `y`.
    pub frame: LocalFrame,
    /// Locations; `locations[i].id == i`.
    pub locations: Vec<Location>,
    /// Directed edges sorted by `(from, from_direction, to, to_direction)`.
    pub edges: Vec<Edge>,
    /// `edges[offsets[s]..offsets[s + 1]]` leave state `s = 2 * id + dir`.
    offsets: Vec<u32>,
    /// Test areas, in configuration order (`Location::area` indexes them).
    pub areas: Vec<TestArea>,
    /// Counters.
    pub stats: GraphStats,
    /// `(chain, metres along it)` of each OSM-sampled location; empty for
    /// imported panoramas.
    chain_positions: Vec<(u32, f64)>,
}

/// Where an OSM-sampled location lies on the road network.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChainPosition {
    /// The chain (a run of road between two vertices, in a stable order).
    pub chain: u32,
    /// Distance along the chain from its first vertex, metres.
    pub along_m: f64,
}

impl LocationGraph {
    /// Builds the graph of `extract`'s drivable roads and grows the test areas.
    pub fn build(
        extract: &Extract,
        config: &GraphConfig,
        test_areas: &[TestAreaSpec],
    ) -> Result<LocationGraph, GraphError> {
        check_config(config)?;
        let net = Network::build(extract, config);
        if net.chains.is_empty() {
            return Err(GraphError::NoDrivableRoads {
                classes: config
                    .road_classes
                    .iter()
                    .map(|c| c.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
            });
        }
        let sampling = sample::place(&net, config.spacing_m);
        let buildings = BuildingIndex::new(&extract.buildings);
        let locations: Vec<Location> = sampling
            .samples
            .par_iter()
            .enumerate()
            .map(|(id, s)| {
                let chain = &net.chains[s.chain as usize];
                let seg = chain.segments[s.segment as usize];
                let road = &extract.roads[seg.road as usize];
                let junction = |v: usize, d: f64| net.vertices[v].junction.then_some(d as f32);
                let plus_ahead = junction(chain.end, chain.length() - s.pos_m);
                let plus_behind = junction(chain.start, s.pos_m);
                let (ahead, behind) = if s.flip {
                    (plus_behind, plus_ahead)
                } else {
                    (plus_ahead, plus_behind)
                };
                let gaps = buildings.gaps(s.xy, s.heading_deg, &config.bsd);
                let (lat, lon) = extract.frame.to_latlon(s.xy);
                Location {
                    id: id as u32,
                    lat,
                    lon,
                    x: s.xy[0],
                    y: s.xy[1],
                    heading_deg: s.heading_deg as f32,
                    road_class: road.class,
                    is_tunnel: road.tunnel,
                    is_bridge: road.bridge,
                    is_motorway: road.class.is_motorway(),
                    junction_ahead_m: ahead,
                    junction_behind_m: behind,
                    bsd: bsd_pair(ahead, behind, gaps, &config.bsd),
                    area: None,
                }
            })
            .collect();
        let successors = successor_lists(&net, &sampling);
        let stats = GraphStats {
            road_km: net.chains.iter().map(|c| c.length()).sum::<f64>() / 1000.0,
            junctions: net.vertices.iter().filter(|v| v.junction).count(),
            ends: net.vertices.iter().filter(|v| v.ends.len() == 1).count(),
            chains: net.chains.len(),
            ways_clipped: extract.stats.drivable_ways_clipped,
            ways_clipped_all: extract.stats.ways_clipped,
        };
        let mut g = Self::assemble(
            extract.frame,
            extract.bbox,
            locations,
            &successors,
            config,
            test_areas,
            stats,
        )?;
        g.chain_positions = sampling
            .samples
            .iter()
            .map(|s| (s.chain, s.pos_m))
            .collect();
        Ok(g)
    }

    /// Builds the graph from locations and their successor lists (one list
    /// per state `2 * id + dir`): labels the edges and grows the test areas.
    /// Used by [`LocationGraph::build`] and the StreetLearn import.
    pub(crate) fn assemble(
        frame: LocalFrame,
        bbox: [f64; 4],
        mut locations: Vec<Location>,
        successors: &[Vec<(u32, Direction)>],
        config: &GraphConfig,
        test_areas: &[TestAreaSpec],
        stats: GraphStats,
    ) -> Result<LocationGraph, GraphError> {
        let mut edges = Vec::new();
        let mut offsets = Vec::with_capacity(successors.len() + 1);
        for (state, list) in successors.iter().enumerate() {
            offsets.push(edges.len() as u32);
            let from = (state / 2) as u32;
            let from_direction = state_direction(state);
            let h0 = locations[from as usize].heading_towards(from_direction);
            for &(to, to_direction) in list {
                let h1 = locations[to as usize].heading_towards(to_direction);
                let (d, turn) = turn_label(h0, h1, config.turn_threshold_deg);
                edges.push(Edge {
                    from,
                    from_direction,
                    to,
                    to_direction,
                    heading_change_deg: d as f32,
                    turn,
                });
            }
        }
        offsets.push(edges.len() as u32);
        let mut neighbours = vec![Vec::new(); locations.len()];
        for e in &edges {
            neighbours[e.from as usize].push(e.to);
            neighbours[e.to as usize].push(e.from);
        }
        for n in &mut neighbours {
            n.sort_unstable();
            n.dedup();
        }
        let areas = areas::assign(&frame, bbox, test_areas, &mut locations, &neighbours)?;
        Ok(LocationGraph {
            frame,
            locations,
            edges,
            offsets,
            areas,
            stats,
            chain_positions: Vec::new(),
        })
    }

    /// Where location `id` lies on the road network; `None` for imported
    /// panoramas.
    pub fn chain_position(&self, id: u32) -> Option<ChainPosition> {
        self.chain_positions
            .get(id as usize)
            .map(|&(chain, along_m)| ChainPosition { chain, along_m })
    }

    /// The edges leaving state `(id, dir)`, sorted by target.
    pub fn successors(&self, id: u32, dir: Direction) -> &[Edge] {
        let s = 2 * id as usize + dir.index() as usize;
        &self.edges[self.offsets[s] as usize..self.offsets[s + 1] as usize]
    }

    /// The names of the test areas, indexed by `Location::area`.
    pub fn area_names(&self) -> Vec<String> {
        self.areas.iter().map(|a| a.name.clone()).collect()
    }
}

/// The successor lists of every state, in state order.
fn successor_lists(net: &Network, sampling: &Sampling) -> Vec<Vec<(u32, Direction)>> {
    (0..sampling.samples.len() as u32 * 2)
        .into_par_iter()
        .map(|s| sampling.successors(net, s / 2, state_direction(s as usize)))
        .collect()
}

/// The direction of state `s = 2 * id + dir`.
pub(crate) fn state_direction(s: usize) -> Direction {
    if s.is_multiple_of(2) {
        Direction::Forward
    } else {
        Direction::Backward
    }
}

/// Rejects settings that cannot give a sensible graph.
pub(crate) fn check_config(config: &GraphConfig) -> Result<(), GraphError> {
    let bad = |key, value: f64, why| {
        Err(GraphError::BadConfig {
            key,
            value: value.to_string(),
            why,
        })
    };
    if !(config.spacing_m.is_finite() && config.spacing_m >= 0.5) {
        return bad(
            "spacing_m",
            config.spacing_m,
            "use a spacing of at least 0.5 m",
        );
    }
    if !(0.0..=180.0).contains(&config.turn_threshold_deg) {
        return bad(
            "turn_threshold_deg",
            config.turn_threshold_deg,
            "use a threshold between 0 and 180 degrees",
        );
    }
    let b = &config.bsd;
    for (key, v) in [
        ("bsd.junction_range_m", b.junction_range_m),
        ("bsd.gap_depth_m", b.gap_depth_m),
        ("bsd.gap_width_m", b.gap_width_m),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return bad(key, v, "use a non-negative distance in metres");
        }
    }
    Ok(())
}
