//! The 2.5-D column ray caster: one ray per panorama column, marched cell by
//! cell through the scene grid (Amanatides–Woo), painting each solid it
//! crosses front to back, then ground and sky into the rows left open.

use image::RgbImage;
use rand::Rng;

use super::scene::{Ground, Scene, SolidKind};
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
    for c in 0..w {
        let az = camera.heading_deg + ((c as f64 + 0.5) / w as f64 * 360.0 - 180.0);
        let (s, co) = az.to_radians().sin_cos();
        let dir = [s, co];
        filled.iter_mut().for_each(|f| *f = false);
        cast_column(scene, camera, dir, &tan_row, &shade, &mut col, &mut filled);
        fill_open_rows(scene, camera, dir, &open, &shade, &mut col, &filled);
        for (r, rgb) in col.iter().enumerate() {
            let o = (r * w + c) * 3;
            let n = shade.noise(r * w + c);
            for k in 0..3 {
                img[o + k] = (rgb[k] * gain[k] + n).clamp(0.0, 255.0) as u8;
            }
        }
    }
    RgbImage::from_raw(width, h as u32, img).expect("sized buffer")
}

/// What a row shows where no solid covers it. It is the same in every
/// column (the sky at the row's elevation, or the ground at the row's
/// distance), so it is worked out once per panorama, not once per pixel.
#[derive(Debug, Clone, Copy)]
enum OpenRow {
    /// Sky (or the haze beyond the range) of this colour.
    Sky([f64; 3]),
    /// Ground `t` metres away, blended `haze` of the way to the horizon.
    Ground { t: f64, haze: f64 },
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
                OpenRow::Ground {
                    t,
                    haze: haze_k(t, cam.max_range_m),
                }
            }
        })
        .collect()
}

/// The share of horizon haze at distance `t` of `max`.
fn haze_k(t: f64, max: f64) -> f64 {
    (t / max).clamp(0.0, 1.0).powi(2) * 0.75
}

/// A smooth periodic wave like sin(x), within 0.06 of it, for textures: it
/// costs a few multiplications where libm's sin was a quarter of the
/// renderer's time (one or two per ground pixel).
fn wave(x: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let x = x - TAU * (x / TAU).round();
    let y = 4.0 / PI * x - 4.0 / (PI * PI) * x * x.abs();
    // One refinement step of the parabola (max error 0.001).
    0.225 * (y * y.abs() - y) + y
}

/// Precomputed lighting terms of one look.
struct Shading {
    sun: [f64; 2],
    sun_el_sin: f64,
    sun_el_cos: f64,
    ambient: f64,
    sky: [[f64; 3]; 2],
    noise: f64,
    noise_seed: u64,
}

impl Shading {
    fn new(l: &Look) -> Shading {
        let (s, c) = l.sun_azimuth_deg.to_radians().sin_cos();
        let (es, ec) = l.sun_elevation_deg.to_radians().sin_cos();
        Shading {
            sun: [s, c],
            sun_el_sin: es,
            sun_el_cos: ec,
            ambient: l.ambient,
            sky: l.sky,
            noise: l.noise,
            noise_seed: l.noise_seed,
        }
    }

    /// Brightness of a vertical face with horizontal normal `n`.
    fn wall(&self, n: [f64; 2]) -> f64 {
        let lambert = (n[0] * self.sun[0] + n[1] * self.sun[1]).max(0.0) * self.sun_el_cos;
        self.ambient + (1.0 - self.ambient) * (0.25 + 0.75 * lambert)
    }

    /// Brightness of a horizontal surface.
    fn flat(&self) -> f64 {
        self.ambient + (1.0 - self.ambient) * self.sun_el_sin
    }

    /// The sky at elevation `tan_e` (≥ 0).
    fn sky(&self, tan_e: f64) -> [f64; 3] {
        let t = (tan_e.atan() / std::f64::consts::FRAC_PI_2)
            .clamp(0.0, 1.0)
            .sqrt();
        std::array::from_fn(|k| self.sky[0][k] * (1.0 - t) + self.sky[1][k] * t)
    }

    /// Uniform noise in ±`noise` for pixel `i`, from a hash (no state).
    fn noise(&self, i: usize) -> f64 {
        if self.noise == 0.0 {
            return 0.0;
        }
        let mut z = (i as u64 ^ self.noise_seed).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 29)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z ^= z >> 32;
        ((z & 0xFFFF) as f64 / 65535.0 * 2.0 - 1.0) * self.noise
    }

    /// Blends `c` towards the horizon haze with distance.
    fn haze(&self, c: [f64; 3], t: f64, max: f64) -> [f64; 3] {
        self.blend(c, haze_k(t, max))
    }

    /// Blends `c` a share `k` of the way to the horizon haze.
    fn blend(&self, c: [f64; 3], k: f64) -> [f64; 3] {
        std::array::from_fn(|i| c[i] * (1.0 - k) + self.sky[0][i] * k)
    }
}

/// Rows `[first, last]` whose tan(elevation) lies in `[lo, hi]`.
fn rows_between(tan_row: &[f64], lo: f64, hi: f64) -> Option<(usize, usize)> {
    let first = tan_row.partition_point(|&t| t > hi);
    let end = tan_row.partition_point(|&t| t >= lo);
    (first < end).then(|| (first, end - 1))
}

