//! Sea polygons from `natural=coastline`, clipped to the extract's box.
//!
//! OSM draws coastline ways with the land on the LEFT and the water on the
//! right. Inside a rectangle, the sea is bounded by pieces of coastline and
//! pieces of the rectangle's border. Walking a coastline piece keeps the
//! water on the right; where it leaves the box, the walk continues clockwise
//! along the border (a clockwise ring has its inside on the right) to the
//! next place a piece enters, and so on until the ring closes. Closed
//! coastlines wholly inside the box are islands (counter-clockwise: land
//! inside) and become holes in the sea, or lagoons (clockwise) that are water
//! themselves. Pieces that stop inside the box, because the extract was cut
//! there, are extended straight to the nearest border.
//!
//! Works in any planar coordinates with x east and y north (yah uses degrees
//! of longitude and latitude, where the extract's box is an exact rectangle).

use geo::{Contains, Coord, LineString, Point, Polygon};

use super::rings::signed_area2;

/// An axis-aligned box `[xmin, ymin, xmax, ymax]`.
pub type Rect = [f64; 4];

/// Sea polygons (exterior counter-clockwise, holes clockwise) and the number
/// of coastline pieces that did not fit a consistent ring.
#[derive(Debug, Default)]
pub struct Sea {
    /// The water polygons.
    pub polygons: Vec<Polygon<f64>>,
    /// Inconsistencies met (wrongly oriented or crossing pieces).
    pub problems: usize,
}

/// A coastline piece inside the box, from border to border.
struct Run {
    points: Vec<[f64; 2]>,
    t_in: f64,
    t_out: f64,
}

/// Builds the sea inside `rect` from directed coastline chains (land left).
/// A chain whose first and last points coincide is closed.
pub fn sea_polygons(chains: &[Vec<[f64; 2]>], rect: Rect) -> Sea {
    let mut sea = Sea::default();
    let mut runs = Vec::new();
    let mut islands = Vec::new();
    for chain in chains {
        if chain.len() < 2 {
            continue;
        }
        let closed = chain.first() == chain.last();
        let inside = clip(chain, rect);
        if closed && inside.len() == 1 && inside[0].len() == chain.len() {
            // Wholly inside: an island (CCW) or a lagoon (CW).
            let ring = inside.into_iter().next().expect("one");
            if signed_area2(&ring) > 0.0 {
                islands.push(ring);
            } else {
                sea.polygons
                    .push(polygon(ring.into_iter().rev().collect(), vec![]));
            }
            continue;
        }
        let mut pieces = inside;
        if closed && pieces.len() > 1 && is_inside(chain[0], rect) {
            // The piece through the closing node was split in two: rejoin.
            let last = pieces.pop().expect("len > 1");
            let first = std::mem::take(&mut pieces[0]);
            pieces[0] = last.into_iter().chain(first.into_iter().skip(1)).collect();
        }
        for mut p in pieces {
            if p.len() < 2 {
                continue;
            }
            let (a, b) = (p[0], *p.last().expect("len ≥ 2"));
            let (ea, eb) = (nearest_border(a, rect), nearest_border(b, rect));
            if ea != a {
                p.insert(0, ea);
            }
            if eb != b {
                p.push(eb);
            }
            runs.push(Run {
                t_in: perimeter_t(ea, rect),
                t_out: perimeter_t(eb, rect),
                points: p,
            });
        }
    }
    let mut rings = walk(&runs, rect, &mut sea.problems);
    if runs.is_empty() && !islands.is_empty() {
        // Only islands: the whole box is sea around them.
        let [x0, y0, x1, y1] = rect;
        rings.push(vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]]);
    }
    let mut polys: Vec<(Polygon<f64>, Vec<LineString<f64>>)> = rings
        .into_iter()
        .filter(|r| r.len() >= 4 && signed_area2(r).abs() > 0.0)
        .map(|r| (polygon(r, vec![]), vec![]))
        .collect();
    for island in islands {
        let p = Point::new(island[0][0], island[0][1]);
        match polys.iter_mut().find(|(poly, _)| poly.contains(&p)) {
            Some((_, holes)) => holes.push(to_line(island.into_iter().rev().collect())),
            None => sea.problems += 1,
        }
    }
    sea.polygons.extend(
        polys
            .into_iter()
            .map(|(p, holes)| Polygon::new(p.into_inner().0, holes)),
    );
    sea
}

