//! A procedural [`PairSource`] whose geometry decides what the views show.
//!
//! Each location has one coloured block in each of the four directions
//! (front, left, right, back of the heading), at a distance and a lateral
//! offset. The map tile draws the road (along the heading) and the blocks as
//! seen from above; view `d` draws the block of direction `d` as a facade:
//! its colour, its height (nearer is taller) and its horizontal position
//! (the lateral offset). A model can only match tiles to 4-images by
//! learning that correspondence, so it is an honest check that training
//! learns, and the exact pixel geometry lets tests check augmentation
//! consistency. Used by tests, benches and `yah train --synthetic`.

use image::{Rgb, RgbImage};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::TrainError;
use super::data::{LocationPair, PairSource};

/// Block colours.
const PALETTE: [[u8; 3]; 6] = [
    [200, 40, 40],
    [40, 160, 60],
    [40, 70, 200],
    [220, 180, 30],
    [150, 50, 170],
    [30, 170, 170],
];

/// One block: colour index, distance and lateral offset (tile pixels at S1,
/// relative to the location; the offset is to the right when facing it).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Block {
    /// Index into the palette.
    pub colour: usize,
    /// Distance along the direction.
    pub dist: i32,
    /// Offset to the right of the direction.
    pub offset: i32,
}

/// The blocks of a location, in F, L, R, B order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Scene {
    /// Blocks F, L, R, B.
    pub blocks: [Block; 4],
    /// The road runs along the heading (else across it, as after a
    /// quarter-turn augmentation).
    pub road_along_heading: bool,
}

/// Unit vectors (x east-of-heading, y along heading) of F, L, R, B.
const DIRS: [(i32, i32); 4] = [(0, 1), (-1, 0), (1, 0), (0, -1)];
/// Half side of a block at S1, in tile pixels.
const BLOCK_HALF: i32 = 14;

impl Scene {
    /// A random scene.
    pub fn random(rng: &mut impl Rng) -> Self {
        Scene {
            blocks: [(); 4].map(|_| Block {
                colour: rng.random_range(0..PALETTE.len()),
                dist: rng.random_range(3..=6) * 10,
                offset: rng.random_range(-2..=2) * 10,
            }),
            road_along_heading: true,
        }
    }

    /// The world position (x, y) of the centre of each block.
    fn positions(&self) -> [(i32, i32); 4] {
        [0, 1, 2, 3].map(|d| {
            let (ux, uy) = DIRS[d];
            let (rx, ry) = (uy, -ux); // right-hand perpendicular
            let b = self.blocks[d];
            (b.dist * ux + b.offset * rx, b.dist * uy + b.offset * ry)
        })
    }

    /// The scene after moving every block by `f` (a rotation or mirror of
    /// the world about the location), re-deriving each block's direction,
    /// distance and offset from its new position.
    pub fn transformed(&self, f: impl Fn((i32, i32)) -> (i32, i32)) -> Scene {
        let mut blocks = self.blocks;
        for (b, p) in self.blocks.iter().zip(self.positions()) {
            let (x, y) = f(p);
            let d = DIRS
                .iter()
                .position(|&(ux, uy)| ux * x + uy * y == b.dist)
                .expect("a block stays on an axis");
            let (ux, uy) = DIRS[d];
            let (rx, ry) = (uy, -ux);
            blocks[d] = Block {
                colour: b.colour,
                dist: b.dist,
                offset: rx * x + ry * y,
            };
        }
        let (hx, _) = f((0, 1));
        Scene {
            blocks,
            road_along_heading: self.road_along_heading == (hx == 0),
        }
    }

    /// The map tile at zoom `zoom` (1 = S1, 2 = S2), `side` pixels.
    pub fn tile(&self, side: u32, zoom: i32) -> RgbImage {
        let half = side as f64 / 2.0;
        let positions = self.positions();
        RgbImage::from_fn(side, side, |c, r| {
            // Pixel centre in world units (y up), never on a block edge
            // because edges are integers and centres are half-integers.
            let x = (c as f64 + 0.5 - half) / zoom as f64;
            let y = (half - r as f64 - 0.5) / zoom as f64;
            for (b, &(bx, by)) in self.blocks.iter().zip(&positions) {
                let h = BLOCK_HALF as f64;
                if (x - bx as f64).abs() < h && (y - by as f64).abs() < h {
                    return Rgb(PALETTE[b.colour]);
                }
            }
            let across = if self.road_along_heading { x } else { y };
            if across.abs() < 6.0 {
                Rgb([255, 255, 255]) // the road
            } else {
                Rgb([235, 230, 220])
            }
        })
    }

    /// The four views (F, L, R, B), `side` pixels each.
    pub fn views(&self, side: u32) -> [RgbImage; 4] {
        let half = side as f64 / 2.0;
        self.blocks.map(|b| {
            let height = 1800.0 / b.dist as f64;
            let width = 900.0 / b.dist as f64;
            RgbImage::from_fn(side, side, |c, r| {
                let x = c as f64 + 0.5 - half;
                let up = half - r as f64 - 0.5;
                if (x - b.offset as f64).abs() < width && up > -8.0 && up < height {
                    Rgb(PALETTE[b.colour])
                } else if up > 0.0 {
                    Rgb([170, 200, 235]) // sky
                } else {
                    Rgb([110, 110, 110]) // road surface
                }
            })
        })
    }

    /// The pair of this scene.
    pub fn pair(&self, tile_px: u32, view_px: u32) -> LocationPair {
        LocationPair {
            tiles: [self.tile(tile_px, 1), self.tile(tile_px, 2)],
            views: self.views(view_px),
        }
    }
}

/// `n` random scenes drawn from a seed, rendered on demand.
#[derive(Debug, Clone)]
pub struct SyntheticSource {
    /// The scenes.
    pub scenes: Vec<Scene>,
    /// Tile side (paper: 256).
    pub tile_px: u32,
    /// View side (paper: 128).
    pub view_px: u32,
}

impl SyntheticSource {
    /// `n` scenes from `seed` at the given sizes.
    pub fn new(n: usize, seed: u64, tile_px: u32, view_px: u32) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        SyntheticSource {
            scenes: (0..n).map(|_| Scene::random(&mut rng)).collect(),
            tile_px,
            view_px,
        }
    }
}

impl PairSource for SyntheticSource {
    fn len(&self) -> usize {
        self.scenes.len()
    }
    fn pair(&self, i: usize) -> Result<LocationPair, TrainError> {
        let s = self.scenes.get(i).ok_or_else(|| {
            TrainError::Data(format!(
                "synthetic location {i} out of range (0..{})",
                self.scenes.len()
            ))
        })?;
        Ok(s.pair(self.tile_px, self.view_px))
    }
}
