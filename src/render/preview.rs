//! A contact sheet of tiles, for looking at them.
//!
//! One row per location: S1 heading-up, S2 heading-up and S1 north-up. Each
//! tile gets an arrow at its centre along the direction of travel (up on the
//! heading-up tiles) and a north arrow in its top-left corner, so the
//! rotation can be checked by eye without any text.

use tiny_skia::{FillRule, Paint, PathBuilder, Pixmap, PixmapPaint, Transform};

use super::draw::{Renderer, Scratch, TileView};
use super::stage::TileSite;

const GAP: u32 = 4;

/// A filled arrow at `at` (pixels) pointing along `dir` (unit, pixels),
/// `len` long, black with a white rim.
fn arrow(pm: &mut Pixmap, at: [f32; 2], dir: [f32; 2], len: f32, rgb: [u8; 3]) {
    let n = [-dir[1], dir[0]];
    let tip = [at[0] + dir[0] * len / 2.0, at[1] + dir[1] * len / 2.0];
    let back = [at[0] - dir[0] * len / 2.0, at[1] - dir[1] * len / 2.0];
    let w = len / 3.0;
    let mut pb = PathBuilder::new();
    pb.move_to(tip[0], tip[1]);
    pb.line_to(back[0] + n[0] * w, back[1] + n[1] * w);
    pb.line_to(at[0] - dir[0] * len / 4.0, at[1] - dir[1] * len / 4.0);
    pb.line_to(back[0] - n[0] * w, back[1] - n[1] * w);
    pb.close();
    let path = pb.finish().expect("arrow has area");
    let mut p = Paint::default();
    p.set_color_rgba8(255, 255, 255, 255);
    let rim = tiny_skia::Stroke {
        width: 3.0,
        ..Default::default()
    };
    pm.stroke_path(&path, &p, &rim, Transform::identity(), None);
    p.set_color_rgba8(rgb[0], rgb[1], rgb[2], 255);
    pm.fill_path(&path, &p, FillRule::Winding, Transform::identity(), None);
}

/// Draws one annotated tile.
fn annotated(r: &Renderer, view: &TileView, travel_deg: f64, scratch: &mut Scratch) -> Pixmap {
    let mut pm = r.render(view, scratch);
    let s = view.size_px as f32;
    // Directions on screen of north and of travel, relative to the view.
    let screen = |deg: f64| {
        let a = (deg - view.heading_deg).to_radians();
        [a.sin() as f32, -a.cos() as f32]
    };
    arrow(
        &mut pm,
        [s / 2.0, s / 2.0],
        screen(travel_deg),
        18.0,
        [220, 0, 0],
    );
    arrow(&mut pm, [16.0, 16.0], screen(0.0), 20.0, [0, 0, 0]);
    pm
}

/// The contact sheet of `sites`: one row each, columns S1 heading-up,
/// S2 heading-up, S1 north-up.
pub fn contact_sheet(r: &Renderer, sites: &[TileSite], scales_m: [f64; 2], size_px: u32) -> Pixmap {
    let cols = 3;
    let w = cols * size_px + (cols + 1) * GAP;
    let h = sites.len() as u32 * (size_px + GAP) + GAP;
    let mut sheet = Pixmap::new(w, h.max(1)).expect("sheet size is positive");
    sheet.fill(tiny_skia::Color::from_rgba8(60, 60, 60, 255));
    let mut scratch = Scratch::default();
    for (row, site) in sites.iter().enumerate() {
        let heading = site.heading_deg as f64;
        let views = [
            (scales_m[0], heading),
            (scales_m[1], heading),
            (scales_m[0], 0.0),
        ];
        for (col, (m, up)) in views.into_iter().enumerate() {
            let view = TileView {
                centre: site.xy,
                heading_deg: up,
                metres_across: m,
                size_px,
            };
            let tile = annotated(r, &view, heading, &mut scratch);
            let x = GAP + col as u32 * (size_px + GAP);
            let y = GAP + row as u32 * (size_px + GAP);
            sheet.draw_pixmap(
                x as i32,
                y as i32,
                tile.as_ref(),
                &PixmapPaint::default(),
                Transform::identity(),
                None,
            );
        }
    }
    sheet
}
