//! The 2.5-D column ray caster: one ray per panorama column, marched cell by
//! cell through the scene grid (Amanatides–Woo), painting each solid it
//! crosses front to back, then ground and sky into the rows left open.

use image::RgbImage;
use rand::Rng;

use super::march::{Dda, reach_ahead};
use super::scene::{Ground, Scene, Solid, SolidKind};
use super::shade::{Shading, fract_floor, haze_k, wave};
use crate::views::random::standard_normal;

/// The per-panorama look: lighting, colour jitter and sensor noise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Look {
    /// Sun azimuth, degrees clockwise from north.
    pub sun_azimuth_deg: f64,
    /// Sun elevation, degrees.
    pub sun_elevation_deg: f64,
    /// Share of light that is ambient (overcast is near 1).
    pub ambient: f64,
    /// Overall exposure gain.
    pub exposure: f64,
    /// Per-channel colour gains (white balance).
    pub tint: [f64; 3],
    /// Sky colour at the horizon and at the zenith.
    pub sky: [[f64; 3]; 2],
    /// Amplitude of the per-pixel noise, in 8-bit levels.
    pub noise: f64,
    /// Seed of the per-pixel noise.
    pub noise_seed: u64,
}

impl Look {
    /// A fixed, noiseless look (for tests and for the map-agreement checks).
    pub const NEUTRAL: Look = Look {
        sun_azimuth_deg: 200.0,
        sun_elevation_deg: 40.0,
        ambient: 0.55,
        exposure: 1.0,
        tint: [1.0, 1.0, 1.0],
        sky: [[200.0, 215.0, 230.0], [95.0, 140.0, 205.0]],
        noise: 0.0,
        noise_seed: 0,
    };

    /// A random look: any sun, clear to overcast, jittered colours, noise.
    pub fn sample<R: Rng + ?Sized>(rng: &mut R) -> Look {
        let overcast: f64 = rng.random();
        let grey = |c: [f64; 3], k: f64| c.map(|v| v * (1.0 - k) + 190.0 * k);
        let hz = [200.0, 215.0, 230.0].map(|v: f64| v + 12.0 * standard_normal(rng));
        let zen = [95.0, 140.0, 205.0].map(|v: f64| v + 15.0 * standard_normal(rng));
        Look {
            sun_azimuth_deg: rng.random_range(0.0..360.0),
            sun_elevation_deg: rng.random_range(10.0..65.0),
            ambient: 0.35 + 0.55 * overcast,
            exposure: (1.0 + 0.12 * standard_normal(rng)).clamp(0.7, 1.3),
            tint: std::array::from_fn(|_| (1.0 + 0.05 * standard_normal(rng)).clamp(0.85, 1.15)),
            sky: [grey(hz, overcast * 0.8), grey(zen, overcast * 0.8)],
            noise: rng.random_range(0.0..8.0),
            noise_seed: rng.random(),
        }
    }
}

/// The camera: where it stands and how far it sees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Position in the local frame, metres.
    pub xy: [f64; 2],
    /// The heading the panorama's centre column faces, degrees clockwise
    /// from north.
    pub heading_deg: f64,
    /// Eye height above the road, metres.
    pub height_m: f64,
    /// Farthest distance drawn; beyond it, haze.
    pub max_range_m: f64,
}

