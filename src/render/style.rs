//! Tile styles: TOML files in `styles/` that say which features are drawn,
//! in which order, with which colours and widths.
//!
//! Widths are in metres on the ground, not pixels, so a road is equally wide
//! in metres at every scale (S1 and S2 agree). Layers are drawn in this
//! order: `[[area]]` layers as listed, railways, roads (tunnels, ground,
//! bridges; within each level every casing before any fill, `[[road]]`
//! entries bottom to top), then buildings.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Deserializer};

use crate::osm::{AreaClass, RoadClass};

/// An sRGB colour with alpha, written `"#rrggbb"` or `"#rrggbbaa"`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Colour {
    /// Red.
    pub r: u8,
    /// Green.
    pub g: u8,
    /// Blue.
    pub b: u8,
    /// Alpha (255 = opaque).
    pub a: u8,
}

impl Colour {
    /// Parses `#rrggbb` or `#rrggbbaa`.
    pub fn parse(s: &str) -> Result<Colour, String> {
        let hex = s
            .strip_prefix('#')
            .ok_or_else(|| format!("colour `{s}` must start with `#`"))?;
        if !(hex.len() == 6 || hex.len() == 8) || !hex.bytes().all(|b| b.is_ascii_hexdigit()) {
            return Err(format!("colour `{s}`: expected #rrggbb or #rrggbbaa"));
        }
        let byte = |i: usize| u8::from_str_radix(&hex[i..i + 2], 16).expect("checked hex");
        Ok(Colour {
            r: byte(0),
            g: byte(2),
            b: byte(4),
            a: if hex.len() == 8 { byte(6) } else { 255 },
        })
    }

    /// This colour with its alpha multiplied by `opacity` (0..=1).
    pub fn faded(self, opacity: f32) -> Colour {
        Colour {
            a: (self.a as f32 * opacity.clamp(0.0, 1.0)).round() as u8,
            ..self
        }
    }

    /// The tiny-skia colour.
    pub fn to_skia(self) -> tiny_skia::Color {
        tiny_skia::Color::from_rgba8(self.r, self.g, self.b, self.a)
    }
}

impl<'de> Deserialize<'de> for Colour {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        Colour::parse(&s).map_err(serde::de::Error::custom)
    }
}

/// One area layer: polygons of some classes, filled one feature at a time.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct AreaLayer {
    /// The area classes of this layer.
    pub classes: Vec<AreaClass>,
    /// Fill colour.
    pub fill: Colour,
    /// Optional outline colour.
    #[serde(default)]
    pub outline: Option<Colour>,
    /// Outline width, metres.
    #[serde(default)]
    pub outline_width_m: f32,
}

/// How railways are drawn (below the roads).
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RailwayStyle {
    /// Line colour.
    pub colour: Colour,
    /// Line width, metres.
    pub width_m: f32,
    /// Opacity of railways in tunnels (0 hides them).
    #[serde(default = "default_tunnel_opacity")]
    pub tunnel_opacity: f32,
}

/// One road class group: a fill line over a wider casing line.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RoadLayer {
    /// The road classes drawn this way.
    pub classes: Vec<RoadClass>,
    /// Fill colour.
    pub fill: Colour,
    /// Fill width, metres.
    pub width_m: f32,
    /// Casing colour; no casing when absent.
    #[serde(default)]
    pub casing: Option<Colour>,
    /// Total casing width, metres (wider than `width_m`).
    #[serde(default)]
    pub casing_width_m: f32,
    /// Dash pattern of the fill, metres on / off; solid when absent. Dashes
    /// are butt-capped (as in Mapnik's carto) and run along each way from
    /// its first node.
    #[serde(default)]
    pub dash_m: Option<[f32; 2]>,
}

/// What distinguishes tunnels and bridges.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LevelStyle {
    /// Opacity of roads in tunnels (faded, as carto does).
    #[serde(default = "default_tunnel_opacity")]
    pub tunnel_opacity: f32,
    /// Casing colour of bridges.
    pub bridge_casing: Colour,
    /// How much wider a bridge casing is than the normal one, metres.
    #[serde(default)]
    pub bridge_extra_m: f32,
}

/// Building footprints, drawn last.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BuildingStyle {
    /// Fill colour.
    pub fill: Colour,
    /// Outline colour; none when absent.
    #[serde(default)]
    pub outline: Option<Colour>,
    /// Outline width, metres.
    #[serde(default)]
    pub outline_width_m: f32,
}

fn default_tunnel_opacity() -> f32 {
    0.4
}

/// A whole style file.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Style {
    /// A short name (`carto`, `semantic`).
    pub name: String,
    /// The land colour under everything.
    pub background: Colour,
    /// Area layers, in draw order.
    #[serde(default, rename = "area")]
    pub areas: Vec<AreaLayer>,
    /// Railways; none drawn when absent.
    #[serde(default)]
    pub railway: Option<RailwayStyle>,
    /// Tunnels and bridges.
    pub levels: LevelStyle,
    /// Road class groups, bottom to top.
    #[serde(default, rename = "road")]
    pub roads: Vec<RoadLayer>,
    /// Buildings; none drawn when absent.
    #[serde(default)]
    pub building: Option<BuildingStyle>,
}

