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
    decode_panorama_at_least(bytes, file, location_id, 0).map(|(img, _)| img)
}

/// As [`decode_panorama`], but decoded straight at a reduced size when the
/// panorama is wider than `min_width`: the JPEG's DCT is scaled by 1/2, 1/4
/// or 1/8 (the smallest that keeps at least `min_width` columns), which
/// skips most of the inverse-DCT and colour-conversion work. A 1664-wide
/// StreetLearn panorama needed for 832-wide storage, or for 128 px views of
/// 100° (461 columns), is decoded at 832 × 416. Returns the image and the
/// file's own width.
pub fn decode_panorama_at_least(
    bytes: &[u8],
    file: &Path,
    location_id: u32,
    min_width: u32,
) -> Result<(RgbImage, u32), ViewsError> {
    let bad = |message: String| ViewsError::BadPanorama {
        file: file.to_path_buf(),
        location_id,
        message,
    };
    let unreadable =
        |e: &dyn std::fmt::Display| bad(format!("not a readable JPEG ({e}); replace the file"));
    let mut dec = jpeg_decoder::Decoder::new(bytes);
    dec.read_info().map_err(|e| unreadable(&e))?;
    let info = dec.info().ok_or_else(|| unreadable(&"no frame header"))?;
    let (w0, h0) = (info.width, info.height);
    if w0 as u32 != 2 * h0 as u32 || h0 == 0 {
        return Err(bad(format!(
            "{w0}×{h0} is not an equirectangular panorama (width must be twice the height)"
        )));
    }
    if min_width > 0 && min_width < w0 as u32 {
        // The decoder picks the smallest scale at least this large.
        let want_w = min_width.min(u16::MAX as u32) as u16;
        dec.scale(want_w, want_w.div_ceil(2))
            .map_err(|e| unreadable(&e))?;
    }
    let pixels = dec.decode().map_err(|e| unreadable(&e))?;
    let info = dec.info().expect("decoded");
    let (w, h) = (info.width as u32, info.height as u32);
    let rgb = match info.pixel_format {
        jpeg_decoder::PixelFormat::RGB24 => pixels,
        jpeg_decoder::PixelFormat::L8 => pixels.iter().flat_map(|&v| [v, v, v]).collect(),
        other => {
            return Err(bad(format!(
                "{other:?} JPEGs are not supported; convert it to RGB"
            )));
        }
    };
    let img = RgbImage::from_raw(w, h, rgb).ok_or_else(|| bad("decoded size mismatch".into()))?;
    Ok((img, w0 as u32))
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
    let (img, original_width) = decode_panorama_at_least(&bytes, &file, location_id, width)?;
    if width == 0 || width == original_width {
        return Ok((bytes, original_width, original_width / 2));
    }
    if img.width() == width {
        return Ok((encode_jpeg(&img, quality), width, width / 2));
    }
    let small = image::imageops::resize(
        &img,
        width,
        width / 2,
        image::imageops::FilterType::CatmullRom,
    );
    Ok((encode_jpeg(&small, quality), width, width / 2))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pano(w: u32) -> Vec<u8> {
        let img = RgbImage::from_fn(w, w / 2, |x, y| {
            image::Rgb([(x * 3) as u8, (y * 5) as u8, 90])
        });
        crate::views::table::encode_jpeg(&img, 95)
    }

    #[test]
    fn decodes_at_the_smallest_dct_scale_that_is_wide_enough() {
        let f = Path::new("p.jpg");
        let bytes = pano(128);
        for (min, want) in [
            (0, 128),
            (128, 128),
            (100, 128),
            (64, 64),
            (40, 64),
            (20, 32),
            (1, 16),
        ] {
            let (img, own) = decode_panorama_at_least(&bytes, f, 0, min).unwrap();
            assert_eq!(
                (img.width(), img.height(), own),
                (want, want / 2, 128),
                "min {min}"
            );
        }
        // Half-scale decoding agrees with a full decode downsampled.
        let (full, _) = decode_panorama_at_least(&bytes, f, 0, 0).unwrap();
        let (half, _) = decode_panorama_at_least(&bytes, f, 0, 64).unwrap();
        let small = image::imageops::resize(&full, 64, 32, image::imageops::FilterType::Triangle);
        let diff: f64 = small
            .as_raw()
            .iter()
            .zip(half.as_raw())
            .map(|(&a, &b)| (a as f64 - b as f64).abs())
            .sum::<f64>()
            / small.as_raw().len() as f64;
        assert!(diff < 4.0, "mean difference {diff}");
    }

    #[test]
    fn a_non_equirectangular_jpeg_is_rejected_before_decoding() {
        let img = RgbImage::new(40, 40);
        let bytes = crate::views::table::encode_jpeg(&img, 90);
        let e = decode_panorama_at_least(&bytes, Path::new("sq.jpg"), 7, 10).unwrap_err();
        assert!(
            e.to_string().contains("sq.jpg") && e.to_string().contains("40×40"),
            "{e}"
        );
    }
}