/// Renders the equirectangular panorama (`width × width/2`) seen by
/// `camera`, centred on its heading.
pub fn render_panorama(scene: &Scene, camera: &Camera, look: &Look, width: u32) -> RgbImage {
    let (w, h) = (width as usize, (width / 2) as usize);
    // tan(elevation) of each row's centre, decreasing down the image.
    let tan_row: Vec<f64> = (0..h)
        .map(|r| ((0.5 - (r as f64 + 0.5) / h as f64) * std::f64::consts::PI).tan())
        .collect();
    let shade = Shading::new(look);
    let open = open_rows(camera, &tan_row, &shade);
    let gain: [f64; 3] = std::array::from_fn(|k| look.exposure * look.tint[k]);
    let mut img = vec![0u8; w * h * 3];
    let mut col = vec![[0.0f64; 3]; h];
    let mut filled = vec![false; h];
    let mut reach = Vec::new();
    // Columns are rendered into a tile of `TILE_COLS` columns and copied
    // out a row at a time: written straight down the row-major image, a
    // column's pixels (1536 bytes apart at 512 px) fell in 8 of L1's 64
    // sets, and the cache misses were a fifth of the render time.
    let mut tile = vec![[0u8; 3]; TILE_COLS * h];
    for c0 in (0..w).step_by(TILE_COLS) {
        let cols = TILE_COLS.min(w - c0);
        for j in 0..cols {
            let c = c0 + j;
            let az = camera.heading_deg + ((c as f64 + 0.5) / w as f64 * 360.0 - 180.0);
            let (s, co) = az.to_radians().sin_cos();
            let dir = [s, co];
            filled.fill(false);
            cast_column(
                scene,
                camera,
                dir,
                &tan_row,
                &shade,
                &mut col,
                &mut filled,
                &mut reach,
            );
            let ray = Ray { c, w, dir };
            finish_column(
                scene,
                camera,
                &ray,
                &open,
                &shade,
                gain,
                &col,
                &filled,
                &mut tile[j..],
            );
        }
        for (r, line) in img.chunks_exact_mut(w * 3).enumerate() {
            let src = &tile[r * TILE_COLS..r * TILE_COLS + cols];
            line[c0 * 3..(c0 + cols) * 3].copy_from_slice(src.as_flattened());
        }
    }
    RgbImage::from_raw(width, h as u32, img).expect("sized buffer")
}

/// Columns rendered per tile (see `render_panorama`).
const TILE_COLS: usize = 16;

/// The column being finished: its index, the panorama width and its
/// horizontal direction (east, north).
struct Ray {
    c: usize,
    w: usize,
    dir: [f64; 2],
}

/// Fills the rows no solid covers (`filled`) with the ground or the sky,
/// and writes the column to every `TILE_COLS`th pixel of `out` with the
/// look's gain and noise.
#[allow(clippy::too_many_arguments)]
fn finish_column(
    scene: &Scene,
    cam: &Camera,
    ray: &Ray,
    open: &[OpenRow],
    shade: &Shading,
    gain: [f64; 3],
    col: &[[f64; 3]],
    filled: &[bool],
    out: &mut [[u8; 3]],
) {
    let (g, dir) = (&scene.grid, ray.dir);
    // The camera and the ray in cells, for the ground lookups.
    let cam_cells = [0, 1].map(|k| (cam.xy[k] - g.origin[k]) / g.cell_m);
    let dir_cells = dir.map(|d| d / g.cell_m);
    for (r, ((row, &hit), solid)) in open.iter().zip(filled).zip(col).enumerate() {
        let rgb = if hit {
            *solid
        } else {
            match *row {
                OpenRow::Sky(c) => c,
                OpenRow::Ground { t, keep, add } => {
                    let p = [cam.xy[0] + dir[0] * t, cam.xy[1] + dir[1] * t];
                    let cell = g.index_cells([
                        cam_cells[0] + dir_cells[0] * t,
                        cam_cells[1] + dir_cells[1] * t,
                    ]);
                    let ground = cell.map_or(Ground::Other, |i| Ground::from_u8(scene.ground[i]));
                    let k = ground_colour(ground, p);
                    std::array::from_fn(|i| k[i] * keep + add[i])
                }
            }
        };
        let n = shade.noise(r * ray.w + ray.c);
        // `as` saturates to 0..=255: no clamp needed.
        out[r * TILE_COLS] = std::array::from_fn(|k| (rgb[k] * gain[k] + n) as u8);
    }
}

/// What a row shows where no solid covers it. It is the same in every
/// column (the sky at the row's elevation, or the ground at the row's
/// distance), so it is worked out once per panorama, not once per pixel.
#[derive(Debug, Clone, Copy)]
enum OpenRow {
    /// Sky (or the haze beyond the range) of this colour.
    Sky([f64; 3]),
    /// Ground `t` metres away: its colour times `keep` (light and the share
    /// not hazed), plus `add` (the haze).
    Ground { t: f64, keep: f64, add: [f64; 3] },
}

