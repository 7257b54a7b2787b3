//! Drawing one heading-up tile of a [`Scene`] with tiny-skia.
//!
//! The tile is a square of `metres_across` metres of the local metric frame
//! (true scale, x east / y north), centred on the location and turned so the
//! heading points up.
//!
//! How this differs from the authors' tiles: they drew with Mapnik from a
//! PostGIS database, turning the map by changing its projection per tile so
//! the heading pointed up (the issue calls it a polar-projection trick; the
//! paper says only "map projection aligned with the GSV heading"). Their
//! scales are Web-Mercator z18/z19 tile widths, 152.87 m and 76.44 m at the
//! equator, so the ground a tile covers depends on that projection's scale
//! at the tile and can differ between its two axes. yah's pixels are square
//! metres of the ground, the same in every direction and at every latitude:
//! S1 is 152.87 m across on the ground, wherever the tile is.

use tiny_skia::{
    FillRule, LineCap, LineJoin, Paint, Path, PathBuilder, Pixmap, Stroke, StrokeDash, Transform,
};

use super::clip::{Px, Window};
use super::encode::{encode_rgb, pixmap_rgb};
use super::scene::{RoadKind, Scene, ScenePolygon, Visible};
use super::style::{Colour, Style};
use crate::projection::Xy;

/// Where a tile looks: centre, heading and ground width.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TileView {
    /// Centre in the local frame, metres.
    pub centre: Xy,
    /// The direction that points up, degrees clockwise from north.
    pub heading_deg: f64,
    /// Ground width of the tile, metres.
    pub metres_across: f64,
    /// Tile side, pixels.
    pub size_px: u32,
}

impl TileView {
    /// Pixels per metre.
    pub fn px_per_m(&self) -> f64 {
        self.size_px as f64 / self.metres_across
    }

    /// The pixel position (x right, y down; pixel centres at +0.5) of a
    /// point of the local frame.
    pub fn to_px(&self, p: Xy) -> Px {
        self.projector().to_px(p)
    }

    /// The map from the local frame to this tile's pixels, with its
    /// trigonometry done once.
    pub fn projector(&self) -> Projector {
        let (sin, cos) = self.heading_deg.to_radians().sin_cos();
        let k = self.px_per_m();
        Projector {
            centre: self.centre,
            sin_k: sin * k,
            cos_k: cos * k,
            half: self.size_px as f64 / 2.0,
        }
    }
}

/// Local frame → tile pixels for one [`TileView`].
#[derive(Debug, Clone, Copy)]
pub struct Projector {
    centre: Xy,
    sin_k: f64,
    cos_k: f64,
    half: f64,
}

impl Projector {
    /// The pixel position of a point of the local frame.
    #[inline]
    pub fn to_px(&self, p: Xy) -> Px {
        let d = [p[0] - self.centre[0], p[1] - self.centre[1]];
        // Forward (the heading) maps to up and its right-hand side to right.
        let ahead = d[0] * self.sin_k + d[1] * self.cos_k;
        let right = d[0] * self.cos_k - d[1] * self.sin_k;
        [self.half + right, self.half - ahead]
    }
}

/// Draws tiles of one scene in one style. Cheap to share between threads.
pub struct Renderer<'a> {
    scene: &'a Scene,
    style: &'a Style,
    margin_m: f64,
}

/// Scratch buffers reused from tile to tile on one thread.
#[derive(Default)]
pub struct Scratch {
    visible: Visible,
    ring: Vec<Px>,
    clipped: Vec<Px>,
    pixmap: Option<Pixmap>,
    rgb: Vec<u8>,
}

fn paint(c: Colour) -> Paint<'static> {
    let mut p = Paint::default();
    p.set_color(c.to_skia());
    p.anti_alias = true;
    p
}

fn stroke(width_px: f32, dash: Option<[f32; 2]>) -> Stroke {
    Stroke {
        width: width_px,
        line_cap: LineCap::Round,
        line_join: LineJoin::Round,
        dash: dash.and_then(|[on, off]| StrokeDash::new(vec![on, off], 0.0)),
        ..Stroke::default()
    }
}

