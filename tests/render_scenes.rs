//! Golden-geometry tests of the tile renderer on tiny hand-made scenes.
//!
//! The semantic style draws flat colours on black, so the pixels of each
//! class can be found exactly.

use std::path::Path;

use geo::{LineString, MultiPolygon, Polygon};
use yah::osm::{Area, AreaClass, Building, Extract, IngestStats, Oneway, Road, RoadClass};
use yah::projection::LocalFrame;
use yah::render::encode::{pixmap_png, rotate_180, to_rgb};
use yah::render::{Renderer, Scene, Scratch, Style, TileView};

const S1: f64 = 152.87;
const S2: f64 = 76.44;

fn style(name: &str) -> Style {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("styles")
        .join(name);
    Style::load(&p).unwrap_or_else(|e| panic!("{e}")).0
}

fn empty() -> Extract {
    Extract {
        frame: LocalFrame::new(60.17, 24.94),
        bbox: [60.16, 24.93, 60.18, 24.95],
        roads: vec![],
        buildings: vec![],
        areas: vec![],
        railways: vec![],
        trees: vec![],
        stats: IngestStats::default(),
    }
}

fn square(cx: f64, cy: f64, half: f64) -> MultiPolygon<f64> {
    let ring = LineString::from(vec![
        (cx - half, cy - half),
        (cx + half, cy - half),
        (cx + half, cy + half),
        (cx - half, cy + half),
        (cx - half, cy - half),
    ]);
    MultiPolygon(vec![Polygon::new(ring, vec![])])
}

fn road(class: RoadClass, points: &[(f64, f64)]) -> Road {
    Road {
        way_id: 1,
        class,
        oneway: Oneway::No,
        tunnel: false,
        bridge: false,
        layer: 0,
        width_m: None,
        lanes: None,
        node_ids: (0..points.len() as i64).collect(),
        line: LineString::from(points.to_vec()),
    }
}

fn view(centre: [f64; 2], heading_deg: f64, metres_across: f64) -> TileView {
    TileView {
        centre,
        heading_deg,
        metres_across,
        size_px: 256,
    }
}

fn render(extract: &Extract, style: &Style, v: &TileView) -> image::RgbImage {
    let scene = Scene::new(extract, style);
    let r = Renderer::new(&scene, style);
    to_rgb(&r.render(v, &mut Scratch::default()))
}

/// Coverage-weighted centroid of the pixels close to `rgb`.
fn centroid(img: &image::RgbImage, rgb: [u8; 3]) -> (f64, f64, f64) {
    let (mut sx, mut sy, mut sw) = (0.0, 0.0, 0.0);
    for (x, y, p) in img.enumerate_pixels() {
        let d: i32 = (0..3).map(|k| (p[k] as i32 - rgb[k] as i32).abs()).sum();
        if d < 12 {
            sx += x as f64 + 0.5;
            sy += y as f64 + 0.5;
            sw += 1.0;
        }
    }
    (sx / sw, sy / sw, sw)
}

#[test]
fn building_at_known_offset_lands_on_expected_pixels_for_four_headings() {
    // A 10 m square building 20 m east and 30 m north of the tile centre.
    let mut e = empty();
    e.buildings.push(Building {
        osm_id: 7,
        is_relation: false,
        height_m: None,
        levels: None,
        footprint: square(20.0, 30.0, 5.0),
    });
    let st = style("semantic.toml");
    let k = 256.0 / S1;
    // (heading, expected pixel of the building's centre), worked out by hand:
    // heading 0 north is up; 90 east is up (north left); 180 south is up;
    // 270 west is up (north right).
    let cases = [
        (0.0, (128.0 + 20.0 * k, 128.0 - 30.0 * k)),
        (90.0, (128.0 - 30.0 * k, 128.0 - 20.0 * k)),
        (180.0, (128.0 - 20.0 * k, 128.0 + 30.0 * k)),
        (270.0, (128.0 + 30.0 * k, 128.0 + 20.0 * k)),
    ];
    for (h, (ex, ey)) in cases {
        let img = render(&e, &st, &view([0.0, 0.0], h, S1));
        let (x, y, n) = centroid(&img, [0x80, 0x80, 0x80]);
        // 10 m × 10 m at 1.675 px/m is 280.4 px: the fully covered pixels
        // are a 15 or 16 px square, and the coverage of all of them (grey
        // 0x80 on black, anti-aliased edges darker) adds up to the area.
        assert!((220.0..=256.0).contains(&n), "heading {h}: {n} px");
        let area: f64 = img.pixels().map(|p| p[0] as f64 / 128.0).sum();
        let exact = (10.0 * k) * (10.0 * k);
        assert!(
            (area - exact).abs() < 0.01 * exact,
            "heading {h}: area {area:.1} px, expected {exact:.1}"
        );
        assert!(
            (x - ex).abs() <= 1.0 && (y - ey).abs() <= 1.0,
            "heading {h}: centre at ({x:.2}, {y:.2}), expected ({ex:.2}, {ey:.2})"
        );
    }
}

/// Extent of the white pixels along the unit direction `d` (pixels).
fn extent_along(img: &image::RgbImage, d: (f64, f64)) -> f64 {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (x, y, p) in img.enumerate_pixels() {
        // Count pixels at least half covered (anti-aliased edge).
        if p[0] >= 128 && p[1] >= 128 && p[2] >= 128 {
            let t = (x as f64 + 0.5) * d.0 + (y as f64 + 0.5) * d.1;
            lo = lo.min(t - 0.5);
            hi = hi.max(t + 0.5);
        }
    }
    hi - lo
}

