//! Stage 6 of yah: the two-branch image/map embedding and its training
//! (libtorch). Its settings ([`TrainConfig`]) live in the `yah` crate, so
//! that a pipeline file is read without libtorch; this crate, and the
//! `yah-train` binary that `yah train` and `yah embed` run, are the only
//! parts of yah that link it.
//!
//! * [`data`]: the [`PairSource`] trait the dataset plugs into.
//! * [`augment`], [`batch`]: consistent tile/4-image augmentation and the
//!   prefetching batch loader.
//! * [`model`]: the paper's network and the `tiny` preset.
//! * [`loss`]: the weighted soft-margin ranking loss (batch-all, 4 terms).
//! * [`trainer`], [`checkpoint`], [`metrics`]: the training run.
//! * [`descriptors`]: retrieval recall and the 16-D descriptor Parquet.
//! * [`synthetic`]: a procedural pair source for tests, benches and demos.
//! * [`cmd`]: the command line of `yah train` and `yah embed`.

// The module docs link the private items they describe; `make doc` builds
// them with those items.
#![allow(rustdoc::private_intra_doc_links)]

pub mod augment;
pub mod batch;
pub mod checkpoint;
pub mod cmd;
pub mod data;
pub mod descriptors;
pub mod loss;
pub mod metrics;
pub mod model;
pub mod shard_source;
pub mod synthetic;
pub mod trainer;

use std::path::PathBuf;

pub use data::{LocationPair, MemorySource, PairSource};
pub use model::{Embedder, ModelSpec};
pub use trainer::{Trainer, train};
pub use yah::train::{TrainConfig, config};

/// Errors of training and export.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// A bad setting.
    #[error("train config: {0}")]
    Config(String),
    /// A pair source could not give a location.
    #[error("training data: {0}")]
    Data(String),
    /// Pretrained weights that cannot be used.
    #[error("{}: {reason}", path.display())]
    Weights {
        /// The file.
        path: PathBuf,
        /// What is wrong and what to do.
        reason: String,
    },
    /// A checkpoint that cannot be read or does not fit the model.
    #[error("{}: {reason}", path.display())]
    Checkpoint {
        /// The file.
        path: PathBuf,
        /// What is wrong and what to do.
        reason: String,
    },
    /// libtorch failed.
    #[error("libtorch: {0}")]
    Torch(#[from] tch::TchError),
    /// Writing an output failed.
    #[error(transparent)]
    Store(#[from] yah::store::StoreError),
    /// Writing Parquet failed.
    #[error("{}: parquet: {reason}", path.display())]
    Parquet {
        /// The file.
        path: PathBuf,
        /// The writer's message.
        reason: String,
    },
}

/// Parses `cpu`, `cuda` or `cuda:N` into a libtorch device; CUDA must be
/// present in the libtorch that yah was built with.
pub fn parse_device(name: &str) -> Result<tch::Device, TrainError> {
    let dev = match name {
        "cpu" => tch::Device::Cpu,
        "cuda" => tch::Device::Cuda(0),
        s => match s.strip_prefix("cuda:").and_then(|n| n.parse().ok()) {
            Some(n) => tch::Device::Cuda(n),
            None => {
                return Err(TrainError::Config(format!(
                    "unknown device `{s}`; use cpu, cuda or cuda:N"
                )));
            }
        },
    };
    if dev.is_cuda() && !tch::Cuda::is_available() {
        return Err(TrainError::Config(format!(
            "device `{name}` asked for, but this libtorch has no usable CUDA; build with LIBTORCH pointing to a CUDA libtorch 2.13.0"
        )));
    }
    Ok(dev)
}
