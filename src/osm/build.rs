//! Turning decoded blocks into typed features: node lookup, cutting ways at
//! missing nodes, multipolygon rings, and the coastline sea.

use geo::{Contains, Coord, LineString, MultiPolygon, Point, Polygon};
use rayon::prelude::*;

use super::coastline::sea_polygons;
use super::decode::{Block, NodeRec, RelRec, WayFeat};
use super::features::{Area, AreaClass, Building, Extract, IngestStats, Railway, Road, Tree};
use super::nodes::{self, NodeStore, sort_dedup_last};
use super::rings::{assemble_rings, signed_area2};
use crate::projection::{LocalFrame, Xy};

/// Where one way lives: its id and its place in the decoded blocks.
#[derive(Debug, Clone, Copy)]
struct WayLoc {
    id: i64,
    block: u32,
    idx: u32,
}

/// The ways of all blocks, deduplicated and sorted by id.
struct Ways<'a> {
    blocks: &'a [Block],
    locs: Vec<WayLoc>,
}

impl Ways<'_> {
    fn refs(&self, w: WayLoc) -> &[i64] {
        let b = &self.blocks[w.block as usize];
        let r = &b.ways[w.idx as usize];
        &b.refs[r.start as usize..(r.start + r.len) as usize]
    }

    fn feat(&self, w: WayLoc) -> &WayFeat {
        &self.blocks[w.block as usize].ways[w.idx as usize].feat
    }

    fn find(&self, id: i64) -> Option<WayLoc> {
        self.locs
            .binary_search_by_key(&id, |w| w.id)
            .ok()
            .map(|i| self.locs[i])
    }
}

/// Everything one way contributes.
#[derive(Default)]
struct WayOut {
    roads: Vec<Road>,
    building: Option<Building>,
    area: Option<Area>,
    railways: Vec<Railway>,
    coast: Vec<Vec<i64>>,
    missing: u64,
    drivable: bool,
    dropped: bool,
}

