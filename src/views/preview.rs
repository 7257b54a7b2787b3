//! `yah views --preview N`: a contact sheet of N random locations, each
//! 4-image (F, L, R, B) beside its S1 and S2 map tiles, so that a person can
//! check that image and map agree (a building on the left of the tile is in
//! the L view, a park ahead is in the F view, and so on).
//!
//! Tiles come from the tiles stage's shards in the same output directory
//! (`tiles-*.parquet`: `location_id`, `scale` `s1`/`s2`, `heading_deg`,
//! `png`), if that set is complete; without them the sheet shows the
//! 4-images alone and [`Preview::tiles`] says so.

use std::collections::HashMap;
use std::path::Path;

use arrow::array::{Array, BinaryArray, Float32Array, StringArray, UInt32Array};
use image::{Rgb, RgbImage};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::crop::{CropSpec, Jitter};
use super::error::ViewsError;
use super::table::{column, read_records, shards_holding};
use crate::graph::{Direction, Location};
use crate::projection::heading_change_deg;

/// What a written contact sheet holds.
#[derive(Debug, Clone, PartialEq)]
pub struct Preview {
    /// The locations shown, top to bottom.
    pub location_ids: Vec<u32>,
    /// Whether map tiles were found and shown.
    pub tiles: bool,
}

/// Gap between images, pixels.
const GAP: u32 = 6;
const BACKGROUND: Rgb<u8> = Rgb([40, 40, 40]);

/// Writes the contact sheet of `n` seeded random locations to `png`.
pub fn write_preview(
    dir: &Path,
    locations: &[Location],
    n: usize,
    seed: u64,
    spec: CropSpec,
    png: &Path,
) -> Result<Preview, ViewsError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x0070_7265_7669_6577);
    let n = n.min(locations.len());
    let mut ids: Vec<u32> = rand::seq::index::sample(&mut rng, locations.len(), n)
        .into_iter()
        .map(|i| i as u32)
        .collect();
    ids.sort_unstable();
    let records = read_records(dir, &ids)?;
    let tiles = read_tiles(dir, &ids, locations)?;
    let s = spec.view_px;
    let width = 6 * s + 4 * GAP;
    let height = (s + GAP) * records.len().max(1) as u32 + GAP;
    let mut sheet = RgbImage::from_pixel(width, height, BACKGROUND);
    for (row, r) in records.iter().enumerate() {
        let y = GAP + row as u32 * (s + GAP);
        let four = r
            .four_image(spec, Direction::Forward, Jitter::NONE)
            .map_err(|e| ViewsError::BadTable {
                path: dir.join("views-*.parquet"),
                message: format!(
                    "location {}: unreadable panorama ({e}); rerun `yah views`",
                    r.location_id
                ),
            })?;
        image::imageops::replace(&mut sheet, &four.strip(), GAP as i64, y as i64);
        if let Some(t) = tiles.as_ref().and_then(|t| t.get(&r.location_id)) {
            for (k, tile) in t.iter().enumerate() {
                if let Some(tile) = tile {
                    let small =
                        image::imageops::resize(tile, s, s, image::imageops::FilterType::Triangle);
                    let x = GAP + 4 * s + GAP + k as u32 * (s + GAP);
                    image::imageops::replace(&mut sheet, &small, x as i64, y as i64);
                }
            }
        }
    }
    let mut bytes = std::io::Cursor::new(Vec::new());
    sheet
        .write_to(&mut bytes, image::ImageFormat::Png)
        .expect("encoding a PNG to memory cannot fail");
    crate::store::write_bytes_atomic(png, bytes.get_ref())?;
    Ok(Preview {
        location_ids: records.iter().map(|r| r.location_id).collect(),
        tiles: tiles.is_some(),
    })
}

/// A location's S1 and S2 tiles (either may be missing).
pub type TilePair = [Option<RgbImage>; 2];

/// The S1 and S2 tiles of `ids` facing each location's forward heading, or
/// `None` when the tiles set is absent or incomplete.
pub fn read_tiles(
    dir: &Path,
    ids: &[u32],
    locations: &[Location],
) -> Result<Option<HashMap<u32, TilePair>>, ViewsError> {
    let Ok(m) = crate::shards::verify(dir, "tiles") else {
        return Ok(None);
    };
    // Best (smallest heading difference) tile per location and scale.
    let mut best: HashMap<(u32, usize), (f64, Vec<u8>)> = HashMap::new();
    for path in shards_holding(dir, &m, ids) {
        for b in crate::store::read_parquet(&path)? {
            let loc = column::<UInt32Array>(&b, "location_id");
            let scale = column::<StringArray>(&b, "scale");
            let heading = column::<Float32Array>(&b, "heading_deg");
            let png = column::<BinaryArray>(&b, "png");
            let (Some(loc), Some(scale), Some(png)) = (loc, scale, png) else {
                return Err(ViewsError::BadTable {
                    path,
                    message: "expected tiles columns `location_id` u32, `scale` utf8, `png` binary; rerun `yah tiles`".into(),
                });
            };
            for i in 0..b.num_rows() {
                let l = loc.value(i);
                if !ids.contains(&l) {
                    continue;
                }
                let k = match scale.value(i) {
                    "s1" => 0,
                    "s2" => 1,
                    _ => continue,
                };
                let diff = heading.filter(|h| !h.is_null(i)).map_or(0.0, |h| {
                    heading_change_deg(locations[l as usize].heading_deg as f64, h.value(i) as f64)
                        .abs()
                });
                if best.get(&(l, k)).is_none_or(|(d, _)| diff < *d) {
                    best.insert((l, k), (diff, png.value(i).to_vec()));
                }
            }
        }
    }
    let mut out: HashMap<u32, TilePair> = HashMap::new();
    for ((l, k), (_, bytes)) in best {
        let img = image::load_from_memory(&bytes).map_err(|e| ViewsError::BadTable {
            path: dir.join("tiles-*.parquet"),
            message: format!("location {l}: unreadable tile PNG ({e}); rerun `yah tiles`"),
        })?;
        out.entry(l).or_default()[k] = Some(img.into_rgb8());
    }
    Ok(Some(out))
}
