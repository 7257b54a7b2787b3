//! Typed map features: what the later stages need of an OSM extract, in the
//! extract's local metric frame (see [`crate::projection`]).

use geo::{LineString, MultiPolygon};
use serde::{Deserialize, Serialize};

use crate::projection::LocalFrame;

/// OSM `highway=*` classes that yah distinguishes. The drivable ones carry
/// locations; the others are drawn on tiles only.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RoadClass {
    /// `motorway`
    Motorway,
    /// `motorway_link`
    MotorwayLink,
    /// `trunk`
    Trunk,
    /// `trunk_link`
    TrunkLink,
    /// `primary`
    Primary,
    /// `primary_link`
    PrimaryLink,
    /// `secondary`
    Secondary,
    /// `secondary_link`
    SecondaryLink,
    /// `tertiary`
    Tertiary,
    /// `tertiary_link`
    TertiaryLink,
    /// `residential`
    Residential,
    /// `unclassified`
    Unclassified,
    /// `service`
    Service,
    /// `living_street`
    LivingStreet,
    /// `pedestrian` (as a line)
    Pedestrian,
    /// `footway`, `path`, `steps`, `cycleway`, `bridleway`, `track` and the like.
    Path,
}

impl RoadClass {
    /// Every class, in a stable order (used by styles and Parquet schemas).
    pub const ALL: [RoadClass; 16] = [
        RoadClass::Motorway,
        RoadClass::MotorwayLink,
        RoadClass::Trunk,
        RoadClass::TrunkLink,
        RoadClass::Primary,
        RoadClass::PrimaryLink,
        RoadClass::Secondary,
        RoadClass::SecondaryLink,
        RoadClass::Tertiary,
        RoadClass::TertiaryLink,
        RoadClass::Residential,
        RoadClass::Unclassified,
        RoadClass::Service,
        RoadClass::LivingStreet,
        RoadClass::Pedestrian,
        RoadClass::Path,
    ];

    /// The OSM tag value (for `Path`, the representative `footway`).
    pub fn as_str(self) -> &'static str {
        match self {
            RoadClass::Motorway => "motorway",
            RoadClass::MotorwayLink => "motorway_link",
            RoadClass::Trunk => "trunk",
            RoadClass::TrunkLink => "trunk_link",
            RoadClass::Primary => "primary",
            RoadClass::PrimaryLink => "primary_link",
            RoadClass::Secondary => "secondary",
            RoadClass::SecondaryLink => "secondary_link",
            RoadClass::Tertiary => "tertiary",
            RoadClass::TertiaryLink => "tertiary_link",
            RoadClass::Residential => "residential",
            RoadClass::Unclassified => "unclassified",
            RoadClass::Service => "service",
            RoadClass::LivingStreet => "living_street",
            RoadClass::Pedestrian => "pedestrian",
            RoadClass::Path => "path",
        }
    }

    /// Parses an OSM `highway=*` value; `None` for values yah ignores
    /// (construction, proposed, platform, elevator, …).
    pub fn from_highway(v: &str) -> Option<RoadClass> {
        Some(match v {
            "motorway" => RoadClass::Motorway,
            "motorway_link" => RoadClass::MotorwayLink,
            "trunk" => RoadClass::Trunk,
            "trunk_link" => RoadClass::TrunkLink,
            "primary" => RoadClass::Primary,
            "primary_link" => RoadClass::PrimaryLink,
            "secondary" => RoadClass::Secondary,
            "secondary_link" => RoadClass::SecondaryLink,
            "tertiary" => RoadClass::Tertiary,
            "tertiary_link" => RoadClass::TertiaryLink,
            "residential" => RoadClass::Residential,
            "unclassified" | "road" => RoadClass::Unclassified,
            "service" => RoadClass::Service,
            "living_street" => RoadClass::LivingStreet,
            "pedestrian" => RoadClass::Pedestrian,
            "footway" | "path" | "steps" | "cycleway" | "bridleway" | "track" | "corridor" => {
                RoadClass::Path
            }
            _ => return None,
        })
    }

    /// Whether the class is drivable: the default `road_classes` of the
    /// graph stage (motorway … living_street, links included; no paths).
    pub fn is_drivable(self) -> bool {
        !matches!(self, RoadClass::Pedestrian | RoadClass::Path)
    }

    /// Whether this is a motorway or motorway link (excluded from test routes).
    pub fn is_motorway(self) -> bool {
        matches!(self, RoadClass::Motorway | RoadClass::MotorwayLink)
    }
}

/// Direction restriction of a road, relative to its node order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum Oneway {
    /// Traffic in both directions.
    #[default]
    No,
    /// Traffic only along the node order (`oneway=yes|1|true`, roundabouts).
    Forward,
    /// Traffic only against the node order (`oneway=-1|reverse`).
    Backward,
}

/// A road, footway or other `highway=*` line: one connected piece of a way.
///
/// A way that references nodes missing from the extract is cut at each gap
/// into several `Road`s that share its `way_id`.
#[derive(Debug, Clone, PartialEq)]
pub struct Road {
    /// The OSM way id.
    pub way_id: i64,
    /// The highway class.
    pub class: RoadClass,
    /// Direction restriction.
    pub oneway: Oneway,
    /// `tunnel=yes` (or any value other than `no`), or `covered=yes`.
    pub tunnel: bool,
    /// `bridge=yes` (or any value other than `no`).
    pub bridge: bool,
    /// `layer=*`, 0 when absent.
    pub layer: i8,
    /// `width=*` in metres, when tagged.
    pub width_m: Option<f32>,
    /// `lanes=*`, when tagged.
    pub lanes: Option<u8>,
    /// OSM node ids of the points, for junction detection (same length as `line`).
    pub node_ids: Vec<i64>,
    /// The geometry in the local frame (at least two points).
    pub line: LineString<f64>,
}