fn open_rows(cam: &Camera, tan_row: &[f64], shade: &Shading) -> Vec<OpenRow> {
    tan_row
        .iter()
        .map(|&tr| {
            if tr >= 0.0 {
                return OpenRow::Sky(shade.sky(tr));
            }
            let t = cam.height_m / -tr;
            if t > cam.max_range_m {
                OpenRow::Sky(shade.sky[0])
            } else {
                let k = haze_k(t, cam.max_range_m);
                OpenRow::Ground {
                    t,
                    keep: shade.flat() * (1.0 - k),
                    add: shade.sky[0].map(|v| v * k),
                }
            }
        })
        .collect()
}

/// Rows `[first, last]` whose tan(elevation) lies in `[lo, hi]`.
fn rows_between(tan_row: &[f64], lo: f64, hi: f64) -> Option<(usize, usize)> {
    let first = tan_row.partition_point(|&t| t > hi);
    let end = tan_row.partition_point(|&t| t >= lo);
    (first < end).then(|| (first, end - 1))
}

/// Marches one column's ray and paints the solids it meets, front to back.
#[allow(clippy::too_many_arguments)]
fn cast_column(
    scene: &Scene,
    cam: &Camera,
    dir: [f64; 2],
    tan_row: &[f64],
    shade: &Shading,
    col: &mut [[f64; 3]],
    filled: &mut [bool],
    reach: &mut Vec<(f64, f32)>,
) {
    let g = &scene.grid;
    let p = [
        (cam.xy[0] - g.origin[0]) / g.cell_m,
        (cam.xy[1] - g.origin[1]) / g.cell_m,
    ];
    let max_cells = cam.max_range_m / g.cell_m;
    reach_ahead(scene, p, dir, max_cells, reach);
    // The entry of `reach` one block behind the ray: a margin for where
    // the block and the cell walks round differently.
    let mut behind = 0;
    let mut dda = Dda::new(p, dir);
    let step = dda.step;
    // Rows at and below `occluded` are hidden by ground-standing solids.
    let mut occluded = tan_row.len();
    let mut t_in = 0.0;
    let mut entered_axis = 0usize;
    let mut last_solid = 0u32;
    while t_in < max_cells && occluded > 0 {
        let (t_out, axis) = dda.exit();
        let [cx, cy] = dda.cell;
        // A negative cell index is huge as `u64`: one test per axis.
        if t_in > 0.0 && (cx as u64) < g.nx as u64 && (cy as u64) < g.ny as u64 {
            let id = scene.solid_at[cy as usize * g.nx + cx as usize];
            if id != 0 {
                let s = &scene.solids[id as usize - 1];
                let (near, far) = (t_in * g.cell_m, t_out * g.cell_m);
                // The lowest row still open to farther solids.
                let lowest_open = tan_row[occluded - 1];
                while behind + 1 < reach.len() && reach[behind + 1].0 <= t_in {
                    behind += 1;
                }
                // Nothing ahead rises above tan(elevation) = (top − eye) /
                // near (or 0, for tops below the eye, seen from farther):
                // once that is below every open row, the rest is hidden.
                let top_ahead = reach.get(behind).map_or(0.0, |e| e.1 as f64);
                if (top_ahead - cam.height_m).max(0.0) < lowest_open * near {
                    break;
                }
                let (lo, hi) = (
                    s.base_m as f64 - cam.height_m,
                    s.top_m as f64 - cam.height_m,
                );
                // The solid's top is seen at tan(elevation) hi / near if it
                // is above the eye, else hi / far. Most solid cells (the
                // inside of a building, anything behind one) end below
                // every open row: a product tells, and only the rest divide.
                let top_at = if hi >= 0.0 { near } else { far };
                if hi >= lowest_open * top_at
                    && let Some((r0, r1)) = rows_between(
                        &tan_row[..occluded],
                        (lo / near).min(lo / far),
                        (hi / near).max(hi / far),
                    )
                {
                    // A new solid is entered through a face; inside one, the
                    // ray only sees its top (or underside).
                    let face = id != last_solid;
                    let normal = if entered_axis == 0 {
                        [-step[0] as f64, 0.0]
                    } else {
                        [0.0, -step[1] as f64]
                    };
                    let hit = [cam.xy[0] + dir[0] * near, cam.xy[1] + dir[1] * near];
                    let along = if entered_axis == 0 { hit[1] } else { hit[0] };
                    let surf = Surface::new(s, along, normal, near, cam.max_range_m, shade);
                    for r in r0..=r1 {
                        if filled[r] {
                            continue;
                        }
                        let z = tan_row[r] * near;
                        let on_face = face && z >= lo && z <= hi;
                        col[r] = surf.colour(on_face, z + cam.height_m);
                        filled[r] = true;
                    }
                    if s.base_m == 0.0 {
                        occluded = r0;
                    }
                }
            }
            last_solid = id;
        }
        t_in = t_out;
        entered_axis = axis;
        dda.advance(axis);
    }
}

