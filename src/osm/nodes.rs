//! The extract's nodes, sorted by id, with positions in degrees and in the
//! local frame. Lookup is a binary search: dense, no hashing, no per-node
//! allocation.

use rayon::prelude::*;

use super::decode::NodeRec;
use crate::projection::{LocalFrame, Xy};

/// Degrees per PBF coordinate unit (1e-7).
pub const DEG_PER_UNIT: f64 = 1e-7;

/// Sorts records by id and keeps the last of each run of equal ids (input
/// order is file order, so the last copy in the file wins). Returns the
/// number of duplicates removed. Already-sorted input costs one scan.
pub fn sort_dedup_last<T: Send>(v: &mut Vec<T>, id: impl Fn(&T) -> i64 + Sync) -> u64 {
    let sorted = v.windows(2).all(|w| id(&w[0]) < id(&w[1]));
    if sorted {
        return 0;
    }
    // Stable, so copies of one id stay in file order.
    v.par_sort_by_key(|t| id(t));
    let before = v.len();
    let mut keep = vec![true; before];
    for i in 0..before.saturating_sub(1) {
        if id(&v[i]) == id(&v[i + 1]) {
            keep[i] = false;
        }
    }
    let mut k = keep.iter();
    v.retain(|_| *k.next().expect("same length"));
    (before - v.len()) as u64
}

/// Nodes by id.
pub struct NodeStore {
    ids: Vec<i64>,
    lat_lon: Vec<[i32; 2]>,
    xy: Vec<Xy>,
}

impl NodeStore {
    /// Builds the store from deduplicated, sorted nodes, projecting each once.
    pub fn new(nodes: Vec<NodeRec>, frame: &LocalFrame) -> Self {
        let xy = nodes
            .par_iter()
            .map(|n| frame.to_xy(n.lat as f64 * DEG_PER_UNIT, n.lon as f64 * DEG_PER_UNIT))
            .collect();
        let lat_lon = nodes.iter().map(|n| [n.lat, n.lon]).collect();
        let ids = nodes.into_iter().map(|n| n.id).collect();
        NodeStore { ids, lat_lon, xy }
    }

    /// The index of node `id`, if the extract has it.
    pub fn find(&self, id: i64) -> Option<usize> {
        self.ids.binary_search(&id).ok()
    }

    /// Position of node index `i` in the local frame.
    pub fn xy(&self, i: usize) -> Xy {
        self.xy[i]
    }

    /// Position of node index `i` as `[lon, lat]` degrees.
    pub fn lon_lat(&self, i: usize) -> [f64; 2] {
        let [lat, lon] = self.lat_lon[i];
        [lon as f64 * DEG_PER_UNIT, lat as f64 * DEG_PER_UNIT]
    }
}

/// The `[min_lat, min_lon, max_lat, max_lon]` extent of nodes.
pub fn extent(nodes: &[NodeRec]) -> [f64; 4] {
    let (mut a, mut b, mut c, mut d) = (i32::MAX, i32::MAX, i32::MIN, i32::MIN);
    for n in nodes {
        a = a.min(n.lat);
        b = b.min(n.lon);
        c = c.max(n.lat);
        d = d.max(n.lon);
    }
    [a, b, c, d].map(|v| v as f64 * DEG_PER_UNIT)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn last_copy_wins() {
        let mut v = vec![(3, 'a'), (1, 'b'), (3, 'c'), (2, 'd'), (1, 'e')];
        let dups = sort_dedup_last(&mut v, |t| t.0);
        assert_eq!(dups, 2);
        assert_eq!(v, vec![(1, 'e'), (2, 'd'), (3, 'c')]);
        let mut s = vec![(1, 'x'), (2, 'y')];
        assert_eq!(sort_dedup_last(&mut s, |t| t.0), 0);
    }
}
