//! Anti-aliased polygon fills with exact area coverage: each edge adds the
//! signed area it sweeps to a row-major accumulator, and a running sum along
//! each row then gives every pixel's winding (the approach of font
//! rasterisers such as font-rs). Even-odd folds the winding, so holes stay
//! open and a polygon's overlapping rings are handled as tiny-skia's
//! `FillRule::EvenOdd` would.
//!
//! The rings must lie within the tile (`0..=size` on both axes); clip them
//! first ([`super::clip::ring_in_rect`]). Only the rows and columns a
//! polygon touched are read and cleared.

use tiny_skia::Pixmap;

use super::lines::Src;
use super::style::Colour;

/// Fixed point of the accumulator: 1.0 (a whole pixel's coverage) is 2¹⁶.
const ONE: i32 = 1 << 16;

/// Even-odd coverage (0..=ONE) of a winding sum (±ONE inside one ring,
/// 0 or ±2·ONE inside a hole, fractions at edges).
#[inline]
fn even_odd(sum: i32) -> u32 {
    let m = sum.unsigned_abs() & (2 * ONE as u32 - 1);
    if m > ONE as u32 {
        2 * ONE as u32 - m
    } else {
        m
    }
}

/// `v` (a coverage) in fixed point.
#[inline]
fn fixed(v: f32) -> i32 {
    (v * ONE as f32) as i32
}

/// The accumulator of one polygon.
pub struct Filler {
    size: usize,
    /// `size + 2` columns per row (the last edges land one past the tile),
    /// in fixed point; each edge's deposits in a row add up exactly to its
    /// share, so a closed ring sums back to (almost exactly) zero.
    acc: Vec<i32>,
    /// Touched rows `[y0, y1)` and columns `[x0, x1)`.
    rows: [usize; 2],
    cols: [usize; 2],
}

impl Default for Filler {
    fn default() -> Self {
        Filler::new(0)
    }
}

impl Filler {
    /// An empty accumulator for `size`² pixels.
    pub fn new(size: usize) -> Filler {
        Filler {
            size,
            acc: vec![0; (size + 2) * size],
            rows: [size, 0],
            cols: [size + 2, 0],
        }
    }

    /// Makes sure the accumulator is for `size`² pixels (and empty).
    pub fn ensure(&mut self, size: usize) {
        if size != self.size {
            *self = Filler::new(size);
        }
    }

    /// Adds the edge `p0 → p1` (pixels, within `0..=size`).
    pub fn edge(&mut self, p0: [f32; 2], p1: [f32; 2]) {
        if p0[1] == p1[1] {
            return;
        }
        let stride = self.size + 2;
        let (dir, p0, p1) = if p0[1] < p1[1] {
            (1.0, p0, p1)
        } else {
            (-1.0, p1, p0)
        };
        let hmax = self.size as f32;
        let (y_top, y_bot) = (p0[1].max(0.0), p1[1].min(hmax));
        if y_top >= y_bot {
            return;
        }
        let dxdy = (p1[0] - p0[0]) / (p1[1] - p0[1]);
        let wmax = self.size as f32;
        let clampx = |x: f32| x.clamp(0.0, wmax);
        let mut x = p0[0] + (y_top - p0[1]) * dxdy;
        let ys = y_top as usize;
        let ye = {
            let t = y_bot as usize;
            if (t as f32) < y_bot { t + 1 } else { t }
        }
        .min(self.size);
        let (mut cmin, mut cmax) = (usize::MAX, 0usize);
        for y in ys..ye {
            let dy = ((y + 1) as f32).min(y_bot) - (y as f32).max(y_top);
            let xnext = x + dxdy * dy;
            let d = dy * dir;
            let total = fixed(d);
            let (xa, xb) = if x < xnext { (x, xnext) } else { (xnext, x) };
            let (xa, xb) = (clampx(xa), clampx(xb));
            let row = &mut self.acc[y * stride..(y + 1) * stride];
            // Both are ≥ 0: truncation is floor.
            let x0i = xa as usize;
            let x0f = x0i as f32;
            let x1i = {
                let t = xb as usize;
                if (t as f32) < xb { t + 1 } else { t }
            };
            let x1c = x1i as f32;
            if x1i <= x0i + 1 {
                // Within one pixel column: split at the mean x.
                let xm = 0.5 * (xa + xb) - x0f;
                let first = fixed(d - d * xm);
                row[x0i] += first;
                row[x0i + 1] += total - first;
                cmin = cmin.min(x0i);
                cmax = cmax.max(x0i + 2);
            } else {
                let s = 1.0 / (xb - xa);
                let x0r = xa - x0f;
                let a0 = 0.5 * s * (1.0 - x0r) * (1.0 - x0r);
                let x1r = xb - x1c + 1.0;
                let am = 0.5 * s * x1r * x1r;
                let mut given = fixed(d * a0);
                row[x0i] += given;
                if x1i == x0i + 2 {
                    let v = fixed(d * (1.0 - a0 - am));
                    row[x0i + 1] += v;
                    given += v;
                } else {
                    let a1 = s * (1.5 - x0r);
                    let v = fixed(d * (a1 - a0));
                    row[x0i + 1] += v;
                    given += v;
                    let ds = fixed(d * s);
                    for c in &mut row[x0i + 2..x1i - 1] {
                        *c += ds;
                    }
                    given += ds * (x1i - x0i - 3) as i32;
                    let a2 = a1 + (x1i - x0i - 3) as f32 * s;
                    let v = fixed(d * (1.0 - a2 - am));
                    row[x1i - 1] += v;
                    given += v;
                }
                row[x1i] += total - given;
                cmin = cmin.min(x0i);
                cmax = cmax.max(x1i + 1);
            }
            x = xnext;
        }
        self.rows[0] = self.rows[0].min(ys);
        self.rows[1] = self.rows[1].max(ye);
        self.cols[0] = self.cols[0].min(cmin);
        self.cols[1] = self.cols[1].max(cmax);
    }

