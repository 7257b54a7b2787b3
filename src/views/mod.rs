//! Stage 4: ground-level 4-images (front, left, right, back), from StreetLearn
//! panoramas or from the synthetic street-view renderer.

pub mod config;
pub mod crop;
pub mod fixture;
pub mod random;
pub mod synth;

pub use config::ViewConfig;
pub use crop::{CropSpec, Cropper, FourImage, Jitter, View, four_image};
