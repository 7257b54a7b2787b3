//! Placing locations along the chains of the network, and their successors.
//!
//! **Spacing.** A chain of length `L` gets `n = max(1, round(L / s))`
//! locations exactly `s` apart along the road, centred on the chain, so both
//! end gaps lie in `[s/4, 3s/4]` and the step across a vertex (the two end
//! gaps of the chains that meet there) lies in `[s/2, 3s/2]`: sampling runs
//! on through junctions with no location *on* a junction node, whose heading
//! would be ambiguous. Chains shorter than `s/2` (a stub between the two
//! carriageways of an avenue) get no location; travel passes through them.
//!
//! **Directions.** A location's forward heading follows its way's node
//! order, so OSM's `oneway=yes` is travel `Forward`. A directed state
//! `(location, direction)` has as successors the states one location on in
//! that direction, never reversing: along a chain that is the neighbouring
//! location; at a vertex it is the first location of every *other* chain end
//! there (U-turns are not successors, so a dead end has none). With
//! `respect_oneway` a step is allowed only when every segment it crosses
//! permits that direction.

use std::ops::Range;

use super::Direction;
use super::network::{Chain, Network};
use crate::projection::{Xy, heading_deg};

/// How many empty chains a step may pass through (guards against cycles of
/// stubs; real networks need one or two).
const MAX_STUB_DEPTH: usize = 8;

/// One placed location before its labels are known.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Sample {
    /// The chain it lies on.
    pub chain: u32,
    /// Distance along the chain, metres.
    pub pos_m: f64,
    /// The chain segment it lies on.
    pub segment: u32,
    /// Position in the local frame.
    pub xy: Xy,
    /// The way runs against the chain here, so `Forward` is the chain's minus.
    pub flip: bool,
    /// Heading of the forward direction, degrees clockwise from north.
    pub heading_deg: f64,
}

/// Locations on a network: `samples[ranges[c]]` lie on chain `c`.
#[derive(Debug, Clone)]
pub(crate) struct Sampling {
    /// Every location, chain by chain, each chain in position order.
    pub samples: Vec<Sample>,
    /// The id range of each chain's locations.
    pub ranges: Vec<Range<u32>>,
}

/// Positions of the locations on a chain of length `len` at spacing `s`.
pub(crate) fn positions(len: f64, s: f64) -> Vec<f64> {
    if len < s / 2.0 {
        return Vec::new();
    }
    let n = ((len / s).round() as usize).max(1);
    let first = (len - (n - 1) as f64 * s) / 2.0;
    (0..n).map(|k| first + k as f64 * s).collect()
}

/// Places locations every `spacing_m` along each chain.
pub(crate) fn place(net: &Network, spacing_m: f64) -> Sampling {
    let mut samples = Vec::new();
    let mut ranges = Vec::with_capacity(net.chains.len());
    for (ci, chain) in net.chains.iter().enumerate() {
        let begin = samples.len() as u32;
        for p in positions(chain.length(), spacing_m) {
            let s = chain.segment_at(p);
            let seg = chain.segments[s];
            let h = heading_deg(chain.points[s], chain.points[s + 1]);
            let flip = !seg.along_way;
            samples.push(Sample {
                chain: ci as u32,
                pos_m: p,
                segment: s as u32,
                xy: chain.point_at(p),
                flip,
                heading_deg: if flip { (h + 180.0) % 360.0 } else { h },
            });
        }
        ranges.push(begin..samples.len() as u32);
    }
    Sampling { samples, ranges }
}

/// The direction of a location that travels the chain's plus way or not.
fn direction(plus: bool, flip: bool) -> Direction {
    if plus ^ flip {
        Direction::Forward
    } else {
        Direction::Backward
    }
}

impl Sampling {
    /// The successors of state `(id, dir)`, sorted and without duplicates.
    pub fn successors(&self, net: &Network, id: u32, dir: Direction) -> Vec<(u32, Direction)> {
        let s = self.samples[id as usize];
        let chain = &net.chains[s.chain as usize];
        let range = &self.ranges[s.chain as usize];
        let plus = (dir == Direction::Forward) ^ s.flip;
        let seg = s.segment as usize;
        let mut out = Vec::new();
        let neighbour = if plus { id + 1 } else { id.wrapping_sub(1) };
        if range.contains(&neighbour) {
            let n = self.samples[neighbour as usize];
            if chain.allows(seg, n.segment as usize, plus) {
                out.push((neighbour, direction(plus, n.flip)));
            }
        } else {
            let (to_end, vertex) = if plus {
                (chain.allows(seg, chain.segments.len() - 1, true), chain.end)
            } else {
                (chain.allows(0, seg, false), chain.start)
            };
            if to_end {
                self.depart(net, vertex, (s.chain as usize, !plus), 0, &mut out);
            }
        }
        out.sort_unstable();
        out.dedup();
        out
    }

    /// Collects the first location of every chain end at `vertex` other than
    /// `arrived` (a `(chain, at_start)` end), passing through empty chains.
    fn depart(
        &self,
        net: &Network,
        vertex: usize,
        arrived: (usize, bool),
        depth: usize,
        out: &mut Vec<(u32, Direction)>,
    ) {
        for &(c, at_start) in &net.vertices[vertex].ends {
            if (c, at_start) == arrived {
                continue;
            }
            let chain: &Chain = &net.chains[c];
            let range = &self.ranges[c];
            let plus = at_start;
            let last = chain.segments.len() - 1;
            if range.is_empty() {
                if depth < MAX_STUB_DEPTH && chain.allows(0, last, plus) {
                    let other = if plus { chain.end } else { chain.start };
                    self.depart(net, other, (c, !at_start), depth + 1, out);
                }
                continue;
            }
            let id = if plus { range.start } else { range.end - 1 };
            let n = self.samples[id as usize];
            let ok = if plus {
                chain.allows(0, n.segment as usize, true)
            } else {
                chain.allows(n.segment as usize, last, false)
            };
            if ok {
                out.push((id, direction(plus, n.flip)));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn positions_are_spaced_exactly_and_centred() {
        let p = positions(95.0, 10.0);
        assert_eq!(p.len(), 10);
        for w in p.windows(2) {
            assert!((w[1] - w[0] - 10.0).abs() < 1e-9);
        }
        assert!((p[0] - 2.5).abs() < 1e-9 && (95.0 - p[9] - 2.5).abs() < 1e-9);
        assert_eq!(positions(4.0, 10.0), Vec::<f64>::new());
        assert_eq!(positions(6.0, 10.0), vec![3.0]);
    }
}
