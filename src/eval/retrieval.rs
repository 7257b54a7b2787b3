//! The retrieval figure of the report: seeded query 4-images, each beside
//! the five map tiles nearest to it by descriptor distance, with the true
//! tile framed in green (or shown after them, framed in orange, when it is
//! not among the five). It needs the images, so it is drawn for yah's own
//! datasets (views and tiles shards) and not for the authors' release,
//! which has descriptors only.

use std::path::{Path, PathBuf};

use image::{Rgb, RgbImage};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::graph::{Direction, Location};
use crate::localise::golden::Descriptors;
use crate::views::{CropSpec, Jitter, ViewsError, read_records};

/// Where an area's images are: the dataset's shards and what each golden
/// state (row of the descriptor arrays) is.
#[derive(Debug, Clone)]
pub struct AreaImages {
    /// The dataset directory (`views-*.parquet`, `tiles-*.parquet`).
    pub dataset: PathBuf,
    /// Every location of the dataset, indexed by id.
    pub locations: Vec<Location>,
    /// Per golden state, in order: its location and direction of travel.
    pub states: Vec<(u32, Direction)>,
    /// How the views are cropped from the panoramas.
    pub spec: CropSpec,
}

/// One query of the figure.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RetrievalRow {
    /// The query's golden state.
    pub state: usize,
    /// Its location.
    pub location_id: u32,
    /// The rank (1 = nearest) of its own tile among all the area's tiles.
    pub rank: usize,
    /// The five nearest tiles' states, nearest first.
    pub top5: Vec<usize>,
}

const GAP: u32 = 6;
const FRAME: u32 = 4;
const BACKGROUND: Rgb<u8> = Rgb([40, 40, 40]);
const TRUE_IN_TOP: Rgb<u8> = Rgb([40, 200, 60]);
const TRUE_ELSEWHERE: Rgb<u8> = Rgb([240, 150, 30]);

/// The nearest map rows to image row `q` (ties by index, as the metrics
/// break them) and the rank of row `q` itself.
fn nearest(image: &Descriptors, map: &Descriptors, q: usize, k: usize) -> (Vec<usize>, usize) {
    let qv = image.row(q);
    let d: Vec<f32> = (0..map.rows())
        .map(|j| {
            qv.iter()
                .zip(map.row(j))
                .map(|(a, b)| (a - b) * (a - b))
                .sum::<f32>()
        })
        .collect();
    let mut order: Vec<usize> = (0..d.len()).collect();
    order.sort_by(|&a, &b| d[a].total_cmp(&d[b]).then(a.cmp(&b)));
    let rank = order.iter().position(|&j| j == q).map_or(0, |p| p + 1);
    order.truncate(k);
    (order, rank)
}

/// Draws a [`FRAME`]-pixel frame of `c` just inside `img`'s border.
fn frame(img: &mut RgbImage, c: Rgb<u8>) {
    let (w, h) = img.dimensions();
    for y in 0..h {
        for x in 0..w {
            if x < FRAME || y < FRAME || x + FRAME >= w || y + FRAME >= h {
                img.put_pixel(x, y, c);
            }
        }
    }
}