/// A style file that could not be read or understood.
#[derive(Debug, thiserror::Error)]
pub enum StyleError {
    /// The file could not be read.
    #[error("{path}: cannot read style file: {source}")]
    Read {
        /// The style file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// Bad TOML, an unknown key, a wrong type or value.
    #[error("{path}:{line}: {message} (see styles/carto.toml for the keys)")]
    Parse {
        /// The style file.
        path: PathBuf,
        /// 1-based line of the offending key (0 when unknown).
        line: usize,
        /// toml's description, which names the key.
        message: String,
    },
}

impl Style {
    /// Reads and validates a style file; also returns its bytes (they enter
    /// the tiles' fingerprint).
    pub fn load(path: &Path) -> Result<(Style, Vec<u8>), StyleError> {
        let bytes = std::fs::read(path).map_err(|source| StyleError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        let text = String::from_utf8_lossy(&bytes);
        Ok((Self::parse(&text, path)?, bytes))
    }

    /// Parses style text; `path` is used in error messages only.
    pub fn parse(text: &str, path: &Path) -> Result<Style, StyleError> {
        let err = |line: usize, message: String| StyleError::Parse {
            path: path.to_path_buf(),
            line,
            message,
        };
        let style: Style = toml::from_str(text).map_err(|e| {
            let line = e.span().map(|s| line_of(text, s.start)).unwrap_or(0);
            err(line, e.message().trim().to_string())
        })?;
        // A road class in two groups would be drawn twice: say which key.
        let mut seen = std::collections::HashSet::new();
        for r in &style.roads {
            for c in &r.classes {
                if !seen.insert(*c) {
                    let line = find_line(text, c.as_str());
                    return Err(err(
                        line,
                        format!(
                            "road class `{}` is listed in two [[road]] groups",
                            c.as_str()
                        ),
                    ));
                }
            }
            if r.casing.is_some() && r.casing_width_m < r.width_m {
                let line = find_line(text, "casing_width_m");
                return Err(err(
                    line,
                    format!(
                        "key `casing_width_m` ({}) must be at least `width_m` ({})",
                        r.casing_width_m, r.width_m
                    ),
                ));
            }
        }
        Ok(style)
    }

    /// The `[[road]]` group index of `class`, or `None` when it is not drawn.
    pub fn road_layer_of(&self, class: RoadClass) -> Option<usize> {
        self.roads.iter().position(|r| r.classes.contains(&class))
    }

    /// The `[[area]]` layer index of `class`, or `None` when it is not drawn.
    pub fn area_layer_of(&self, class: AreaClass) -> Option<usize> {
        self.areas.iter().position(|a| a.classes.contains(&class))
    }

    /// The widest road casing, metres (for how far beyond a tile to look).
    pub fn max_width_m(&self) -> f32 {
        let roads = self.roads.iter().map(|r| r.width_m.max(r.casing_width_m));
        roads.fold(0.0, f32::max) + self.levels.bridge_extra_m
    }
}

/// The 1-based line of byte offset `at`.
fn line_of(text: &str, at: usize) -> usize {
    text.as_bytes()[..at.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// The first line mentioning `needle` (0 when none).
fn find_line(text: &str, needle: &str) -> usize {
    text.find(needle).map(|at| line_of(text, at)).unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str =
        "name = \"t\"\nbackground = \"#f2efe9\"\n[levels]\nbridge_casing = \"#000000\"\n";

    #[test]
    fn colours_parse_with_and_without_alpha() {
        assert_eq!(
            Colour::parse("#aad3df").unwrap(),
            Colour {
                r: 0xaa,
                g: 0xd3,
                b: 0xdf,
                a: 255
            }
        );
        assert_eq!(Colour::parse("#00000080").unwrap().a, 0x80);
        assert!(Colour::parse("aad3df").is_err());
        assert!(Colour::parse("#aad3dz").is_err());
    }

    #[test]
    fn unknown_key_names_file_line_and_key() {
        let text = format!(
            "{MINIMAL}[[road]]\nclasses = [\"service\"]\nfill = \"#ffffff\"\nwidth_m = 4.0\nwidht = 3\n"
        );
        let s = Style::parse(&text, Path::new("styles/x.toml"))
            .unwrap_err()
            .to_string();
        assert!(s.starts_with("styles/x.toml:9:"), "{s}");
        assert!(s.contains("widht"), "{s}");
    }

    #[test]
    fn bad_colour_names_its_line() {
        let text = format!("{MINIMAL}[building]\nfill = \"red\"\n");
        let s = Style::parse(&text, Path::new("s.toml"))
            .unwrap_err()
            .to_string();
        assert!(s.starts_with("s.toml:6:") && s.contains("red"), "{s}");
    }

    #[test]
    fn shipped_styles_parse() {
        for f in ["styles/carto.toml", "styles/semantic.toml"] {
            let p = Path::new(env!("CARGO_MANIFEST_DIR")).join(f);
            let (s, _) = Style::load(&p).unwrap_or_else(|e| panic!("{e}"));
            assert!(!s.roads.is_empty() && s.building.is_some(), "{f}");
            for c in RoadClass::ALL {
                assert!(s.road_layer_of(c).is_some(), "{f}: {c:?} not drawn");
            }
            for c in AreaClass::ALL {
                assert!(s.area_layer_of(c).is_some(), "{f}: {c:?} not drawn");
            }
        }
    }
}