/// Joins runs and border stretches into closed clockwise rings, returned
/// counter-clockwise.
fn walk(runs: &[Run], rect: Rect, problems: &mut usize) -> Vec<Vec<[f64; 2]>> {
    let perimeter = 2.0 * ((rect[2] - rect[0]) + (rect[3] - rect[1]));
    let ahead = |from: f64, to: f64| (to - from).rem_euclid(perimeter);
    let mut used = vec![false; runs.len()];
    let mut rings = Vec::new();
    for start in 0..runs.len() {
        if used[start] {
            continue;
        }
        used[start] = true;
        let mut ring: Vec<[f64; 2]> = runs[start].points.clone();
        let mut cur = start;
        loop {
            let t = runs[cur].t_out;
            // The next entry clockwise along the border (the start included).
            let next = (0..runs.len())
                .filter(|&j| !used[j] || j == start)
                .min_by(|&a, &b| ahead(t, runs[a].t_in).total_cmp(&ahead(t, runs[b].t_in)))
                .expect("start is a candidate");
            let d = ahead(t, runs[next].t_in);
            ring.extend(corners_between(t, d, rect, perimeter));
            if next == start {
                ring.push(ring[0]);
                break;
            }
            used[next] = true;
            ring.extend_from_slice(&runs[next].points);
            cur = next;
        }
        if signed_area2(&ring) > 0.0 {
            // A clockwise walk must give a clockwise ring; otherwise the
            // pieces are inconsistent (e.g. a coastline drawn backwards).
            *problems += 1;
            continue;
        }
        ring.reverse();
        rings.push(ring);
    }
    rings
}

/// The box corners passed walking clockwise a distance `d` from `t`.
fn corners_between(t: f64, d: f64, rect: Rect, perimeter: f64) -> Vec<[f64; 2]> {
    let [x0, y0, x1, y1] = rect;
    let (w, h) = (x1 - x0, y1 - y0);
    let corners = [
        (0.0, [x0, y1]),
        (w, [x1, y1]),
        (w + h, [x1, y0]),
        (2.0 * w + h, [x0, y0]),
    ];
    let mut v: Vec<(f64, [f64; 2])> = corners
        .iter()
        .map(|&(ct, p)| ((ct - t).rem_euclid(perimeter), p))
        .filter(|&(a, _)| a > 0.0 && a < d)
        .collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    v.into_iter().map(|(_, p)| p).collect()
}

/// Position along the border, clockwise from the top-left corner.
fn perimeter_t(p: [f64; 2], rect: Rect) -> f64 {
    let [x0, y0, x1, y1] = rect;
    let (w, h) = (x1 - x0, y1 - y0);
    let d = [
        (y1 - p[1]).abs(),
        (x1 - p[0]).abs(),
        (p[1] - y0).abs(),
        (p[0] - x0).abs(),
    ];
    let edge = (0..4)
        .min_by(|&a, &b| d[a].total_cmp(&d[b]))
        .expect("4 edges");
    match edge {
        0 => p[0] - x0,
        1 => w + (y1 - p[1]),
        2 => w + h + (x1 - p[0]),
        _ => 2.0 * w + h + (p[1] - y0),
    }
}

/// The nearest point on the border (the point itself when on it).
fn nearest_border(p: [f64; 2], rect: Rect) -> [f64; 2] {
    let [x0, y0, x1, y1] = rect;
    let d = [y1 - p[1], x1 - p[0], p[1] - y0, p[0] - x0];
    let edge = (0..4)
        .min_by(|&a, &b| d[a].total_cmp(&d[b]))
        .expect("4 edges");
    if d[edge] <= 0.0 {
        return p;
    }
    match edge {
        0 => [p[0], y1],
        1 => [x1, p[1]],
        2 => [p[0], y0],
        _ => [x0, p[1]],
    }
}

fn is_inside(p: [f64; 2], rect: Rect) -> bool {
    p[0] >= rect[0] && p[0] <= rect[2] && p[1] >= rect[1] && p[1] <= rect[3]
}

