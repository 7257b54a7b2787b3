//! Hand-made extracts for tests and benchmarks: roads given as node ids
//! and points in the local frame (shared ids make junctions), rectangular
//! buildings.

use geo::{LineString, MultiPolygon, polygon};

use crate::osm::{Building, Extract, IngestStats, Oneway, Road, RoadClass};
use crate::projection::{LocalFrame, Xy};

/// Builds an [`Extract`] piece by piece.
#[derive(Debug, Clone)]
pub struct ExtractBuilder {
    frame: LocalFrame,
    roads: Vec<Road>,
    buildings: Vec<Building>,
}

impl Default for ExtractBuilder {
    fn default() -> Self {
        ExtractBuilder::new()
    }
}

impl ExtractBuilder {
    /// An empty extract with its frame in central Helsinki.
    pub fn new() -> ExtractBuilder {
        ExtractBuilder {
            frame: LocalFrame::new(60.17, 24.94),
            roads: Vec::new(),
            buildings: Vec::new(),
        }
    }

    /// Adds a road through `nodes` (`(node id, xy)`), in way order.
    pub fn road(mut self, nodes: &[(i64, Xy)], class: RoadClass, oneway: Oneway) -> Self {
        self.roads.push(Road {
            way_id: self.roads.len() as i64 + 1,
            class,
            oneway,
            tunnel: false,
            bridge: false,
            layer: 0,
            width_m: None,
            lanes: None,
            node_ids: nodes.iter().map(|n| n.0).collect(),
            line: LineString::from(nodes.iter().map(|n| (n.1[0], n.1[1])).collect::<Vec<_>>()),
        });
        self
    }

    /// Adds a two-way residential street through `nodes`.
    pub fn street(self, nodes: &[(i64, Xy)]) -> Self {
        self.road(nodes, RoadClass::Residential, Oneway::No)
    }

    /// Adds a rectangular building `[x0, y0, x1, y1]`.
    pub fn building(mut self, r: [f64; 4]) -> Self {
        let [x0, y0, x1, y1] = r;
        self.buildings.push(Building {
            osm_id: self.buildings.len() as i64 + 1,
            is_relation: false,
            height_m: None,
            levels: None,
            footprint: MultiPolygon(vec![polygon![
                (x: x0, y: y0), (x: x1, y: y0), (x: x1, y: y1), (x: x0, y: y1), (x: x0, y: y0)
            ]]),
        });
        self
    }

    /// The extract, its bounding box the roads' extent plus 50 m.
    pub fn build(self) -> Extract {
        let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
        for p in self.roads.iter().flat_map(|r| r.line.0.iter()) {
            lo = [lo[0].min(p.x), lo[1].min(p.y)];
            hi = [hi[0].max(p.x), hi[1].max(p.y)];
        }
        if lo[0] > hi[0] {
            (lo, hi) = ([0.0; 2], [0.0; 2]);
        }
        let (la0, lo0) = self.frame.to_latlon([lo[0] - 50.0, lo[1] - 50.0]);
        let (la1, lo1) = self.frame.to_latlon([hi[0] + 50.0, hi[1] + 50.0]);
        Extract {
            frame: self.frame,
            bbox: [la0, lo0, la1, lo1],
            roads: self.roads,
            buildings: self.buildings,
            areas: Vec::new(),
            railways: Vec::new(),
            trees: Vec::new(),
            stats: IngestStats::default(),
        }
    }
}