/// Builds the extract from the decoded blocks (header block first).
/// Returns `None` when the file holds no nodes.
pub fn build(mut blocks: Vec<Block>, bytes: u64) -> Option<Extract> {
    let mut stats = IngestStats {
        bytes,
        ..IngestStats::default()
    };
    let header_bbox = blocks.iter().find_map(|b| b.header_bbox);
    let mut all_nodes: Vec<NodeRec> =
        Vec::with_capacity(blocks.iter().map(|b| b.nodes.len()).sum());
    let mut trees: Vec<NodeRec> = Vec::new();
    let mut rels: Vec<RelRec> = Vec::new();
    let mut locs: Vec<WayLoc> = Vec::new();
    for (bi, b) in blocks.iter_mut().enumerate() {
        stats.elements_decoded += b.nodes.len() as u64 + b.ways.len() as u64 + b.relations_seen;
        stats.relations += b.relations_seen;
        all_nodes.append(&mut b.nodes);
        trees.append(&mut b.trees);
        rels.append(&mut b.relations);
        locs.extend(b.ways.iter().enumerate().map(|(i, w)| WayLoc {
            id: w.id,
            block: bi as u32,
            idx: i as u32,
        }));
    }
    stats.duplicates += sort_dedup_last(&mut all_nodes, |n| n.id);
    stats.duplicates += sort_dedup_last(&mut locs, |w| w.id);
    sort_dedup_last(&mut rels, |r| r.id);
    sort_dedup_last(&mut trees, |t| t.id);
    if all_nodes.is_empty() {
        return None;
    }
    stats.nodes = all_nodes.len() as u64;
    stats.ways = locs.len() as u64;
    let bbox = header_bbox.unwrap_or_else(|| nodes::extent(&all_nodes));
    let frame = LocalFrame::centred_on(bbox[0], bbox[1], bbox[2], bbox[3]);
    let store = NodeStore::new(all_nodes, &frame);
    let ways = Ways {
        blocks: &blocks,
        locs,
    };

    // Member ways of multipolygons are needed even when untagged.
    let mut member = vec![false; ways.locs.len()];
    for r in &rels {
        for &(wid, _) in &r.members {
            if let Ok(i) = ways.locs.binary_search_by_key(&wid, |w| w.id) {
                member[i] = true;
            }
        }
    }
    let outs: Vec<WayOut> = ways
        .locs
        .par_iter()
        .zip(member.par_iter())
        .map(|(&w, &m)| way_features(&ways, w, m, &store))
        .collect();

    let mut ex = Extract {
        frame,
        bbox,
        roads: Vec::new(),
        buildings: Vec::new(),
        areas: Vec::new(),
        railways: Vec::new(),
        trees: Vec::new(),
        stats: IngestStats::default(),
    };
    let mut coast = Vec::new();
    for o in outs {
        if o.missing > 0 {
            stats.ways_clipped += 1;
            stats.missing_node_refs += o.missing;
            if o.drivable {
                stats.drivable_ways_clipped += 1;
                stats.drivable_missing_node_refs += o.missing;
            }
        }
        stats.polygons_dropped += o.dropped as u64;
        if !o.coast.is_empty() {
            stats.coastline_ways += 1;
        }
        ex.roads.extend(o.roads);
        ex.buildings.extend(o.building);
        ex.areas.extend(o.area);
        ex.railways.extend(o.railways);
        coast.extend(o.coast);
    }

    let mps: Vec<(Option<MultiPolygon<f64>>, bool)> = rels
        .par_iter()
        .map(|r| multipolygon(&ways, r, &store))
        .collect();
    for (r, (mp, broken)) in rels.iter().zip(mps) {
        stats.broken_multipolygons += broken as u64;
        let Some(mp) = mp else { continue };
        if let Some(b) = r.building {
            ex.buildings.push(Building {
                osm_id: r.id,
                is_relation: true,
                height_m: b.height_m,
                levels: b.levels,
                footprint: mp.clone(),
            });
        }
        if let Some(class) = r.area {
            ex.areas.push(Area {
                osm_id: r.id,
                class,
                polygon: mp,
            });
        }
    }

    let (sea, problems) = sea(coast, &store, bbox, &frame);
    stats.coastline_problems = problems;
    ex.areas.extend(sea);
    ex.trees = trees
        .iter()
        .map(|t| Tree {
            xy: frame.to_xy(
                t.lat as f64 * nodes::DEG_PER_UNIT,
                t.lon as f64 * nodes::DEG_PER_UNIT,
            ),
        })
        .collect();
    ex.stats = stats;
    Some(ex)
}

/// Runs of consecutive refs present in the store, as node indices, and the
/// number of refs missing.
fn present_runs(refs: &[i64], store: &NodeStore) -> (Vec<Vec<(i64, usize)>>, u64) {
    let mut runs = Vec::new();
    let mut cur = Vec::with_capacity(refs.len());
    let mut missing = 0;
    for &id in refs {
        match store.find(id) {
            Some(i) => cur.push((id, i)),
            None => {
                missing += 1;
                if !cur.is_empty() {
                    runs.push(std::mem::take(&mut cur));
                }
            }
        }
    }
    if !cur.is_empty() {
        runs.push(cur);
    }
    (runs, missing)
}

fn line(run: &[(i64, usize)], store: &NodeStore) -> LineString<f64> {
    LineString(run.iter().map(|&(_, i)| coord(store.xy(i))).collect())
}

fn coord(p: Xy) -> Coord<f64> {
    Coord { x: p[0], y: p[1] }
}

/// A ring of points as a line string, counter-clockwise (`ccw`) or clockwise.
fn oriented(mut ring: Vec<Xy>, ccw: bool) -> LineString<f64> {
    if (signed_area2(&ring) > 0.0) != ccw {
        ring.reverse();
    }
    LineString(ring.into_iter().map(coord).collect())
}