#[test]
fn hundred_metre_road_spans_expected_pixels_at_both_scales() {
    let st = style("semantic.toml");
    let mut e = empty();
    e.roads
        .push(road(RoadClass::Residential, &[(-50.0, 0.0), (50.0, 0.0)]));
    let w = st.roads[st.road_layer_of(RoadClass::Residential).unwrap()].width_m as f64;
    // S1: heading north, so the east-west road is horizontal; round caps
    // add half a width at each end.
    let img = render(&e, &st, &view([0.0, 0.0], 0.0, S1));
    let k1 = 256.0 / S1;
    let len = extent_along(&img, (1.0, 0.0));
    assert!(
        (len - (100.0 + w) * k1).abs() <= 1.5,
        "S1 length {len}, expected {}",
        (100.0 + w) * k1
    );
    let across = extent_along(&img, (0.0, 1.0));
    assert!((across - w * k1).abs() <= 1.5, "S1 width {across}");
    // S2 is 76.44 m across: a 100 m road fits only along the diagonal
    // (108 m), so look with heading 45°, where the road runs corner to corner.
    let img = render(&e, &st, &view([0.0, 0.0], 45.0, S2));
    let k2 = 256.0 / S2;
    let diag = std::f64::consts::FRAC_1_SQRT_2;
    let len = extent_along(&img, (diag, -diag));
    assert!(
        (len - (100.0 + w) * k2).abs() <= 2.0,
        "S2 length {len}, expected {}",
        (100.0 + w) * k2
    );
    let across = extent_along(&img, (diag, diag));
    assert!((across - w * k2).abs() <= 2.0, "S2 width {across}");
}

#[test]
fn empty_area_gives_background_tile() {
    for name in ["carto.toml", "semantic.toml"] {
        let st = style(name);
        let img = render(&empty(), &st, &view([5000.0, -3000.0], 33.0, S1));
        let bg = [st.background.r, st.background.g, st.background.b];
        assert!(img.pixels().all(|p| p.0 == bg), "{name}");
    }
}

#[test]
fn overlapping_parks_do_not_cancel() {
    let st = style("semantic.toml");
    let mut e = empty();
    for (i, cx) in [-10.0, 10.0].into_iter().enumerate() {
        e.areas.push(Area {
            osm_id: i as i64,
            class: AreaClass::Park,
            polygon: square(cx, 0.0, 20.0),
        });
    }
    let img = render(&e, &st, &view([0.0, 0.0], 0.0, S1));
    // The centre lies in both parks: it must be green, not background.
    assert_eq!(img.get_pixel(128, 128).0, [0, 0xc0, 0]);
}

#[test]
fn reverse_direction_is_the_tile_turned_180_and_pixels_repeat() {
    let st = style("carto.toml");
    let mut e = empty();
    e.roads.push(road(
        RoadClass::Primary,
        &[(-80.0, -20.0), (0.0, 5.0), (90.0, 40.0)],
    ));
    e.roads
        .push(road(RoadClass::Path, &[(-30.0, 60.0), (30.0, -60.0)]));
    e.buildings.push(Building {
        osm_id: 1,
        is_relation: false,
        height_m: None,
        levels: None,
        footprint: square(25.0, -20.0, 8.0),
    });
    e.areas.push(Area {
        osm_id: 2,
        class: AreaClass::Water,
        polygon: square(-40.0, 30.0, 25.0),
    });
    let scene = Scene::new(&e, &st);
    let r = Renderer::new(&scene, &st);
    let mut s = Scratch::default();
    for h in [0.0, 37.5, 123.0] {
        let fwd = r.render(&view([3.0, 2.0], h, S1), &mut s);
        let again = r.render(&view([3.0, 2.0], h, S1), &mut s);
        assert_eq!(pixmap_png(&fwd), pixmap_png(&again), "identical inputs");
        // Scratch buffers carry nothing from one tile to the next: after
        // other tiles (another scale, another place), with fresh buffers,
        // and through render_png, the pixels are the same.
        r.render(&view([40.0, -10.0], h + 10.0, S2), &mut s);
        let fresh = r.render(&view([3.0, 2.0], h, S1), &mut Scratch::default());
        let reused = r.render(&view([3.0, 2.0], h, S1), &mut s);
        assert_eq!(fresh.data(), reused.data(), "scratch history");
        let mut png = Vec::new();
        r.render_png(&view([3.0, 2.0], h, S1), &mut s, &mut png);
        assert_eq!(png, pixmap_png(&fwd), "render_png");
        let back = to_rgb(&r.render(&view([3.0, 2.0], h + 180.0, S1), &mut s));
        let turned = rotate_180(&to_rgb(&fwd));
        let diff: u64 = back
            .as_raw()
            .iter()
            .zip(turned.as_raw())
            .map(|(a, b)| (*a as i32 - *b as i32).unsigned_abs() as u64)
            .sum();
        let mean = diff as f64 / back.as_raw().len() as f64;
        // Dashes restart at the clip edge, so allow a little.
        assert!(mean < 0.5, "heading {h}: mean |diff| {mean}");
    }
}
