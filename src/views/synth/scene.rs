//! The synthetic scene: an extract rasterised once into two grids, the
//! ground class of every cell and the solid (building, tree, vehicle) that
//! stands on it, with the seeded scene-level randomisation that makes map
//! and image disagree as real OSM and real streets do.

use geo::{BoundingRect, Coord, MultiPolygon, Polygon, Translate};
use rand::Rng;

use super::raster::Grid;
use crate::osm::{AreaClass, Extract, RoadClass};
use crate::views::random::{item_rng, mix, unit};

/// What the ground of a cell is made of.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Ground {
    /// Anything else: bare or paved land, courtyards, railways.
    Other = 0,
    /// A carriageway.
    Road = 1,
    /// Pavement, footways and pedestrian areas.
    Pavement = 2,
    /// Grass, parks, gardens and forest floor.
    Grass = 3,
    /// Water.
    Water = 4,
}

impl Ground {
    /// The class stored as `v`.
    pub fn from_u8(v: u8) -> Ground {
        match v {
            1 => Ground::Road,
            2 => Ground::Pavement,
            3 => Ground::Grass,
            4 => Ground::Water,
            _ => Ground::Other,
        }
    }
}

/// What kind of solid stands on a cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SolidKind {
    /// A building, with windows on its facades.
    Building,
    /// A tree's canopy (floats above the ground).
    Canopy,
    /// A tree trunk.
    Trunk,
    /// A parked vehicle (a box).
    Vehicle,
}

/// A vertical prism standing on some cells of the grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Solid {
    /// The kind.
    pub kind: SolidKind,
    /// Bottom above the ground, metres (0 for buildings and vehicles).
    pub base_m: f32,
    /// Top above the ground, metres.
    pub top_m: f32,
    /// Base colour (facade, leaves, paint), sRGB.
    pub colour: [u8; 3],
}

/// The seeded choices that make the scene disagree with the map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SceneRandomness {
    /// Probability that a mapped building is not drawn.
    pub building_missing: f64,
    /// Probability that a building is drawn shifted by up to `shift_m`.
    pub building_shifted: f64,
    /// Largest shift, metres.
    pub shift_m: f64,
    /// Parked vehicles per 10 m of each side of a drivable road.
    pub vehicles_per_10m: f64,
}

impl SceneRandomness {
    /// No disagreement: every building where the map says, no clutter.
    pub const NONE: SceneRandomness = SceneRandomness {
        building_missing: 0.0,
        building_shifted: 0.0,
        shift_m: 0.0,
        vehicles_per_10m: 0.0,
    };
}

impl Default for SceneRandomness {
    fn default() -> Self {
        SceneRandomness {
            building_missing: 0.04,
            building_shifted: 0.15,
            shift_m: 1.5,
            vehicles_per_10m: 0.35,
        }
    }
}

/// An extract ready to be rendered from any location.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The grid both layers share.
    pub grid: Grid,
    /// [`Ground`] class per cell, as `u8`.
    pub ground: Vec<u8>,
    /// Index + 1 into `solids` per cell; 0 for none.
    pub solid_at: Vec<u32>,
    /// The solids.
    pub solids: Vec<Solid>,
    /// Top of the tallest solid on each block of `BLOCK_CELLS` ×
    /// `BLOCK_CELLS` cells, metres (0 with none), row-major with
    /// `grid.nx.div_ceil(BLOCK_CELLS)` blocks a row: the ray caster stops a
    /// ray once nothing farther along it can rise above what it has hit.
    pub block_top: Vec<f32>,
}

/// Side of the blocks of [`Scene::block_top`], cells.
pub const BLOCK_CELLS: usize = 8;

/// Most cells a scene grid may have; coarser cells beyond (≈ 256 MB).
const MAX_CELLS: usize = 50_000_000;

/// Ground beyond the outermost road or building that is still drawn, metres.
pub const MARGIN_M: f64 = 150.0;

/// Half the carriageway width below which no vehicles are parked, metres.
const MIN_PARKING_HALF_WIDTH_M: f64 = 3.9;

/// Stream tags of [`item_rng`], one per kind of seeded choice.
const STREAM_BUILDING: u64 = 1;
const STREAM_TREE: u64 = 2;
const STREAM_VEHICLE: u64 = 3;

