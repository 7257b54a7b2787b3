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

/// The ranks are the definition's, 1 + the number of map descriptors
/// strictly closer than the own one, with the distance of the route search
/// (`step_cost`), on descriptors with exact ties (repeated map rows).
#[test]
fn ranks_follow_the_definition_with_ties() {
    use yah::localise::golden::{Descriptors, Metric, step_cost};
    let (n, dim) = (300usize, 16usize);
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
    };
    let image: Vec<f32> = (0..n * dim).map(|_| next()).collect();
    let mut map: Vec<f32> = (0..n * dim).map(|_| next()).collect();
    // Every tenth map row repeats the one before: equal distances.
    for r in (10..n).step_by(10) {
        map.copy_within((r - 1) * dim..r * dim, r * dim);
    }
    let image = Descriptors { dim, data: image };
    let map = Descriptors { dim, data: map };
    let m = EmbeddingMetrics::compute(&image, &map, 1);
    for i in 0..n {
        let own = step_cost(Metric::Euclidean, image.row(i), map.row(i));
        let want = 1
            + (0..n)
                .filter(|&j| step_cost(Metric::Euclidean, image.row(i), map.row(j)) < own)
                .count();
        assert_eq!(m.ranks[i], want, "rank of query {i}");
    }
}
