//! Wide anti-aliased lines drawn from a distance field, for roads and
//! railways (and the thin outlines of buildings).
//!
//! A round-joined, round-capped stroke of a set of polylines (the nonzero
//! stroke of a multi-subpath path) is the set of points within half its
//! width of some segment: a union of capsules. A [`Field`] keeps, for every
//! pixel centre near the added segments, the squared distance to the
//! nearest one; a pixel's coverage is then the overlap of its one-pixel box
//! with the band `|d| ≤ w/2` ([`coverage`]). One field serves every width,
//! so a road group's casing and fill come from one pass over its segments,
//! and a translucent casing is even where its segments overlap, as with the
//! nonzero rule.
//!
//! Each segment visits only the pixels of its capsule, row by row, with a
//! loop the compiler vectorises; painting and resetting visit only the runs
//! of 16 columns that some segment touched. Results depend on nothing but the inputs.
//!
//! [`DashField`] does the same for butt-capped dashes (carto's footways),
//! keeping coverage rather than distance: the dash phase runs with the
//! distance along each polyline from its first point (in pixels), so it does
//! not restart where the tile window cuts a line.

use tiny_skia::Pixmap;

use super::style::Colour;

/// Which pixels of a field were touched: per row, a bit per run of
/// `chunk` columns (16 for 256-pixel tiles), and the range of rows.
struct Touched {
    size: usize,
    chunk: usize,
    mask: Vec<u64>,
    rows: [usize; 2],
}

impl Touched {
    fn new(size: usize) -> Touched {
        Touched {
            size,
            chunk: size.div_ceil(64).max(16),
            mask: vec![0; size],
            rows: [size, 0],
        }
    }

    fn is_empty(&self) -> bool {
        self.rows[0] >= self.rows[1]
    }

    /// Marks columns `[x0, x1)` (non-empty) of row `y`.
    #[inline]
    fn mark(&mut self, y: usize, x0: usize, x1: usize) {
        let (lo, hi) = (x0 / self.chunk, (x1 - 1) / self.chunk);
        let upto = if hi >= 63 {
            u64::MAX
        } else {
            (1u64 << (hi + 1)) - 1
        };
        self.mask[y] |= upto & !((1u64 << lo) - 1);
        self.rows[0] = self.rows[0].min(y);
        self.rows[1] = self.rows[1].max(y + 1);
    }

    /// Calls `f(y, x0, x1)` for each touched run of columns, row by row.
    #[inline]
    fn for_each(&self, mut f: impl FnMut(usize, usize, usize)) {
        for y in self.rows[0]..self.rows[1] {
            let mut m = self.mask[y];
            while m != 0 {
                let lo = m.trailing_zeros() as usize;
                // Merge adjacent chunks into one run.
                let run = (!(m >> lo)).trailing_zeros() as usize;
                let x0 = lo * self.chunk;
                let x1 = ((lo + run) * self.chunk).min(self.size);
                f(y, x0, x1);
                m &= if lo + run >= 64 {
                    0
                } else {
                    u64::MAX << (lo + run)
                };
            }
        }
    }

    /// Forgets every mark.
    fn clear(&mut self) {
        for y in self.rows[0]..self.rows[1] {
            self.mask[y] = 0;
        }
        self.rows = [self.size, 0];
    }
}

/// Squared distances, pixels², to the nearest added segment.
pub struct Field {
    size: usize,
    d2: Vec<f32>,
    touched: Touched,
}

impl Default for Field {
    fn default() -> Self {
        Field::new(0)
    }
}

/// A segment's capsule of radius `reach`, set up to give its chord along
/// any row quickly: the band part is linear in the row, so only multiplies
/// are left per row (no divisions, no library calls).
struct Capsule {
    a: [f32; 2],
    b: [f32; 2],
    r2: f32,
    cap_b: bool,
    /// Band: `x − a.x ∈ [k1·ey + lo1, k1·ey + hi1] ∩ [k2·ey − c2, k2·ey + c2]`
    /// with `ey = yc − a.y`; `None` when that constraint is a test on `ey`
    /// alone (the segment is vertical / horizontal), or the segment is a
    /// point.
    band1: Option<(f32, f32, f32)>,
    band2: Option<(f32, f32)>,
    /// For an axis-parallel segment, the `ey` range of the band.
    ey_range: (f32, f32),
    point: bool,
}

