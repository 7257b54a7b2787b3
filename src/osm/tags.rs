//! Tag lookup without allocation: each block's string table is mapped once
//! to the few keys yah reads, and values stay borrowed byte slices.

use super::features::{AreaClass, Oneway, RoadClass};

/// The keys yah reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Key {
    /// `highway`
    Highway,
    /// `building`
    Building,
    /// `natural`
    Natural,
    /// `waterway`
    Waterway,
    /// `water`
    Water,
    /// `landuse`
    Landuse,
    /// `leisure`
    Leisure,
    /// `railway`
    Railway,
    /// `oneway`
    Oneway,
    /// `junction`
    Junction,
    /// `tunnel`
    Tunnel,
    /// `bridge`
    Bridge,
    /// `covered`
    Covered,
    /// `layer`
    Layer,
    /// `width`
    Width,
    /// `lanes`
    Lanes,
    /// `height`
    Height,
    /// `building:levels`
    BuildingLevels,
    /// `area`
    Area,
    /// `type` (relations)
    Type,
    /// `amenity`
    Amenity,
    /// `place`
    Place,
    /// `area:highway`
    AreaHighway,
}

/// Number of [`Key`]s.
pub const N_KEYS: usize = 23;

impl Key {
    fn from_bytes(b: &[u8]) -> Option<Key> {
        Some(match b {
            b"highway" => Key::Highway,
            b"building" => Key::Building,
            b"natural" => Key::Natural,
            b"waterway" => Key::Waterway,
            b"water" => Key::Water,
            b"landuse" => Key::Landuse,
            b"leisure" => Key::Leisure,
            b"railway" => Key::Railway,
            b"oneway" => Key::Oneway,
            b"junction" => Key::Junction,
            b"tunnel" => Key::Tunnel,
            b"bridge" => Key::Bridge,
            b"covered" => Key::Covered,
            b"layer" => Key::Layer,
            b"width" => Key::Width,
            b"lanes" => Key::Lanes,
            b"height" => Key::Height,
            b"building:levels" => Key::BuildingLevels,
            b"area" => Key::Area,
            b"type" => Key::Type,
            b"amenity" => Key::Amenity,
            b"place" => Key::Place,
            b"area:highway" => Key::AreaHighway,
            _ => return None,
        })
    }
}

/// A block's string table mapped to [`Key`]s (`u8::MAX` for other strings).
pub struct KeyTable<'a> {
    strings: &'a [Vec<u8>],
    keys: Vec<u8>,
}

impl<'a> KeyTable<'a> {
    /// Maps every string of the table once.
    pub fn new(strings: &'a [Vec<u8>]) -> Self {
        let keys = strings
            .iter()
            .map(|s| Key::from_bytes(s).map_or(u8::MAX, |k| k as u8))
            .collect();
        KeyTable { strings, keys }
    }

    /// The tags of one element, from `(key, value)` string indices.
    pub fn tags(&self, pairs: impl Iterator<Item = (u32, u32)>) -> Tags<'a> {
        let mut t = Tags::default();
        for (k, v) in pairs {
            if let Some(&code) = self.keys.get(k as usize)
                && code != u8::MAX
                && let Some(val) = self.strings.get(v as usize)
            {
                t.vals[code as usize] = Some(val.as_slice());
            }
        }
        t
    }

    /// The string at `i`, empty when out of range.
    pub fn string(&self, i: usize) -> &'a [u8] {
        self.strings.get(i).map_or(&[], |s| s.as_slice())
    }
}

/// The values of the [`Key`]s an element carries.
#[derive(Default, Debug, Clone, Copy)]
pub struct Tags<'a> {
    vals: [Option<&'a [u8]>; N_KEYS],
}

impl<'a> Tags<'a> {
    /// Tags from `(key, value)` pairs of strings (for tests and hand-made data).
    pub fn from_pairs(pairs: &[(&'a str, &'a str)]) -> Self {
        let mut t = Tags::default();
        for (k, v) in pairs {
            if let Some(key) = Key::from_bytes(k.as_bytes()) {
                t.vals[key as usize] = Some(v.as_bytes());
            }
        }
        t
    }