fn way_features(ways: &Ways, w: WayLoc, member: bool, store: &NodeStore) -> WayOut {
    let feat = ways.feat(w);
    let used = feat.road.is_some()
        || feat.building.is_some()
        || feat.area.is_some()
        || feat.railway.is_some()
        || feat.coastline;
    let mut out = WayOut::default();
    if !used && !member {
        return out;
    }
    let refs = ways.refs(w);
    let (runs, missing) = present_runs(refs, store);
    out.missing = missing;
    if !used {
        return out;
    }
    if let Some(r) = feat.road {
        out.drivable = r.class.is_drivable();
        out.roads = runs
            .iter()
            .filter(|run| run.len() >= 2)
            .map(|run| Road {
                way_id: w.id,
                class: r.class,
                oneway: r.oneway,
                tunnel: r.tunnel,
                bridge: r.bridge,
                layer: r.layer,
                width_m: r.width_m,
                lanes: r.lanes,
                node_ids: run.iter().map(|&(id, _)| id).collect(),
                line: line(run, store),
            })
            .collect();
    }
    if let Some(rail) = &feat.railway {
        out.railways = runs
            .iter()
            .filter(|run| run.len() >= 2)
            .map(|run| Railway {
                way_id: w.id,
                kind: rail.kind.clone(),
                tunnel: rail.tunnel,
                bridge: rail.bridge,
                line: line(run, store),
            })
            .collect();
    }
    if feat.coastline {
        out.coast = runs
            .iter()
            .filter(|run| run.len() >= 2)
            .map(|run| run.iter().map(|&(id, _)| id).collect())
            .collect();
    }
    let closed = refs.len() >= 4 && refs.first() == refs.last();
    if closed && (feat.building.is_some() || feat.area.is_some()) {
        if missing > 0 {
            out.dropped = true;
        } else {
            let ring: Vec<Xy> = runs[0].iter().map(|&(_, i)| store.xy(i)).collect();
            let mp = MultiPolygon(vec![Polygon::new(oriented(ring, true), vec![])]);
            if let Some(b) = feat.building {
                out.building = Some(Building {
                    osm_id: w.id,
                    is_relation: false,
                    height_m: b.height_m,
                    levels: b.levels,
                    footprint: mp.clone(),
                });
            }
            if let Some(class) = feat.area {
                out.area = Some(Area {
                    osm_id: w.id,
                    class,
                    polygon: mp,
                });
            }
        }
    }
    out
}

/// The polygons of a multipolygon relation, and whether some ring could
/// not be closed (a missing member, or nodes missing from a member).
fn multipolygon(ways: &Ways, r: &RelRec, store: &NodeStore) -> (Option<MultiPolygon<f64>>, bool) {
    let mut broken = false;
    let mut pieces = [Vec::new(), Vec::new()]; // outer, inner
    for &(wid, inner) in &r.members {
        let Some(w) = ways.find(wid) else {
            broken = true;
            continue;
        };
        let (runs, missing) = present_runs(ways.refs(w), store);
        broken |= missing > 0;
        pieces[inner as usize].extend(
            runs.into_iter()
                .map(|run| run.into_iter().map(|(id, _)| id).collect::<Vec<i64>>()),
        );
    }
    let [outer, inner] = pieces.map(assemble_rings);
    broken |= outer.open > 0 || inner.open > 0;
    let ring_xy = |ring: &[i64]| -> Vec<Xy> {
        ring.iter()
            .map(|&id| store.xy(store.find(id).expect("runs hold present nodes")))
            .collect()
    };
    let mut polys: Vec<Polygon<f64>> = outer
        .rings
        .iter()
        .map(|r| Polygon::new(oriented(ring_xy(r), true), vec![]))
        .collect();
    if polys.is_empty() {
        return (None, true);
    }
    for ring in &inner.rings {
        let pts = ring_xy(ring);
        let p = Point::new(pts[0][0], pts[0][1]);
        if let Some(poly) = polys.iter_mut().find(|poly| poly.contains(&p)) {
            poly.interiors_push(oriented(pts, false));
        }
    }
    (Some(MultiPolygon(polys)), broken)
}

