//! Drawing one heading-up tile of a [`Scene`] into a tiny-skia pixmap, with
//! yah's own rasterisers ([`super::fill`] for polygons, [`super::lines`] for
//! roads, railways and outlines).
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

use tiny_skia::Pixmap;

use super::clip::{Px, Window, ring_in_rect};
use super::encode::{encode_rgb, pixmap_rgb};
use super::fill::Filler;
use super::lines::{Dash, DashField, Field};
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

/// Scratch buffers reused from tile to tile on one thread, so that drawing
/// and encoding a tile allocates (almost) nothing.
#[derive(Default)]
pub struct Scratch {
    visible: Visible,
    local: Vec<Xy>,
    local_tmp: Vec<Xy>,
    ring: Vec<Px>,
    clipped: Vec<Px>,
    clip_tmp: Vec<Px>,
    pts: Vec<[f32; 2]>,
    filler: Filler,
    /// One distance field per road group of a level (and one for outlines).
    fields: Vec<Field>,
    dashes: Vec<DashField>,
    groups: Vec<(Look, usize)>,
    pixmap: Option<Pixmap>,
    rgb: Vec<u8>,
}

/// How one road group of one kind is drawn, in pixels.
#[derive(Debug, Clone, Copy)]
struct Look {
    /// Casing colour and half-width.
    casing: Option<(Colour, f32)>,
    /// Fill colour and half-width.
    fill: (Colour, f32),
    /// The fill's dashes.
    dash: Option<Dash>,
}

