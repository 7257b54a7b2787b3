//! The local metric frame shared by every stage: a tangent plane at the
//! area's centre, in metres, x east and y north.
//!
//! Why a tangent plane: tiles, spacing and building gaps are all measured in
//! metres, and over the few kilometres of an extract a plane tangent to the
//! WGS84 ellipsoid is true to scale in every direction (the scale error grows
//! as (d/R)², about 1e-6 at 6 km). The authors' Mapnik tiles instead used a
//! polar azimuthal-equidistant trick that stretches east–west by ~13% at New
//! York's latitude; yah's tiles have no anisotropic stretch.
//!
//! The forward map is the exact orthographic projection of the ECEF point
//! onto the tangent plane (the east and north components of ENU). The
//! inverse solves for the ellipsoid point with a few Newton steps.

use serde::{Deserialize, Serialize};

/// WGS84 semi-major axis, metres.
const WGS84_A: f64 = 6_378_137.0;
/// WGS84 flattening.
const WGS84_F: f64 = 1.0 / 298.257_223_563;
/// WGS84 first eccentricity squared.
const WGS84_E2: f64 = WGS84_F * (2.0 - WGS84_F);

/// A point in the local frame, metres east (x) and north (y) of the origin.
pub type Xy = [f64; 2];

/// A tangent-plane frame centred on `(lat0, lon0)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LocalFrame {
    /// Latitude of the origin, degrees.
    pub lat0: f64,
    /// Longitude of the origin, degrees.
    pub lon0: f64,
    #[serde(skip)]
    cache: Cache,
}

#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Cache {
    sin_lat0: f64,
    cos_lat0: f64,
    sin_lon0: f64,
    cos_lon0: f64,
    origin: [f64; 3],
}

impl LocalFrame {
    /// The frame whose origin is `(lat0, lon0)`, in degrees.
    pub fn new(lat0: f64, lon0: f64) -> Self {
        let (sin_lat0, cos_lat0) = lat0.to_radians().sin_cos();
        let (sin_lon0, cos_lon0) = lon0.to_radians().sin_cos();
        let origin = ecef(lat0, lon0);
        LocalFrame {
            lat0,
            lon0,
            cache: Cache {
                sin_lat0,
                cos_lat0,
                sin_lon0,
                cos_lon0,
                origin,
            },
        }
    }

    /// The frame centred on the middle of a lat/lon bounding box.
    pub fn centred_on(min_lat: f64, min_lon: f64, max_lat: f64, max_lon: f64) -> Self {
        Self::new((min_lat + max_lat) / 2.0, (min_lon + max_lon) / 2.0)
    }

    fn cache(&self) -> Cache {
        // Frames read back with serde have an empty cache; rebuild it then.
        if self.cache.cos_lat0 == 0.0 && self.cache.sin_lat0 == 0.0 {
            LocalFrame::new(self.lat0, self.lon0).cache
        } else {
            self.cache
        }
    }

    /// Project `(lat, lon)` in degrees to metres east and north of the origin.
    pub fn to_xy(&self, lat: f64, lon: f64) -> Xy {
        let c = self.cache();
        let p = ecef(lat, lon);
        let d = [p[0] - c.origin[0], p[1] - c.origin[1], p[2] - c.origin[2]];
        let east = -c.sin_lon0 * d[0] + c.cos_lon0 * d[1];
        let north =
            -c.sin_lat0 * c.cos_lon0 * d[0] - c.sin_lat0 * c.sin_lon0 * d[1] + c.cos_lat0 * d[2];
        [east, north]
    }

    /// The inverse of [`LocalFrame::to_xy`]: `(lat, lon)` in degrees.
    pub fn to_latlon(&self, xy: Xy) -> (f64, f64) {
        // Start from the local radii of curvature, then correct with Newton
        // steps on the exact forward map (3 steps reach < 1 µm at 20 km).
        let (m, n) = radii(self.lat0);
        let mut lat = self.lat0 + (xy[1] / m).to_degrees();
        let mut lon = self.lon0 + (xy[0] / (n * self.lat0.to_radians().cos())).to_degrees();
        for _ in 0..4 {
            let p = self.to_xy(lat, lon);
            let (m, n) = radii(lat);
            lat += ((xy[1] - p[1]) / m).to_degrees();
            lon += ((xy[0] - p[0]) / (n * lat.to_radians().cos())).to_degrees();
        }
        (lat, lon)
    }
}

