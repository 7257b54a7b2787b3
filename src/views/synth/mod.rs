//! The synthetic street view: equirectangular panoramas ray-cast through
//! the OSM scene, so that the whole pipeline runs, trains and is evaluated
//! anywhere, without StreetLearn.
//!
//! **A stand-in, not real imagery.** These panoramas are a testing and
//! teaching device. They show the cues the paper relies on (junctions and
//! gaps between buildings, parks, trees, water, building heights) because
//! they are drawn *from the map itself*: every facade, tree and patch of
//! grass is where OSM says it is, give or take the seeded disagreement
//! below. Real street view has none of that agreement for free: occlusion
//! by traffic and people, unmapped walls and fences, signage, shop fronts,
//! seasons, night, motion blur, and buildings whose height and appearance
//! OSM gets wrong or does not record. A model trained or scored on these
//! views says nothing about its accuracy on real imagery.
//!
//! # How they are made
//!
//! [`Scene::build`] rasterises the extract once onto a uniform grid (1 m
//! cells by default): a ground class per cell (road, pavement or
//! pedestrian area, grass/park/forest, water, other) and the solid standing
//! on it (buildings extruded to `height`, else `building:levels` × 3 m,
//! else a seeded 2–8 levels; tree canopies and trunks at `natural=tree`
//! and scattered through parks and forests; parked vehicles as boxes).
//! [`render_panorama`] is a 2.5-D column ray caster: per panorama column it
//! marches one ray from a camera 2.5 m above the road through the grid
//! (Amanatides–Woo), paints every solid it crosses front to back (faces lit
//! by a sun, windows every 3 m of height, roofs of low solids), then fills
//! the rows left open with the ground class where the ray meets the road
//! plane, or with sky. The panorama's centre column faces the location's
//! heading, exactly like StreetLearn's, and is cropped by
//! [`crate::views::crop`] like one.
//!
//! Domain randomisation, all seeded and order-independent: per scene, some
//! buildings missing (4%) or shifted by up to 1.5 m (15%), seeded facade
//! colours and default heights, vehicles at the kerbs, tree sizes; per
//! panorama, sun direction, overcast, exposure, white balance, sky colour
//! and pixel noise ([`Look::sample`]).
//!
//! Panoramas are rendered at 512 × 256 by default (`views.pano_width`): a
//! 128 px view of 100° needs ≈ 0.93 panorama px per degree at its centre,
//! and 512 px gives 1.42.

mod march;

pub mod raster;
pub mod render;
pub mod scene;
mod shade;

pub use render::{Camera, Look, render_panorama};
pub use scene::{Ground, Scene, SceneRandomness, Solid, SolidKind};

use image::RgbImage;

use super::ViewConfig;
use super::random::item_rng;
use crate::graph::Location;

/// The synthetic renderer's output version, part of the views stage's
/// fingerprint: bump it whenever a change alters any rendered pixel, so that
/// a resumed run never mixes shards of two renderers (2: the faster ray
/// caster, within one level of version 1's pixels).
pub const RENDERER_VERSION: u32 = 2;

/// Stream tag of the per-panorama look.
const STREAM_LOOK: u64 = 10;

/// Builds the scene of `extract` for the settings of `cfg` and `seed`.
pub fn scene_for(extract: &crate::osm::Extract, cfg: &ViewConfig, seed: u64) -> Scene {
    let rnd = if cfg.randomise {
        SceneRandomness::default()
    } else {
        SceneRandomness::NONE
    };
    Scene::build(extract, cfg.grid_m, seed, rnd)
}

/// The synthetic panorama of `location`, centred on its heading.
pub fn render_location(
    scene: &Scene,
    location: &Location,
    cfg: &ViewConfig,
    seed: u64,
) -> RgbImage {
    let look = if cfg.randomise {
        Look::sample(&mut item_rng(seed, STREAM_LOOK, location.id as u64))
    } else {
        Look::NEUTRAL
    };
    let camera = Camera {
        xy: [location.x, location.y],
        heading_deg: location.heading_deg as f64,
        height_m: cfg.camera_height_m,
        max_range_m: cfg.max_range_m,
    };
    render_panorama(scene, &camera, &look, cfg.pano_width)
}
