//! Golden test: the authors' released results (and the reference results for
//! the configurations they did not release) are reproduced cell for cell.

#[path = "localise_shared.rs"]
mod shared;

use yah::localise::cost::DescriptorCost;
use yah::localise::golden::GoldenArea;
use yah::localise::results::RouteRanks;
use yah::localise::search::{SearchConfig, SearchGraph, TurnMode};
use yah::localise::{localise_with, method_label};

/// (features, turn threshold, keep %).
type Config = (&'static str, Option<u32>, f64);

const AUTHORS: &[Config] = &[
    ("es_s1", None, 100.0),
    ("es_s1", Some(30), 100.0),
    ("es_s1", None, 50.0),
    ("es_s1", Some(30), 50.0),
    ("bsd_resnet18", None, 100.0),
    ("bsd_resnet18", Some(30), 100.0),
    ("bsd_resnet18", None, 50.0),
    ("bsd_resnet18", Some(30), 50.0),
];

const REFERENCE: &[Config] = &[
    ("es_s2", None, 100.0),
    ("es_s2", Some(30), 100.0),
    ("es_s2", None, 50.0),
    ("es_s2", Some(30), 50.0),
    ("es_s1", Some(45), 100.0),
    ("es_s1", Some(60), 100.0),
];

fn run(area: &GoldenArea, sg: &SearchGraph<'_>, (features, turns, keep): Config) -> RouteRanks {
    let f = area.features(features).expect("features");
    let bits = turns.map(|t| area.turns(t).expect("turns"));
    let cfg = SearchConfig {
        keep_pct: keep,
        turns: if turns.is_some() {
            TurnMode::Hard
        } else {
            TurnMode::Off
        },
        turn_threshold_deg: f64::from(turns.unwrap_or(30)),
        ..SearchConfig::default()
    };
    let label = method_label(features, turns, keep);
    localise_with(
        sg,
        &area.routes,
        bits.as_ref(),
        &DescriptorCost::new(&f),
        &cfg,
        &label,
    )
}

/// Compares every rank cell and every curve value of each configuration.
fn check(configs: &[Config], ranks_file: &str, curves_file: &str) {
    let Some(dir) = shared::golden_area() else {
        return;
    };
    let area = GoldenArea::read(&dir).expect("golden area");
    let sg = SearchGraph::new(&area.graph, area.routes.route_len());
    let want_ranks = shared::rows_by_method(&dir.join(ranks_file));
    let want_curves = shared::rows_by_method(&dir.join(curves_file));
    let mut failures = Vec::new();
    for &c in configs {
        let got = run(&area, &sg, c);
        let want = &want_ranks[&got.method];
        assert_eq!(want.len(), got.ranks.len(), "{}: route count", got.method);
        let mut bad = 0;
        for (row, mine) in want.iter().zip(&got.ranks) {
            let r: usize = row[0].parse().unwrap();
            for (m, cell) in row[1..].iter().enumerate() {
                if cell.parse::<u8>().unwrap() != mine[m] {
                    if bad < 5 {
                        eprintln!(
                            "{}: route {r} len{}: authors {cell}, ours {}",
                            got.method,
                            m + 1,
                            mine[m]
                        );
                    }
                    bad += 1;
                }
            }
        }
        let curve = got.curve();
        let want_c = &want_curves[&got.method];
        for (row, p) in want_c.iter().zip(&curve) {
            assert_eq!(row[0], p.route_length.to_string());
            let (t1, t5): (f64, f64) = (row[1].parse().unwrap(), row[2].parse().unwrap());
            if format!("{t1:.1}") != format!("{:.1}", p.top1)
                || format!("{t5:.1}") != format!("{:.1}", p.topk)
            {
                bad += 1;
                eprintln!(
                    "{}: length {}: curve {t1}/{t5}, ours {:.1}/{:.1}",
                    got.method, p.route_length, p.top1, p.topk
                );
            }
        }
        eprintln!(
            "{}: {} rank cells and {} curve points checked, {bad} differ",
            got.method,
            want.len() * got.lengths(),
            2 * curve.len()
        );
        if bad > 0 {
            failures.push(format!("{}: {bad} cells differ", got.method));
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}

#[test]
fn reproduces_authors_released_results() {
    check(
        AUTHORS,
        "authors_route_ranks.csv",
        "authors_result_curves.csv",
    );
}

#[test]
fn reproduces_reference_results_for_unreleased_configurations() {
    check(REFERENCE, "ref_route_ranks.csv", "ref_result_curves.csv");
}
