//! The evaluation of one area in the golden layout: embedding metrics, the
//! route-localisation comparisons, CSV/JSON results, plots and
//! `report/index.html`. [`evaluate_area`] does it all from a folder, so the
//! authors' data and yah's own exported datasets share this code path.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::localise::cost::{DescriptorCost, FusedCost, ZeroCost};
use crate::localise::golden::{FeaturePair, GoldenArea, GoldenError};
use crate::localise::results::{RouteRanks, difference_score, write_curves_csv, write_ranks_csv};
use crate::localise::search::{CostModel, SearchConfig, SearchGraph, TurnMode};
use crate::localise::{calibrated_ar, localise_with, method_label, method_label_soft};
use crate::store::{StoreError, sha256_file, write_atomic, write_bytes_atomic};

use super::embedding::EmbeddingMetrics;
use super::plots::{Chart, PlotError, Series, line_chart};

use super::retrieval::{AreaImages, RetrievalRow, write_retrieval_figure};

/// Errors of the evaluation.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// Reading the golden folder failed.
    #[error(transparent)]
    Golden(#[from] GoldenError),
    /// Writing a result failed.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// Drawing a chart failed.
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// Reading the area's views or tiles for the retrieval figure failed.
    #[error(transparent)]
    Views(#[from] crate::views::ViewsError),
}

/// Summary figures of one embedding scale.
#[derive(Debug, Clone, Serialize)]
pub struct EmbeddingSummary {
    /// `s1`, `s2`, ….
    pub scale: String,
    /// Locations.
    pub n: usize,
    /// Top-1, top-5, top-10 (%).
    pub top1: f64,
    /// Top-5 (%).
    pub top5: f64,
    /// Top-10 (%).
    pub top10: f64,
    /// Top-1% recall (rank ≤ round(0.01·N)), %.
    pub top1pct: f64,
    /// Median rank.
    pub median_rank: usize,
    /// Average precision of the balanced matched/unmatched pairs.
    pub average_precision: f64,
}

/// Computes and writes the embedding metrics of scale `scale` (descriptors
/// `es_<scale>_{image,map}.npy`) into `out`: `embedding_<scale>_*.csv`.
pub fn embedding_report(
    area: &GoldenArea,
    scale: &str,
    out: &Path,
) -> Result<(EmbeddingSummary, EmbeddingMetrics), EvalError> {
    let f = area.features(&format!("es_{scale}"))?;
    let m = EmbeddingMetrics::compute(&f.image, &f.map, 0x5941_4820);
    let summary = EmbeddingSummary {
        scale: scale.to_string(),
        n: m.n,
        top1: m.top_k(1),
        top5: m.top_k(5),
        top10: m.top_k(10),
        top1pct: m.top_pct(1.0),
        median_rank: m.median_rank(),
        average_precision: m.average_precision(),
    };
    write_atomic(&out.join(format!("embedding_{scale}_recall.csv")), |w| {
        writeln!(w, "k_pct,recall_pct")?;
        for (k, r) in m.recall_curve() {
            writeln!(w, "{k},{r:.2}")?;
        }
        Ok(())
    })?;
    write_atomic(&out.join(format!("embedding_{scale}_pr.csv")), |w| {
        writeln!(w, "threshold,precision,recall")?;
        for p in m.precision_recall() {
            writeln!(w, "{:.6},{:.6},{:.6}", p.threshold, p.precision, p.recall)?;
        }
        Ok(())
    })?;
    let (edges, hm, hu) = m.histograms(40);
    write_atomic(&out.join(format!("embedding_{scale}_hist.csv")), |w| {
        writeln!(w, "bin_lower,matched,unmatched")?;
        for ((e, a), b) in edges.iter().zip(&hm).zip(&hu) {
            writeln!(w, "{e:.4},{a},{b}")?;
        }
        Ok(())
    })?;
    Ok((summary, m))
}

/// One localisation run of the comparison.
struct Run {
    ranks: RouteRanks,
    /// Which family it belongs to in the figures.
    group: &'static str,
}

/// Options of [`evaluate_area_with`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ReportOptions {
    /// Also run the soft turn constraint with this penalty (rows
    /// `<features>_softturns30p<P>_keep100`).
    pub turn_penalty: Option<f64>,
}

/// The whole evaluation of one area. Returns the path of the HTML report.
pub fn evaluate_area(golden: &Path, out: &Path) -> Result<PathBuf, EvalError> {
    evaluate_area_with(golden, out, &ReportOptions::default())
}