impl Capsule {
    /// Without `cap_b`, the half disc beyond `b` is left out (the next
    /// segment of a line, which starts there, covers it).
    #[inline]
    fn new(a: [f32; 2], b: [f32; 2], reach: f32, cap_b: bool) -> Capsule {
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len2 = dx * dx + dy * dy;
        let rl = reach * len2.sqrt();
        // 0 ≤ (p − a)·d ≤ |d|² (the projection falls on the segment) and
        // |(p − a) × d| ≤ reach·|d| (close to its line), as x − a.x ranges.
        let band1 = (dx != 0.0).then(|| {
            let (u, v) = (0.0f32, len2 / dx);
            (-dy / dx, u.min(v), u.max(v))
        });
        let band2 = (dy != 0.0).then(|| (dx / dy, rl / dy.abs()));
        let mut ey_range = (f32::NEG_INFINITY, f32::INFINITY);
        if dx == 0.0 && dy != 0.0 {
            // Vertical: the projection test is on ey·dy alone.
            let (u, v) = (0.0f32, len2 / dy);
            ey_range = (u.min(v), u.max(v));
        } else if dy == 0.0 && dx != 0.0 {
            // Horizontal: the distance test is on |ey| alone.
            ey_range = (-reach, reach);
        }
        Capsule {
            a,
            b,
            r2: reach * reach,
            cap_b,
            band1,
            band2,
            ey_range,
            point: len2 <= 0.0,
        }
    }

    /// The x range of row centre `yc` within reach, or `None`.
    #[inline]
    fn chord(&self, yc: f32) -> Option<(f32, f32)> {
        let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
        let mut disc = |p: [f32; 2]| {
            let dy = yc - p[1];
            let h = self.r2 - dy * dy;
            if h >= 0.0 {
                let s = h.sqrt();
                lo = lo.min(p[0] - s);
                hi = hi.max(p[0] + s);
            }
        };
        disc(self.a);
        if self.cap_b {
            disc(self.b);
        }
        if !self.point {
            let ey = yc - self.a[1];
            if ey >= self.ey_range.0 && ey <= self.ey_range.1 {
                let (mut l, mut h) = (f32::NEG_INFINITY, f32::INFINITY);
                if let Some((k, l1, h1)) = self.band1 {
                    l = l.max(k * ey + l1);
                    h = h.min(k * ey + h1);
                }
                if let Some((k, c)) = self.band2 {
                    l = l.max(k * ey - c);
                    h = h.min(k * ey + c);
                }
                if l <= h {
                    lo = lo.min(self.a[0] + l);
                    hi = hi.max(self.a[0] + h);
                }
            }
        }
        (lo <= hi).then_some((lo, hi))
    }
}

/// ⌈x⌉ without a library call (x86-64's baseline has no SSE4.1 `roundss`),
/// for |x| < 2³¹.
#[inline]
fn ceil_i(x: f32) -> i32 {
    let i = x as i32;
    i + ((i as f32) < x) as i32
}

/// ⌊x⌋, likewise.
#[inline]
fn floor_i(x: f32) -> i32 {
    let i = x as i32;
    i - ((i as f32) > x) as i32
}

/// The pixels `[x0, x1)` whose centres lie in `[lo, hi]`, within `0..size`.
#[inline]
fn pixel_range(lo: f32, hi: f32, size: usize) -> (usize, usize) {
    let x0 = ceil_i(lo - 0.5).clamp(0, size as i32) as usize;
    let x1 = (floor_i(hi - 0.5) + 1).clamp(0, size as i32) as usize;
    (x0, x1)
}

/// Calls `f(y, x0, x1)` for each row of `touched`'s field holding pixel
/// centres `[x0, x1)` within `reach` of segment `a → b` (its capsule; the
/// cap at `b` only with `cap_b`), and marks those pixels touched. Both
/// fields' `segment` visit their pixels this way.
#[inline(always)]
fn capsule_rows(
    touched: &mut Touched,
    a: [f32; 2],
    b: [f32; 2],
    reach: f32,
    cap_b: bool,
    mut f: impl FnMut(usize, usize, usize),
) {
    let size = touched.size;
    let (y0, y1) = row_range(a, b, reach, size);
    let capsule = Capsule::new(a, b, reach, cap_b);
    for y in y0..y1 {
        let Some((lo, hi)) = capsule.chord(y as f32 + 0.5) else {
            continue;
        };
        let (x0, x1) = pixel_range(lo, hi, size);
        if x0 < x1 {
            f(y, x0, x1);
            touched.mark(y, x0, x1);
        }
    }
}

/// The rows whose centres lie within `reach` of `a → b`'s y extent.
#[inline]
fn row_range(a: [f32; 2], b: [f32; 2], reach: f32, size: usize) -> (usize, usize) {
    pixel_range(a[1].min(b[1]) - reach, a[1].max(b[1]) + reach, size)
}