    /// The value of `k`.
    pub fn get(&self, k: Key) -> Option<&'a [u8]> {
        self.vals[k as usize]
    }

    /// Whether `k` is present with a value other than `no`.
    fn yes(&self, k: Key) -> bool {
        self.get(k)
            .is_some_and(|v| v != b"no" && v != b"false" && v != b"0")
    }

    /// Whether `k` equals `v`.
    fn is(&self, k: Key, v: &str) -> bool {
        self.get(k) == Some(v.as_bytes())
    }

    /// Road attributes, when the element is a `highway=*` line yah uses.
    pub fn road(&self) -> Option<RoadAttrs> {
        let class = RoadClass::from_highway(std::str::from_utf8(self.get(Key::Highway)?).ok()?)?;
        Some(RoadAttrs {
            class,
            oneway: self.oneway(class),
            tunnel: self.yes(Key::Tunnel) || self.is(Key::Covered, "yes"),
            bridge: self.yes(Key::Bridge),
            layer: self
                .get(Key::Layer)
                .and_then(parse_first_int)
                .map_or(0, |l| l.clamp(-9, 9) as i8),
            width_m: self.get(Key::Width).and_then(parse_metres),
            lanes: self
                .get(Key::Lanes)
                .and_then(parse_max_number)
                .filter(|&l| (1.0..=20.0).contains(&l))
                .map(|l| l as u8),
        })
    }

    /// `oneway=*`, with roundabouts and motorways oneway unless tagged otherwise
    /// (OSM's implied-oneway convention).
    fn oneway(&self, class: RoadClass) -> Oneway {
        match self.get(Key::Oneway) {
            Some(b"yes" | b"1" | b"true") => Oneway::Forward,
            Some(b"-1" | b"reverse") => Oneway::Backward,
            Some(b"no" | b"false" | b"0") => Oneway::No,
            _ if matches!(self.get(Key::Junction), Some(b"roundabout" | b"circular")) => {
                Oneway::Forward
            }
            _ if class == RoadClass::Motorway => Oneway::Forward,
            _ => Oneway::No,
        }
    }

    /// Building attributes, when `building=*` is present and not `no`.
    pub fn building(&self) -> Option<BuildingAttrs> {
        if !self.yes(Key::Building) {
            return None;
        }
        Some(BuildingAttrs {
            height_m: self.get(Key::Height).and_then(parse_metres),
            levels: self
                .get(Key::BuildingLevels)
                .and_then(parse_max_number)
                .filter(|&l| (0.0..=200.0).contains(&l))
                .map(|l| l as f32),
        })
    }

    /// The area class of a closed way or multipolygon, if any.
    pub fn area_class(&self) -> Option<AreaClass> {
        let natural = self.get(Key::Natural);
        if self.get(Key::Water).is_some()
            || natural == Some(b"water")
            || self.is(Key::Waterway, "riverbank")
            || matches!(self.get(Key::Landuse), Some(b"reservoir" | b"basin"))
        {
            return Some(AreaClass::Water);
        }
        if self.is(Key::AreaHighway, "pedestrian")
            || self.is(Key::Place, "square")
            || (self.is(Key::Highway, "pedestrian") && self.is(Key::Area, "yes"))
        {
            return Some(AreaClass::Pedestrian);
        }
        if let Some(
            b"park" | b"garden" | b"playground" | b"pitch" | b"dog_park" | b"golf_course"
            | b"recreation_ground" | b"common" | b"nature_reserve",
        ) = self.get(Key::Leisure)
        {
            return Some(AreaClass::Park);
        }
        match natural {
            Some(b"wood") => return Some(AreaClass::Forest),
            Some(b"grassland" | b"scrub" | b"heath") => return Some(AreaClass::Grass),
            _ => {}
        }
        if let Some(landuse) = self.get(Key::Landuse) {
            return Some(match landuse {
                b"forest" => AreaClass::Forest,
                b"grass" | b"meadow" | b"village_green" | b"recreation_ground" => AreaClass::Grass,
                b"residential" => AreaClass::Residential,
                b"commercial" | b"retail" => AreaClass::Commercial,
                b"industrial" | b"railway" | b"construction" | b"brownfield" => {
                    AreaClass::Industrial
                }
                _ => AreaClass::OtherLanduse,
            });
        }
        if !self.yes(Key::Building)
            && matches!(
                self.get(Key::Amenity),
                Some(
                    b"parking"
                        | b"school"
                        | b"university"
                        | b"college"
                        | b"hospital"
                        | b"kindergarten"
                        | b"grave_yard"
                )
            )
        {
            return Some(AreaClass::OtherLanduse);
        }
        None
    }

    /// `railway=*` value, for the line kinds yah draws.
    pub fn railway(&self) -> Option<RailAttrs> {
        let kind = self.get(Key::Railway)?;
        matches!(
            kind,
            b"rail"
                | b"light_rail"
                | b"subway"
                | b"tram"
                | b"narrow_gauge"
                | b"monorail"
                | b"funicular"
                | b"preserved"
                | b"miniature"
        )
        .then(|| RailAttrs {
            kind: String::from_utf8_lossy(kind).into_owned(),
            tunnel: self.yes(Key::Tunnel) || self.is(Key::Covered, "yes"),
            bridge: self.yes(Key::Bridge),
        })
    }

    /// `natural=coastline`.
    pub fn is_coastline(&self) -> bool {
        self.is(Key::Natural, "coastline")
    }

    /// `natural=tree`.
    pub fn is_tree(&self) -> bool {
        self.is(Key::Natural, "tree")
    }

    /// `type=multipolygon`.
    pub fn is_multipolygon(&self) -> bool {
        self.is(Key::Type, "multipolygon")
    }

    /// Whether a closed way is meant as a line (`area=no`), as for a
    /// roundabout drawn as a closed road.
    pub fn area_no(&self) -> bool {
        self.is(Key::Area, "no")
    }
}