/// The parts of a polyline inside the box (Liang–Barsky per segment).
pub fn clip(line: &[[f64; 2]], rect: Rect) -> Vec<Vec<[f64; 2]>> {
    let mut out: Vec<Vec<[f64; 2]>> = Vec::new();
    let mut cur: Vec<[f64; 2]> = Vec::new();
    for w in line.windows(2) {
        let (a, b) = (w[0], w[1]);
        match clip_segment(a, b, rect) {
            Some((t0, t1)) => {
                let pa = lerp(a, b, t0);
                let pb = lerp(a, b, t1);
                if cur.is_empty() {
                    cur.push(pa);
                }
                cur.push(pb);
                if t1 < 1.0 {
                    out.push(std::mem::take(&mut cur));
                }
            }
            None => {
                if !cur.is_empty() {
                    out.push(std::mem::take(&mut cur));
                }
            }
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out.retain(|p| p.len() >= 2);
    out
}

fn lerp(a: [f64; 2], b: [f64; 2], t: f64) -> [f64; 2] {
    if t <= 0.0 {
        a
    } else if t >= 1.0 {
        b
    } else {
        [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t]
    }
}

/// The parameter range of segment `a → b` inside the box, if any.
fn clip_segment(a: [f64; 2], b: [f64; 2], rect: Rect) -> Option<(f64, f64)> {
    crate::geometry::clip_segment(a, b, rect)
}

fn to_line(points: Vec<[f64; 2]>) -> LineString<f64> {
    LineString(points.into_iter().map(|[x, y]| Coord { x, y }).collect())
}

fn polygon(points: Vec<[f64; 2]>, holes: Vec<LineString<f64>>) -> Polygon<f64> {
    Polygon::new(to_line(points), holes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use geo::Area;

    const BOX: Rect = [0.0, 0.0, 10.0, 10.0];

    fn water_at(sea: &Sea, x: f64, y: f64) -> bool {
        sea.polygons.iter().any(|p| p.contains(&Point::new(x, y)))
    }

    /// A coastline running north along x = 5: land on its left (west),
    /// so the sea is the eastern half.
    #[test]
    fn water_is_on_the_right_of_a_coastline() {
        let sea = sea_polygons(&[vec![[5.0, -2.0], [5.0, 12.0]]], BOX);
        assert_eq!(sea.problems, 0);
        assert!(water_at(&sea, 8.0, 5.0));
        assert!(!water_at(&sea, 2.0, 5.0));
        let area: f64 = sea.polygons.iter().map(|p| p.unsigned_area()).sum();
        assert!((area - 50.0).abs() < 1e-9, "{area}");
        // Reversed, the sea is the western half.
        let sea = sea_polygons(&[vec![[5.0, 12.0], [5.0, -2.0]]], BOX);
        assert!(water_at(&sea, 2.0, 5.0) && !water_at(&sea, 8.0, 5.0));
    }

    /// Two rivers' banks (like the Hudson and East rivers around Manhattan):
    /// land in the middle, water on both sides, pieces stopping short of the box.
    #[test]
    fn two_banks_and_short_pieces() {
        let west = vec![[2.0, 9.5], [2.0, 0.5]]; // southwards: land east (left)
        let east = vec![[8.0, 0.5], [8.0, 9.5]]; // northwards: land west (left)
        let sea = sea_polygons(&[west, east], BOX);
        assert_eq!(sea.problems, 0);
        assert!(water_at(&sea, 1.0, 5.0) && water_at(&sea, 9.0, 5.0));
        assert!(!water_at(&sea, 5.0, 5.0));
    }

    /// An island (counter-clockwise coastline) in open water is a hole.
    #[test]
    fn island_is_a_hole() {
        let island = vec![[4.0, 4.0], [6.0, 4.0], [6.0, 6.0], [4.0, 6.0], [4.0, 4.0]];
        let sea = sea_polygons(&[island], BOX);
        assert_eq!(sea.polygons.len(), 1);
        assert!(water_at(&sea, 1.0, 1.0) && !water_at(&sea, 5.0, 5.0));
        assert!((sea.polygons[0].unsigned_area() - 96.0).abs() < 1e-9);
    }

    /// A bay: the coast enters and leaves through the same edge.
    #[test]
    fn bay_through_one_edge_and_corners() {
        // Enters at the bottom, loops, leaves at the bottom: land left (outside the loop).
        let bay = vec![[3.0, -1.0], [3.0, 5.0], [7.0, 5.0], [7.0, -1.0]];
        let sea = sea_polygons(&[bay], BOX);
        // Walking north then east then south, the right side is inside the loop.
        assert!(water_at(&sea, 5.0, 2.0));
        assert!(!water_at(&sea, 1.0, 8.0));
        // The reverse makes everything but the bay water, around three corners.
        let sea = sea_polygons(
            &[vec![[7.0, -1.0], [7.0, 5.0], [3.0, 5.0], [3.0, -1.0]]],
            BOX,
        );
        assert!(!water_at(&sea, 5.0, 2.0) && water_at(&sea, 1.0, 8.0) && water_at(&sea, 9.0, 1.0));
        let area: f64 = sea.polygons.iter().map(|p| p.unsigned_area()).sum();
        assert!((area - 80.0).abs() < 1e-9, "{area}");
    }

    #[test]
    fn clips_a_line_that_leaves_and_returns() {
        let parts = clip(
            &[
                [-1.0, 5.0],
                [5.0, 5.0],
                [5.0, 15.0],
                [6.0, 15.0],
                [6.0, 5.0],
            ],
            BOX,
        );
        assert_eq!(parts.len(), 2);
        assert_eq!(parts[0], vec![[0.0, 5.0], [5.0, 5.0], [5.0, 10.0]]);
        assert_eq!(parts[1], vec![[6.0, 10.0], [6.0, 5.0]]);
    }
}