/// Writes the figure of `queries` seeded queries to `png` and returns its
/// rows, or `None` when the area's views or tiles are not all at hand.
pub fn write_retrieval_figure(
    images: &AreaImages,
    image: &Descriptors,
    map: &Descriptors,
    queries: usize,
    seed: u64,
    png: &Path,
) -> Result<Option<Vec<RetrievalRow>>, ViewsError> {
    let n = images.states.len().min(image.rows()).min(map.rows());
    if n == 0 {
        return Ok(None);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x7265_7472_6965_7665);
    let mut picked: Vec<usize> = rand::seq::index::sample(&mut rng, n, queries.min(n)).into_vec();
    picked.sort_unstable();
    let rows: Vec<RetrievalRow> = picked
        .iter()
        .map(|&q| {
            let (top5, rank) = nearest(image, map, q, 5);
            RetrievalRow {
                state: q,
                location_id: images.states[q].0,
                rank,
                top5,
            }
        })
        .collect();
    let mut ids: Vec<u32> = rows
        .iter()
        .flat_map(|r| std::iter::once(r.state).chain(r.top5.iter().copied()))
        .map(|s| images.states[s].0)
        .collect();
    ids.sort_unstable();
    ids.dedup();
    let Ok(records) = read_records(&images.dataset, &ids) else {
        return Ok(None);
    };
    let Some(tiles) = crate::views::preview::read_tiles(&images.dataset, &ids, &images.locations)?
    else {
        return Ok(None);
    };
    let s = images.spec.view_px;
    // The tile of a state: its location's S1 tile, turned 180° for the
    // backward direction, at the views' size.
    let tile = |state: usize| -> Option<RgbImage> {
        let (id, dir) = images.states[state];
        let t = tiles.get(&id)?[0].as_ref()?;
        let t = image::imageops::resize(t, s, s, image::imageops::FilterType::Triangle);
        Some(match dir {
            Direction::Forward => t,
            Direction::Backward => image::imageops::rotate180(&t),
        })
    };
    let width = 4 * s + GAP + 6 * (s + GAP) + 2 * GAP;
    let height = (s + GAP) * rows.len() as u32 + GAP;
    let mut sheet = RgbImage::from_pixel(width, height, BACKGROUND);
    for (i, r) in rows.iter().enumerate() {
        let y = (GAP + i as u32 * (s + GAP)) as i64;
        let (id, dir) = images.states[r.state];
        let Some(rec) = records.iter().find(|x| x.location_id == id) else {
            return Ok(None);
        };
        let four = rec
            .four_image(images.spec, dir, Jitter::NONE)
            .map_err(|e| ViewsError::BadTable {
                path: images.dataset.join("views-*.parquet"),
                message: format!("location {id}: unreadable panorama ({e}); rerun `yah views`"),
            })?;
        image::imageops::replace(&mut sheet, &four.strip(), GAP as i64, y);
        let x0 = GAP + 4 * s + GAP;
        for (k, &c) in r.top5.iter().enumerate() {
            let Some(mut t) = tile(c) else {
                return Ok(None);
            };
            if c == r.state {
                frame(&mut t, TRUE_IN_TOP);
            }
            image::imageops::replace(&mut sheet, &t, (x0 + k as u32 * (s + GAP)) as i64, y);
        }
        if !r.top5.contains(&r.state) {
            let Some(mut t) = tile(r.state) else {
                return Ok(None);
            };
            frame(&mut t, TRUE_ELSEWHERE);
            let x = x0 + 5 * (s + GAP) + GAP;
            image::imageops::replace(&mut sheet, &t, x as i64, y);
        }
    }
    let mut bytes = std::io::Cursor::new(Vec::new());
    sheet
        .write_to(&mut bytes, image::ImageFormat::Png)
        .expect("encoding a PNG to memory cannot fail");
    crate::store::write_bytes_atomic(png, bytes.get_ref())?;
    Ok(Some(rows))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn desc(rows: &[[f32; 2]]) -> Descriptors {
        Descriptors {
            dim: 2,
            data: rows.iter().flatten().copied().collect(),
        }
    }

    #[test]
    fn nearest_ranks_by_distance_with_ties_by_index() {
        let image = desc(&[[0.0, 0.0], [5.0, 5.0], [1.0, 0.0]]);
        let map = desc(&[[3.0, 0.0], [1.0, 0.0], [-1.0, 0.0], [0.0, 0.2]]);
        // Row 0's own tile (map row 0) is at distance 3; rows 3, 1, 2 are nearer
        // (1 and 2 tie at 1, broken by index).
        let (top, rank) = nearest(&image, &map, 0, 3);
        assert_eq!(top, vec![3, 1, 2]);
        assert_eq!(rank, 4);
        let (top, rank) = nearest(&image, &map, 2, 5);
        assert_eq!(top[0], 1);
        assert_eq!(rank, 4);
    }
}
