//! The `[eval]` section of a pipeline file.

use serde::{Deserialize, Serialize};

/// Route simulation and evaluation settings.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct EvalConfig {
    /// Simulated test routes per test area (the paper: 500).
    pub routes_per_area: usize,
    /// Locations per route (the paper: 40).
    pub route_length: usize,
    /// Turn threshold for the "with turns" results, degrees.
    pub turn_threshold_deg: f64,
}

impl Default for EvalConfig {
    fn default() -> Self {
        EvalConfig {
            routes_per_area: 500,
            route_length: 40,
            turn_threshold_deg: 30.0,
        }
    }
}