impl<'a> Renderer<'a> {
    /// A renderer of `scene` (prepared with `style`).
    pub fn new(scene: &'a Scene, style: &'a Style) -> Renderer<'a> {
        let margin_m = style.max_width_m() as f64 + 1.0;
        Renderer {
            scene,
            style,
            margin_m,
        }
    }

    /// Draws the tile `view` into a new pixmap (opaque: the background
    /// covers it).
    pub fn render(&self, view: &TileView, scratch: &mut Scratch) -> Pixmap {
        let mut pm = Pixmap::new(view.size_px, view.size_px).expect("tile size is positive");
        self.render_into(view, scratch, &mut pm);
        pm
    }

    /// Draws the tile `view` and encodes it as an RGB PNG into `out`
    /// ([`super::encode::encode_rgb`]), reusing `scratch`'s pixmap and
    /// buffers: what the tiles stage and the benchmark call per tile.
    pub fn render_png(&self, view: &TileView, scratch: &mut Scratch, out: &mut Vec<u8>) {
        let mut pm = match scratch.pixmap.take() {
            Some(pm) if pm.width() == view.size_px && pm.height() == view.size_px => pm,
            _ => Pixmap::new(view.size_px, view.size_px).expect("tile size is positive"),
        };
        self.render_into(view, scratch, &mut pm);
        pixmap_rgb(&pm, &mut scratch.rgb);
        encode_rgb(&scratch.rgb, pm.width(), pm.height(), out);
        scratch.pixmap = Some(pm);
    }

    /// Draws the tile `view` into `pm` (which must be `size_px` square).
    pub fn render_into(&self, view: &TileView, scratch: &mut Scratch, pm: &mut Pixmap) {
        pm.fill(self.style.background.to_skia());
        let k = view.px_per_m();
        let proj = view.projector();
        // The tile's corners lie half a diagonal from its centre; widths and
        // outlines reach a little further.
        let half = view.metres_across * std::f64::consts::FRAC_1_SQRT_2 + self.margin_m;
        let mut vis = std::mem::take(&mut scratch.visible);
        self.scene.query(view.centre, half, &mut vis);
        let margin_px = (self.margin_m * k).ceil() + 2.0;
        let win = Window {
            lo: -margin_px,
            hi: view.size_px as f64 + margin_px,
        };

        for &i in &vis.areas {
            let a = &self.scene.areas[i as usize];
            let layer = &self.style.areas[a.layer as usize];
            let outline = layer.outline.map(|c| (c, layer.outline_width_m));
            self.fill_polygon(pm, view, &win, a, layer.fill, outline, scratch);
        }
        if let Some(rail) = &self.style.railway {
            for tunnel in [true, false] {
                let opacity = if tunnel { rail.tunnel_opacity } else { 1.0 };
                if opacity <= 0.0 {
                    continue;
                }
                let mut pb = PathBuilder::new();
                for &i in &vis.railways {
                    let r = &self.scene.railways[i as usize];
                    if r.tunnel == tunnel {
                        add_polyline(&mut pb, &proj, &win, &r.points);
                    }
                }
                if let Some(path) = pb.finish() {
                    let s = stroke((rail.width_m as f64 * k) as f32, None);
                    let p = paint(rail.colour.faded(opacity));
                    pm.stroke_path(&path, &p, &s, Transform::identity(), None);
                }
            }
        }
        self.draw_roads(pm, view, &win, &vis.roads);
        if let Some(b) = &self.style.building {
            let outline = b.outline.map(|c| (c, b.outline_width_m));
            for &i in &vis.buildings {
                let poly = &self.scene.buildings[i as usize];
                self.fill_polygon(pm, view, &win, poly, b.fill, outline, scratch);
            }
        }
        scratch.visible = vis;
    }

    /// Roads level by level; in each, every casing before any fill, so
    /// crossings of one level join seamlessly. One path per (kind, group)
    /// keeps the number of strokes small and translucent casings even.
    fn draw_roads(&self, pm: &mut Pixmap, view: &TileView, win: &Window, ids: &[u32]) {
        let k = view.px_per_m();
        let proj = view.projector();
        let roads = &self.scene.roads;
        let mut start = 0;
        while start < ids.len() {
            let level = roads[ids[start] as usize].level;
            let mut end = start;
            let mut groups: Vec<(RoadKind, u16, Path)> = Vec::new();
            while end < ids.len() && roads[ids[end] as usize].level == level {
                let first = &roads[ids[end] as usize];
                let (kind, layer) = (first.kind, first.layer);
                let mut pb = PathBuilder::new();
                while end < ids.len() {
                    let r = &roads[ids[end] as usize];
                    if r.level != level || r.kind != kind || r.layer != layer {
                        break;
                    }
                    add_polyline(&mut pb, &proj, win, &r.points);
                    end += 1;
                }
                if let Some(path) = pb.finish() {
                    groups.push((kind, layer, path));
                }
            }
            let lv = &self.style.levels;
            let opacity = |kind: RoadKind| {
                if kind == RoadKind::Tunnel {
                    lv.tunnel_opacity
                } else {
                    1.0
                }
            };
            for (kind, layer, path) in &groups {
                let rs = &self.style.roads[*layer as usize];
                let opacity = opacity(*kind);
                let casing = match (kind, rs.casing) {
                    (RoadKind::Bridge, Some(_)) => Some((
                        lv.bridge_casing,
                        rs.casing_width_m.max(rs.width_m) + lv.bridge_extra_m,
                    )),
                    (RoadKind::Bridge, None) if lv.bridge_extra_m > 0.0 => {
                        Some((lv.bridge_casing, rs.width_m + lv.bridge_extra_m))
                    }
                    (_, Some(c)) => Some((c, rs.casing_width_m)),
                    _ => None,
                };
                if let Some((c, w)) = casing
                    && opacity > 0.0
                {
                    let s = stroke((w as f64 * k) as f32, None);
                    pm.stroke_path(
                        path,
                        &paint(c.faded(opacity)),
                        &s,
                        Transform::identity(),
                        None,
                    );
                }
            }
            for (kind, layer, path) in &groups {
                let rs = &self.style.roads[*layer as usize];
                let opacity = opacity(*kind);
                if opacity <= 0.0 {
                    continue;
                }
                let dash = rs
                    .dash_m
                    .map(|[on, off]| [(on as f64 * k) as f32, (off as f64 * k) as f32]);
                let s = stroke((rs.width_m as f64 * k) as f32, dash);
                pm.stroke_path(
                    path,
                    &paint(rs.fill.faded(opacity)),
                    &s,
                    Transform::identity(),
                    None,
                );
            }
            start = end;
        }
    }

    /// Fills one polygon (even-odd, so its holes stay open) and outlines it.
    #[allow(clippy::too_many_arguments)]
    fn fill_polygon(
        &self,
        pm: &mut Pixmap,
        view: &TileView,
        win: &Window,
        poly: &ScenePolygon,
        fill: Colour,
        outline: Option<(Colour, f32)>,
        scratch: &mut Scratch,
    ) {
        let proj = view.projector();
        let mut pb = PathBuilder::new();
        for ring in &poly.rings {
            scratch.ring.clear();
            scratch.ring.extend(ring.iter().map(|&p| proj.to_px(p)));
            win.ring(&scratch.ring, &mut scratch.clipped);
            if scratch.clipped.len() < 3 {
                continue;
            }
            let p0 = scratch.clipped[0];
            pb.move_to(p0[0] as f32, p0[1] as f32);
            for p in &scratch.clipped[1..] {
                pb.line_to(p[0] as f32, p[1] as f32);
            }
            pb.close();
        }
        let Some(path) = pb.finish() else { return };
        // A ring clipped to a sliver along the window edge has no area.
        let b = path.bounds();
        if b.width() <= 0.0 || b.height() <= 0.0 {
            return;
        }
        pm.fill_path(
            &path,
            &paint(fill),
            FillRule::EvenOdd,
            Transform::identity(),
            None,
        );
        if let Some((c, w)) = outline
            && w > 0.0
        {
            let s = Stroke {
                width: (w as f64 * view.px_per_m()) as f32,
                ..Stroke::default()
            };
            pm.stroke_path(&path, &paint(c), &s, Transform::identity(), None);
        }
    }
}

/// Adds the parts of a polyline that fall inside `win` to `pb`, as
/// continuous sub-paths where consecutive segments stay inside.
fn add_polyline(pb: &mut PathBuilder, view: &Projector, win: &Window, points: &[Xy]) {
    let mut prev = view.to_px(points[0]);
    let mut open = false;
    for &p in &points[1..] {
        let cur = view.to_px(p);
        match win.segment(prev, cur) {
            Some((a, b)) => {
                if !open || a != prev {
                    pb.move_to(a[0] as f32, a[1] as f32);
                }
                pb.line_to(b[0] as f32, b[1] as f32);
                // The sub-path continues only if this segment ended inside.
                open = b == cur;
            }
            None => open = false,
        }
        prev = cur;
    }
}
