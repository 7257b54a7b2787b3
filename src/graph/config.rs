//! The `[graph]` section of a pipeline file.

use serde::{Deserialize, Serialize};

use crate::osm::RoadClass;

/// How the location graph is built.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct GraphConfig {
    /// Distance between consecutive locations along a road, metres
    /// (StreetLearn's panoramas are ~10 m apart).
    pub spacing_m: f64,
    /// The highway classes that carry locations.
    pub road_classes: Vec<RoadClass>,
    /// Respect `oneway=*`: no successor against the permitted direction.
    pub respect_oneway: bool,
    /// A directed edge is a turn when its wrapped |Δheading| exceeds this.
    /// The authors use 30°, 45° and 60°.
    pub turn_threshold_deg: f64,
    /// Baseline (BSD) label geometry.
    pub bsd: BsdConfig,
}

/// Geometry of the binary semantic descriptor labels (Panphattarasap &
/// Calway 2018): junction ahead/behind and building gap left/right.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct BsdConfig {
    /// A junction within this distance ahead (behind) sets the bit, metres.
    pub junction_range_m: f64,
    /// How far to the side a building gap is looked for, metres.
    pub gap_depth_m: f64,
    /// The along-road width of the probe window for a gap, metres.
    pub gap_width_m: f64,
}

impl Default for GraphConfig {
    fn default() -> Self {
        GraphConfig {
            spacing_m: 10.0,
            // The drivable classes: every highway class except pedestrian
            // ways and paths (one definition, `RoadClass::is_drivable`).
            road_classes: RoadClass::ALL
                .into_iter()
                .filter(|c| c.is_drivable())
                .collect(),
            respect_oneway: true,
            turn_threshold_deg: 30.0,
            bsd: BsdConfig::default(),
        }
    }
}

impl Default for BsdConfig {
    fn default() -> Self {
        BsdConfig {
            junction_range_m: 15.0,
            gap_depth_m: 30.0,
            gap_width_m: 10.0,
        }
    }
}