/// Joins directed coastline pieces end to start (never reversing: the
/// direction says where the land is).
fn join_directed(pieces: Vec<Vec<i64>>) -> Vec<Vec<i64>> {
    use std::collections::HashMap;
    let mut starts: HashMap<i64, Vec<usize>> = HashMap::new();
    let mut has_pred = vec![false; pieces.len()];
    for (i, p) in pieces.iter().enumerate() {
        starts.entry(p[0]).or_default().push(i);
    }
    for p in &pieces {
        if let Some(js) = starts.get(p.last().expect("len ≥ 2")) {
            for &j in js {
                has_pred[j] = true;
            }
        }
    }
    let mut used = vec![false; pieces.len()];
    let mut chains = Vec::new();
    // Chain heads first, then whatever is left (closed loops).
    let order: Vec<usize> = (0..pieces.len())
        .filter(|&i| !has_pred[i])
        .chain((0..pieces.len()).filter(|&i| has_pred[i]))
        .collect();
    for i in order {
        if used[i] {
            continue;
        }
        used[i] = true;
        let mut chain = pieces[i].clone();
        while chain.first() != chain.last() {
            let last = *chain.last().expect("len ≥ 2");
            let Some(j) = starts
                .get(&last)
                .and_then(|js| js.iter().copied().find(|&j| !used[j]))
            else {
                break;
            };
            used[j] = true;
            chain.extend_from_slice(&pieces[j][1..]);
        }
        chains.push(chain);
    }
    chains
}

