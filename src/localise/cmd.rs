//! `yah localise`: route search on a folder in the golden layout.

use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, ValueEnum};

use super::cost::{DescriptorCost, FusedCost};
use super::golden::{GoldenArea, Metric};
use super::results::{write_curves_csv, write_ranks_csv};
use super::search::{CostModel, SearchConfig, SearchGraph, TurnMode};
use super::{calibrated_ar, localise_with, method_label_soft};

/// Which localiser to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Method {
    /// The authors' search (accumulated distance, hard turn constraint).
    Authors,
    /// Beyond the paper: S1 and S2 map descriptors fused (each distance,
    /// summed in f32, weighed by the inverse of its mean), with the
    /// authors' search.
    Fused,
    /// Beyond the paper: the likelihood of a vector-autoregressive Gaussian
    /// model of the image–map residuals (an HMM whose emission depends on
    /// the previous state), self-calibrated from the authors' own top-1
    /// paths; `--features` picks the descriptors (e.g. es_s1; pairs joined
    /// by `+` are modelled jointly when their image descriptors differ).
    Ar,
}

/// Arguments of `yah localise`.
#[derive(Debug, Args)]
pub struct LocaliseArgs {
    /// A folder in the golden layout (metadata.csv, edges.csv, test_routes.csv, …).
    #[arg(long)]
    pub golden: PathBuf,
    /// Descriptors: es_s1, es_s2 or bsd_{net} (e.g. bsd_resnet18).
    #[arg(long, default_value = "es_s1")]
    pub features: String,
    /// Turn constraint threshold in degrees (reads test_turns_{T}.csv); off if absent.
    #[arg(long)]
    pub turns: Option<u32>,
    /// Soft turn constraint: a candidate whose turn bit differs from the
    /// query's is kept, with this penalty added to its score (in the units
    /// of the step cost), instead of being dropped. Needs --turns.
    #[arg(long, requires = "turns")]
    pub turn_penalty: Option<f64>,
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
    if let Some(p) = a.turn_penalty {
        anyhow::ensure!(
            p.is_finite() && p >= 0.0,
            "--turn-penalty {p}: must be a finite number ≥ 0"
        );
    }
    let area = GoldenArea::read(&a.golden)?;
    let turns = a.turns.map(|t| area.turns(t)).transpose()?;
    let cfg = SearchConfig {
        keep_pct: a.keep,
        top: a.top,
        turns: match (&turns, a.turn_penalty) {
            (None, _) => TurnMode::Off,
            (Some(_), None) => TurnMode::Hard,
            (Some(_), Some(p)) => TurnMode::Soft(p),
        },
        turn_threshold_deg: f64::from(a.turns.unwrap_or(30)),
        ..SearchConfig::default()
    };
    // The descriptors each method needs: one pair, S1 and S2 to fuse, or
    // the `+`-separated list of the AR model.
    let names: Vec<&str> = match a.method {
        Method::Authors => vec![a.features.as_str()],
        Method::Fused => vec!["es_s1", "es_s2"],
        Method::Ar => a.features.split('+').collect(),
    };
    let pairs = names
        .iter()
        .map(|n| area.features(n))
        .collect::<Result<Vec<_>, _>>()?;
    let sg = SearchGraph::new(&area.graph, area.routes.route_len());
    let label = |f: &str| method_label_soft(f, a.turns, a.turn_penalty, a.keep);
    let (cost, label): (Box<dyn CostModel>, String) = match a.method {
        Method::Authors => (Box::new(DescriptorCost::new(&pairs[0])), label(&a.features)),
        Method::Fused => (
            Box::new(FusedCost::new(pairs.iter().collect())),
            label("fused_s1s2"),
        ),
        Method::Ar => {
            anyhow::ensure!(
                pairs.iter().all(|p| p.metric == Metric::Euclidean),
                "--method ar needs embedding (es_*) features"
            );
            for (i, p) in pairs.iter().enumerate() {
                if let Some(q) = pairs[..i].iter().find(|q| q.image == p.image) {
                    anyhow::bail!(
                        "--method ar: {} and {} have identical image descriptors, so a joint \
                         model would score map locations by the difference of their map \
                         descriptors alone; pass one of them (e.g. --features {})",
                        q.name,
                        p.name,
                        q.name
                    );
                }
            }
            let refs: Vec<&_> = pairs.iter().collect();
            let ar = calibrated_ar(&sg, &area, &refs, turns.as_ref(), &cfg);
            log::info!("ar: mean residual autocorrelation {:.3}", ar.mean_rho());
            let name = format!("ar_{}", names.join("+"));
            (Box::new(ar), label(&name))
        }
    };
    let ranks = localise_with(
        &sg,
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
