//! The synthetic street view on the fixture street (see
//! `yah::views::fixture`): one heading convention (a building on the left
//! of the street is in the L view), the paper's cues, and determinism.

use image::RgbImage;
use yah::graph::Direction;
use yah::views::fixture::{location, street_extract};
use yah::views::synth::{Scene, render_location, scene_for};
use yah::views::{CropSpec, FourImage, Jitter, View, ViewConfig, four_image};

fn neutral() -> ViewConfig {
    ViewConfig {
        randomise: false,
        ..ViewConfig::default()
    }
}

fn four_at(scene: &Scene, cfg: &ViewConfig, x: f64, y: f64, heading: f32) -> FourImage {
    let pano = render_location(scene, &location(0, x, y, heading), cfg, 7);
    four_image(&pano, CropSpec::default(), Direction::Forward, Jitter::NONE)
}

/// Share of pixels of `v` in rows `rows` that satisfy `pred`.
fn share(v: &RgbImage, rows: std::ops::Range<u32>, pred: impl Fn([u8; 3]) -> bool) -> f64 {
    let n = rows.len() as f64 * v.width() as f64;
    let hits = rows
        .flat_map(|y| (0..v.width()).map(move |x| (x, y)))
        .filter(|&(x, y)| pred(v.get_pixel(x, y).0))
        .count();
    hits as f64 / n
}

fn green(p: [u8; 3]) -> bool {
    p[1] as i32 > p[0] as i32 + 20 && p[1] as i32 > p[2] as i32 + 15
}

/// Sky: blue dominant and bright (the neutral sky is (95..200, 140..215, 205..230)).
fn sky(p: [u8; 3]) -> bool {
    p[2] > 180 && p[2] as i32 > p[0] as i32 + 15
}

fn water(p: [u8; 3]) -> bool {
    p[2] as i32 > p[0] as i32 + 40 && p[2] < 170
}

#[test]
fn buildings_on_the_left_of_the_street_are_in_the_left_view() {
    let cfg = neutral();
    let scene = scene_for(&street_extract(), &cfg, 7);
    // Heading north at y = −30: buildings west (left), park east (right).
    let north = four_at(&scene, &cfg, 0.0, -30.0, 0.0);
    let upper = 10..60; // above the horizon, below the top of the facades
    assert!(
        share(north.view(View::Left), upper.clone(), sky) < 0.02,
        "L should be facade"
    );
    assert!(
        share(north.view(View::Right), 40..100, green) > 0.3,
        "R should be park"
    );
    assert!(share(north.view(View::Left), 40..100, green) < 0.05);
    // Heading south at the same place, the sides swap.
    let south = four_at(&scene, &cfg, 0.0, -30.0, 180.0);
    assert!(
        share(south.view(View::Left), 40..100, green) > 0.3,
        "L should be park"
    );
    assert!(
        share(south.view(View::Right), upper, sky) < 0.02,
        "R should be facade"
    );
}

#[test]
fn a_gap_between_buildings_shows_sky_on_its_side() {
    let cfg = neutral();
    let scene = scene_for(&street_extract(), &cfg, 7);
    let at_wall = four_at(&scene, &cfg, 0.0, -30.0, 0.0);
    let at_gap = four_at(&scene, &cfg, 0.0, 20.0, 0.0);
    let wall = share(at_wall.view(View::Left), 0..64, sky);
    let gap = share(at_gap.view(View::Left), 0..64, sky);
    assert!(
        gap > wall + 0.2,
        "sky above the horizon on the left: gap {gap:.2}, wall {wall:.2}"
    );
}

#[test]
fn water_and_building_heights_are_visible() {
    let cfg = neutral();
    let scene = scene_for(&street_extract(), &cfg, 7);
    // Water lies east of the street south of y = −150.
    let by_water = four_at(&scene, &cfg, 0.0, -200.0, 0.0);
    assert!(share(by_water.view(View::Right), 64..128, water) > 0.1);
    assert!(
        share(
            four_at(&scene, &cfg, 0.0, -30.0, 0.0).view(View::Right),
            64..128,
            water
        ) < 0.01
    );
    // Raising every building leaves less sky above the street ahead.
    let mut tall = street_extract();
    for b in &mut tall.buildings {
        b.height_m = Some(60.0);
    }
    let tall_scene = scene_for(&tall, &cfg, 7);
    let low = share(
        four_at(&scene, &cfg, 0.0, -30.0, 0.0).view(View::Front),
        0..64,
        sky,
    );
    let high = share(
        four_at(&tall_scene, &cfg, 0.0, -30.0, 0.0).view(View::Front),
        0..64,
        sky,
    );
    assert!(
        high + 0.1 < low,
        "sky ahead: 60 m buildings {high:.2}, mapped heights {low:.2}"
    );
}

#[test]
fn the_same_seed_gives_the_same_pixels_and_another_seed_another_look() {
    let cfg = ViewConfig::default();
    let l = location(3, 0.0, -30.0, 0.0);
    let a = render_location(&scene_for(&street_extract(), &cfg, 7), &l, &cfg, 7);
    let b = render_location(&scene_for(&street_extract(), &cfg, 7), &l, &cfg, 7);
    let c = render_location(&scene_for(&street_extract(), &cfg, 8), &l, &cfg, 8);
    assert_eq!(a.as_raw(), b.as_raw());
    assert_ne!(a.as_raw(), c.as_raw());
    assert_eq!(a.dimensions(), (512, 256));
}
