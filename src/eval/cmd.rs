//! `yah eval`: the whole evaluation of a golden-layout folder, or
//! `yah eval embedding` for the embedding metrics alone.

use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, Subcommand};

use crate::localise::golden::GoldenArea;

use super::report::{embedding_report, evaluate_area};

/// Arguments of `yah eval`.
#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct EvalArgs {
    /// Only part of the evaluation.
    #[command(subcommand)]
    pub part: Option<EvalPart>,
    /// A folder in the golden layout.
    #[arg(long)]
    pub golden: Option<PathBuf>,
    /// Output directory (CSV/JSON results, report/index.html and figures).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Parts of the evaluation.
#[derive(Debug, Subcommand)]
pub enum EvalPart {
    /// Single-image retrieval metrics of one embedding scale.
    Embedding {
        /// A folder in the golden layout.
        #[arg(long)]
        golden: PathBuf,
        /// The scale: s1 or s2 (reads es_<scale>_{image,map}.npy).
        #[arg(long, default_value = "s1")]
        scale: String,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
    },
}

/// Runs `yah eval`.
pub fn run(a: EvalArgs) -> anyhow::Result<()> {
    match a.part {
        Some(EvalPart::Embedding { golden, scale, out }) => {
            let area = GoldenArea::read(&golden)?;
            let (s, _) = embedding_report(&area, &scale, &out)?;
            let json = serde_json::to_string_pretty(&s)?;
            crate::store::write_bytes_atomic(
                &out.join(format!("embedding_{scale}.json")),
                json.as_bytes(),
            )?;
            println!(
                "{}: top-1 {:.1}%  top-5 {:.1}%  top-10 {:.1}%  top-1% {:.1}%  median rank {}",
                scale, s.top1, s.top5, s.top10, s.top1pct, s.median_rank
            );
            Ok(())
        }
        None => {
            let golden = a
                .golden
                .context("yah eval needs --golden DIR (a golden-layout folder)")?;
            let out = a.out.context("yah eval needs --out DIR")?;
            let page = evaluate_area(&golden, &out)?;
            println!("report: {}", page.display());
            Ok(())
        }
    }
}
