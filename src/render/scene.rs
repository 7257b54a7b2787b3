//! The features of an extract prepared for drawing with one style: sorted
//! into draw order and indexed with R-trees, so that a tile touches only the
//! features near it.

use geo::{Area as _, MultiPolygon};
use rstar::primitives::{GeomWithData, Rectangle};
use rstar::{AABB, RTree};

use super::style::Style;
use crate::osm::Extract;
use crate::projection::Xy;

/// A bounding box entry: the item's position in its draw-ordered list.
type Entry = GeomWithData<Rectangle<[f64; 2]>, u32>;

/// How a road sits: in a tunnel, at ground level or on a bridge.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum RoadKind {
    /// Faded.
    Tunnel,
    /// Normal.
    Ground,
    /// With a bridge casing.
    Bridge,
}

/// A road ready to draw.
#[derive(Debug, Clone)]
pub struct SceneRoad {
    /// Draw level: the OSM `layer`, else −1 for tunnels, 1 for bridges, 0.
    pub level: i8,
    /// The style's `[[road]]` group.
    pub layer: u16,
    /// Tunnel, ground or bridge.
    pub kind: RoadKind,
    /// Distance along the way at `points[0]`, metres (a long way is
    /// stored as several consecutive pieces, each indexed on its own; dash
    /// patterns run on across them).
    pub start_m: f64,
    /// Points in the local frame.
    pub points: Vec<Xy>,
}

/// The most segments in one indexed piece of a road: a tile then projects
/// and clips only the pieces near it, not the whole of a long avenue.
const ROAD_PIECE_SEGMENTS: usize = 16;

/// The most length of one indexed piece of a road, metres.
const ROAD_PIECE_M: f64 = 60.0;

/// Cuts `points` into consecutive pieces (sharing their end points) of at
/// most [`ROAD_PIECE_SEGMENTS`] segments and about [`ROAD_PIECE_M`] metres,
/// each with its distance from the start.
fn pieces(points: &[Xy]) -> Vec<(f64, Vec<Xy>)> {
    let mut out = Vec::new();
    let (mut start, mut start_m, mut len) = (0, 0.0, 0.0);
    for i in 1..points.len() {
        let (a, b) = (points[i - 1], points[i]);
        len += ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        if i - start >= ROAD_PIECE_SEGMENTS
            || len - start_m >= ROAD_PIECE_M
            || i == points.len() - 1
        {
            out.push((start_m, points[start..=i].to_vec()));
            start = i;
            start_m = len;
        }
    }
    out
}

/// A polygon (with holes) ready to fill.
#[derive(Debug, Clone)]
pub struct ScenePolygon {
    /// The style's `[[area]]` layer (0 for buildings).
    pub layer: u16,
    /// Rings (outer and inner alike; filled even-odd) in the local frame.
    pub rings: Vec<Vec<Xy>>,
}

/// A railway ready to draw.
#[derive(Debug, Clone)]
pub struct SceneRailway {
    /// In a tunnel.
    pub tunnel: bool,
    /// Points in the local frame.
    pub points: Vec<Xy>,
}

/// Every drawable feature of an extract, in draw order, with indices.
pub struct Scene {
    /// Area polygons: by style layer, then largest first (small areas on top).
    pub areas: Vec<ScenePolygon>,
    /// Railway pieces.
    pub railways: Vec<SceneRailway>,
    /// Road pieces, sorted by (level, kind, layer), then along each way.
    pub roads: Vec<SceneRoad>,
    /// Building footprints.
    pub buildings: Vec<ScenePolygon>,
    area_index: RTree<Entry>,
    railway_index: RTree<Entry>,
    road_index: RTree<Entry>,
    building_index: RTree<Entry>,
}

fn bbox(points: impl Iterator<Item = Xy>) -> Option<Rectangle<[f64; 2]>> {
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for p in points {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo[0] <= hi[0]).then(|| Rectangle::from_corners(lo, hi))
}

fn index_of<T>(items: &[T], points: impl Fn(&T) -> Vec<Xy>) -> RTree<Entry> {
    let entries = items
        .iter()
        .enumerate()
        .filter_map(|(i, it)| bbox(points(it).into_iter()).map(|r| Entry::new(r, i as u32)))
        .collect();
    RTree::bulk_load(entries)
}

fn rings_of(mp: &MultiPolygon<f64>) -> Vec<Vec<Xy>> {
    let mut rings = Vec::new();
    for poly in mp {
        for ring in std::iter::once(poly.exterior()).chain(poly.interiors()) {
            let pts: Vec<Xy> = ring.coords().map(|c| [c.x, c.y]).collect();
            if pts.len() >= 3 {
                rings.push(pts);
            }
        }
    }
    rings
}

fn outer_points(p: &ScenePolygon) -> Vec<Xy> {
    p.rings.iter().flatten().copied().collect()
}