impl Scene {
    /// Rasterises `extract` at `cell_m` metres per cell with the seeded
    /// `randomness`.
    pub fn build(extract: &Extract, cell_m: f64, seed: u64, randomness: SceneRandomness) -> Scene {
        let grid = extent_grid(extract, cell_m);
        let mut s = Scene {
            grid,
            ground: vec![Ground::Other as u8; grid.len()],
            solid_at: vec![0; grid.len()],
            solids: Vec::new(),
            block_top: Vec::new(),
        };
        let mut tree_sites: Vec<[f64; 2]> = extract.trees.iter().map(|t| t.xy).collect();
        s.paint_areas(extract, seed, &mut tree_sites);
        s.paint_roads(extract);
        s.place_buildings(extract, seed, randomness);
        for (k, &p) in tree_sites.iter().enumerate() {
            s.place_tree(p, seed, k as u64);
        }
        s.place_vehicles(extract, seed, randomness);
        s.block_top = s.block_tops();
        s
    }

    /// [`Scene::block_top`] of the solids placed.
    fn block_tops(&self) -> Vec<f32> {
        let nbx = self.grid.nx.div_ceil(BLOCK_CELLS);
        let mut tops = vec![0.0f32; nbx * self.grid.ny.div_ceil(BLOCK_CELLS)];
        for (cy, row) in self.solid_at.chunks_exact(self.grid.nx).enumerate() {
            let line = &mut tops[cy / BLOCK_CELLS * nbx..];
            for (cx, &id) in row.iter().enumerate() {
                if id != 0 {
                    let t = &mut line[cx / BLOCK_CELLS];
                    *t = t.max(self.solids[id as usize - 1].top_m);
                }
            }
        }
        tops
    }

    /// The ground class under a frame point (`Other` outside the grid).
    #[inline]
    pub fn ground_at(&self, p: [f64; 2]) -> Ground {
        self.grid
            .index(p)
            .map_or(Ground::Other, |i| Ground::from_u8(self.ground[i]))
    }

    /// Areas in a fixed class order, so that water and parks win over the
    /// land use they sit in; parks and forests also seed tree sites.
    fn paint_areas(&mut self, extract: &Extract, seed: u64, trees: &mut Vec<[f64; 2]>) {
        let rank = |c: AreaClass| match c {
            AreaClass::Residential | AreaClass::Commercial | AreaClass::Industrial => 0,
            AreaClass::OtherLanduse => 1,
            AreaClass::Grass | AreaClass::Park | AreaClass::Forest => 2,
            AreaClass::Pedestrian => 3,
            AreaClass::Water => 4,
        };
        let mut areas: Vec<_> = extract.areas.iter().collect();
        areas.sort_by_key(|a| (rank(a.class), a.osm_id));
        let cell_area = self.grid.cell_m * self.grid.cell_m;
        for a in areas {
            let (ground, m2_per_tree) = match a.class {
                AreaClass::Water => (Some(Ground::Water), None),
                AreaClass::Park => (Some(Ground::Grass), Some(120.0)),
                AreaClass::Forest => (Some(Ground::Grass), Some(30.0)),
                AreaClass::Grass => (Some(Ground::Grass), None),
                AreaClass::Pedestrian => (Some(Ground::Pavement), None),
                _ => (None, None),
            };
            let Some(g) = ground else { continue };
            for poly in &a.polygon {
                self.grid.fill_polygon(poly, |i, c| {
                    self.ground[i] = g as u8;
                    if let Some(m2) = m2_per_tree
                        && unit(mix(seed, STREAM_TREE, i as u64)) < cell_area / m2
                    {
                        trees.push(c);
                    }
                });
            }
        }
    }

    /// Pavements first (wider), then carriageways over them; footways are
    /// pavement.
    fn paint_roads(&mut self, extract: &Extract) {
        for pass in [Ground::Pavement, Ground::Road] {
            for r in extract.roads.iter().filter(|r| !r.tunnel) {
                let w = road_width_m(r.class, r.width_m, r.lanes);
                let (g, half) = match (pass, r.class) {
                    (_, RoadClass::Path | RoadClass::Pedestrian) => (Ground::Pavement, w / 2.0),
                    (Ground::Pavement, _) => (Ground::Pavement, w / 2.0 + 2.5),
                    _ => (Ground::Road, w / 2.0),
                };
                if pass == Ground::Road && g == Ground::Pavement {
                    continue;
                }
                let ground = &mut self.ground;
                self.grid
                    .stroke_line(&r.line, half, |i| ground[i] = g as u8);
            }
        }
    }

    fn add_solid(&mut self, s: Solid) -> u32 {
        self.solids.push(s);
        self.solids.len() as u32
    }

