//! Stage 2: the road location graph: locations every ~10 m along drivable
//! roads, directed successors, turn and BSD labels, and test areas.

pub mod cmd;
pub mod config;

pub use config::{BsdConfig, GraphConfig};
pub mod location;
pub mod table;

pub use location::{Bsd, Direction, Location};
pub use table::{read_locations, write_locations};