impl Scene {
    /// Prepares `extract` for drawing with `style`. Features of classes the
    /// style does not draw are left out.
    pub fn new(extract: &Extract, style: &Style) -> Scene {
        let mut areas: Vec<(u16, f64, usize, ScenePolygon)> = extract
            .areas
            .iter()
            .enumerate()
            .filter_map(|(i, a)| {
                let layer = style.area_layer_of(a.class)? as u16;
                let rings = rings_of(&a.polygon);
                (!rings.is_empty()).then(|| {
                    let size = a.polygon.unsigned_area();
                    (layer, size, i, ScenePolygon { layer, rings })
                })
            })
            .collect();
        // Largest first within a layer, so a small park inside a big one
        // stays visible; ties by input order keep the result deterministic.
        areas.sort_by(|a, b| {
            (a.0, b.1, a.2)
                .partial_cmp(&(b.0, a.1, b.2))
                .expect("finite areas")
        });
        let areas: Vec<ScenePolygon> = areas.into_iter().map(|a| a.3).collect();

        let mut roads: Vec<(usize, usize, SceneRoad)> = extract
            .roads
            .iter()
            .enumerate()
            .filter_map(|(i, r)| {
                let layer = style.road_layer_of(r.class)? as u16;
                let kind = if r.tunnel {
                    RoadKind::Tunnel
                } else if r.bridge {
                    RoadKind::Bridge
                } else {
                    RoadKind::Ground
                };
                let level = match (r.layer, kind) {
                    (0, RoadKind::Tunnel) => -1,
                    (0, RoadKind::Bridge) => 1,
                    (l, _) => l,
                };
                let points: Vec<Xy> = r.line.coords().map(|c| [c.x, c.y]).collect();
                (points.len() >= 2).then_some((i, layer, kind, level, points))
            })
            .flat_map(|(i, layer, kind, level, points)| {
                pieces(&points)
                    .into_iter()
                    .enumerate()
                    .map(move |(j, (start_m, points))| {
                        (
                            i,
                            j,
                            SceneRoad {
                                level,
                                layer,
                                kind,
                                start_m,
                                points,
                            },
                        )
                    })
            })
            .collect();
        roads.sort_by_key(|(i, j, r)| (r.level, r.kind, r.layer, *i, *j));
        let roads: Vec<SceneRoad> = roads.into_iter().map(|r| r.2).collect();

        let railways: Vec<SceneRailway> = if style.railway.is_some() {
            extract
                .railways
                .iter()
                .flat_map(|r| {
                    let points: Vec<Xy> = r.line.coords().map(|c| [c.x, c.y]).collect();
                    pieces(&points)
                        .into_iter()
                        .map(move |(_, points)| SceneRailway {
                            tunnel: r.tunnel,
                            points,
                        })
                })
                .collect()
        } else {
            Vec::new()
        };
        let buildings: Vec<ScenePolygon> = if style.building.is_some() {
            extract
                .buildings
                .iter()
                .map(|b| ScenePolygon {
                    layer: 0,
                    rings: rings_of(&b.footprint),
                })
                .filter(|b| !b.rings.is_empty())
                .collect()
        } else {
            Vec::new()
        };
        Scene {
            area_index: index_of(&areas, outer_points),
            railway_index: index_of(&railways, |r| r.points.clone()),
            road_index: index_of(&roads, |r| r.points.clone()),
            building_index: index_of(&buildings, outer_points),
            areas,
            railways,
            roads,
            buildings,
        }
    }

    /// Positions (in draw order) of the features whose bounding boxes meet
    /// the square of half-side `half` around `centre`, per kind: areas,
    /// railways, roads, buildings.
    pub fn query(&self, centre: Xy, half: f64, out: &mut Visible) {
        let env = AABB::from_corners(
            [centre[0] - half, centre[1] - half],
            [centre[0] + half, centre[1] + half],
        );
        let fill = |tree: &RTree<Entry>, v: &mut Vec<u32>| {
            v.clear();
            v.extend(tree.locate_in_envelope_intersecting(env).map(|e| e.data));
            // The tree's order is arbitrary; draw order is the list order.
            v.sort_unstable();
        };
        fill(&self.area_index, &mut out.areas);
        fill(&self.railway_index, &mut out.railways);
        fill(&self.road_index, &mut out.roads);
        fill(&self.building_index, &mut out.buildings);
    }
}

/// The features near one tile (reused between tiles to save allocations).
#[derive(Debug, Default, Clone)]
pub struct Visible {
    /// Positions into [`Scene::areas`].
    pub areas: Vec<u32>,
    /// Positions into [`Scene::railways`].
    pub railways: Vec<u32>,
    /// Positions into [`Scene::roads`].
    pub roads: Vec<u32>,
    /// Positions into [`Scene::buildings`].
    pub buildings: Vec<u32>,
}
