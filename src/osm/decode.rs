//! Decoding one PBF blob into compact records, on a worker thread. Nothing
//! here depends on other blobs, so blobs decode in parallel in any order.

use std::io::Cursor;

use osmpbf::{BlobDecode, BlobReader, PrimitiveBlock, RelMemberType};

use super::features::AreaClass;
use super::frames::Frame;
use super::tags::{BuildingAttrs, KeyTable, RailAttrs, RoadAttrs, Tags};

/// A node position in 1e-7 degrees (the PBF default granularity).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NodeRec {
    /// OSM node id.
    pub id: i64,
    /// Latitude, 1e-7 degrees.
    pub lat: i32,
    /// Longitude, 1e-7 degrees.
    pub lon: i32,
}

/// What a way may become. A way may be several things at once (a closed
/// `highway=pedestrian` line that is also a square), or nothing but a
/// possible multipolygon member.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct WayFeat {
    /// A road line.
    pub road: Option<RoadAttrs>,
    /// A building footprint (when closed).
    pub building: Option<BuildingAttrs>,
    /// An area (when closed).
    pub area: Option<AreaClass>,
    /// A railway line.
    pub railway: Option<Box<RailAttrs>>,
    /// `natural=coastline`.
    pub coastline: bool,
}

/// A way: id, feature kinds, and a slice of its block's flat ref array.
#[derive(Debug, Clone)]
pub struct WayRec {
    /// OSM way id.
    pub id: i64,
    /// Start of the refs in [`Block::refs`].
    pub start: u32,
    /// Number of refs.
    pub len: u32,
    /// What it becomes.
    pub feat: WayFeat,
}

/// A multipolygon relation yah uses.
#[derive(Debug, Clone)]
pub struct RelRec {
    /// OSM relation id.
    pub id: i64,
    /// A building multipolygon.
    pub building: Option<BuildingAttrs>,
    /// An area multipolygon.
    pub area: Option<AreaClass>,
    /// Member ways: id and whether the role is `inner`.
    pub members: Vec<(i64, bool)>,
}

/// Everything decoded from one blob.
#[derive(Debug, Default)]
pub struct Block {
    /// Index of the blob in the file.
    pub index: usize,
    /// Header bbox `[min_lat, min_lon, max_lat, max_lon]` (header blob only).
    pub header_bbox: Option<[f64; 4]>,
    /// Every node, in block order.
    pub nodes: Vec<NodeRec>,
    /// `natural=tree` nodes.
    pub trees: Vec<NodeRec>,
    /// Every way.
    pub ways: Vec<WayRec>,
    /// The refs of all ways, back to back.
    pub refs: Vec<i64>,
    /// Multipolygon relations with a building or area class.
    pub relations: Vec<RelRec>,
    /// Relations of any kind decoded.
    pub relations_seen: u64,
}

/// Decodes one frame. Errors are osmpbf's message.
pub fn decode(frame: &Frame) -> Result<Block, String> {
    let mut reader = BlobReader::new(Cursor::new(frame.bytes.as_slice()));
    let blob = reader
        .next()
        .ok_or_else(|| "empty blob".to_string())?
        .map_err(|e| e.to_string())?;
    let mut block = Block {
        index: frame.index,
        ..Block::default()
    };
    match blob.decode().map_err(|e| e.to_string())? {
        BlobDecode::OsmHeader(h) => {
            for f in h.required_features() {
                if !matches!(f.as_str(), "OsmSchema-V0.6" | "DenseNodes") {
                    return Err(format!("unsupported required feature {f}"));
                }
            }
            block.header_bbox = h
                .bbox()
                .map(|b| [b.bottom.min(b.top), b.left, b.bottom.max(b.top), b.right]);
        }
        BlobDecode::OsmData(pb) => fill(&pb, &mut block),
        BlobDecode::Unknown(_) => {}
    }
    Ok(block)
}

fn fill(pb: &PrimitiveBlock, out: &mut Block) {
    let keys = KeyTable::new(pb.raw_stringtable());
    for group in pb.groups() {
        for n in group.dense_nodes() {
            let rec = NodeRec {
                id: n.id(),
                lat: n.decimicro_lat(),
                lon: n.decimicro_lon(),
            };
            out.nodes.push(rec);
            let mut raw = n.raw_tags().peekable();
            if raw.peek().is_some() && keys.tags(raw.map(|(k, v)| (k as u32, v as u32))).is_tree() {
                out.trees.push(rec);
            }
        }
        for n in group.nodes() {
            let rec = NodeRec {
                id: n.id(),
                lat: n.decimicro_lat(),
                lon: n.decimicro_lon(),
            };
            out.nodes.push(rec);
            if keys.tags(n.raw_tags()).is_tree() {
                out.trees.push(rec);
            }
        }
        for w in group.ways() {
            let t = keys.tags(w.raw_tags());
            let start = out.refs.len() as u32;
            out.refs.extend(w.refs());
            let len = out.refs.len() as u32 - start;
            out.ways.push(WayRec {
                id: w.id(),
                start,
                len,
                feat: way_feat(&t),
            });
        }
        for r in group.relations() {
            out.relations_seen += 1;
            let t = keys.tags(r.raw_tags());
            if !t.is_multipolygon() {
                continue;
            }
            let (building, area) = (t.building(), t.area_class());
            if building.is_none() && area.is_none() {
                continue;
            }
            let members = r
                .members()
                .filter(|m| m.member_type == RelMemberType::Way)
                .map(|m| (m.member_id, keys.string(m.role_sid as usize) == b"inner"))
                .collect();
            out.relations.push(RelRec {
                id: r.id(),
                building,
                area,
                members,
            });
        }
    }
}

/// What a way's tags make of it.
pub fn way_feat(t: &Tags) -> WayFeat {
    let area = t.area_class();
    let mut road = t.road();
    // A pedestrian square (highway=pedestrian, area=yes) is an area, not a line.
    if area == Some(AreaClass::Pedestrian) && t.get(super::tags::Key::Area) == Some(b"yes") {
        road = None;
    }
    WayFeat {
        road,
        building: t.building(),
        area: if t.area_no() { None } else { area },
        railway: t.railway().map(Box::new),
        coastline: t.is_coastline(),
    }
}
