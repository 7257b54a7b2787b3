//! A plain, obviously-correct implementation of the search: every candidate
//! is a full path, the list is stable-sorted at every step. It is the
//! reference the fast engine ([`super::search`]) is tested against.

use super::golden::{AreaGraph, turn_bit};
use super::search::{CostModel, Query, Rank, SearchConfig, TurnMode};

/// Searches one route by brute force; returns the rank at each length and
/// the top candidates (paths) at each length.
pub fn brute_search_route(
    graph: &AreaGraph,
    cost: &dyn CostModel,
    cfg: &SearchConfig,
    query: Query<'_>,
) -> (Vec<Rank>, Vec<Vec<Vec<u32>>>) {
    let len = query.route.len();
    let mut cands: Vec<(Vec<u32>, f64)> = (0..graph.len() as u32).map(|v| (vec![v], 0.0)).collect();
    let mut ranks = Vec::new();
    let mut tops = Vec::new();
    for m in 1..=len {
        let qbit = if m >= 2 {
            query.turns.get(m - 2).copied()
        } else {
            None
        };
        let mut scored = Vec::with_capacity(cands.len());
        for (path, score) in cands {
            let last = *path.last().expect("non-empty");
            let mut inc = match path.as_slice() {
                [.., a, b] if cost.edge_costs() => {
                    cost.edge_cost(m - 1, query.route[m - 2], query.route[m - 1], *a, *b)
                }
                _ => cost.cost(m - 1, query.route[m - 1], last),
            };
            if let (Some(q), [.., a, b]) = (qbit, path.as_slice()) {
                let bit = turn_bit(graph.yaw(*a), graph.yaw(*b), cfg.turn_threshold_deg);
                match cfg.turns {
                    TurnMode::Hard if bit != q => continue,
                    TurnMode::Soft(p) if bit != q => inc += p,
                    _ => {}
                }
            }
            scored.push((path, score + inc));
        }
        // Stable: equal scores keep generation order.
        scored.sort_by(|a, b| a.1.partial_cmp(&b.1).expect("finite scores"));
        let keep = cfg.kept(scored.len());
        scored.truncate(keep);
        let w = cfg.window.min(m);
        let truth = &query.route[m - w..m];
        let top: Vec<Vec<u32>> = scored.iter().take(cfg.top).map(|c| c.0.clone()).collect();
        let rank = top
            .iter()
            .position(|p| p.len() >= w && &p[p.len() - w..] == truth)
            .map_or(0, |i| (i + 1) as Rank);
        ranks.push(rank);
        tops.push(top);
        cands = Vec::new();
        if m == len {
            break;
        }
        for (path, score) in scored {
            let last = *path.last().expect("non-empty");
            for &s in graph.successors(last) {
                if !path.contains(&s) {
                    let mut p = path.clone();
                    p.push(s);
                    cands.push((p, score));
                }
            }
        }
    }
    (ranks, tops)
}
