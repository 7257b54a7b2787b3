//! `yah localise`: route search on a folder in the golden layout.

use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, ValueEnum};

use super::cost::{DescriptorCost, FusedCost};
use super::golden::GoldenArea;
use super::results::{write_curves_csv, write_ranks_csv};
use super::search::{CostModel, SearchConfig, TurnMode};
use super::{localise_routes, method_label};

/// Which localiser to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Method {
    /// The authors' search (accumulated distance, hard turn constraint).
    Authors,
    /// Beyond the paper: S1 and S2 map descriptors fused (each distance
    /// divided by its mean), with the authors' search.
    Fused,
}

/// Arguments of `yah localise`.
#[derive(Debug, Args)]
pub struct LocaliseArgs {
    /// A folder in the golden layout (metadata.csv, edges.csv, test_routes.csv, …).
    #[arg(long)]
    pub golden: PathBuf,
    /// Descriptors: es_s1, es_s2 or bsd_<net> (e.g. bsd_resnet18).
    #[arg(long, default_value = "es_s1")]
    pub features: String,
    /// Turn constraint threshold in degrees (reads test_turns_<T>.csv); off if absent.
    #[arg(long)]
    pub turns: Option<u32>,
    /// Percentage of candidates kept at each step while more than 100 remain.
    #[arg(long, default_value_t = 100.0)]
    pub keep: f64,
    /// How many leading candidates count for top-k.
    #[arg(long, default_value_t = 5)]
    pub top: usize,
    /// The localiser.
    #[arg(long, value_enum, default_value_t = Method::Authors)]
    pub method: Method,
    /// Output directory (result_curves.csv, route_ranks.csv).
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs `yah localise`.
pub fn run(a: LocaliseArgs) -> anyhow::Result<()> {
    anyhow::ensure!(
        a.keep > 0.0 && a.keep <= 100.0,
        "--keep {}: must be in (0, 100]",
        a.keep
    );
    anyhow::ensure!(
        (1..=255).contains(&a.top),
        "--top {}: must be 1..=255",
        a.top
    );
    let area = GoldenArea::read(&a.golden)?;
    let turns = a.turns.map(|t| area.turns(t)).transpose()?;
    let cfg = SearchConfig {
        keep_pct: a.keep,
        top: a.top,
        turns: if turns.is_some() {
            TurnMode::Hard
        } else {
            TurnMode::Off
        },
        turn_threshold_deg: f64::from(a.turns.unwrap_or(30)),
        ..SearchConfig::default()
    };
    // The descriptors each method needs: one pair, or S1 and S2 to fuse.
    let names: Vec<&str> = match a.method {
        Method::Authors => vec![a.features.as_str()],
        Method::Fused => vec!["es_s1", "es_s2"],
    };
    let pairs = names
        .iter()
        .map(|n| area.features(n))
        .collect::<Result<Vec<_>, _>>()?;
    let (cost, label): (Box<dyn CostModel>, String) = match a.method {
        Method::Authors => (
            Box::new(DescriptorCost {
                features: &pairs[0],
            }),
            method_label(&a.features, a.turns, a.keep),
        ),
        Method::Fused => (
            Box::new(FusedCost::new(pairs.iter().collect())),
            method_label("fused_s1s2", a.turns, a.keep),
        ),
    };
    let ranks = localise_routes(
        &area.graph,
        &area.routes,
        turns.as_ref(),
        cost.as_ref(),
        &cfg,
        &label,
    );
    write_curves_csv(&a.out.join("result_curves.csv"), &[&ranks])
        .context("writing result_curves.csv")?;
    write_ranks_csv(&a.out.join("route_ranks.csv"), &ranks).context("writing route_ranks.csv")?;
    let c = ranks.curve();
    for m in [5usize, 10, 20, 40] {
        if let Some(p) = c.get(m - 1) {
            log::info!(
                "{label}: length {m}: top-1 {:.1}%, top-{} {:.1}%",
                p.top1,
                a.top,
                p.topk
            );
        }
    }
    Ok(())
}