/// As [`evaluate_area`], with options.
pub fn evaluate_area_with(
    golden: &Path,
    out: &Path,
    opts: &ReportOptions,
) -> Result<PathBuf, EvalError> {
    evaluate_area_full(golden, out, opts, None)
}

/// As [`evaluate_area_with`]; with the area's images, the report also
/// shows the retrieval figure (`report/retrieval.png`).
pub fn evaluate_area_full(
    golden: &Path,
    out: &Path,
    opts: &ReportOptions,
    images: Option<&AreaImages>,
) -> Result<PathBuf, EvalError> {
    let area = GoldenArea::read(golden)?;
    let sg = SearchGraph::new(&area.graph, area.routes.route_len());
    let mut summaries = Vec::new();
    let mut curves: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    let mut hist_series = Vec::new();
    let mut pr_series = Vec::new();
    for scale in ["s1", "s2"] {
        if !golden.join(format!("es_{scale}_map.npy")).is_file() {
            continue;
        }
        let (s, m) = embedding_report(&area, scale, out)?;
        curves.push((format!("ES {}", scale.to_uppercase()), m.recall_curve()));
        let (edges, hm, hu) = m.histograms(40);
        let w = edges.get(1).copied().unwrap_or(1.0);
        let frac = |h: &[usize]| -> Vec<(f64, f64)> {
            edges
                .iter()
                .zip(h)
                .map(|(e, &c)| (e + w / 2.0, 100.0 * c as f64 / m.n as f64))
                .collect()
        };
        hist_series.push(Series {
            name: format!("{} matched", scale.to_uppercase()),
            points: frac(&hm),
        });
        hist_series.push(Series {
            name: format!("{} unmatched", scale.to_uppercase()),
            points: frac(&hu),
        });
        pr_series.push(Series {
            name: format!("ES {}", scale.to_uppercase()),
            points: m
                .precision_recall()
                .iter()
                .map(|p| (100.0 * p.recall, 100.0 * p.precision))
                .collect(),
        });
        summaries.push(s);
    }

    // The descriptors each run needs, read once.
    let mut features: BTreeMap<String, FeaturePair> = BTreeMap::new();
    let bsd = [
        "resnet18",
        "resnet50",
        "vgg",
        "alexnet",
        "googlenet",
        "densenet161",
    ]
    .into_iter()
    .find(|n| golden.join(format!("bsd_image_{n}.npy")).is_file())
    .map(|n| format!("bsd_{n}"));
    for name in ["es_s1", "es_s2"]
        .iter()
        .map(|s| s.to_string())
        .chain(bsd.clone())
    {
        if golden.join(format!("{}_map.npy", name)).is_file() || name.starts_with("bsd_") {
            features.insert(name.clone(), area.features(&name)?);
        }
    }
    let turns30 = area.turns(30)?;
    let mut runs: Vec<Run> = Vec::new();
    let mut run =
        |label: String, group: &'static str, cost: &dyn CostModel, turns: TurnMode, keep: f64| {
            let cfg = SearchConfig {
                keep_pct: keep,
                turns,
                ..SearchConfig::default()
            };
            let t = (turns != TurnMode::Off).then_some(&turns30);
            runs.push(Run {
                ranks: localise_with(&sg, &area.routes, t, cost, &cfg, &label),
                group,
            });
        };
    for (name, f) in &features {
        let cost = DescriptorCost::new(f);
        let fam = if name.starts_with("bsd") { "BSD" } else { "ES" };
        for keep in [100.0, 50.0] {
            if name == "es_s2" && keep < 100.0 {
                continue;
            }
            run(
                method_label(name, None, keep),
                fam,
                &cost,
                TurnMode::Off,
                keep,
            );
            run(
                method_label(name, Some(30), keep),
                fam,
                &cost,
                TurnMode::Hard,
                keep,
            );
        }
    }
    let zero = ZeroCost;
    run(
        "turns_only_turns30_keep100".into(),
        "turns",
        &zero,
        TurnMode::Hard,
        100.0,
    );
    if let (Some(p), Some(s1)) = (opts.turn_penalty, features.get("es_s1")) {
        run(
            method_label_soft("es_s1", Some(30), Some(p), 100.0),
            "ES",
            &DescriptorCost::new(s1),
            TurnMode::Soft(p),
            100.0,
        );
    }
    if let Some(s1) = features.get("es_s1") {
        // Ours: the AR residual likelihood, calibrated on the authors' own
        // top-1 paths (same turn setting), no ground truth.
        for (turns, mode) in [(None, TurnMode::Off), (Some(30), TurnMode::Hard)] {
            let cfg = SearchConfig {
                turns: mode,
                ..SearchConfig::default()
            };
            let t = turns.map(|_| &turns30);
            let ar = calibrated_ar(&sg, &area, &[s1], t, &cfg);
            run(
                method_label("ar_es_s1", turns, 100.0),
                "ours",
                &ar,
                mode,
                100.0,
            );
        }
    }
    if let (Some(s1), Some(s2)) = (features.get("es_s1"), features.get("es_s2")) {
        let fused = FusedCost::new(vec![s1, s2]);
        run(
            method_label("fused_s1s2", None, 100.0),
            "ours",
            &fused,
            TurnMode::Off,
            100.0,
        );
        run(
            method_label("fused_s1s2", Some(30), 100.0),
            "ours",
            &fused,
            TurnMode::Hard,
            100.0,
        );
    }

    // CSV results.
    let all: Vec<&RouteRanks> = runs.iter().map(|r| &r.ranks).collect();
    write_curves_csv(&out.join("result_curves.csv"), &all)?;
    for r in &all {
        write_ranks_csv(&out.join(format!("route_ranks_{}.csv", r.method)), r)?;
    }
    let by_name: BTreeMap<&str, &RouteRanks> =
        all.iter().map(|r| (r.method.as_str(), *r)).collect();
    let pairs: Vec<(&str, &str)> = [
        ("es_s1_keep100", "bsd_resnet18_keep100"),
        ("bsd_resnet18_keep100", "es_s1_keep100"),
        ("es_s1_turns30_keep100", "bsd_resnet18_turns30_keep100"),
        ("bsd_resnet18_turns30_keep100", "es_s1_turns30_keep100"),
        ("es_s1_keep100", "es_s2_keep100"),
        ("es_s2_keep100", "es_s1_keep100"),
    ]
    .into_iter()
    .filter(|(a, b)| by_name.contains_key(a) && by_name.contains_key(b))
    .collect();
    let diffs: Vec<(String, Vec<f64>)> = pairs
        .iter()
        .map(|(a, b)| {
            (
                format!("S_d({a}, {b})"),
                difference_score(by_name[a], by_name[b]),
            )
        })
        .collect();
    write_atomic(&out.join("difference_score.csv"), |w| {
        writeln!(w, "a,b,route_length,s_d")?;
        for ((a, b), (_, d)) in pairs.iter().zip(&diffs) {
            for (i, v) in d.iter().enumerate() {
                writeln!(w, "{a},{b},{},{v:.4}", i + 1)?;
            }
        }
        Ok(())
    })?;

    // Figures.
    let fig = out.join("report");
    let lengths = area.routes.route_len() as f64;
    let pct = (0.0, 100.0);
    line_chart(
        &fig.join("recall_curves.png"),
        &Chart {
            title: "Single-image retrieval: top-k% recall",
            x_label: "k (% of map tiles)",
            y_label: "recall (%)",
            x: (0.0, 100.0),
            y: pct,
        },
        &curves
            .iter()
            .map(|(n, p)| Series {
                name: n.clone(),
                points: p.clone(),
            })
            .collect::<Vec<_>>(),
    )?;
    line_chart(
        &fig.join("precision_recall.png"),
        &Chart {
            title: "Precision-recall, balanced pairs",
            x_label: "recall (%)",
            y_label: "precision (%)",
            x: (0.0, 100.0),
            y: (40.0, 100.0),
        },
        &pr_series,
    )?;
    let hmax = hist_series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.1))
        .fold(1.0, f64::max);
    let dmax = hist_series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.0))
        .fold(1.0, f64::max);
    line_chart(
        &fig.join("distance_histograms.png"),
        &Chart {
            title: "Distances of matched and unmatched pairs",
            x_label: "Euclidean distance",
            y_label: "% of pairs",
            x: (0.0, dmax * 1.05),
            y: (0.0, hmax * 1.1),
        },
        &hist_series,
    )?;
    let curve_series = |pick: &dyn Fn(&Run) -> bool, top1: bool| -> Vec<Series> {
        runs.iter()
            .filter(|r| pick(r))
            .map(|r| Series {
                name: r.ranks.method.clone(),
                points: r
                    .ranks
                    .curve()
                    .iter()
                    .map(|p| (p.route_length as f64, if top1 { p.top1 } else { p.topk }))
                    .collect(),
            })
            .collect()
    };
    let main = |r: &Run| {
        r.ranks.method.ends_with("keep100")
            && r.group != "ours"
            && !r.ranks.method.starts_with("es_s2")
    };
    for (top1, name) in [(true, "accuracy_top1.png"), (false, "accuracy_top5.png")] {
        let title = if top1 {
            "Route localisation: top-1 accuracy"
        } else {
            "Route localisation: top-5 accuracy"
        };
        line_chart(
            &fig.join(name),
            &Chart {
                title,
                x_label: "route length",
                y_label: "localised (%)",
                x: (1.0, lengths),
                y: pct,
            },
            &curve_series(&main, top1),
        )?;
    }
    let culling =
        |r: &Run| r.group != "ours" && r.group != "turns" && !r.ranks.method.starts_with("es_s2");
    line_chart(
        &fig.join("culling.png"),
        &Chart {
            title: "Culling: 100% vs 50% kept (top-1)",
            x_label: "route length",
            y_label: "localised (%)",
            x: (1.0, lengths),
            y: pct,
        },
        &curve_series(&culling, true),
    )?;
    line_chart(
        &fig.join("difference_score.png"),
        &Chart {
            title: "Difference score S_d(a,b) = |S_a \\ S_b| / |S_a|",
            x_label: "route length",
            y_label: "S_d",
            x: (1.0, lengths),
            y: (0.0, 1.0),
        },
        &diffs
            .iter()
            .map(|(n, d)| Series {
                name: n.clone(),
                points: d
                    .iter()
                    .enumerate()
                    .map(|(i, &v)| ((i + 1) as f64, v))
                    .collect(),
            })
            .collect::<Vec<_>>(),
    )?;
    let ours = |r: &Run| {
        r.group == "ours"
            || r.ranks.method == "es_s1_keep100"
            || r.ranks.method == "es_s1_turns30_keep100"
            || r.ranks.method == "es_s2_keep100"
    };
    line_chart(
        &fig.join("improved.png"),
        &Chart {
            title: "Ours (AR; fused S1+S2) vs the authors' ES, top-1",
            x_label: "route length",
            y_label: "localised (%)",
            x: (1.0, lengths),
            y: pct,
        },
        &curve_series(&ours, true),
    )?;

    // Manifest, summary JSON, HTML.
    let mut inputs = BTreeMap::new();
    for f in [
        "metadata.csv",
        "edges.csv",
        "test_routes.csv",
        "test_turns_30.csv",
    ] {
        inputs.insert(f.to_string(), sha256_file(&golden.join(f))?);
    }
    for name in features.keys() {
        for side in ["image", "map"] {
            let file = if let Some(net) = name.strip_prefix("bsd_") {
                if side == "map" {
                    "bsd_map.npy".to_string()
                } else {
                    format!("bsd_image_{net}.npy")
                }
            } else {
                format!("{name}_{side}.npy")
            };
            inputs.insert(file.clone(), sha256_file(&golden.join(&file))?);
        }
    }
    let table: Vec<serde_json::Value> = runs
        .iter()
        .map(|r| {
            let c = r.ranks.curve();
            let at = |m: usize| c.get(m - 1).map(|p| (p.top1, p.topk));
            let top1 = [5, 10, 20, 40].map(|m| at(m).map(|x| x.0));
            let top5 = [5, 10, 20, 40].map(|m| at(m).map(|x| x.1));
            serde_json::json!({
                "method": r.ranks.method, "group": r.group,
                "lengths": [5, 10, 20, 40], "top1": top1, "top5": top5,
            })
        })
        .collect();
    let manifest = serde_json::json!({
        "yah_version": env!("CARGO_PKG_VERSION"),
        "golden": golden.display().to_string(),
        "locations": area.graph.len(),
        "edges": area.graph.edge_count(),
        "routes": area.routes.routes.len(),
        "route_length": area.routes.route_len(),
        "search": {"cull_above": 100, "top": 5, "success_window": 5, "turn_threshold_deg": 30},
        "inputs_sha256": inputs,
    });
    let summary =
        serde_json::json!({"manifest": manifest, "embedding": summaries, "localisation": table});
    let json = serde_json::to_string_pretty(&summary).expect("JSON of plain values");
    write_bytes_atomic(&out.join("summary.json"), json.as_bytes())?;
    let retrieval = match images {
        Some(images) if golden.join("es_s1_map.npy").is_file() => {
            let f = area.features("es_s1")?;
            write_retrieval_figure(
                images,
                &f.image,
                &f.map,
                RETRIEVAL_QUERIES,
                0x5941_4820,
                &fig.join("retrieval.png"),
            )?
        }
        _ => None,
    };
    let html = render_html(&manifest, &summaries, &runs, retrieval.as_deref());
    let page = fig.join("index.html");
    write_bytes_atomic(&page, html.as_bytes())?;
    Ok(page)
}