/// What a road's tags say.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoadAttrs {
    /// Highway class.
    pub class: RoadClass,
    /// Direction restriction.
    pub oneway: Oneway,
    /// Tunnel flag.
    pub tunnel: bool,
    /// Bridge flag.
    pub bridge: bool,
    /// Layer.
    pub layer: i8,
    /// Width, metres.
    pub width_m: Option<f32>,
    /// Lanes.
    pub lanes: Option<u8>,
}

/// What a building's tags say.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BuildingAttrs {
    /// Height, metres.
    pub height_m: Option<f32>,
    /// Levels.
    pub levels: Option<f32>,
}

/// What a railway's tags say.
#[derive(Debug, Clone, PartialEq)]
pub struct RailAttrs {
    /// `railway=*` value.
    pub kind: String,
    /// Tunnel flag.
    pub tunnel: bool,
    /// Bridge flag.
    pub bridge: bool,
}

/// The leading number of a value such as `12`, `12.5`, `12,5`, ` 3 m`.
fn leading_number(s: &str) -> Option<(f64, &str)> {
    let s = s.trim();
    let end = s
        .char_indices()
        .find(|&(i, c)| !(c.is_ascii_digit() || c == '.' || c == ',' || (i == 0 && c == '-')))
        .map_or(s.len(), |(i, _)| i);
    let num: f64 = s[..end].replace(',', ".").parse().ok()?;
    num.is_finite().then_some((num, s[end..].trim()))
}

/// A length in metres: `12`, `12 m`, `12.5m`, `40 ft`, `40'`, `3;4` (largest).
pub fn parse_metres(v: &[u8]) -> Option<f32> {
    let s = std::str::from_utf8(v).ok()?;
    s.split(';')
        .filter_map(|part| {
            let (n, unit) = leading_number(part)?;
            let metres = match unit {
                "" | "m" | "meter" | "meters" | "metre" | "metres" => n,
                "ft" | "feet" | "'" => n * 0.3048,
                _ if unit.starts_with('\'') => n * 0.3048,
                _ => return None,
            };
            (metres > 0.0 && metres < 1000.0).then_some(metres as f32)
        })
        .reduce(f32::max)
}

/// The largest number in a `;`-separated list, such as `3;4` or `2.5`.
pub fn parse_max_number(v: &[u8]) -> Option<f64> {
    let s = std::str::from_utf8(v).ok()?;
    s.split(';')
        .filter_map(|p| {
            leading_number(p)
                .filter(|(_, rest)| rest.is_empty())
                .map(|(n, _)| n)
        })
        .reduce(f64::max)
}