/// The sea from coastline pieces, clipped to the bbox in degrees, then
/// projected; and the number of inconsistencies met.
fn sea(
    pieces: Vec<Vec<i64>>,
    store: &NodeStore,
    bbox: [f64; 4],
    frame: &LocalFrame,
) -> (Vec<Area>, u64) {
    if pieces.is_empty() {
        return (Vec::new(), 0);
    }
    let chains: Vec<Vec<[f64; 2]>> = join_directed(pieces)
        .iter()
        .map(|c| {
            c.iter()
                .map(|&id| store.lon_lat(store.find(id).expect("present")))
                .collect()
        })
        .collect();
    let rect = [bbox[1], bbox[0], bbox[3], bbox[2]];
    let sea = sea_polygons(&chains, rect);
    let project = |ls: &LineString<f64>| -> LineString<f64> {
        LineString(ls.0.iter().map(|c| coord(frame.to_xy(c.y, c.x))).collect())
    };
    let areas = sea
        .polygons
        .iter()
        .map(|p| Area {
            osm_id: 0,
            class: AreaClass::Water,
            polygon: MultiPolygon(vec![Polygon::new(
                project(p.exterior()),
                p.interiors().iter().map(project).collect(),
            )]),
        })
        .collect();
    (areas, sea.problems as u64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::osm::decode::{WayRec, way_feat};
    use crate::osm::tags::Tags;
    use geo::Area as _;

    fn node(id: i64, lat: f64, lon: f64) -> NodeRec {
        NodeRec {
            id,
            lat: (lat * 1e7).round() as i32,
            lon: (lon * 1e7).round() as i32,
        }
    }

    /// A hand-made extract: a header with a 0.01° box at (10°N, 20°E), the
    /// given nodes, and ways as (id, refs, tags).
    fn extract(
        nodes: Vec<NodeRec>,
        ways: &[(i64, &[i64], &[(&str, &str)])],
        rels: Vec<RelRec>,
    ) -> Extract {
        let header = Block {
            index: 0,
            header_bbox: Some([10.0, 20.0, 10.01, 20.01]),
            ..Block::default()
        };
        let mut data = Block {
            index: 1,
            nodes,
            relations: rels,
            ..Block::default()
        };
        for (id, refs, tags) in ways {
            let start = data.refs.len() as u32;
            data.refs.extend_from_slice(refs);
            data.ways.push(WayRec {
                id: *id,
                start,
                len: refs.len() as u32,
                feat: way_feat(&Tags::from_pairs(tags)),
            });
        }
        build(vec![header, data], 0).expect("has nodes")
    }

    fn square(first_id: i64, lat: f64, lon: f64, d: f64) -> Vec<NodeRec> {
        vec![
            node(first_id, lat, lon),
            node(first_id + 1, lat, lon + d),
            node(first_id + 2, lat + d, lon + d),
            node(first_id + 3, lat + d, lon),
        ]
    }

    #[test]
    fn a_way_is_cut_at_a_missing_node_not_dropped() {
        let nodes = vec![
            node(1, 10.001, 20.001),
            node(2, 10.002, 20.001),
            node(3, 10.004, 20.001),
            node(4, 10.005, 20.001),
        ];
        let ex = extract(
            nodes,
            &[(7, &[1, 2, 99, 3, 4], &[("highway", "residential")])],
            vec![],
        );
        assert_eq!(ex.roads.len(), 2);
        assert_eq!(ex.roads[0].node_ids, vec![1, 2]);
        assert_eq!(ex.roads[1].node_ids, vec![3, 4]);
        assert!(
            ex.roads
                .iter()
                .all(|r| r.way_id == 7 && r.line.0.len() == 2)
        );
        let s = &ex.stats;
        assert_eq!((s.ways_clipped, s.missing_node_refs), (1, 1));
        assert_eq!(
            (s.drivable_ways_clipped, s.drivable_missing_node_refs),
            (1, 1)
        );
        // 110.6 km per degree of latitude at 10°N: the second piece starts 0.003° (331.8 m) north.
        let y = ex.roads[1].line.0[0].y - ex.roads[0].line.0[0].y;
        assert!((y - 331.8).abs() < 0.5, "{y}");
    }

    #[test]
    fn multipolygon_from_untagged_members_with_an_inner_ring() {
        let mut nodes = square(10, 10.002, 20.002, 0.004);
        nodes.extend(square(20, 10.003, 20.003, 0.001));
        let none: &[(&str, &str)] = &[];
        let ways: &[(i64, &[i64], &[(&str, &str)])] = &[
            (1, &[10, 11, 12], none),
            (2, &[10, 13, 12], none),
            (3, &[20, 21, 22, 23, 20], none),
        ];
        let rel = RelRec {
            id: 5,
            building: Some(Default::default()),
            area: None,
            members: vec![(2, false), (3, true), (1, false)],
        };
        let ex = extract(nodes, ways, vec![rel]);
        assert_eq!(ex.buildings.len(), 1);
        let b = &ex.buildings[0];
        assert!(b.is_relation && b.osm_id == 5);
        let poly = &b.footprint.0[0];
        assert_eq!(poly.interiors().len(), 1);
        assert!(
            signed_area2(
                &poly
                    .exterior()
                    .0
                    .iter()
                    .map(|c| [c.x, c.y])
                    .collect::<Vec<_>>()
            ) > 0.0
        );
        assert!(
            signed_area2(
                &poly.interiors()[0]
                    .0
                    .iter()
                    .map(|c| [c.x, c.y])
                    .collect::<Vec<_>>()
            ) < 0.0
        );
        // 0.004° square minus a 0.001° square: 15/16 of the outer area.
        let outer = Polygon::new(poly.exterior().clone(), vec![]).unsigned_area();
        assert!((poly.unsigned_area() / outer - 15.0 / 16.0).abs() < 1e-3);
        assert_eq!(ex.stats.broken_multipolygons, 0);
    }

    #[test]
    fn coastline_water_lies_to_the_right() {
        // Northwards through the middle of the box, starting and ending outside it.
        let nodes = vec![
            node(1, 9.99, 20.005),
            node(2, 10.005, 20.005),
            node(3, 10.02, 20.005),
        ];
        let ex = extract(
            nodes,
            &[(1, &[1, 2, 3], &[("natural", "coastline")])],
            vec![],
        );
        let sea: Vec<&Area> = ex.areas.iter().filter(|a| a.osm_id == 0).collect();
        assert_eq!(sea.len(), 1);
        let east = ex.frame.to_xy(10.005, 20.008);
        let west = ex.frame.to_xy(10.005, 20.002);
        assert!(sea[0].polygon.contains(&Point::new(east[0], east[1])));
        assert!(!sea[0].polygon.contains(&Point::new(west[0], west[1])));
        assert_eq!(ex.stats.coastline_ways, 1);
    }

    #[test]
    fn directed_join_never_reverses() {
        let chains = join_directed(vec![vec![3, 4], vec![1, 2, 3], vec![9, 8], vec![5, 6, 5]]);
        assert!(chains.contains(&vec![1, 2, 3, 4]));
        assert!(chains.contains(&vec![9, 8]));
        assert!(chains.contains(&vec![5, 6, 5]));
        assert_eq!(chains.len(), 3);
    }
}
