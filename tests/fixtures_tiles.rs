//! Re-renders a handful of Helsinki tiles (data/Helsinki.osm.pbf, fixed
//! points and headings) and compares them with the expected images in
//! `fixtures/tiles/`. `make fixtures` (YAH_WRITE_FIXTURES=1) rewrites them
//! on purpose, after a deliberate change of the renderer or the styles.

use std::path::{Path, PathBuf};

use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::{ImageEncoder, RgbImage};
use yah::render::encode::to_rgb;
use yah::render::{Renderer, Scene, Scratch, Style, TileView};

/// (name, style, lat, lon, heading, metres across).
const CASES: [(&str, &str, f64, f64, f64, f64); 4] = [
    // Esplanadi, looking east along the park.
    (
        "esplanadi_s1_h78",
        "carto",
        60.16766,
        24.94760,
        78.0,
        152.87,
    ),
    // Senate Square, north-up, close.
    ("senate_s2_h0", "carto", 60.16940, 24.95210, 0.0, 76.44),
    // Mannerheimintie by the station, an odd heading.
    (
        "mannerheimintie_s1_h203",
        "carto",
        60.17100,
        24.93980,
        203.0,
        152.87,
    ),
    // Kaisaniemi park edge, class masks.
    (
        "kaisaniemi_s2_h301_semantic",
        "semantic",
        60.17380,
        24.94630,
        301.0,
        76.44,
    ),
];

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn write_png(path: &Path, img: &RgbImage) {
    let mut bytes = Vec::new();
    // Best compression: these files are committed.
    PngEncoder::new_with_quality(&mut bytes, CompressionType::Best, FilterType::Adaptive)
        .write_image(
            img.as_raw(),
            img.width(),
            img.height(),
            image::ExtendedColorType::Rgb8,
        )
        .unwrap();
    yah::store::write_bytes_atomic(path, &bytes).unwrap();
}

#[test]
fn helsinki_tiles_match_the_committed_fixtures() {
    let pbf = root().join("data/Helsinki.osm.pbf");
    if !pbf.exists() {
        assert!(
            std::env::var("CI").as_deref() != Ok("true"),
            "{} missing: run `make data/Helsinki.osm.pbf`",
            pbf.display()
        );
        eprintln!(
            "WARNING: {} missing (run `make data/Helsinki.osm.pbf`); skipping the tile fixtures",
            pbf.display()
        );
        return;
    }
    let write = std::env::var("YAH_WRITE_FIXTURES").as_deref() == Ok("1");
    let extract = yah::osm::read_extract(&pbf).unwrap();
    let dir: PathBuf = root().join("fixtures/tiles");
    let mut failures = Vec::new();
    for style_name in ["carto", "semantic"] {
        let (style, _) = Style::load(&root().join(format!("styles/{style_name}.toml"))).unwrap();
        let scene = Scene::new(&extract, &style);
        let r = Renderer::new(&scene, &style);
        for (name, s, lat, lon, heading, m) in CASES {
            if s != style_name {
                continue;
            }
            let view = TileView {
                centre: extract.frame.to_xy(lat, lon),
                heading_deg: heading,
                metres_across: m,
                size_px: 256,
            };
            let ours = to_rgb(&r.render(&view, &mut Scratch::default()));
            let path = dir.join(format!("{name}.png"));
            if write {
                write_png(&path, &ours);
                continue;
            }
            let expected = image::open(&path)
                .unwrap_or_else(|e| {
                    panic!("{}: {e}; run `make fixtures` to create it", path.display())
                })
                .to_rgb8();
            let diffs: Vec<u32> = ours
                .as_raw()
                .iter()
                .zip(expected.as_raw())
                .map(|(a, b)| (*a as i32 - *b as i32).unsigned_abs())
                .collect();
            let mean = diffs.iter().map(|&d| d as f64).sum::<f64>() / diffs.len() as f64;
            let off = diffs.iter().filter(|&&d| d > 32).count() as f64 / diffs.len() as f64;
            // A small tolerance: anti-aliasing may move with float rounding.
            if mean > 0.5 || off > 0.005 {
                failures.push(format!(
                    "{}: mean |diff| {mean:.3}, {:.2}% channels off by > 32",
                    path.display(),
                    off * 100.0
                ));
            }
            // The fixture must show something: not a blank background tile.
            let bg = [style.background.r, style.background.g, style.background.b];
            let covered = ours.pixels().filter(|p| p.0 != bg).count();
            assert!(
                covered > 256 * 256 / 4,
                "{name}: only {covered} drawn pixels"
            );
        }
    }
    assert!(
        failures.is_empty(),
        "tiles differ from fixtures (if the change is deliberate, run `make fixtures`):\n{}",
        failures.join("\n")
    );
}
