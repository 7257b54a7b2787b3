//! Stage 2: the road location graph: locations every ~10 m along drivable
//! roads, directed successors, turn and BSD labels, and test areas.
//!
//! [`LocationGraph::build`] turns an [`Extract`](crate::osm::Extract) into
//! the graph; [`write_graph`] writes `locations.parquet`, `edges.parquet`
//! and `manifest.json`; [`streetlearn`] imports StreetLearn panoramas as
//! locations instead. The modules, in build order: [`network`] (chains
//! between junctions), [`sample`] (spacing, directions, successors),
//! [`labels`] (turn and BSD labels), [`areas`] (test areas).

pub mod areas;
pub mod build;
pub mod cmd;
pub mod config;
pub mod edges;
pub mod error;
pub mod fixture;
pub mod labels;
pub mod location;
pub(crate) mod network;
pub mod output;
pub(crate) mod sample;
pub mod streetlearn;
pub mod table;
#[cfg(test)]
mod tests;

pub use areas::TestArea;
pub use build::{Edge, GraphStats, LocationGraph};
pub use config::{BsdConfig, GraphConfig};
pub use edges::{read_edges, write_edges};
pub use error::GraphError;
pub use location::{Bsd, Direction, Location};
pub use output::write_graph;
pub use table::{read_locations, write_locations};
