//! A uniform grid over the local frame and the three shapes the scene is
//! rasterised from: polygons (even–odd scanline at cell centres), thick
//! polylines and discs.

use geo::{LineString, Polygon};

/// A uniform grid of square cells over the local frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    /// Frame coordinates of the grid's south-west corner, metres.
    pub origin: [f64; 2],
    /// Side of a cell, metres.
    pub cell_m: f64,
    /// Columns (east).
    pub nx: usize,
    /// Rows (north).
    pub ny: usize,
}

impl Grid {
    /// The cell index of a frame point, or `None` outside the grid.
    #[inline]
    pub fn index(&self, p: [f64; 2]) -> Option<usize> {
        self.index_cells([
            (p[0] - self.origin[0]) / self.cell_m,
            (p[1] - self.origin[1]) / self.cell_m,
        ])
    }

    /// The cell index of a point given in cells from the origin, or `None`
    /// outside the grid.
    #[inline]
    pub fn index_cells(&self, [fx, fy]: [f64; 2]) -> Option<usize> {
        // Truncation is floor for the non-negative values that remain (and
        // is no libm call, unlike `floor` on baseline x86-64: the renderer
        // looks up a cell per ground pixel). `as` saturates, so the bounds
        // test below also rejects the huge.
        if !(fx >= 0.0 && fy >= 0.0) {
            return None;
        }
        let (cx, cy) = (fx as usize, fy as usize);
        (cx < self.nx && cy < self.ny).then(|| cy * self.nx + cx)
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.nx * self.ny
    }

    /// Whether the grid has no cells.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Frame coordinates of the centre of cell `(cx, cy)`.
    fn centre(&self, cx: usize, cy: usize) -> [f64; 2] {
        [
            self.origin[0] + (cx as f64 + 0.5) * self.cell_m,
            self.origin[1] + (cy as f64 + 0.5) * self.cell_m,
        ]
    }

    /// The cell range `[lo, hi)` along one axis covering `[a, b]` metres.
    fn span(&self, a: f64, b: f64, axis: usize) -> (usize, usize) {
        let n = if axis == 0 { self.nx } else { self.ny };
        let lo = ((a - self.origin[axis]) / self.cell_m - 0.5)
            .ceil()
            .max(0.0);
        let hi = ((b - self.origin[axis]) / self.cell_m - 0.5).floor() + 1.0;
        (lo.min(n as f64) as usize, hi.clamp(0.0, n as f64) as usize)
    }

    /// Calls `f(index, centre)` for every cell whose centre lies inside
    /// `poly` (exterior minus holes), by even–odd scanlines.
    pub fn fill_polygon(&self, poly: &Polygon<f64>, mut f: impl FnMut(usize, [f64; 2])) {
        let rings: Vec<&LineString<f64>> = std::iter::once(poly.exterior())
            .chain(poly.interiors())
            .collect();
        let (mut y_min, mut y_max) = (f64::INFINITY, f64::NEG_INFINITY);
        for c in poly.exterior().coords() {
            y_min = y_min.min(c.y);
            y_max = y_max.max(c.y);
        }
        if !y_min.is_finite() {
            return;
        }
        let (r0, r1) = self.span(y_min, y_max, 1);
        let mut xs: Vec<f64> = Vec::new();
        for cy in r0..r1 {
            let y = self.centre(0, cy)[1];
            xs.clear();
            for ring in &rings {
                for seg in ring.lines() {
                    let (a, b) = (seg.start, seg.end);
                    // Half-open rule, so a vertex on the scanline counts once.
                    if (a.y <= y) != (b.y <= y) {
                        xs.push(a.x + (y - a.y) / (b.y - a.y) * (b.x - a.x));
                    }
                }
            }
            xs.sort_by(f64::total_cmp);
            for pair in xs.chunks_exact(2) {
                let (c0, c1) = self.span(pair[0], pair[1], 0);
                for cx in c0..c1 {
                    f(cy * self.nx + cx, self.centre(cx, cy));
                }
            }
        }
    }

    /// Calls `f(index)` for every cell whose centre is within `half_width`
    /// of the polyline `line`.
    pub fn stroke_line(&self, line: &LineString<f64>, half_width: f64, mut f: impl FnMut(usize)) {
        for seg in line.lines() {
            let (a, b) = ([seg.start.x, seg.start.y], [seg.end.x, seg.end.y]);
            let (c0, c1) = self.span(a[0].min(b[0]) - half_width, a[0].max(b[0]) + half_width, 0);
            let (r0, r1) = self.span(a[1].min(b[1]) - half_width, a[1].max(b[1]) + half_width, 1);
            let d = [b[0] - a[0], b[1] - a[1]];
            let len2 = (d[0] * d[0] + d[1] * d[1]).max(1e-12);
            for cy in r0..r1 {
                for cx in c0..c1 {
                    let p = self.centre(cx, cy);
                    let t = (((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / len2).clamp(0.0, 1.0);
                    let q = [a[0] + t * d[0] - p[0], a[1] + t * d[1] - p[1]];
                    if q[0] * q[0] + q[1] * q[1] <= half_width * half_width {
                        f(cy * self.nx + cx);
                    }
                }
            }
        }
    }

    /// Calls `f(index)` for every cell whose centre is within `r` of `c`
    /// (at least the cell holding `c`).
    pub fn fill_disc(&self, c: [f64; 2], r: f64, mut f: impl FnMut(usize)) {
        let (c0, c1) = self.span(c[0] - r, c[0] + r, 0);
        let (r0, r1) = self.span(c[1] - r, c[1] + r, 1);
        let mut any = false;
        for cy in r0..r1 {
            for cx in c0..c1 {
                let p = self.centre(cx, cy);
                if (p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2) <= r * r {
                    f(cy * self.nx + cx);
                    any = true;
                }
            }
        }
        if !any && let Some(i) = self.index(c) {
            f(i);
        }
    }
}

#[cfg(test)]
mod tests {
    use geo::polygon;

    use super::*;

    fn grid() -> Grid {
        Grid {
            origin: [0.0, 0.0],
            cell_m: 1.0,
            nx: 20,
            ny: 20,
        }
    }

    #[test]
    fn square_with_hole_fills_its_ring() {
        let p = polygon!(
            exterior: [(x: 2.0, y: 2.0), (x: 12.0, y: 2.0), (x: 12.0, y: 12.0), (x: 2.0, y: 12.0)],
            interiors: [[(x: 5.0, y: 5.0), (x: 9.0, y: 5.0), (x: 9.0, y: 9.0), (x: 5.0, y: 9.0)]],
        );
        let mut n = 0;
        let mut inner = false;
        grid().fill_polygon(&p, |i, _| {
            n += 1;
            inner |= i == grid().index([7.0, 7.0]).unwrap();
        });
        assert_eq!(n, 100 - 16);
        assert!(!inner, "the hole is not filled");
    }

    #[test]
    fn stroke_and_disc_cover_the_expected_cells() {
        let l = LineString::from(vec![(1.0, 10.0), (19.0, 10.0)]);
        let mut n = 0;
        grid().stroke_line(&l, 1.0, |_| n += 1);
        // Centres at y = 9.5 and 10.5, x = 0.5..19.5 (the end cells are
        // 0.71 m from the segment's ends).
        assert_eq!(n, 2 * 20);
        let mut d = 0;
        grid().fill_disc([10.0, 10.0], 0.1, |_| d += 1);
        assert_eq!(d, 1, "a tiny disc still marks its cell");
    }
}
