//! Stage 3: heading-aligned, text-free map tiles drawn with tiny-skia.

pub mod config;

pub use config::TileConfig;