/// One solid where a ray meets it: what of its colouring is the same in
/// every row (the lighting, the haze, where along the face it is hit).
struct Surface {
    kind: SolidKind,
    colour: [f64; 3],
    /// Whether this column of the facade passes through windows.
    window_column: bool,
    /// The canopy dapple's phase along the face.
    dapple: f64,
    /// Light times the share not hazed, of a face and of a top.
    keep_face: f64,
    keep_top: f64,
    /// The haze added.
    add: [f64; 3],
}

impl Surface {
    fn new(
        s: &Solid,
        along: f64,
        normal: [f64; 2],
        near: f64,
        max: f64,
        shade: &Shading,
    ) -> Surface {
        let k = haze_k(near, max);
        Surface {
            kind: s.kind,
            colour: s.colour.map(|v| v as f64),
            window_column: (0.25..0.75).contains(&fract_floor(along / 2.6)),
            dapple: along * 1.7,
            keep_face: shade.wall(normal) * (1.0 - k),
            keep_top: shade.flat() * (1.0 - k),
            add: shade.sky[0].map(|v| v * k),
        }
    }

    /// The colour at height `z` on a face (`on_face`) or on the top:
    /// windows on facades, darker tops and roofs, dappled leaves.
    #[inline]
    fn colour(&self, on_face: bool, z: f64) -> [f64; 3] {
        let c = self.colour;
        let base = match self.kind {
            SolidKind::Building if on_face => {
                let fz = fract_floor(z / 3.0);
                if z > 0.8 && (0.35..0.8).contains(&fz) && self.window_column {
                    [70.0, 85.0, 100.0]
                } else if fz < 0.08 {
                    c.map(|v| v * 0.85)
                } else {
                    c
                }
            }
            SolidKind::Building => c.map(|v| v * 0.6),
            SolidKind::Canopy => {
                // Dapple the leaves so canopies read as foliage, not boxes.
                let k = 0.85 + 0.3 * (wave(z * 2.1 + self.dapple) * 0.5 + 0.5);
                c.map(|v| v * k)
            }
            SolidKind::Trunk => c,
            SolidKind::Vehicle if on_face && z < 0.5 => [25.0, 25.0, 25.0],
            SolidKind::Vehicle if on_face && z > 1.0 => [60.0, 70.0, 80.0],
            SolidKind::Vehicle => c,
        };
        let keep = if on_face {
            self.keep_face
        } else {
            self.keep_top
        };
        std::array::from_fn(|i| base[i] * keep + self.add[i])
    }
}

/// Ground colours (unlit), with a faint texture so that distance reads.
#[inline]
fn ground_colour(g: Ground, p: [f64; 2]) -> [f64; 3] {
    let base = match g {
        Ground::Road => [78.0, 78.0, 84.0],
        Ground::Pavement => [168.0, 162.0, 152.0],
        Ground::Grass => [80.0, 132.0, 58.0],
        Ground::Water => [55.0, 95.0, 140.0],
        Ground::Other => [140.0, 128.0, 112.0],
    };
    let k = 0.94 + 0.06 * (wave(p[0] * 1.3) * wave(p[1] * 1.7));
    base.map(|v| v * k)
}
