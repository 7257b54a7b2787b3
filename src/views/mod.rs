//! Stage 4: ground-level 4-images (front, left, right, back), from StreetLearn
//! panoramas or from the synthetic street-view renderer.

pub mod config;

pub use config::ViewConfig;
