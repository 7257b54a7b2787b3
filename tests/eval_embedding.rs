//! Golden check of the embedding metrics on the authors' descriptors:
//! top-1% recall 82.1% (S1) and 78.6% (S2), top-1 19.1% / 17.0%.

#[path = "localise_shared.rs"]
mod shared;

use yah::eval::embedding::EmbeddingMetrics;
use yah::localise::golden::GoldenArea;

#[test]
fn retrieval_figures_match_the_authors() {
    let Some(dir) = shared::golden_area() else {
        return;
    };
    let area = GoldenArea::read(&dir).unwrap();
    for (scale, top1, top5, top1pct, median) in [
        ("es_s1", 19.1, 42.1, 82.1, 8),
        ("es_s2", 17.0, 39.3, 78.6, 10),
    ] {
        let f = area.features(scale).unwrap();
        let m = EmbeddingMetrics::compute(&f.image, &f.map, 1);
        assert_eq!(
            format!("{:.1}", m.top_k(1)),
            format!("{top1:.1}"),
            "{scale} top-1"
        );
        assert_eq!(
            format!("{:.1}", m.top_k(5)),
            format!("{top5:.1}"),
            "{scale} top-5"
        );
        assert_eq!(
            format!("{:.1}", m.top_pct(1.0)),
            format!("{top1pct:.1}"),
            "{scale} top-1%"
        );
        assert_eq!(m.median_rank(), median, "{scale} median rank");
        let curve = m.recall_curve();
        assert_eq!(curve.len(), 101);
        assert_eq!(curve[0].1, 0.0);
        assert_eq!(curve[100].1, 100.0);
        assert!(
            curve.windows(2).all(|w| w[0].1 <= w[1].1),
            "recall curve must not fall"
        );
        // Balanced pairs: matched distances are smaller on the whole.
        let pr = m.precision_recall();
        assert!((pr.last().unwrap().recall - 1.0).abs() < 1e-12);
        assert!((pr.last().unwrap().precision - 0.5).abs() < 1e-12);
        assert!(
            m.average_precision() > 0.8,
            "{scale} AP {}",
            m.average_precision()
        );
    }
}
