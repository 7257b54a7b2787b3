//! `yah eval`: the whole evaluation of a golden-layout folder, or
//! `yah eval embedding` for the embedding metrics alone.

use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, Subcommand};

use crate::localise::golden::GoldenArea;
use crate::store::{ReuseRecord, files_under, sha256_bytes, sha256_file};

use super::report::{ReportOptions, embedding_report, evaluate_area_full, evaluate_area_with};
use super::retrieval::AreaImages;

/// Arguments of `yah eval`.
#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct EvalArgs {
    /// Only part of the evaluation.
    #[command(subcommand)]
    pub part: Option<EvalPart>,
    /// A pipeline file: evaluate every test area of its dataset (exported
    /// to the golden layout under `<out>/golden/`, routes simulated), with
    /// the results under `<out>/eval/<area>/`.
    #[arg(long, conflicts_with = "golden")]
    pub pipeline: Option<PathBuf>,
    /// A folder in the golden layout.
    #[arg(long)]
    pub golden: Option<PathBuf>,
    /// Output directory (CSV/JSON results, report/index.html and figures).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Also evaluate the soft turn constraint (T = 30°): a differing turn
    /// bit adds this penalty (in step-cost units) instead of dropping the
    /// candidate; the rows are named es_s1_softturns30p{P}_keep100.
    #[arg(long)]
    pub turn_penalty: Option<f64>,
    /// With --pipeline: evaluate even when an area's results are up to
    /// date with its exported data and descriptors (the record
    /// `<out>/eval/<area>.inputs.json` says so).
    #[arg(long)]
    pub force: bool,
}

/// Parts of the evaluation.
#[derive(Debug, Subcommand)]
pub enum EvalPart {
    /// Single-image retrieval metrics of one embedding scale.
    Embedding {
        /// A folder in the golden layout.
        #[arg(long)]
        golden: PathBuf,
        /// The scale: s1 or s2 (reads es_{scale}_{image,map}.npy).
        #[arg(long, default_value = "s1")]
        scale: String,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
    },
}

/// Runs `yah eval`.
pub fn run(a: EvalArgs) -> anyhow::Result<()> {
    if let Some(p) = a.turn_penalty {
        anyhow::ensure!(
            p.is_finite() && p >= 0.0,
            "--turn-penalty {p}: must be a finite number ≥ 0"
        );
    }
    let opts = ReportOptions {
        turn_penalty: a.turn_penalty,
    };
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
        None if a.pipeline.is_some() => {
            let path = a.pipeline.expect("checked");
            let p = crate::pipeline::Pipeline::load(&path)?;
            let (locations, areas) = super::dataset::export_areas(&p)
                .with_context(|| format!("exporting the test areas of {}", path.display()))?;
            for area in areas {
                let (name, golden) = (&area.name, &area.folder);
                let images = AreaImages {
                    dataset: p.dataset.out.clone(),
                    locations: locations.clone(),
                    states: area.states.clone(),
                    spec: p.views.crop_spec(),
                };
                let out = a
                    .out
                    .clone()
                    .unwrap_or_else(|| p.dataset.out.join("eval"))
                    .join(name);
                // The results are a pure function of the exported area
                // (descriptors, graph, routes) and the options: a rerun
                // with the same ones reuses them (`make demo` again).
                let inputs = eval_inputs(golden, &opts)?;
                let record = ReuseRecord::at(out.with_extension("inputs.json"));
                let page = out.join("report").join("index.html");
                if !a.force && out.is_dir() && record.is_current(&inputs, &files_under(&out)?) {
                    println!(
                        "{name}: report {} (up to date; --force re-evaluates)",
                        page.display()
                    );
                } else {
                    let page = evaluate_area_full(golden, &out, &opts, Some(&images))?;
                    record.write(&inputs, &files_under(&out)?)?;
                    println!("{name}: report {}", page.display());
                }
                print_headline(&out.join("summary.json"))?;
            }
            Ok(())
        }
        None => {
            let golden = a
                .golden
                .context("yah eval needs --golden DIR (a golden-layout folder)")?;
            let out = a.out.context("yah eval needs --out DIR")?;
            let page = evaluate_area_with(&golden, &out, &opts)?;
            println!("report: {}", page.display());
            Ok(())
        }
    }
}

/// A digest of what an area's evaluation depends on: every file of its
/// golden-layout folder, the options and yah's version and sources.
fn eval_inputs(golden: &std::path::Path, opts: &ReportOptions) -> anyhow::Result<String> {
    let mut parts = vec![
        env!("CARGO_PKG_VERSION").to_string(),
        crate::SOURCE_DIGEST.to_string(),
        format!("{:?}", opts.turn_penalty),
    ];
    for f in files_under(golden)? {
        let name = f
            .strip_prefix(golden)
            .unwrap_or(&f)
            .to_string_lossy()
            .into_owned();
        parts.push(format!("{name} {}", sha256_file(&f)?));
    }
    Ok(sha256_bytes(parts.join("\n").as_bytes()))
}

/// Prints the three headline numbers of an area's `summary.json`: top-1%
/// recall (S1) and top-1 route accuracy at 10 and 20 locations (ES S1).
fn print_headline(summary: &std::path::Path) -> anyhow::Result<()> {
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(summary)?)?;
    let recall = v["embedding"][0]["top1pct"].as_f64().unwrap_or(f64::NAN);
    let es = v["localisation"]
        .as_array()
        .and_then(|rows| rows.iter().find(|r| r["method"] == "es_s1_keep100"));
    let at = |i: usize| es.and_then(|r| r["top1"][i].as_f64()).unwrap_or(f64::NAN);
    println!(
        "  top-1% recall {recall:.1}%   top-1 route accuracy: {:.1}% at 10 locations, {:.1}% at 20",
        at(1),
        at(2)
    );
    Ok(())
}