    fn place_buildings(&mut self, extract: &Extract, seed: u64, rnd: SceneRandomness) {
        for b in &extract.buildings {
            let mut rng = item_rng(
                seed,
                STREAM_BUILDING,
                b.osm_id as u64 ^ (b.is_relation as u64) << 63,
            );
            // Draw every choice, used or not, so that one knob does not
            // reshuffle the others.
            let missing = rng.random::<f64>() < rnd.building_missing;
            let shifted = rng.random::<f64>() < rnd.building_shifted;
            let shift = [
                rng.random_range(-1.0..=1.0) * rnd.shift_m,
                rng.random_range(-1.0..=1.0) * rnd.shift_m,
            ];
            let default_levels = rng.random_range(2..=8) as f32;
            let colour = FACADES[rng.random_range(0..FACADES.len())];
            let tint: [i16; 3] = std::array::from_fn(|_| rng.random_range(-18..=18));
            if missing {
                continue;
            }
            let height = b
                .height_m
                .filter(|h| *h > 0.5)
                .or(b.levels.filter(|l| *l > 0.0).map(|l| l * 3.0))
                .unwrap_or(default_levels * 3.0);
            let id = self.add_solid(Solid {
                kind: SolidKind::Building,
                base_m: 0.0,
                top_m: height,
                colour: std::array::from_fn(|k| (colour[k] as i16 + tint[k]).clamp(0, 255) as u8),
            });
            let fp: MultiPolygon<f64> = if shifted {
                b.footprint.translate(shift[0], shift[1])
            } else {
                b.footprint.clone()
            };
            for poly in &fp {
                let at = &mut self.solid_at;
                self.grid.fill_polygon(poly, |i, _| at[i] = id);
            }
        }
    }

    /// A trunk and a round canopy, where no building stands.
    fn place_tree(&mut self, p: [f64; 2], seed: u64, k: u64) {
        let mut rng = item_rng(seed, STREAM_TREE, k);
        let radius = rng.random_range(1.8..3.5);
        let base = rng.random_range(2.0..3.5);
        let top = base + rng.random_range(3.5..9.0);
        let green = [
            rng.random_range(40..80),
            rng.random_range(85..135),
            rng.random_range(30..60),
        ];
        let canopy = self.add_solid(Solid {
            kind: SolidKind::Canopy,
            base_m: base as f32,
            top_m: top as f32,
            colour: green,
        });
        let trunk = self.add_solid(Solid {
            kind: SolidKind::Trunk,
            base_m: 0.0,
            top_m: base as f32 + 0.5,
            colour: [85, 65, 45],
        });
        let (grid, at, solids) = (self.grid, &mut self.solid_at, &self.solids);
        let free = |v: u32| v == 0 || solids[v as usize - 1].kind != SolidKind::Building;
        grid.fill_disc(p, radius, |i| {
            if free(at[i]) {
                at[i] = canopy;
            }
        });
        if let Some(i) = grid.index(p)
            && free(at[i])
        {
            at[i] = trunk;
        }
    }

    /// Parked vehicles as boxes along the kerbs of drivable roads.
    fn place_vehicles(&mut self, extract: &Extract, seed: u64, rnd: SceneRandomness) {
        if rnd.vehicles_per_10m <= 0.0 {
            return;
        }
        for r in &extract.roads {
            if r.tunnel || matches!(r.class, RoadClass::Path | RoadClass::Pedestrian) {
                continue;
            }
            let half = road_width_m(r.class, r.width_m, r.lanes) / 2.0;
            // Only streets wide enough to park on and still drive down the
            // middle, where the camera is.
            if half < MIN_PARKING_HALF_WIDTH_M {
                continue;
            }
            let mut rng = item_rng(
                seed,
                STREAM_VEHICLE,
                r.way_id as u64 ^ r.node_ids.first().copied().unwrap_or(0) as u64,
            );
            for seg in r.line.lines() {
                let d = [seg.end.x - seg.start.x, seg.end.y - seg.start.y];
                let len = d[0].hypot(d[1]);
                if len < 6.0 {
                    continue;
                }
                let (u, n) = ([d[0] / len, d[1] / len], [-d[1] / len, d[0] / len]);
                let mut t = 3.0;
                while t + 3.0 < len {
                    for side in [-1.0, 1.0] {
                        if rng.random::<f64>() >= rnd.vehicles_per_10m * 0.6 {
                            continue;
                        }
                        let van = rng.random::<f64>() < 0.15;
                        let (l, w, h) = if van {
                            (5.5, 2.1, 2.6)
                        } else {
                            (4.5, 1.8, 1.5)
                        };
                        let off = side * (half - w / 2.0 - 0.2);
                        let c = [
                            seg.start.x + u[0] * t + n[0] * off,
                            seg.start.y + u[1] * t + n[1] * off,
                        ];
                        let colour = CARS[rng.random_range(0..CARS.len())];
                        let id = self.add_solid(Solid {
                            kind: SolidKind::Vehicle,
                            base_m: 0.0,
                            top_m: h as f32,
                            colour,
                        });
                        let corner = |a: f64, b: f64| Coord {
                            x: c[0] + u[0] * a * l / 2.0 + n[0] * b * w / 2.0,
                            y: c[1] + u[1] * a * l / 2.0 + n[1] * b * w / 2.0,
                        };
                        let rect = Polygon::new(
                            vec![
                                corner(-1.0, -1.0),
                                corner(1.0, -1.0),
                                corner(1.0, 1.0),
                                corner(-1.0, 1.0),
                                corner(-1.0, -1.0),
                            ]
                            .into(),
                            vec![],
                        );
                        let at = &mut self.solid_at;
                        self.grid.fill_polygon(&rect, |i, _| {
                            if at[i] == 0 {
                                at[i] = id;
                            }
                        });
                    }
                    t += 6.5;
                }
            }
        }
    }
}