/// Queries in the retrieval figure.
const RETRIEVAL_QUERIES: usize = 6;

fn render_html(
    manifest: &serde_json::Value,
    emb: &[EmbeddingSummary],
    runs: &[Run],
    retrieval: Option<&[RetrievalRow]>,
) -> String {
    let mut h = String::new();
    let _ = write!(
        h,
        "<!doctype html><html><head><meta charset=\"utf-8\"><title>yah evaluation</title><style>\
body{{font-family:sans-serif;margin:24px;max-width:1500px;color:#222}}\
table{{border-collapse:collapse;margin:8px 0 20px}}td,th{{border:1px solid #bbb;padding:3px 8px;text-align:right}}\
th{{background:#eee}}td:first-child{{text-align:left}}tr.ours td{{background:#eef7ee}}\
.figs{{display:flex;flex-wrap:wrap;gap:12px}}img.wide{{max-width:100%}}.figs img{{width:480px;border:1px solid #ddd}}\
pre{{background:#f6f6f6;padding:8px;font-size:12px;overflow:auto;max-height:260px}}</style></head><body>\
<h1>yah evaluation: route localisation and embedding metrics</h1>"
    );
    h.push_str("<h2>Single-image retrieval</h2><table><tr><th>scale</th><th>N</th><th>top-1</th><th>top-5</th><th>top-10</th><th>top-1%</th><th>median rank</th><th>AP</th></tr>");
    for e in emb {
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{:.1}</td><td>{:.1}</td><td>{:.1}</td><td>{:.1}</td><td>{}</td><td>{:.3}</td></tr>",
            e.scale.to_uppercase(),
            e.n,
            e.top1,
            e.top5,
            e.top10,
            e.top1pct,
            e.median_rank,
            e.average_precision
        );
    }
    if let Some(rows) = retrieval {
        h.push_str(
            "</table><h2>Retrieval examples (ES S1)</h2><p>Each row: a query 4-image (F, L, R, B), \
then the five nearest map tiles by descriptor distance, nearest first. The true tile is framed \
green, or shown last in orange when it is not among the five.</p>\
<img class=\"wide\" src=\"retrieval.png\" alt=\"retrieval examples\"><table><tr><th>row</th>\
<th>query state</th><th>location</th><th>rank of the true tile</th></tr>",
        );
        for (i, r) in rows.iter().enumerate() {
            let _ = write!(
                h,
                "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                i + 1,
                r.state,
                r.location_id,
                r.rank
            );
        }
    }
    h.push_str("</table><h2>Route localisation (% of routes; lengths 5 / 10 / 20 / 40)</h2><table><tr><th>method</th><th>top-1 @5</th><th>@10</th><th>@20</th><th>@40</th><th>top-5 @5</th><th>@10</th><th>@20</th><th>@40</th></tr>");
    for r in runs {
        let c = r.ranks.curve();
        let cls = if r.group == "ours" {
            " class=\"ours\""
        } else {
            ""
        };
        let _ = write!(h, "<tr{cls}><td>{}</td>", r.ranks.method);
        for top1 in [true, false] {
            for m in [5, 10, 20, 40] {
                match c.get(m - 1) {
                    Some(p) => {
                        let _ = write!(h, "<td>{:.1}</td>", if top1 { p.top1 } else { p.topk });
                    }
                    None => h.push_str("<td>-</td>"),
                }
            }
        }
        h.push_str("</tr>");
    }
    h.push_str("</table><h2>Figures</h2><div class=\"figs\">");
    for f in [
        "recall_curves",
        "precision_recall",
        "distance_histograms",
        "accuracy_top1",
        "accuracy_top5",
        "culling",
        "difference_score",
        "improved",
    ] {
        let _ = write!(h, "<img src=\"{f}.png\" alt=\"{f}\">");
    }
    let _ = write!(
        h,
        "</div><h2>Manifest</h2><pre>{}</pre></body></html>",
        serde_json::to_string_pretty(manifest)
            .expect("JSON")
            .replace('<', "&lt;")
    );
    h
}