impl Field {
    /// An empty field for `size`² pixels.
    pub fn new(size: usize) -> Field {
        Field {
            size,
            d2: vec![f32::INFINITY; size * size],
            touched: Touched::new(size),
        }
    }

    /// Empties the field, resizing it to `size`² pixels.
    pub fn reset(&mut self, size: usize) {
        if size != self.size {
            *self = Field::new(size);
            return;
        }
        let d2 = &mut self.d2;
        self.touched
            .for_each(|y, x0, x1| d2[y * size + x0..y * size + x1].fill(f32::INFINITY));
        self.touched.clear();
    }

    /// Whether no segment touched any pixel.
    pub fn is_empty(&self) -> bool {
        self.touched.is_empty()
    }

    /// Adds segment `a → b` (pixels), recording distances for the pixels
    /// whose centres lie within `reach` of it. With `cap_b` false the
    /// pixels nearest to `b` itself may be left out: pass it false only
    /// when another added segment starts at `b` (inside a line, around a
    /// ring).
    pub fn segment(&mut self, a: [f32; 2], b: [f32; 2], reach: f32, cap_b: bool) {
        let size = self.size;
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len2 = dx * dx + dy * dy;
        let inv = if len2 > 0.0 { 1.0 / len2 } else { 0.0 };
        let d2 = &mut self.d2;
        capsule_rows(&mut self.touched, a, b, reach, cap_b, |y, x0, x1| {
            let ey = y as f32 + 0.5 - a[1];
            let ax = a[0] - 0.5;
            let row = &mut d2[y * size + x0..y * size + x1];
            for (i, d) in row.iter_mut().enumerate() {
                let ex = (x0 + i) as f32 - ax;
                let t = ((ex * dx + ey * dy) * inv).clamp(0.0, 1.0);
                let (qx, qy) = (ex - t * dx, ey - t * dy);
                *d = d.min(qx * qx + qy * qy);
            }
        });
    }

    /// Blends `colour` over `pm` where the band of half-width `half` (pixels)
    /// around the added segments covers it, leaving out the pixels within
    /// `inner` of them (a casing's, under its opaque fill).
    pub fn paint(&self, pm: &mut Pixmap, colour: Colour, half: f32, inner: Option<f32>) {
        let size = self.size;
        debug_assert_eq!((pm.width() as usize, pm.height() as usize), (size, size));
        let src = Src::new(colour);
        let data = pm.data_mut();
        // No coverage beyond `outer`, full coverage within `full`; where an
        // opaque fill of this field will cover a pixel fully (within
        // `inner`), its casing need not be drawn. All squared.
        let outer = (half + 0.5) * (half + 0.5);
        let full = if half >= 0.5 {
            (half - 0.5) * (half - 0.5)
        } else {
            -1.0
        };
        let inner = inner.map_or(-1.0, |r| r * r);
        self.touched.for_each(|y, x0, x1| {
            let d2 = &self.d2[y * size + x0..y * size + x1];
            let px = &mut data[(y * size + x0) * 4..(y * size + x1) * 4];
            for (p, &d2) in px.chunks_exact_mut(4).zip(d2) {
                if d2 >= outer || d2 <= inner {
                    continue;
                }
                if d2 <= full {
                    src.full(p);
                } else {
                    src.over(p, src.weight(coverage(d2.sqrt(), half)));
                }
            }
        });
    }
}

/// The coverage of a pixel whose centre lies `d` pixels from a line, by a
/// band of half-width `half` around it: the overlap of the pixel's box
/// `[d − ½, d + ½]` with `[−half, half]` (exact for a straight edge along a
/// pixel axis, close otherwise, and right for lines thinner than a pixel).
#[inline]
pub fn coverage(d: f32, half: f32) -> f32 {
    ((d + 0.5).min(half) - (d - 0.5).max(-half)).clamp(0.0, 1.0)
}

/// A colour ready to blend: source-over of a premultiplied colour of
/// alpha `A` at coverage `c` onto premultiplied RGBA8 is a linear step
/// from the pixel towards (r, g, b, 255) by `A·c`, done here in 8.8 fixed
/// point (`A·c` as 0..=256).
#[derive(Clone, Copy)]
pub(super) struct Src {
    rgba: [u16; 4],
    /// The bytes of a fully covered pixel of an opaque colour.
    solid: [u8; 4],
    a256: f32,
}

