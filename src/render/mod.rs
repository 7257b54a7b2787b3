//! Stage 3: heading-aligned, text-free map tiles.
//!
//! A [`Style`] (TOML in `styles/`) says what is drawn and how; a [`Scene`]
//! holds an extract's features in draw order with R-tree indices (long
//! roads cut into short pieces); a [`Renderer`] draws one [`TileView`]
//! (centre, heading up, metres across) into a 256×256 tiny-skia pixmap,
//! encoded as RGB PNG by [`encode`]. The pixels are yah's own: polygons by
//! exact-area accumulation ([`fill`]), roads, railways and outlines from
//! distance fields ([`lines`]); tiny-skia holds the pixmap. Tiles are in
//! the true-scale local metric frame (see [`draw`] for how that differs
//! from the authors' Mapnik tiles). The tile of the reverse direction is the
//! same tile turned 180° ([`encode::rotate_180`]).

pub mod clip;
pub mod cmd;
pub mod config;
pub mod draw;
pub mod encode;
pub mod fill;
pub mod lines;
pub mod preview;
pub mod scene;
pub mod stage;
pub mod style;

pub use config::TileConfig;
pub use draw::{Renderer, Scratch, TileView};
pub use scene::Scene;
pub use style::{Style, StyleError};
