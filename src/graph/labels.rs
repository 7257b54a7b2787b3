//! Turn and BSD labels.
//!
//! **Turns.** A directed edge is a turn when the wrapped |Δheading| between
//! the travel heading at its two ends exceeds `turn_threshold_deg` (30° by
//! default; the authors also use 45° and 60°).
//!
//! **BSD** (Panphattarasap & Calway 2018), per directed state, relative to
//! the direction of travel:
//! - *junction ahead / behind*: a junction lies within
//!   `bsd.junction_range_m` (15 m, i.e. the next or previous location at
//!   10 m spacing reaches it) along the road ahead / behind;
//! - *gap left / right*: no building footprint intersects a probe window on
//!   that side: a rectangle `bsd.gap_width_m` long (10 m, one location
//!   step, centred on the location) along the heading and reaching from the
//!   road centreline out to `bsd.gap_depth_m` (30 m: past the pavement and a
//!   typical front setback, so a gap means open space between buildings, not
//!   a deep front garden). Left and right swap for the backward direction.
//!
//! Buildings are indexed by their bounding boxes in an R-tree; candidate
//! footprints are then tested exactly against the window.

use geo::{Coord, Intersects, LineString, MultiPolygon, Polygon};
use rstar::{AABB, RTree, RTreeObject};

use super::{Bsd, BsdConfig};
use crate::osm::Building;
use crate::projection::{Xy, heading_change_deg};

/// Whether a heading change is a turn at `threshold_deg`.
pub fn is_turn(heading_change_deg: f64, threshold_deg: f64) -> bool {
    heading_change_deg.abs() > threshold_deg
}

/// The signed heading change from `from` to `to` and its turn label.
pub fn turn_label(from_deg: f64, to_deg: f64, threshold_deg: f64) -> (f64, bool) {
    let d = heading_change_deg(from_deg, to_deg);
    (d, is_turn(d, threshold_deg))
}

struct Footprint<'a> {
    bbox: AABB<[f64; 2]>,
    shape: &'a MultiPolygon<f64>,
}

impl RTreeObject for Footprint<'_> {
    type Envelope = AABB<[f64; 2]>;
    fn envelope(&self) -> Self::Envelope {
        self.bbox
    }
}

/// Building footprints indexed for the gap probes.
pub struct BuildingIndex<'a> {
    tree: RTree<Footprint<'a>>,
}

impl<'a> BuildingIndex<'a> {
    /// Indexes every building with a non-empty footprint.
    pub fn new(buildings: &'a [Building]) -> BuildingIndex<'a> {
        use geo::BoundingRect;
        let items = buildings
            .iter()
            .filter_map(|b| {
                let r = b.footprint.bounding_rect()?;
                Some(Footprint {
                    bbox: AABB::from_corners([r.min().x, r.min().y], [r.max().x, r.max().y]),
                    shape: &b.footprint,
                })
            })
            .collect();
        BuildingIndex {
            tree: RTree::bulk_load(items),
        }
    }

    /// Whether any footprint intersects `window`.
    pub fn any_in(&self, window: &Polygon<f64>) -> bool {
        let pts = window.exterior().0.iter();
        let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
        for c in pts {
            lo = [lo[0].min(c.x), lo[1].min(c.y)];
            hi = [hi[0].max(c.x), hi[1].max(c.y)];
        }
        self.tree
            .locate_in_envelope_intersecting(AABB::from_corners(lo, hi))
            .any(|f| f.shape.intersects(window))
    }

    /// The (left, right) gap bits of travel at `heading_deg` from `xy`.
    pub fn gaps(&self, xy: Xy, heading_deg: f64, cfg: &BsdConfig) -> (bool, bool) {
        let (s, c) = heading_deg.to_radians().sin_cos();
        let fwd = [s, c];
        let right = [c, -s];
        let half = cfg.gap_width_m / 2.0;
        let window = |side: f64| {
            let at = |a: f64, l: f64| Coord {
                x: xy[0] + a * fwd[0] + side * l * right[0],
                y: xy[1] + a * fwd[1] + side * l * right[1],
            };
            let ring = vec![
                at(-half, 0.0),
                at(half, 0.0),
                at(half, cfg.gap_depth_m),
                at(-half, cfg.gap_depth_m),
                at(-half, 0.0),
            ];
            Polygon::new(LineString::new(ring), Vec::new())
        };
        (!self.any_in(&window(-1.0)), !self.any_in(&window(1.0)))
    }
}

/// The BSD of both directions of a location with forward `heading_deg`,
/// junction distances (forward ahead, forward behind) and gaps of the
/// forward direction.
pub fn bsd_pair(
    junction_ahead_m: Option<f32>,
    junction_behind_m: Option<f32>,
    gaps_forward: (bool, bool),
    cfg: &BsdConfig,
) -> [Bsd; 2] {
    let near = |d: Option<f32>| d.is_some_and(|d| f64::from(d) <= cfg.junction_range_m);
    let (ahead, behind) = (near(junction_ahead_m), near(junction_behind_m));
    [
        Bsd {
            junction_ahead: ahead,
            junction_behind: behind,
            gap_left: gaps_forward.0,
            gap_right: gaps_forward.1,
        },
        Bsd {
            junction_ahead: behind,
            junction_behind: ahead,
            gap_left: gaps_forward.1,
            gap_right: gaps_forward.0,
        },
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use geo::polygon;

    fn building(x0: f64, y0: f64, x1: f64, y1: f64) -> Building {
        Building {
            osm_id: 1,
            is_relation: false,
            height_m: None,
            levels: None,
            footprint: MultiPolygon(vec![polygon![
                (x: x0, y: y0), (x: x1, y: y0), (x: x1, y: y1), (x: x0, y: y1), (x: x0, y: y0)
            ]]),
        }
    }

    /// A building east of a northbound street is on the right, and on the
    /// left when travelling south.
    #[test]
    fn gap_sides_follow_the_heading() {
        let b = vec![building(8.0, -20.0, 20.0, 20.0)];
        let idx = BuildingIndex::new(&b);
        let cfg = BsdConfig::default();
        assert_eq!(idx.gaps([0.0, 0.0], 0.0, &cfg), (true, false));
        assert_eq!(idx.gaps([0.0, 0.0], 180.0, &cfg), (false, true));
        assert_eq!(
            idx.gaps([0.0, 0.0], 90.0, &cfg),
            (true, true),
            "ahead, not beside"
        );
    }

    #[test]
    fn turn_threshold_is_strict() {
        assert_eq!(turn_label(350.0, 20.0, 30.0), (30.0, false));
        assert!(turn_label(0.0, 90.0, 30.0).1);
        assert!(!turn_label(0.0, 40.0, 45.0).1);
    }
}
