//! Assembling closed rings from way pieces, by shared end nodes: the member
//! ways of a multipolygon, or a way cut at missing nodes.

use std::collections::HashMap;

/// The result of [`assemble_rings`]: closed rings of node ids (first == last)
/// and the number of pieces left over that could not be closed.
#[derive(Debug, Default, PartialEq)]
pub struct Assembled {
    /// Closed rings.
    pub rings: Vec<Vec<i64>>,
    /// Chains that stayed open.
    pub open: usize,
}

/// Joins pieces (node id sequences, any order, any direction) into closed
/// rings. A piece that is already closed is a ring by itself.
pub fn assemble_rings(pieces: Vec<Vec<i64>>) -> Assembled {
    let mut out = Assembled::default();
    let mut open: Vec<Option<Vec<i64>>> = Vec::new();
    for p in pieces {
        if p.len() < 2 {
            continue;
        }
        if p.first() == p.last() {
            if p.len() >= 4 {
                out.rings.push(p);
            }
        } else {
            open.push(Some(p));
        }
    }
    // End node → pieces that end (or start) there.
    let mut ends: HashMap<i64, Vec<usize>> = HashMap::new();
    for (i, p) in open.iter().enumerate() {
        let p = p.as_ref().expect("fresh");
        ends.entry(p[0]).or_default().push(i);
        ends.entry(*p.last().expect("len ≥ 2")).or_default().push(i);
    }
    for i in 0..open.len() {
        let Some(mut chain) = open[i].take() else {
            continue;
        };
        let mut reversed_once = false;
        loop {
            let (first, last) = (chain[0], *chain.last().expect("len ≥ 2"));
            if first == last {
                if chain.len() >= 4 {
                    out.rings.push(chain);
                } else {
                    out.open += 1;
                }
                break;
            }
            let next = ends
                .get(&last)
                .and_then(|c| c.iter().copied().find(|&j| open[j].is_some()));
            match next {
                Some(j) => {
                    let mut p = open[j].take().expect("checked");
                    if p[0] != last {
                        p.reverse();
                    }
                    chain.extend_from_slice(&p[1..]);
                }
                None if !reversed_once => {
                    // Nothing continues at this end: grow from the other one.
                    chain.reverse();
                    reversed_once = true;
                }
                None => {
                    out.open += 1;
                    break;
                }
            }
        }
    }
    out
}

/// Twice the signed area of a ring of points (positive when counter-clockwise).
pub fn signed_area2(ring: &[[f64; 2]]) -> f64 {
    ring.windows(2)
        .map(|w| w[0][0] * w[1][1] - w[1][0] * w[0][1])
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn same_cycle(ring: &[i64], n: i64) -> bool {
        // A closed ring over 0..n in cyclic order, either direction.
        if ring.len() as i64 != n + 1 || ring[0] != ring[n as usize] {
            return false;
        }
        let step = (ring[1] - ring[0]).rem_euclid(n);
        (step == 1 || step == n - 1) && ring.windows(2).all(|w| (w[1] - w[0]).rem_euclid(n) == step)
    }

    #[test]
    fn joins_two_halves_and_keeps_closed_pieces() {
        let a = assemble_rings(vec![vec![1, 2, 3], vec![1, 4, 3], vec![7, 8, 9, 7]]);
        assert_eq!(a.open, 0);
        assert_eq!(a.rings.len(), 2);
        assert!(a.rings.iter().any(|r| r.len() == 5 && r[0] == r[4]));
    }

    #[test]
    fn an_unclosable_chain_is_counted() {
        let a = assemble_rings(vec![vec![1, 2, 3], vec![3, 4, 5]]);
        assert_eq!(a.rings.len(), 0);
        assert_eq!(a.open, 1);
    }

    proptest! {
        /// A ring cut into pieces, shuffled and randomly reversed, comes back
        /// as the same cycle.
        #[test]
        fn shuffled_pieces_reassemble(n in 4i64..60, cuts in proptest::collection::vec(0usize..1000, 1..8),
                                      seed in any::<u64>()) {
            let ring: Vec<i64> = (0..n).chain(std::iter::once(0)).collect();
            let mut at: Vec<usize> = cuts.iter().map(|c| c % n as usize).collect();
            at.push(0);
            at.push(n as usize);
            at.sort_unstable();
            at.dedup();
            let mut pieces: Vec<Vec<i64>> = at.windows(2).map(|w| ring[w[0]..=w[1]].to_vec()).collect();
            let mut s = seed;
            for p in pieces.iter_mut() {
                s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                if s >> 63 == 1 { p.reverse(); }
            }
            let k = pieces.len();
            for i in (1..k).rev() {
                s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                pieces.swap(i, (s >> 33) as usize % (i + 1));
            }
            let a = assemble_rings(pieces);
            prop_assert_eq!(a.open, 0);
            prop_assert_eq!(a.rings.len(), 1);
            prop_assert!(same_cycle(&a.rings[0], n), "{:?}", a.rings[0]);
        }
    }
}
