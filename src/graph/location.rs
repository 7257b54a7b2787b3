//! The location: a point every ~10 m along a drivable road, with the
//! attributes every later stage reads.

use serde::{Deserialize, Serialize};

use crate::osm::RoadClass;

/// The direction of travel at a location: along its heading or against it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Direction {
    /// Travelling along `heading_deg`.
    Forward,
    /// Travelling along `heading_deg + 180°`.
    Backward,
}

impl Direction {
    /// 0 for forward, 1 for backward (the Parquet encoding).
    pub fn index(self) -> u8 {
        match self {
            Direction::Forward => 0,
            Direction::Backward => 1,
        }
    }

    /// The inverse of [`Direction::index`].
    pub fn from_index(i: u8) -> Option<Direction> {
        match i {
            0 => Some(Direction::Forward),
            1 => Some(Direction::Backward),
            _ => None,
        }
    }

    /// The other direction.
    pub fn reversed(self) -> Direction {
        match self {
            Direction::Forward => Direction::Backward,
            Direction::Backward => Direction::Forward,
        }
    }
}

/// The baseline's binary semantic descriptor of one directed state
/// (Panphattarasap & Calway 2018), relative to the direction of travel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Bsd {
    /// A junction lies within range ahead.
    pub junction_ahead: bool,
    /// A junction lies within range behind.
    pub junction_behind: bool,
    /// A gap between buildings on the left.
    pub gap_left: bool,
    /// A gap between buildings on the right.
    pub gap_right: bool,
}

impl Bsd {
    /// The four bits packed as `ahead | behind << 1 | left << 2 | right << 3`.
    pub fn bits(self) -> u8 {
        self.junction_ahead as u8
            | (self.junction_behind as u8) << 1
            | (self.gap_left as u8) << 2
            | (self.gap_right as u8) << 3
    }

    /// The inverse of [`Bsd::bits`].
    pub fn from_bits(b: u8) -> Bsd {
        Bsd {
            junction_ahead: b & 1 != 0,
            junction_behind: b & 2 != 0,
            gap_left: b & 4 != 0,
            gap_right: b & 8 != 0,
        }
    }
}

/// One location of the graph. Ids are dense, `0..n`, in a stable order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Location {
    /// Dense id, the row number in `locations.parquet`.
    pub id: u32,
    /// WGS84 latitude, degrees.
    pub lat: f64,
    /// WGS84 longitude, degrees.
    pub lon: f64,
    /// Metres east of the frame origin.
    pub x: f64,
    /// Metres north of the frame origin.
    pub y: f64,
    /// Heading of the forward direction, degrees clockwise from north, [0, 360).
    pub heading_deg: f32,
    /// The road's highway class.
    pub road_class: RoadClass,
    /// On a tunnel.
    pub is_tunnel: bool,
    /// On a bridge.
    pub is_bridge: bool,
    /// On a motorway or motorway link.
    pub is_motorway: bool,
    /// Along-road distance to the nearest junction ahead (forward), metres;
    /// `None` when the road ends without one.
    pub junction_ahead_m: Option<f32>,
    /// Along-road distance to the nearest junction behind, metres.
    pub junction_behind_m: Option<f32>,
    /// BSD labels for travel forward and backward.
    pub bsd: [Bsd; 2],
    /// Index into the graph's test areas, or `None` for training locations.
    pub area: Option<u16>,
}

impl Location {
    /// The heading of travel in `dir`, degrees clockwise from north, [0, 360).
    pub fn heading_towards(&self, dir: Direction) -> f64 {
        match dir {
            Direction::Forward => self.heading_deg as f64,
            Direction::Backward => (self.heading_deg as f64 + 180.0) % 360.0,
        }
    }
}
