//! The synthetic street view on the fixture street: the heading convention
//! (left of the street is in the L view), the cues, and determinism.

use yah::graph::Direction;
use yah::views::fixture::{location, street_extract};
use yah::views::synth::{render_location, scene_for};
use yah::views::{CropSpec, Jitter, ViewConfig, four_image};

fn neutral() -> ViewConfig {
    ViewConfig {
        randomise: false,
        ..ViewConfig::default()
    }
}

#[test]
fn dump_for_eyes() {
    let Ok(dir) = std::env::var("YAH_VIEWS_DUMP") else {
        return;
    };
    let cfg = neutral();
    let scene = scene_for(&street_extract(), &cfg, 7);
    let l = location(0, 0.0, 0.0, 0.0);
    let pano = render_location(&scene, &l, &cfg, 7);
    pano.save(format!("{dir}/pano.png")).unwrap();
    let f = four_image(&pano, CropSpec::default(), Direction::Forward, Jitter::NONE);
    f.strip().save(format!("{dir}/strip.png")).unwrap();
    let cfg = ViewConfig::default();
    let scene = scene_for(&street_extract(), &cfg, 7);
    let pano = render_location(&scene, &l, &cfg, 7);
    pano.save(format!("{dir}/pano_rand.png")).unwrap();
}
