//! Test areas: a BFS over the location graph from the location nearest each
//! configured centre until the area holds `size` locations (the paper's
//! 5,000). Every other location is training data.
//!
//! - The BFS walks the *undirected* location graph (an edge in either
//!   direction joins two locations), so oneway streets do not cut an area
//!   short; neighbours are visited in ascending id, so areas are
//!   deterministic. Areas are grown in file order and never take a location
//!   an earlier area holds.
//! - A centre may lie a little outside the extract: the Union Square centre
//!   of the paper's test set is ~150 m south of the midtown extract's edge.
//!   It is an error only when it is more than [`MAX_CENTRE_OUTSIDE_M`]
//!   outside the bounding box.
//! - An area's km² is the area of the convex hull of its locations.

use std::collections::VecDeque;

use geo::{Area, ConvexHull, MultiPoint, Point};
use serde::{Deserialize, Serialize};

use super::{GraphError, Location};
use crate::pipeline::TestAreaSpec;
use crate::projection::{LocalFrame, distance};

/// How far outside the extract's bounding box a centre may lie, metres.
pub const MAX_CENTRE_OUTSIDE_M: f64 = 1000.0;

/// A test area as built.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TestArea {
    /// The configured name.
    pub name: String,
    /// The configured centre, degrees.
    pub centre: [f64; 2],
    /// The configured size in locations.
    pub requested: usize,
    /// The location the BFS started from.
    pub seed_location: u32,
    /// Distance from the centre to that location, metres.
    pub seed_distance_m: f64,
    /// Locations in the area (less than `requested` when its component ran out).
    pub locations: usize,
    /// Area of the convex hull of its locations, km².
    pub km2: f64,
}

/// How far `(lat, lon)` lies outside `bbox` (`[min_lat, min_lon, max_lat,
/// max_lon]`), metres; 0 inside.
pub fn outside_bbox_m(frame: &LocalFrame, bbox: [f64; 4], lat: f64, lon: f64) -> f64 {
    let clamped = (lat.clamp(bbox[0], bbox[2]), lon.clamp(bbox[1], bbox[3]));
    distance(frame.to_xy(lat, lon), frame.to_xy(clamped.0, clamped.1))
}

/// Grows every area over the undirected adjacency `neighbours` and writes
/// each location's `area`.
pub fn assign(
    frame: &LocalFrame,
    bbox: [f64; 4],
    specs: &[TestAreaSpec],
    locations: &mut [Location],
    neighbours: &[Vec<u32>],
) -> Result<Vec<TestArea>, GraphError> {
    let mut out: Vec<TestArea> = Vec::with_capacity(specs.len());
    for (ai, spec) in specs.iter().enumerate() {
        if out.iter().any(|a| a.name == spec.name) {
            return Err(GraphError::DuplicateArea(spec.name.clone()));
        }
        let outside = outside_bbox_m(frame, bbox, spec.lat, spec.lon);
        if outside > MAX_CENTRE_OUTSIDE_M {
            return Err(GraphError::CentreOutside {
                name: spec.name.clone(),
                lat: spec.lat,
                lon: spec.lon,
                outside_m: outside,
                limit_m: MAX_CENTRE_OUTSIDE_M,
            });
        }
        let c = frame.to_xy(spec.lat, spec.lon);
        let seed = locations
            .iter()
            .filter(|l| l.area.is_none())
            .map(|l| (distance(c, [l.x, l.y]), l.id))
            .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let Some((seed_distance_m, seed)) = seed else {
            return Err(GraphError::BadConfig {
                key: "test_area",
                value: spec.name.clone(),
                why: "no training location is left for this area: make the earlier areas smaller",
            });
        };
        let id = ai as u16;
        let mut members = Vec::new();
        let mut queue = VecDeque::from([seed]);
        locations[seed as usize].area = Some(id);
        while let Some(v) = queue.pop_front() {
            if members.len() >= spec.size {
                locations[v as usize].area = None;
                continue;
            }
            members.push(v);
            for &n in &neighbours[v as usize] {
                if locations[n as usize].area.is_none() {
                    locations[n as usize].area = Some(id);
                    queue.push_back(n);
                }
            }
        }
        let hull = MultiPoint(
            members
                .iter()
                .map(|&m| Point::new(locations[m as usize].x, locations[m as usize].y))
                .collect(),
        )
        .convex_hull();
        out.push(TestArea {
            name: spec.name.clone(),
            centre: [spec.lat, spec.lon],
            requested: spec.size,
            seed_location: seed,
            seed_distance_m,
            locations: members.len(),
            km2: hull.unsigned_area() / 1e6,
        });
    }
    Ok(out)
}