    /// Adds a closed ring.
    pub fn ring(&mut self, pts: &[[f32; 2]]) {
        if pts.len() < 3 {
            return;
        }
        let mut prev = pts[pts.len() - 1];
        for &p in pts {
            self.edge(prev, p);
            prev = p;
        }
    }

    /// Blends `colour` over `pm` where the added rings cover it (even-odd),
    /// and empties the accumulator.
    pub fn paint(&mut self, pm: &mut Pixmap, colour: Colour) {
        let size = self.size;
        let stride = size + 2;
        let src = Src::new(colour);
        // Below this a pixel is left alone; above ONE − it, fully covered.
        const NONE: u32 = (ONE / 512) as u32;
        let [x0, x1] = self.cols;
        let xe = x1.min(size);
        let data = pm.data_mut();
        for y in self.rows[0]..self.rows[1] {
            let row = &mut self.acc[y * stride..(y + 1) * stride];
            if x0 < xe {
                let px = &mut data[(y * size + x0) * 4..(y * size + xe) * 4];
                let acc = &mut row[x0..xe];
                let (mut sum, mut x) = (0i32, 0);
                while x < acc.len() {
                    // A run without deposits keeps the coverage: inside a
                    // big polygon, or outside it between two of its parts.
                    let start = x;
                    while x < acc.len() && acc[x] == 0 {
                        x += 1;
                    }
                    if x > start {
                        let cov = even_odd(sum);
                        if cov >= NONE {
                            let run = &mut px[start * 4..x * 4];
                            if cov > ONE as u32 - NONE {
                                run.chunks_exact_mut(4).for_each(|p| src.full(p));
                            } else {
                                let w = src.weight(cov as f32 * (1.0 / ONE as f32));
                                run.chunks_exact_mut(4).for_each(|p| src.over(p, w));
                            }
                        }
                        continue;
                    }
                    sum += acc[x];
                    acc[x] = 0;
                    let cov = even_odd(sum);
                    let p = &mut px[x * 4..x * 4 + 4];
                    if cov > ONE as u32 - NONE {
                        src.full(p);
                    } else if cov >= NONE {
                        src.over(p, src.weight(cov as f32 * (1.0 / ONE as f32)));
                    }
                    x += 1;
                }
            }
            if xe.max(x0) < x1 {
                row[xe.max(x0)..x1].fill(0);
            }
        }
        self.rows = [size, 0];
        self.cols = [size + 2, 0];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn covered(rings: &[Vec<[f32; 2]>]) -> Vec<u8> {
        let mut f = Filler::new(16);
        for r in rings {
            f.ring(r);
        }
        let mut pm = Pixmap::new(16, 16).unwrap();
        f.paint(
            &mut pm,
            Colour {
                r: 255,
                g: 255,
                b: 255,
                a: 255,
            },
        );
        assert!(f.acc.iter().all(|&a| a == 0), "accumulator left dirty");
        pm.data().chunks(4).map(|p| p[3]).collect()
    }

    #[test]
    fn square_covers_its_pixels_and_half_pixels_at_edges() {
        let sq = vec![[2.0, 2.0], [10.5, 2.0], [10.5, 6.0], [2.0, 6.0]];
        let a = covered(&[sq]);
        assert_eq!(a[3 * 16 + 5], 255);
        assert_eq!(a[3 * 16 + 10], 128);
        assert_eq!(a[3 * 16 + 11], 0);
        assert_eq!(a[7 * 16 + 5], 0);
        let total: f32 = a.iter().map(|&v| v as f32 / 255.0).sum();
        assert!((total - 8.5 * 4.0).abs() < 0.1, "{total}");
    }

    #[test]
    fn holes_stay_open_whatever_their_orientation() {
        let outer = vec![[1.0, 1.0], [15.0, 1.0], [15.0, 15.0], [1.0, 15.0]];
        let same = vec![[5.0, 5.0], [11.0, 5.0], [11.0, 11.0], [5.0, 11.0]];
        let a = covered(&[outer.clone(), same.clone()]);
        assert_eq!(a[8 * 16 + 8], 0);
        assert_eq!(a[2 * 16 + 2], 255);
        let reversed: Vec<_> = same.into_iter().rev().collect();
        assert_eq!(covered(&[outer, reversed]), a);
    }

    #[test]
    fn diagonal_edge_gives_exact_area() {
        // A right triangle of area 32 over 8×8 pixels.
        let tri = vec![[0.0, 0.0], [8.0, 8.0], [0.0, 8.0]];
        let a = covered(&[tri]);
        let total: f32 = a.iter().map(|&v| v as f32 / 255.0).sum();
        assert!((total - 32.0).abs() < 0.05, "{total}");
        // Pixels on the diagonal are half covered.
        assert!((a[3 * 16 + 3] as i32 - 128).abs() <= 1);
    }
}
