//! Stage 6: the two-branch image/map embedding and its training (libtorch).

pub mod config;

pub use config::TrainConfig;