/// Carriageway width: the tagged width, else lanes × 3.2 m, else a default
/// by class.
pub fn road_width_m(class: RoadClass, width: Option<f32>, lanes: Option<u8>) -> f64 {
    if let Some(w) = width.filter(|w| *w > 0.5) {
        return w as f64;
    }
    if let Some(l) = lanes.filter(|l| *l > 0) {
        return l as f64 * 3.2;
    }
    match class {
        RoadClass::Motorway | RoadClass::Trunk => 14.0,
        RoadClass::Primary => 12.0,
        RoadClass::Secondary => 10.0,
        RoadClass::Tertiary => 8.0,
        RoadClass::Residential | RoadClass::Unclassified => 8.0,
        RoadClass::LivingStreet => 6.0,
        RoadClass::Service => 4.0,
        RoadClass::Pedestrian => 5.0,
        RoadClass::Path => 2.0,
        _ => 7.0,
    }
}

/// A grid over the roads, buildings and trees, with a margin as deep as a
/// camera sees. (Not the extract's bbox: sea polygons and header boxes can
/// be far larger than the streets.)
fn extent_grid(extract: &Extract, cell_m: f64) -> Grid {
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    let mut grow = |x: f64, y: f64| {
        lo = [lo[0].min(x), lo[1].min(y)];
        hi = [hi[0].max(x), hi[1].max(y)];
    };
    for t in &extract.trees {
        grow(t.xy[0], t.xy[1]);
    }
    for r in &extract.roads {
        if let Some(rect) = r.line.bounding_rect() {
            grow(rect.min().x, rect.min().y);
            grow(rect.max().x, rect.max().y);
        }
    }
    for bld in &extract.buildings {
        if let Some(rect) = bld.footprint.bounding_rect() {
            grow(rect.min().x, rect.min().y);
            grow(rect.max().x, rect.max().y);
        }
    }
    if !lo[0].is_finite() {
        (lo, hi) = ([0.0; 2], [0.0; 2]);
    }
    let margin = MARGIN_M;
    let (w, h) = (hi[0] - lo[0] + 2.0 * margin, hi[1] - lo[1] + 2.0 * margin);
    let mut cell = cell_m.max(0.1);
    while (w / cell).ceil() * (h / cell).ceil() > MAX_CELLS as f64 {
        cell *= 1.25;
    }
    Grid {
        origin: [lo[0] - margin, lo[1] - margin],
        cell_m: cell,
        nx: (w / cell).ceil().max(1.0) as usize,
        ny: (h / cell).ceil().max(1.0) as usize,
    }
}

/// Facade base colours: plaster, brick, stone, concrete, glass.
const FACADES: [[u8; 3]; 10] = [
    [205, 190, 160],
    [180, 95, 70],
    [150, 80, 60],
    [190, 185, 175],
    [160, 160, 155],
    [215, 205, 185],
    [120, 135, 150],
    [225, 200, 140],
    [170, 125, 95],
    [200, 175, 175],
];

/// Vehicle paints.
const CARS: [[u8; 3]; 7] = [
    [30, 30, 35],
    [200, 200, 205],
    [150, 20, 25],
    [30, 55, 120],
    [120, 120, 125],
    [230, 230, 225],
    [60, 90, 60],
];
