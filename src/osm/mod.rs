//! Stage 1: read an `.osm.pbf` extract into typed features
//! ([`features::Extract`]) in a local metric frame.

pub mod features;

pub use features::{
    Area, AreaClass, Building, Extract, IngestStats, Oneway, Railway, Road, RoadClass, Tree,
};
