//! Stage 3: heading-aligned, text-free map tiles drawn with tiny-skia.
//!
//! A [`Style`] (TOML in `styles/`) says what is drawn and how; a [`Scene`]
//! holds an extract's features in draw order with R-tree indices; a
//! [`Renderer`] draws one [`TileView`] (centre, heading up, metres across)
//! into a 256×256 pixmap, encoded as RGB PNG by [`encode`]. Tiles are in
//! the true-scale local metric frame (see [`draw`] for how that differs
//! from the authors' Mapnik tiles). The tile of the reverse direction is the
//! same tile turned 180° ([`encode::rotate_180`]).

pub mod clip;
pub mod cmd;
pub mod config;
pub mod draw;
pub mod encode;
pub mod preview;
pub mod scene;
pub mod stage;
pub mod style;

pub use config::TileConfig;
pub use draw::{Renderer, Scratch, TileView};
pub use scene::Scene;
pub use style::{Style, StyleError};