impl Look {
    /// How far from a segment its pixels are needed (distance field).
    fn reach(&self) -> f32 {
        let fill = if self.dash.is_some() {
            0.0
        } else {
            self.fill.1
        };
        self.casing.map_or(0.0, |c| c.1).max(fill) + 0.5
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
            let proj = view.projector();
            let half = (rail.width_m as f64 * k / 2.0) as f32;
            for tunnel in [true, false] {
                let opacity = if tunnel { rail.tunnel_opacity } else { 1.0 };
                if opacity <= 0.0 {
                    continue;
                }
                let field = field_at(&mut scratch.fields, 0, view.size_px);
                for &i in &vis.railways {
                    let r = &self.scene.railways[i as usize];
                    if r.tunnel == tunnel {
                        add_polyline(&proj, &win, &r.points, 0.0, |a, b, _, cap| {
                            field.segment(a, b, half + 0.5, cap)
                        });
                    }
                }
                if !field.is_empty() {
                    field.paint(pm, rail.colour.faded(opacity), half, None);
                }
            }
        }
        self.draw_roads(pm, view, &win, &vis.roads, scratch);
        if let Some(b) = &self.style.building {
            let outline = b.outline.map(|c| (c, b.outline_width_m));
            for &i in &vis.buildings {
                let poly = &self.scene.buildings[i as usize];
                self.fill_polygon(pm, view, &win, poly, b.fill, outline, scratch);
            }
        }
        scratch.visible = vis;
    }

    /// How road group `layer` of `kind` looks at `k` pixels per metre.
    fn look(&self, kind: RoadKind, layer: u16, k: f64) -> Option<Look> {
        let lv = &self.style.levels;
        let rs = &self.style.roads[layer as usize];
        let opacity = if kind == RoadKind::Tunnel {
            lv.tunnel_opacity
        } else {
            1.0
        };
        if opacity <= 0.0 {
            return None;
        }
        let half = |w: f32| (w as f64 * k / 2.0) as f32;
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
        Some(Look {
            casing: casing.map(|(c, w)| (c.faded(opacity), half(w))),
            fill: (rs.fill.faded(opacity), half(rs.width_m)),
            dash: rs.dash_m.map(|[on, off]| Dash {
                half: half(rs.width_m),
                on: (on as f64 * k) as f32,
                off: (off as f64 * k) as f32,
            }),
        })
    }

    /// Roads level by level; in each, every casing before any fill, so
    /// crossings of one level join seamlessly. Each (kind, group) is one
    /// distance field, i.e. the nonzero union of its roads' strokes, which
    /// keeps translucent casings even; its casing and fill both come from it.
    fn draw_roads(
        &self,
        pm: &mut Pixmap,
        view: &TileView,
        win: &Window,
        ids: &[u32],
        scratch: &mut Scratch,
    ) {
        let k = view.px_per_m();
        let proj = view.projector();
        let roads = &self.scene.roads;
        let mut start = 0;
        while start < ids.len() {
            let level = roads[ids[start] as usize].level;
            let mut end = start;
            scratch.groups.clear();
            while end < ids.len() && roads[ids[end] as usize].level == level {
                let first = &roads[ids[end] as usize];
                let (kind, layer) = (first.kind, first.layer);
                let look = self.look(kind, layer, k);
                let g = scratch.groups.len();
                let field = field_at(&mut scratch.fields, g, view.size_px);
                if scratch.dashes.len() <= g {
                    scratch.dashes.resize_with(g + 1, DashField::default);
                }
                let dashes = &mut scratch.dashes[g];
                dashes.reset(view.size_px as usize);
                while end < ids.len() {
                    let r = &roads[ids[end] as usize];
                    if r.level != level || r.kind != kind || r.layer != layer {
                        break;
                    }
                    end += 1;
                    let Some(look) = look else { continue };
                    let reach = look.reach();
                    let distance = look.casing.is_some() || look.dash.is_none();
                    let s0 = (r.start_m * k) as f32;
                    add_polyline(&proj, win, &r.points, s0, |a, b, s, cap| {
                        if distance {
                            field.segment(a, b, reach, cap);
                        }
                        if let Some(d) = look.dash {
                            dashes.segment(a, b, s, d);
                        }
                    });
                }
                if let Some(look) = look {
                    scratch.groups.push((look, g));
                }
            }
            for &(look, g) in &scratch.groups {
                if let Some((c, half)) = look.casing {
                    // Under an opaque solid fill of at least a pixel, only
                    // the casing's rim shows.
                    let (fill, fill_half) = look.fill;
                    let inner = (fill.a == 255 && look.dash.is_none() && fill_half > 0.5)
                        .then_some(fill_half - 0.5);
                    scratch.fields[g].paint(pm, c, half, inner);
                }
            }
            for &(look, g) in &scratch.groups {
                match look.dash {
                    Some(_) => scratch.dashes[g].paint(pm, look.fill.0),
                    None => scratch.fields[g].paint(pm, look.fill.0, look.fill.1, None),
                }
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
        let k = view.px_per_m();
        let size = view.size_px as f64;
        // Rings with many points (the sea, big parks) are first cut to a
        // square around the tile in the local frame, so that only the few
        // points near it are projected; the square holds the whole
        // (turned) clip window.
        let reach_m = (size / 2.0 - win.lo) / k * std::f64::consts::SQRT_2 + 1.0;
        let local_win = [
            view.centre[0] - reach_m,
            view.centre[1] - reach_m,
            view.centre[0] + reach_m,
            view.centre[1] + reach_m,
        ];
        let outline = outline.filter(|o| o.1 > 0.0);
        let half = outline.map_or(0.0, |o| (o.1 as f64 * k / 2.0) as f32);
        scratch.filler.ensure(view.size_px as usize);
        if outline.is_some() {
            field_at(&mut scratch.fields, 0, view.size_px);
        }
        let to_f32 = |p: &Px| [p[0] as f32, p[1] as f32];
        for ring in &poly.rings {
            let ring: &[Xy] = if ring.len() > 32 {
                ring_in_rect(ring, local_win, &mut scratch.local, &mut scratch.local_tmp);
                &scratch.local
            } else {
                ring
            };
            scratch.ring.clear();
            scratch.ring.extend(ring.iter().map(|&p| proj.to_px(p)));
            // The fill needs the ring within the tile; the outline, within
            // the (wider) window, so that it does not run along the tile's
            // border.
            ring_in_rect(
                &scratch.ring,
                [0.0, 0.0, size, size],
                &mut scratch.clipped,
                &mut scratch.clip_tmp,
            );
            if scratch.clipped.len() >= 3 {
                scratch.pts.clear();
                scratch.pts.extend(scratch.clipped.iter().map(to_f32));
                scratch.filler.ring(&scratch.pts);
            }
            if outline.is_some() {
                win.ring(&scratch.ring, &mut scratch.clipped, &mut scratch.clip_tmp);
                let field = &mut scratch.fields[0];
                let n = scratch.clipped.len();
                if n >= 2 {
                    for i in 0..n {
                        let (a, b) = (scratch.clipped[i], scratch.clipped[(i + 1) % n]);
                        // A closed ring: a segment starts at every corner.
                        field.segment(to_f32(&a), to_f32(&b), half + 0.5, false);
                    }
                }
            }
        }
        scratch.filler.paint(pm, fill);
        if let Some((c, _)) = outline
            && !scratch.fields[0].is_empty()
        {
            scratch.fields[0].paint(pm, c, half, None);
        }
    }
}

/// Field `g` of `fields`, emptied and sized for `size_px` square tiles.
fn field_at(fields: &mut Vec<Field>, g: usize, size_px: u32) -> &mut Field {
    if fields.len() <= g {
        fields.resize_with(g + 1, Field::default);
    }
    let f = &mut fields[g];
    f.reset(size_px as usize);
    f
}

/// Calls `seg(a, b, s, cap)` for the parts of a polyline (starting `s0`
/// pixels along its way) that fall inside `win`, in pixels; `s` is how far
/// along the way `a` is, and `cap` whether no further part starts at `b`.
fn add_polyline(
    view: &Projector,
    win: &Window,
    points: &[Xy],
    s0: f32,
    mut seg: impl FnMut([f32; 2], [f32; 2], f32, bool),
) {
    let mut prev = view.to_px(points[0]);
    let mut s = s0 as f64;
    let f = |p: Px| [p[0] as f32, p[1] as f32];
    let last = points.len() - 1;
    for (i, &p) in points[1..].iter().enumerate() {
        let cur = view.to_px(p);
        let len = ((cur[0] - prev[0]).powi(2) + (cur[1] - prev[1]).powi(2)).sqrt();
        if let Some((a, b)) = win.segment(prev, cur) {
            let into = ((a[0] - prev[0]).powi(2) + (a[1] - prev[1]).powi(2)).sqrt();
            // The next segment starts at `cur` (unclipped) unless this one
            // was cut short or is the last.
            let cap = b != cur || i + 1 == last;
            seg(f(a), f(b), (s + into) as f32, cap);
        }
        s += len;
        prev = cur;
    }
}
