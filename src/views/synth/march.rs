//! Grid traversal for the ray caster: the cells (or blocks of cells) a
//! horizontal ray crosses, in order (Amanatides–Woo), and how high the
//! solids ahead of it rise.

use super::scene::{BLOCK_CELLS, Scene};

/// A ray's walk through a grid of unit cells.
pub(super) struct Dda {
    /// The cell the ray is in.
    pub cell: [i64; 2],
    /// The direction of travel on each axis, ±1.
    pub step: [i64; 2],
    /// Distance the ray travels per cell on each axis.
    inv: [f64; 2],
    /// Distance at which it crosses the next boundary on each axis.
    t_max: [f64; 2],
}

impl Dda {
    /// A walk from point `p` (in cells) along the unit vector `dir`.
    pub(super) fn new(p: [f64; 2], dir: [f64; 2]) -> Dda {
        let cell = p.map(|v| v.floor() as i64);
        let step = dir.map(|d| if d >= 0.0 { 1 } else { -1 });
        let inv = dir.map(|d| 1.0 / d.abs().max(1e-12));
        let t_max = std::array::from_fn(|k| {
            let to_edge = if step[k] > 0 {
                cell[k] as f64 + 1.0 - p[k]
            } else {
                p[k] - cell[k] as f64
            };
            to_edge * inv[k]
        });
        Dda {
            cell,
            step,
            inv,
            t_max,
        }
    }

    /// Where the ray leaves the current cell: the distance, and the axis
    /// whose boundary it crosses.
    #[inline]
    pub(super) fn exit(&self) -> (f64, usize) {
        let axis = if self.t_max[0] < self.t_max[1] { 0 } else { 1 };
        (self.t_max[axis], axis)
    }

    /// Moves into the next cell, across `axis` (from [`Dda::exit`]).
    #[inline]
    pub(super) fn advance(&mut self, axis: usize) {
        self.t_max[axis] += self.inv[axis];
        self.cell[axis] += self.step[axis];
    }
}

/// How high the solids ahead of one ray rise: for each block of
/// `BLOCK_CELLS` × `BLOCK_CELLS` cells the ray crosses, in order, the
/// distance (in cells) at which it leaves the block and the top of the
/// tallest solid on that block or any farther one within `max_cells`.
pub(super) fn reach_ahead(
    scene: &Scene,
    p: [f64; 2],
    dir: [f64; 2],
    max_cells: f64,
    out: &mut Vec<(f64, f32)>,
) {
    out.clear();
    let b = BLOCK_CELLS as f64;
    let (nbx, nby) = (
        scene.grid.nx.div_ceil(BLOCK_CELLS) as u64,
        scene.grid.ny.div_ceil(BLOCK_CELLS) as u64,
    );
    let mut dda = Dda::new(p.map(|v| v / b), dir);
    let mut t_in = 0.0;
    while t_in * b < max_cells {
        let (t_out, axis) = dda.exit();
        let [bx, by] = dda.cell.map(|v| v as u64);
        // A negative block index is huge as `u64`: one test per axis.
        let top = if bx < nbx && by < nby {
            scene.block_top[(by * nbx + bx) as usize]
        } else {
            0.0
        };
        out.push((t_out * b, top));
        t_in = t_out;
        dda.advance(axis);
    }
    let mut m = 0.0f32;
    for e in out.iter_mut().rev() {
        m = m.max(e.1);
        e.1 = m;
    }
}

#[cfg(test)]
mod tests {
    use super::Dda;

    #[test]
    fn walks_the_cells_a_diagonal_crosses() {
        let d = std::f64::consts::FRAC_1_SQRT_2;
        let mut dda = Dda::new([0.5, 0.25], [d, d]);
        let mut cells = vec![dda.cell];
        for _ in 0..3 {
            let (_, axis) = dda.exit();
            dda.advance(axis);
            cells.push(dda.cell);
        }
        assert_eq!(cells, [[0, 0], [1, 0], [1, 1], [2, 1]]);
    }
}