impl Src {
    pub(super) fn new(c: Colour) -> Src {
        Src {
            rgba: [c.r as u16, c.g as u16, c.b as u16, 255],
            solid: [c.r, c.g, c.b, 255],
            a256: c.a as f32 * (256.0 / 255.0),
        }
    }

    /// The blend weight (0..=256) of coverage `cov` (0..=1).
    #[inline]
    pub(super) fn weight(&self, cov: f32) -> u16 {
        (cov * self.a256 + 0.5) as u16
    }

    /// Whether the colour is opaque (a full weight replaces the pixel).
    pub(super) fn opaque(&self) -> bool {
        self.a256 >= 256.0
    }

    /// Blends one pixel with weight `w` (0..=256).
    #[inline]
    pub(super) fn over(&self, p: &mut [u8], w: u16) {
        let keep = 256 - w;
        for (p, &c) in p.iter_mut().zip(&self.rgba) {
            *p = ((*p as u16 * keep + c * w + 128) >> 8) as u8;
        }
    }

    /// Blends one fully covered pixel.
    #[inline]
    pub(super) fn full(&self, p: &mut [u8]) {
        if self.opaque() {
            p.copy_from_slice(&self.solid);
        } else {
            self.over(p, self.weight(1.0));
        }
    }
}

/// Coverage (0..=1) of butt-capped dashes along added segments.
pub struct DashField {
    size: usize,
    cov: Vec<f32>,
    touched: Touched,
}

impl Default for DashField {
    fn default() -> Self {
        DashField::new(0)
    }
}

/// One dashed stroke: half-width and the on/off lengths, pixels.
#[derive(Debug, Clone, Copy)]
pub struct Dash {
    /// Half the line width.
    pub half: f32,
    /// Length of each dash.
    pub on: f32,
    /// Gap between dashes.
    pub off: f32,
}

impl DashField {
    /// An empty field for `size`² pixels.
    pub fn new(size: usize) -> DashField {
        DashField {
            size,
            cov: vec![0.0; size * size],
            touched: Touched::new(size),
        }
    }

    /// Empties the field, resizing it to `size`² pixels.
    pub fn reset(&mut self, size: usize) {
        if size != self.size {
            *self = DashField::new(size);
            return;
        }
        let cov = &mut self.cov;
        self.touched
            .for_each(|y, x0, x1| cov[y * size + x0..y * size + x1].fill(0.0));
        self.touched.clear();
    }

    /// Adds segment `a → b` of a dashed line; `s0` is the distance along
    /// the line at `a` (pixels). The dash pattern starts "on" at 0.
    pub fn segment(&mut self, a: [f32; 2], b: [f32; 2], s0: f32, dash: Dash) {
        let size = self.size;
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len = (dx * dx + dy * dy).sqrt();
        if len <= 0.0 {
            return;
        }
        let (ux, uy) = (dx / len, dy / len);
        let period = dash.on + dash.off;
        let inv_period = 1.0 / period;
        // Half a pixel beyond each end, so that neighbouring segments of a
        // line meet without a seam.
        let reach = dash.half + 0.5;
        let cov = &mut self.cov;
        capsule_rows(&mut self.touched, a, b, reach + 0.5, true, |y, x0, x1| {
            let ey = y as f32 + 0.5 - a[1];
            let ax = a[0] - 0.5;
            let row = &mut cov[y * size + x0..y * size + x1];
            for (i, c) in row.iter_mut().enumerate() {
                let ex = (x0 + i) as f32 - ax;
                let along = ex * ux + ey * uy;
                let across = (ex * uy - ey * ux).abs();
                // Inside this segment (softly, half a pixel either side).
                let along_c = along.clamp(-0.5, len + 0.5);
                let s = s0 + along_c;
                // s ≥ −½, so truncation after the shift by one is floor.
                let u = s - (((s * inv_period) + 1.0) as i32 - 1) as f32 * period;
                // Signed distance into the nearest dash along the line.
                let inside = (u.min(dash.on - u)).max(u - period);
                let extent = (along + 1.0).min(len + 1.0 - along);
                let lon = ((inside + 0.5).clamp(0.0, 1.0)).min(extent.clamp(0.0, 1.0));
                let lat = coverage(across, dash.half);
                *c = c.max(lon * lat);
            }
        });
    }

