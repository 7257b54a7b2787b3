//! Tile images: PNG encoding (RGB, fast deflate), decoding, and the 180°
//! turn that gives the tile of the reverse direction of travel.

use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::{ImageEncoder, RgbImage};
use tiny_skia::Pixmap;

/// The RGB pixels of an opaque pixmap (its alpha is dropped; with an opaque
/// background premultiplied and straight colour are the same).
pub fn to_rgb(pm: &Pixmap) -> RgbImage {
    let mut rgb = Vec::with_capacity((pm.width() * pm.height() * 3) as usize);
    for px in pm.data().chunks_exact(4) {
        rgb.extend_from_slice(&px[..3]);
    }
    RgbImage::from_raw(pm.width(), pm.height(), rgb).expect("buffer matches size")
}

/// Encodes an RGB image as PNG with fast compression. Deterministic: the
/// same pixels give the same bytes.
pub fn encode_png(img: &RgbImage, out: &mut Vec<u8>) {
    out.clear();
    let enc = PngEncoder::new_with_quality(&mut *out, CompressionType::Fast, FilterType::Up);
    enc.write_image(
        img.as_raw(),
        img.width(),
        img.height(),
        image::ExtendedColorType::Rgb8,
    )
    .expect("encoding to memory cannot fail");
}

/// Encodes a rendered tile as PNG bytes.
pub fn pixmap_png(pm: &Pixmap) -> Vec<u8> {
    let mut out = Vec::new();
    encode_png(&to_rgb(pm), &mut out);
    out
}

/// Decodes a tile's PNG bytes to RGB.
pub fn decode_png(bytes: &[u8]) -> Result<RgbImage, image::ImageError> {
    Ok(image::load_from_memory_with_format(bytes, image::ImageFormat::Png)?.to_rgb8())
}

/// The tile of the reverse direction of travel: the same tile turned 180°.
/// Shards store one tile per location and scale; readers call this for the
/// backward direction.
pub fn rotate_180(img: &RgbImage) -> RgbImage {
    image::imageops::rotate180(img)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn png_round_trips_and_is_deterministic() {
        let img = RgbImage::from_fn(16, 8, |x, y| image::Rgb([x as u8 * 9, y as u8 * 20, 7]));
        let (mut a, mut b) = (Vec::new(), Vec::new());
        encode_png(&img, &mut a);
        encode_png(&img, &mut b);
        assert_eq!(a, b);
        assert_eq!(decode_png(&a).unwrap(), img);
        let r = rotate_180(&img);
        assert_eq!(r.get_pixel(15, 7), img.get_pixel(0, 0));
        assert_eq!(rotate_180(&r), img);
    }
}
