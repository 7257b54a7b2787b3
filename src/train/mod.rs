//! Stage 6's settings: the `[train]` section of a pipeline file.
//!
//! The stage itself (the two-branch embedding, its loss, the trainer and
//! the descriptor export) is the `yah-train` crate in `train/`, the one
//! part of yah that links libtorch. It is a crate and a binary of its own
//! because loading libtorch takes about 0.2 s, which every other command
//! would pay too: `yah train` and `yah embed` run the `yah-train` binary
//! ([`crate::cli`]).

pub mod config;

pub use config::TrainConfig;
