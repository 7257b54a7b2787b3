//! Clipping in pixel space, so that the rasteriser only sees geometry near
//! the tile (long roads and the sea polygon reach kilometres beyond it).

/// A point in pixels.
pub type Px = [f64; 2];

/// An axis-aligned window `[lo, hi]²` in pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window {
    /// Smallest coordinate.
    pub lo: f64,
    /// Largest coordinate.
    pub hi: f64,
}

impl Window {
    /// Clips the segment `a → b` to the window (Liang–Barsky); `None` when
    /// it misses the window.
    pub fn segment(&self, a: Px, b: Px) -> Option<(Px, Px)> {
        let d = [b[0] - a[0], b[1] - a[1]];
        let (t0, t1) = crate::geometry::clip_segment(a, b, [self.lo, self.lo, self.hi, self.hi])?;
        let at = |t: f64| [a[0] + t * d[0], a[1] + t * d[1]];
        Some((at(t0), at(t1)))
    }

    /// Clips a closed ring to the window (Sutherland–Hodgman) into `out`
    /// (`tmp` is scratch). Clipping each ring of a polygon on its own and
    /// filling even-odd gives the clipped polygon, holes included, because
    /// the window is convex.
    pub fn ring(&self, ring: &[Px], out: &mut Vec<Px>, tmp: &mut Vec<Px>) {
        ring_in_rect(ring, [self.lo, self.lo, self.hi, self.hi], out, tmp);
    }
}

/// Clips a closed ring to the box `[min_x, min_y, max_x, max_y]`
/// (Sutherland–Hodgman) into `out`; `tmp` is scratch.
pub fn ring_in_rect(ring: &[Px], rect: [f64; 4], out: &mut Vec<Px>, tmp: &mut Vec<Px>) {
    out.clear();
    // Most rings lie wholly inside: nothing to cut.
    let inside = ring
        .iter()
        .all(|p| p[0] >= rect[0] && p[0] <= rect[2] && p[1] >= rect[1] && p[1] <= rect[3]);
    out.extend_from_slice(ring);
    if inside {
        return;
    }
    for edge in 0..4 {
        let (axis, bound, keep_below) = match edge {
            0 => (0, rect[0], false),
            1 => (0, rect[2], true),
            2 => (1, rect[1], false),
            _ => (1, rect[3], true),
        };
        let inside = |p: &Px| {
            if keep_below {
                p[axis] <= bound
            } else {
                p[axis] >= bound
            }
        };
        tmp.clear();
        let n = out.len();
        for i in 0..n {
            let cur = out[i];
            let prev = out[(i + n - 1) % n];
            let (ci, pi) = (inside(&cur), inside(&prev));
            if ci != pi {
                let t = (bound - prev[axis]) / (cur[axis] - prev[axis]);
                tmp.push([
                    prev[0] + t * (cur[0] - prev[0]),
                    prev[1] + t * (cur[1] - prev[1]),
                ]);
            }
            if ci {
                tmp.push(cur);
            }
        }
        std::mem::swap(out, tmp);
        if out.is_empty() {
            return;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const W: Window = Window { lo: 0.0, hi: 10.0 };

    #[test]
    fn segments_are_cut_at_the_window() {
        assert_eq!(
            W.segment([-5.0, 5.0], [15.0, 5.0]),
            Some(([0.0, 5.0], [10.0, 5.0]))
        );
        assert_eq!(W.segment([-5.0, -1.0], [15.0, -1.0]), None);
        assert_eq!(
            W.segment([2.0, 2.0], [3.0, 3.0]),
            Some(([2.0, 2.0], [3.0, 3.0]))
        );
    }

    #[test]
    fn ring_larger_than_window_becomes_the_window() {
        let (mut out, mut tmp) = (Vec::new(), Vec::new());
        W.ring(
            &[[-5.0, -5.0], [15.0, -5.0], [15.0, 15.0], [-5.0, 15.0]],
            &mut out,
            &mut tmp,
        );
        let area: f64 = (0..out.len())
            .map(|i| {
                let (a, b) = (out[i], out[(i + 1) % out.len()]);
                a[0] * b[1] - b[0] * a[1]
            })
            .sum::<f64>()
            / 2.0;
        assert!((area.abs() - 100.0).abs() < 1e-9, "{out:?}");
        W.ring(
            &[[20.0, 20.0], [30.0, 20.0], [30.0, 30.0]],
            &mut out,
            &mut tmp,
        );
        assert!(out.is_empty());
    }
}