/// A building footprint.
#[derive(Debug, Clone, PartialEq)]
pub struct Building {
    /// The OSM id: a way id, or a relation id for multipolygons.
    pub osm_id: i64,
    /// Whether `osm_id` is a relation.
    pub is_relation: bool,
    /// `height=*` in metres, when tagged.
    pub height_m: Option<f32>,
    /// `building:levels=*`, when tagged.
    pub levels: Option<f32>,
    /// Footprint, with inner rings (courtyards) as interiors.
    pub footprint: MultiPolygon<f64>,
}

/// Area classes drawn under roads and buildings.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AreaClass {
    /// `natural=water`, `waterway=riverbank`, `water=*`, and sea derived from coastline.
    Water,
    /// `leisure=park|garden|playground|pitch|…`
    Park,
    /// `landuse=grass|meadow|village_green`, `natural=grassland|scrub|heath`
    Grass,
    /// `landuse=forest`, `natural=wood`
    Forest,
    /// `highway=pedestrian` areas, `place=square`, `area:highway=pedestrian`
    Pedestrian,
    /// `landuse=residential`
    Residential,
    /// `landuse=commercial|retail`
    Commercial,
    /// `landuse=industrial|railway|construction|brownfield`
    Industrial,
    /// Other landuse, amenity grounds (`amenity=parking|school|…`), cemeteries.
    OtherLanduse,
}

impl AreaClass {
    /// Every class, in a stable order.
    pub const ALL: [AreaClass; 9] = [
        AreaClass::Water,
        AreaClass::Park,
        AreaClass::Grass,
        AreaClass::Forest,
        AreaClass::Pedestrian,
        AreaClass::Residential,
        AreaClass::Commercial,
        AreaClass::Industrial,
        AreaClass::OtherLanduse,
    ];
}

/// A polygonal land-use, land-cover or water feature.
#[derive(Debug, Clone, PartialEq)]
pub struct Area {
    /// The OSM id (way or relation); 0 for sea polygons built from coastline.
    pub osm_id: i64,
    /// The class.
    pub class: AreaClass,
    /// The geometry in the local frame.
    pub polygon: MultiPolygon<f64>,
}

/// A railway line (`railway=rail|light_rail|subway|tram|…`).
#[derive(Debug, Clone, PartialEq)]
pub struct Railway {
    /// The OSM way id.
    pub way_id: i64,
    /// The `railway=*` value.
    pub kind: String,
    /// Tunnel flag (subways are mostly tunnels).
    pub tunnel: bool,
    /// Bridge flag.
    pub bridge: bool,
    /// Geometry in the local frame.
    pub line: LineString<f64>,
}

/// A single tree (`natural=tree`), for the synthetic street view.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tree {
    /// Position in the local frame.
    pub xy: [f64; 2],
}

/// Counters reported in the stage summary.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct IngestStats {
    /// Nodes decoded.
    pub nodes: u64,
    /// Ways decoded.
    pub ways: u64,
    /// Relations decoded.
    pub relations: u64,
    /// Ways that referenced at least one node missing from the extract.
    pub ways_clipped: u64,
    /// Node references that pointed at nodes missing from the extract.
    pub missing_node_refs: u64,
    /// Multipolygon relations whose rings could not be closed.
    pub broken_multipolygons: u64,
    /// Drivable roads (see [`RoadClass::is_drivable`]) among `ways_clipped`.
    pub drivable_ways_clipped: u64,
    /// Missing node references of those drivable roads.
    pub drivable_missing_node_refs: u64,
    /// Closed ways (buildings, areas) dropped because nodes were missing.
    pub polygons_dropped: u64,
    /// `natural=coastline` ways used for the sea.
    pub coastline_ways: u64,
    /// Coastline pieces that did not fit a consistent sea ring.
    pub coastline_problems: u64,
    /// Elements decoded, duplicates included (for throughput figures).
    pub elements_decoded: u64,
    /// Elements whose id was seen before (the last copy is kept).
    pub duplicates: u64,
    /// Bytes of the file.
    pub bytes: u64,
}

/// Everything yah takes from one OSM extract.
#[derive(Debug, Clone)]
pub struct Extract {
    /// The local metric frame all geometry is in.
    pub frame: LocalFrame,
    /// The extract's bounding box `[min_lat, min_lon, max_lat, max_lon]`:
    /// the PBF header bbox when present, else the nodes' extent.
    pub bbox: [f64; 4],
    /// Roads and paths.
    pub roads: Vec<Road>,
    /// Building footprints.
    pub buildings: Vec<Building>,
    /// Land use, land cover and water (coastline-derived sea included).
    pub areas: Vec<Area>,
    /// Railway lines.
    pub railways: Vec<Railway>,
    /// Single trees.
    pub trees: Vec<Tree>,
    /// Ingest counters.
    pub stats: IngestStats,
}
