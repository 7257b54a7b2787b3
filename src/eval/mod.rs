//! Stage 7b: embedding metrics, route-localisation curves, plots and the report.
//!
//! * [`embedding`]: single-image retrieval metrics (ranks, recall, PR, histograms).
//! * [`plots`]: PNG line charts.
//! * [`report`]: the whole evaluation of a golden-layout folder, with HTML.

pub mod cmd;
pub mod config;
pub mod dataset;
pub mod embedding;
pub mod plots;
pub mod report;
pub mod retrieval;

pub use config::EvalConfig;