/// The first integer of a value such as `-1` or `1;2`.
fn parse_first_int(v: &[u8]) -> Option<i64> {
    let s = std::str::from_utf8(v).ok()?;
    s.split(';').next()?.trim().parse().ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_heights_and_levels_robustly() {
        assert_eq!(parse_metres(b"12"), Some(12.0));
        assert_eq!(parse_metres(b"12 m"), Some(12.0));
        assert_eq!(parse_metres(b"12.5m"), Some(12.5));
        assert_eq!(parse_metres(b"12,5"), Some(12.5));
        assert_eq!(parse_metres(b"3;4"), Some(4.0));
        assert!((parse_metres(b"100 ft").unwrap() - 30.48).abs() < 1e-4);
        assert!((parse_metres(b"10'").unwrap() - 3.048).abs() < 1e-4);
        assert_eq!(parse_metres(b"tall"), None);
        assert_eq!(parse_metres(b"-3"), None);
        assert_eq!(parse_max_number(b"3;4"), Some(4.0));
        assert_eq!(parse_max_number(b" 5 "), Some(5.0));
        assert_eq!(parse_max_number(b"5 floors"), None);
    }

    #[test]
    fn oneway_variants() {
        let t = |pairs: &[(&str, &str)]| Tags::from_pairs(pairs).road().unwrap().oneway;
        assert_eq!(t(&[("highway", "residential")]), Oneway::No);
        assert_eq!(
            t(&[("highway", "residential"), ("oneway", "yes")]),
            Oneway::Forward
        );
        assert_eq!(
            t(&[("highway", "primary"), ("oneway", "-1")]),
            Oneway::Backward
        );
        assert_eq!(
            t(&[("highway", "primary"), ("junction", "roundabout")]),
            Oneway::Forward
        );
        assert_eq!(
            t(&[
                ("highway", "primary"),
                ("junction", "roundabout"),
                ("oneway", "no")
            ]),
            Oneway::No
        );
        assert_eq!(t(&[("highway", "motorway")]), Oneway::Forward);
    }

    #[test]
    fn road_flags_and_numbers() {
        let r = Tags::from_pairs(&[
            ("highway", "secondary"),
            ("tunnel", "yes"),
            ("layer", "-1"),
            ("width", "7.5 m"),
            ("lanes", "2;3"),
        ])
        .road()
        .unwrap();
        assert_eq!(r.class, RoadClass::Secondary);
        assert!(r.tunnel && !r.bridge);
        assert_eq!((r.layer, r.width_m, r.lanes), (-1, Some(7.5), Some(3)));
        let b = Tags::from_pairs(&[("highway", "service"), ("bridge", "no")])
            .road()
            .unwrap();
        assert!(!b.bridge);
        assert!(
            Tags::from_pairs(&[("highway", "construction")])
                .road()
                .is_none()
        );
    }

    #[test]
    fn area_classes() {
        let c = |pairs: &[(&str, &str)]| Tags::from_pairs(pairs).area_class();
        assert_eq!(c(&[("natural", "water")]), Some(AreaClass::Water));
        assert_eq!(c(&[("waterway", "riverbank")]), Some(AreaClass::Water));
        assert_eq!(c(&[("water", "pond")]), Some(AreaClass::Water));
        assert_eq!(c(&[("leisure", "park")]), Some(AreaClass::Park));
        assert_eq!(c(&[("landuse", "grass")]), Some(AreaClass::Grass));
        assert_eq!(c(&[("natural", "wood")]), Some(AreaClass::Forest));
        assert_eq!(
            c(&[("highway", "pedestrian"), ("area", "yes")]),
            Some(AreaClass::Pedestrian)
        );
        assert_eq!(c(&[("landuse", "retail")]), Some(AreaClass::Commercial));
        assert_eq!(c(&[("landuse", "cemetery")]), Some(AreaClass::OtherLanduse));
        assert_eq!(c(&[("highway", "pedestrian")]), None);
        assert_eq!(c(&[("building", "yes"), ("amenity", "school")]), None);
    }
}
