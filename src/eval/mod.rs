//! Stage 7b: embedding metrics, route-localisation curves, plots and the report.

pub mod config;

pub use config::EvalConfig;