/// Earth-centred, earth-fixed coordinates of a point on the ellipsoid.
fn ecef(lat: f64, lon: f64) -> [f64; 3] {
    let (sl, cl) = lat.to_radians().sin_cos();
    let (so, co) = lon.to_radians().sin_cos();
    let n = WGS84_A / (1.0 - WGS84_E2 * sl * sl).sqrt();
    [n * cl * co, n * cl * so, n * (1.0 - WGS84_E2) * sl]
}

/// Meridian (M) and prime-vertical (N) radii of curvature at `lat`, metres.
fn radii(lat: f64) -> (f64, f64) {
    let s = lat.to_radians().sin();
    let w = (1.0 - WGS84_E2 * s * s).sqrt();
    (WGS84_A * (1.0 - WGS84_E2) / (w * w * w), WGS84_A / w)
}

/// Distance between two points of the frame, metres.
pub fn distance(a: Xy, b: Xy) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Heading of the segment `a → b` in degrees clockwise from north, [0, 360).
pub fn heading_deg(a: Xy, b: Xy) -> f64 {
    let h = (b[0] - a[0]).atan2(b[1] - a[1]).to_degrees();
    if h < 0.0 { h + 360.0 } else { h }
}

/// The signed difference `to − from` of two headings, wrapped to (−180, 180].
pub fn heading_change_deg(from: f64, to: f64) -> f64 {
    let mut d = (to - from) % 360.0;
    if d > 180.0 {
        d -= 360.0;
    } else if d <= -180.0 {
        d += 360.0;
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reference geodesics from GeographicLib (`Geodesic.WGS84.Inverse`):
    /// Union Square → Empire State Building is 1469.879 m, and the diagonal
    /// of the Helsinki extract's bounding box is 1943.343 m. A tangent plane
    /// at the midpoint agrees to a few centimetres at this range.
    #[test]
    fn known_distance_in_manhattan() {
        let (a, b) = ((40.735_863, -73.991_084), (40.748_441, -73.985_664));
        let f = LocalFrame::new((a.0 + b.0) / 2.0, (a.1 + b.1) / 2.0);
        let d = distance(f.to_xy(a.0, a.1), f.to_xy(b.0, b.1));
        assert!((d - 1469.879).abs() < 0.05, "got {d}");
        let (a, b) = ((60.1642, 24.9352), (60.1791, 24.9534));
        let f = LocalFrame::centred_on(a.0, a.1, b.0, b.1);
        let d = distance(f.to_xy(a.0, a.1), f.to_xy(b.0, b.1));
        assert!((d - 1943.343).abs() < 0.05, "got {d}");
    }

    /// One degree of latitude and one of longitude at 60°N have textbook
    /// lengths (111,412 m and 55,800 m on WGS84); the plane is true to scale
    /// in both directions, with no east–west stretch.
    #[test]
    fn true_scale_in_both_axes() {
        let f = LocalFrame::new(60.0, 25.0);
        let north = f.to_xy(60.001, 25.0);
        let east = f.to_xy(60.0, 25.001);
        assert!((north[1] - 111.412).abs() < 0.01, "north {north:?}");
        assert!(north[0].abs() < 1e-9);
        assert!((east[0] - 55.800).abs() < 0.01, "east {east:?}");
        assert!(east[1].abs() < 0.001);
    }

    #[test]
    fn inverse_round_trips() {
        let f = LocalFrame::new(40.74, -73.99);
        for &(x, y) in &[(0.0, 0.0), (5000.0, -3000.0), (-12000.0, 9000.0)] {
            let (lat, lon) = f.to_latlon([x, y]);
            let p = f.to_xy(lat, lon);
            assert!((p[0] - x).abs() < 1e-6 && (p[1] - y).abs() < 1e-6, "{p:?}");
        }
    }

    #[test]
    fn headings_are_clockwise_from_north() {
        assert_eq!(heading_deg([0.0, 0.0], [0.0, 1.0]), 0.0);
        assert_eq!(heading_deg([0.0, 0.0], [1.0, 0.0]), 90.0);
        assert_eq!(heading_deg([0.0, 0.0], [0.0, -1.0]), 180.0);
        assert_eq!(heading_deg([0.0, 0.0], [-1.0, 0.0]), 270.0);
        assert_eq!(heading_change_deg(350.0, 10.0), 20.0);
        assert_eq!(heading_change_deg(10.0, 350.0), -20.0);
        assert_eq!(heading_change_deg(0.0, 180.0), 180.0);
    }
}
