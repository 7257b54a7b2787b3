//! Tile images: PNG encoding (RGB, fast deflate), decoding, and the 180°
//! turn that gives the tile of the reverse direction of travel.

use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::{ImageEncoder, RgbImage};
use tiny_skia::Pixmap;

/// The RGB pixels of an opaque pixmap (its alpha is dropped; with an opaque
/// background premultiplied and straight colour are the same).
pub fn to_rgb(pm: &Pixmap) -> RgbImage {
    let mut rgb = Vec::new();
    pixmap_rgb(pm, &mut rgb);
    RgbImage::from_raw(pm.width(), pm.height(), rgb).expect("buffer matches size")
}

/// The RGB bytes of an opaque pixmap into `out` (row by row, no padding).
pub fn pixmap_rgb(pm: &Pixmap, out: &mut Vec<u8>) {
    let n = (pm.width() * pm.height()) as usize;
    out.resize(n * 3, 0);
    // Four pixels (16 bytes RGBA) at a time into 12 bytes RGB, as three
    // little-endian words: R0G0B0R1 G1B1R2G2 B2R3G3B3.
    let (src, dst) = (pm.data(), &mut out[..]);
    let quads = n / 4;
    for (d, s) in dst[..quads * 12]
        .chunks_exact_mut(12)
        .zip(src[..quads * 16].chunks_exact(16))
    {
        let s: &[u8; 16] = s.try_into().expect("16 bytes");
        let d: &mut [u8; 12] = d.try_into().expect("12 bytes");
        let w = |i: usize| u32::from_le_bytes([s[i], s[i + 1], s[i + 2], s[i + 3]]);
        let (w0, w1, w2, w3) = (w(0), w(4), w(8), w(12));
        let o = [
            (w0 & 0x00ff_ffff) | (w1 << 24),
            ((w1 >> 8) & 0xffff) | (w2 << 16),
            ((w2 >> 16) & 0xff) | (w3 << 8),
        ];
        for (d, o) in d.chunks_exact_mut(4).zip(o) {
            d.copy_from_slice(&o.to_le_bytes());
        }
    }
    for (d, s) in dst[quads * 12..]
        .chunks_exact_mut(3)
        .zip(src[quads * 16..].chunks_exact(4))
    {
        d.copy_from_slice(&s[..3]);
    }
}

/// Encodes an RGB image as PNG with fast compression. Deterministic: the
/// same pixels give the same bytes.
pub fn encode_png(img: &RgbImage, out: &mut Vec<u8>) {
    encode_rgb(img.as_raw(), img.width(), img.height(), out);
}

/// Encodes `width` × `height` RGB bytes as PNG into `out`: fdeflate's fast
/// deflate (image's `CompressionType::Fast`) on rows filtered with `Up`.
pub fn encode_rgb(rgb: &[u8], width: u32, height: u32, out: &mut Vec<u8>) {
    out.clear();
    let enc = PngEncoder::new_with_quality(&mut *out, CompressionType::Fast, FilterType::Up);
    enc.write_image(rgb, width, height, image::ExtendedColorType::Rgb8)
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
    fn rgb_of_a_pixmap_drops_alpha_in_order() {
        // 7 pixels: one run of four and a tail of three.
        let mut pm = Pixmap::new(7, 1).unwrap();
        for (i, p) in pm.data_mut().chunks_exact_mut(4).enumerate() {
            p.copy_from_slice(&[i as u8 * 3, i as u8 * 3 + 1, i as u8 * 3 + 2, 255]);
        }
        let mut rgb = Vec::new();
        pixmap_rgb(&pm, &mut rgb);
        assert_eq!(rgb, (0..21).collect::<Vec<u8>>());
    }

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
