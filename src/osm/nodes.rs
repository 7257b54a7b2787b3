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

/// Sorts nodes by id and keeps one copy of each id. Unlike
/// [`sort_dedup_last`] this sorts in place (no buffer as large as the
/// input, which matters for many millions of nodes), so among copies of one
/// id with different positions an arbitrary but deterministic one is kept;
/// repeated files hold identical copies. Returns the number removed.
pub fn sort_dedup_nodes(v: &mut Vec<NodeRec>) -> u64 {
    if v.windows(2).all(|w| w[0].id < w[1].id) {
        return 0;
    }
    v.par_sort_unstable_by_key(|n| n.id);
    let before = v.len();
    v.dedup_by_key(|n| n.id);
    (before - v.len()) as u64
}

/// Appends node blocks to one vector, skipping any block that repeats an
/// earlier one exactly (as `osmium cat a a` writes): found by a hash of the
/// contents, confirmed by comparing the nodes. Costs no extra copy.
#[derive(Default)]
pub struct BlockMerger {
    /// Content hash → (start, len) of the first such block in the output.
    first: std::collections::HashMap<u64, (usize, usize)>,
}

impl BlockMerger {
    /// Appends `block` to `all` unless it repeats; returns the nodes skipped.
    pub fn append(&mut self, all: &mut Vec<NodeRec>, block: Vec<NodeRec>) -> u64 {
        use std::hash::{Hash, Hasher};
        if block.is_empty() {
            return 0;
        }
        let mut h = std::collections::hash_map::DefaultHasher::new();
        block.hash(&mut h);
        let key = h.finish();
        if let Some(&(start, len)) = self.first.get(&key)
            && all[start..start + len] == block[..]
        {
            return block.len() as u64;
        }
        self.first.entry(key).or_insert((all.len(), block.len()));
        all.extend(block);
        0
    }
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
        let n = |id| NodeRec { id, lat: 1, lon: 2 };
        let mut nodes = vec![n(5), n(3), n(5), n(1), n(3)];
        assert_eq!(sort_dedup_nodes(&mut nodes), 2);
        assert_eq!(nodes, vec![n(1), n(3), n(5)]);
        let mut all = Vec::new();
        let mut m = BlockMerger::default();
        assert_eq!(m.append(&mut all, vec![n(1), n(2)]), 0);
        assert_eq!(m.append(&mut all, vec![n(3)]), 0);
        assert_eq!(m.append(&mut all, vec![n(1), n(2)]), 2);
        assert_eq!(all, vec![n(1), n(2), n(3)]);
    }
}
