//! Small planar geometry shared by stages (usable by every stage, like
//! [`crate::projection`]).

/// The parameter range `(t0, t1)` ⊆ [0, 1] of segment `a → b` that lies in
/// the axis-aligned box `[min_x, min_y, max_x, max_y]` (Liang–Barsky), or
/// `None` when the segment misses the box.
pub fn clip_segment(a: [f64; 2], b: [f64; 2], rect: [f64; 4]) -> Option<(f64, f64)> {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-dx, a[0] - rect[0]),
        (dx, rect[2] - a[0]),
        (-dy, a[1] - rect[1]),
        (dy, rect[3] - a[1]),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    (t0 <= t1).then_some((t0, t1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clips_crossing_and_rejects_missing_segments() {
        let r = [0.0, 0.0, 10.0, 10.0];
        assert_eq!(
            clip_segment([-5.0, 5.0], [15.0, 5.0], r),
            Some((0.25, 0.75))
        );
        assert_eq!(clip_segment([1.0, 1.0], [2.0, 2.0], r), Some((0.0, 1.0)));
        assert_eq!(clip_segment([-5.0, -1.0], [15.0, -1.0], r), None);
        assert_eq!(clip_segment([-5.0, 20.0], [5.0, 30.0], r), None);
    }
}
