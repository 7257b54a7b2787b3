//! Reading StreetLearn panoramas for the locations the graph stage imported.
//!
//! The graph stage (`yah graph --streetlearn DIR`) turns StreetLearn's
//! `nodes.txt`/`links.txt` into locations and writes
//! `<out>/streetlearn_panos.parquet` (`location_id` u32, `pano_id` utf8).
//! This module finds `<DIR>/<pano_id>.jpg` for each of them, checks it is an
//! equirectangular (2:1) JPEG, and prepares it for storage.
//!
//! StreetLearn's panoramas already face their own yaw at the centre column,
//! which is the location's heading, so they are stored as they are, never
//! rotated (see [`crate::views::crop`]).

use std::path::{Path, PathBuf};

use arrow::array::{Array, StringArray, UInt32Array};
use image::RgbImage;

use super::error::ViewsError;
use super::table::{column, encode_jpeg};
use crate::store::{StoreError, read_parquet};

/// The file name of the pano list, in the output directory.
pub const PANOS_FILE: &str = "streetlearn_panos.parquet";

/// Reads the pano list: `pano_ids[location_id]`, checking that every one of
/// the `n_locations` locations has exactly one pano.
pub fn read_pano_ids(path: &Path, n_locations: usize) -> Result<Vec<String>, ViewsError> {
    let bad = |message: String| ViewsError::BadTable {
        path: path.to_path_buf(),
        message,
    };
    let mut ids: Vec<Option<String>> = vec![None; n_locations];
    for batch in read_parquet(path)? {
        let loc = column::<UInt32Array>(&batch, "location_id");
        let pano = column::<StringArray>(&batch, "pano_id");
        let (Some(loc), Some(pano)) = (loc, pano) else {
            return Err(bad(
                "expected columns `location_id` (u32) and `pano_id` (utf8); rebuild it with `yah graph --streetlearn DIR`".into(),
            ));
        };
        for i in 0..batch.num_rows() {
            let l = loc.value(i) as usize;
            if pano.is_null(i) || pano.value(i).is_empty() {
                return Err(bad(format!("location {l} has an empty pano_id")));
            }
            let slot = ids.get_mut(l).ok_or_else(|| {
                bad(format!(
                    "location {l} is not in locations.parquet ({n_locations} locations); the two files come from different `yah graph` runs, rerun it"
                ))
            })?;
            if slot.is_some() {
                return Err(bad(format!("location {l} is listed twice")));
            }
            *slot = Some(pano.value(i).to_string());
        }
    }
    ids.into_iter()
        .enumerate()
        .map(|(l, p)| {
            p.ok_or_else(|| {
                bad(format!(
                    "location {l} has no pano; rerun `yah graph --streetlearn DIR`"
                ))
            })
        })
        .collect()
}

/// The JPEG of `pano_id` in the StreetLearn folder `dir`.
pub fn panorama_path(dir: &Path, pano_id: &str) -> PathBuf {
    dir.join(format!("{pano_id}.jpg"))
}

/// Reads the JPEG bytes of a location's panorama.
pub fn read_panorama(dir: &Path, location_id: u32, pano_id: &str) -> Result<Vec<u8>, ViewsError> {
    let file = panorama_path(dir, pano_id);
    std::fs::read(&file).map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotFound {
            ViewsError::MissingPanorama {
                file,
                location_id,
                pano_id: pano_id.to_string(),
            }
        } else {
            StoreError::io(&file, e).into()
        }
    })
}

/// Decodes a panorama's JPEG, checking it is equirectangular (2:1).
pub fn decode_panorama(
    bytes: &[u8],
    file: &Path,
    location_id: u32,
) -> Result<RgbImage, ViewsError> {
    let bad = |message: String| ViewsError::BadPanorama {
        file: file.to_path_buf(),
        location_id,
        message,
    };
    let img = image::load_from_memory_with_format(bytes, image::ImageFormat::Jpeg)
        .map_err(|e| bad(format!("not a readable JPEG ({e}); replace the file")))?
        .into_rgb8();
    let (w, h) = img.dimensions();
    if w != 2 * h || h == 0 {
        return Err(bad(format!(
            "{w}×{h} is not an equirectangular panorama (width must be twice the height)"
        )));
    }
    Ok(img)
}

/// The stored form of a panorama: its JPEG bytes and size. With
/// `width == 0` the original bytes are kept as they are (after checking
/// they decode); otherwise the panorama is resampled to `width × width/2`
/// (Catmull-Rom) and encoded at `quality`.
pub fn prepare(
    dir: &Path,
    location_id: u32,
    pano_id: &str,
    width: u32,
    quality: u8,
) -> Result<(Vec<u8>, u32, u32), ViewsError> {
    let bytes = read_panorama(dir, location_id, pano_id)?;
    let file = panorama_path(dir, pano_id);
    let img = decode_panorama(&bytes, &file, location_id)?;
    if width == 0 || width == img.width() {
        let (w, h) = img.dimensions();
        return Ok((bytes, w, h));
    }
    let small = image::imageops::resize(
        &img,
        width,
        width / 2,
        image::imageops::FilterType::CatmullRom,
    );
    Ok((encode_jpeg(&small, quality), width, width / 2))
}
