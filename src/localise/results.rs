//! Search results: per-route ranks, accuracy curves, and their CSV files
//! (`route_ranks.csv`, `result_curves.csv`).

use std::path::Path;

use crate::store::{StoreError, write_atomic};

use super::search::Rank;

/// The ranks of one method: `ranks[r][m-1]` is 0 or the 1-based position of
/// the first correct candidate of route `r` at length `m`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RouteRanks {
    /// Method label, e.g. `es_s1_turns30_keep100`.
    pub method: String,
    /// How many leading candidates were checked (the top-k).
    pub top: usize,
    /// Per route, per length.
    pub ranks: Vec<Vec<Rank>>,
}

/// Accuracy at one route length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurvePoint {
    /// Route length m (1-based).
    pub route_length: usize,
    /// Percentage of routes whose first candidate is correct.
    pub top1: f64,
    /// Percentage of routes with a correct candidate among the top-k.
    pub topk: f64,
}

impl RouteRanks {
    /// Number of route lengths.
    pub fn lengths(&self) -> usize {
        self.ranks.first().map_or(0, Vec::len)
    }

    /// Top-1 / top-k percentages per length (unrounded).
    pub fn curve(&self) -> Vec<CurvePoint> {
        let n = self.ranks.len().max(1) as f64;
        (0..self.lengths())
            .map(|i| {
                let t1 = self.ranks.iter().filter(|r| r[i] == 1).count();
                let tk = self.ranks.iter().filter(|r| r[i] >= 1).count();
                CurvePoint {
                    route_length: i + 1,
                    top1: 100.0 * t1 as f64 / n,
                    topk: 100.0 * tk as f64 / n,
                }
            })
            .collect()
    }

    /// The set of routes localised (top-1) at length `m` (1-based).
    pub fn localised_at(&self, m: usize) -> Vec<bool> {
        self.ranks.iter().map(|r| r[m - 1] == 1).collect()
    }
}

/// Writes `result_curves.csv` (`method,route_length,top1,top<k>`, 1 decimal)
/// for one or more methods.
pub fn write_curves_csv(path: &Path, methods: &[&RouteRanks]) -> Result<(), StoreError> {
    let k = methods.first().map_or(5, |m| m.top);
    write_atomic(path, |w| {
        writeln!(w, "method,route_length,top1,top{k}")?;
        for m in methods {
            for p in m.curve() {
                writeln!(
                    w,
                    "{},{},{:.1},{:.1}",
                    m.method, p.route_length, p.top1, p.topk
                )?;
            }
        }
        Ok(())
    })
}

/// Writes `route_ranks.csv` (`route_id,len1..lenL`) for one method.
pub fn write_ranks_csv(path: &Path, ranks: &RouteRanks) -> Result<(), StoreError> {
    write_atomic(path, |w| {
        write!(w, "route_id")?;
        for m in 1..=ranks.lengths() {
            write!(w, ",len{m}")?;
        }
        writeln!(w)?;
        for (r, row) in ranks.ranks.iter().enumerate() {
            write!(w, "{r}")?;
            for v in row {
                write!(w, ",{v}")?;
            }
            writeln!(w)?;
        }
        Ok(())
    })
}

/// The difference score `S_d(a, b) = |S_a \ S_b| / |S_a|` at each length,
/// where `S_x` is the set of routes method `x` localises (top-1); 0 where
/// `S_a` is empty.
pub fn difference_score(a: &RouteRanks, b: &RouteRanks) -> Vec<f64> {
    (1..=a.lengths().min(b.lengths()))
        .map(|m| {
            let (sa, sb) = (a.localised_at(m), b.localised_at(m));
            let na = sa.iter().filter(|&&x| x).count();
            let only = sa.iter().zip(&sb).filter(|(x, y)| **x && !**y).count();
            if na == 0 {
                0.0
            } else {
                only as f64 / na as f64
            }
        })
        .collect()
}