/// Marches one column's ray and paints the solids it meets, front to back.
fn cast_column(
    scene: &Scene,
    cam: &Camera,
    dir: [f64; 2],
    tan_row: &[f64],
    shade: &Shading,
    col: &mut [[f64; 3]],
    filled: &mut [bool],
) {
    let g = &scene.grid;
    let p = [
        (cam.xy[0] - g.origin[0]) / g.cell_m,
        (cam.xy[1] - g.origin[1]) / g.cell_m,
    ];
    let (mut cx, mut cy) = (p[0].floor() as i64, p[1].floor() as i64);
    let step = [
        if dir[0] >= 0.0 { 1i64 } else { -1 },
        if dir[1] >= 0.0 { 1i64 } else { -1 },
    ];
    // Distance (in cells) to the next x and y boundary, and per cell.
    let inv = [1.0 / dir[0].abs().max(1e-12), 1.0 / dir[1].abs().max(1e-12)];
    let next = |p: f64, c: i64, s: i64| {
        if s > 0 {
            c as f64 + 1.0 - p
        } else {
            p - c as f64
        }
    };
    let mut t_max = [
        next(p[0], cx, step[0]) * inv[0],
        next(p[1], cy, step[1]) * inv[1],
    ];
    let max_cells = cam.max_range_m / g.cell_m;
    // Rows at and below `occluded` are hidden by ground-standing solids.
    let mut occluded = tan_row.len();
    let mut t_in = 0.0;
    let mut entered_axis = 0usize;
    let mut last_solid = 0u32;
    while t_in < max_cells && occluded > 0 {
        let axis = if t_max[0] < t_max[1] { 0 } else { 1 };
        let t_out = t_max[axis];
        if cx >= 0 && cy >= 0 && (cx as usize) < g.nx && (cy as usize) < g.ny && t_in > 0.0 {
            let id = scene.solid_at[cy as usize * g.nx + cx as usize];
            if id != 0 {
                let s = &scene.solids[id as usize - 1];
                let (near, far) = (t_in * g.cell_m, t_out * g.cell_m);
                let (lo, hi) = (
                    s.base_m as f64 - cam.height_m,
                    s.top_m as f64 - cam.height_m,
                );
                let (bot, top) = ((lo / near).min(lo / far), (hi / near).max(hi / far));
                if let Some((r0, r1)) = rows_between(tan_row, bot, top) {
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
                    let r1 = r1.min(occluded.saturating_sub(1));
                    for r in r0..=r1 {
                        if filled[r] {
                            continue;
                        }
                        let tr = tan_row[r];
                        let on_face = face && tr * near >= lo && tr * near <= hi;
                        let c = surface_colour(
                            s.kind,
                            s.colour,
                            on_face,
                            tr * near + cam.height_m,
                            along,
                        );
                        let b = if on_face {
                            shade.wall(normal)
                        } else {
                            shade.flat()
                        };
                        col[r] = shade.haze(c.map(|v| v * b), near, cam.max_range_m);
                        filled[r] = true;
                    }
                    if s.base_m == 0.0 {
                        occluded = occluded.min(r0);
                    }
                }
            }
            last_solid = id;
        }
        t_in = t_out;
        entered_axis = axis;
        t_max[axis] += inv[axis];
        if axis == 0 {
            cx += step[0];
        } else {
            cy += step[1];
        }
    }
}

/// The colour of a solid's surface at height `z` (on a face) and horizontal
/// position `along` the face: windows on facades, darker tops and roofs.
fn surface_colour(kind: SolidKind, base: [u8; 3], on_face: bool, z: f64, along: f64) -> [f64; 3] {
    let c = base.map(|v| v as f64);
    match kind {
        SolidKind::Building if on_face => {
            let (fz, fa) = ((z / 3.0).fract(), (along / 2.6).rem_euclid(1.0));
            if z > 0.8 && (0.35..0.8).contains(&fz) && (0.25..0.75).contains(&fa) {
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
            let k = 0.85 + 0.3 * (wave(z * 2.1 + along * 1.7) * 0.5 + 0.5);
            c.map(|v| v * k)
        }
        SolidKind::Trunk => c,
        SolidKind::Vehicle if on_face && z < 0.5 => [25.0, 25.0, 25.0],
        SolidKind::Vehicle if on_face && z > 1.0 => [60.0, 70.0, 80.0],
        SolidKind::Vehicle => c,
    }
}

/// The ground and sky in the rows no solid covers.
fn fill_open_rows(
    scene: &Scene,
    cam: &Camera,
    dir: [f64; 2],
    open: &[OpenRow],
    shade: &Shading,
    col: &mut [[f64; 3]],
    filled: &[bool],
) {
    let flat = shade.flat();
    for (r, row) in open.iter().enumerate() {
        if filled[r] {
            continue;
        }
        col[r] = match *row {
            OpenRow::Sky(c) => c,
            OpenRow::Ground { t, haze } => {
                let p = [cam.xy[0] + dir[0] * t, cam.xy[1] + dir[1] * t];
                let g = scene.ground_at(p);
                shade.blend(ground_colour(g, p).map(|v| v * flat), haze)
            }
        };
    }
}

/// Ground colours, with a faint texture so that distance reads.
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

#[cfg(test)]
mod tests {
    use super::wave;

    #[test]
    fn wave_follows_sine() {
        for i in -2000..2000 {
            let x = i as f64 * 0.01;
            assert!((wave(x) - x.sin()).abs() < 2e-3, "x = {x}");
        }
    }
}