    /// Blends `colour` over `pm` with the dashes' coverage.
    pub fn paint(&self, pm: &mut Pixmap, colour: Colour) {
        let size = self.size;
        let src = Src::new(colour);
        let data = pm.data_mut();
        self.touched.for_each(|y, x0, x1| {
            let cov = &self.cov[y * size + x0..y * size + x1];
            let px = &mut data[(y * size + x0) * 4..(y * size + x1) * 4];
            for (p, &c) in px.chunks_exact_mut(4).zip(cov) {
                if c >= 1.0 {
                    src.full(p);
                } else if c > 0.0 {
                    src.over(p, src.weight(c));
                }
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field_of(segs: &[([f32; 2], [f32; 2])], reach: f32) -> Field {
        let mut f = Field::new(32);
        for &(a, b) in segs {
            f.segment(a, b, reach, true);
        }
        f
    }

    #[test]
    fn distances_match_brute_force_within_reach() {
        let segs = [
            ([3.2, 4.1], [27.5, 19.9]),
            ([10.0, 30.0], [10.0, 2.0]),
            ([1.0, 16.0], [31.0, 16.0]),
            ([20.0, 20.0], [20.0, 20.0]),
        ];
        let reach = 3.7;
        let f = field_of(&segs, reach);
        for y in 0..32 {
            for x in 0..32 {
                let p = [x as f32 + 0.5, y as f32 + 0.5];
                let best = segs
                    .iter()
                    .map(|&(a, b)| {
                        let d = [b[0] - a[0], b[1] - a[1]];
                        let l2 = d[0] * d[0] + d[1] * d[1];
                        let t = if l2 > 0.0 {
                            (((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / l2).clamp(0.0, 1.0)
                        } else {
                            0.0
                        };
                        let q = [a[0] + t * d[0] - p[0], a[1] + t * d[1] - p[1]];
                        (q[0] * q[0] + q[1] * q[1]).sqrt()
                    })
                    .fold(f32::INFINITY, f32::min);
                let got = f.d2[y * 32 + x].sqrt();
                if best <= reach - 1e-3 {
                    assert!((got - best).abs() < 1e-3, "({x},{y}): {got} vs {best}");
                } else if best > reach + 1e-3 {
                    assert!(got > reach, "({x},{y}): {got} vs {best}");
                }
            }
        }
    }

    #[test]
    fn inner_joints_without_caps_give_the_same_field() {
        // A bent line: with caps only at its ends, the field within reach
        // is the same as with every segment capped.
        let pts = [[2.0, 3.0], [14.0, 9.5], [16.0, 25.0], [29.5, 28.0]];
        let reach = 4.2;
        let (mut all, mut ends) = (Field::new(32), Field::new(32));
        for (i, w) in pts.windows(2).enumerate() {
            all.segment(w[0], w[1], reach, true);
            ends.segment(w[0], w[1], reach, i + 2 == pts.len());
        }
        for (a, b) in all.d2.iter().zip(&ends.d2) {
            if *a <= reach * reach {
                assert!((a - b).abs() < 1e-3, "{a} vs {b}");
            }
        }
    }

    #[test]
    fn reset_clears_what_was_touched() {
        let mut f = field_of(&[([0.0, 0.0], [31.0, 31.0])], 2.0);
        assert!(!f.is_empty());
        f.reset(32);
        assert!(f.is_empty() && f.d2.iter().all(|d| d.is_infinite()));
    }

    #[test]
    fn coverage_is_a_box_overlap() {
        assert_eq!(coverage(0.0, 3.0), 1.0);
        assert_eq!(coverage(3.0, 3.0), 0.5);
        assert_eq!(coverage(4.0, 3.0), 0.0);
        // A line a quarter pixel wide covers a quarter of the pixel it is in.
        assert!((coverage(0.0, 0.125) - 0.25).abs() < 1e-6);
    }

    #[test]
    fn dashes_alternate_and_run_on_across_segments() {
        let dash = Dash {
            half: 1.0,
            on: 4.0,
            off: 4.0,
        };
        let mut f = DashField::new(32);
        // One line along row 10, cut into two segments at x = 13.
        f.segment([1.0, 10.5], [13.0, 10.5], 0.0, dash);
        f.segment([13.0, 10.5], [31.0, 10.5], 12.0, dash);
        let row: Vec<f32> = (0..32).map(|x| f.cov[10 * 32 + x]).collect();
        // On [1, 5), off [5, 9), on [9, 13), off [13, 17), on [17, 21)...
        for (x, on) in [(2, true), (6, false), (10, true), (14, false), (18, true)] {
            assert_eq!(row[x] > 0.99, on, "x = {x}: {row:?}");
            assert_eq!(row[x] < 0.01, !on, "x = {x}: {row:?}");
        }
        // Nothing off the line.
        assert!(f.cov[14 * 32 + 10] == 0.0);
        f.reset(32);
        assert!(f.cov.iter().all(|&c| c == 0.0));
    }
}
