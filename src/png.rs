//! The one PNG encoder: gray 8-bit and 16-bit images and RGB pictures, in memory.

mod deflate;

use image::{ImageBuffer, ImageFormat, Luma, Pixel, PixelWithColorType, Rgb};

/// Pixel layouts the compiler writes.
pub enum Pixels<'a> {
    Gray8(&'a [u8]),
    Gray16(&'a [u16]),
    Rgb8(&'a [u8]),
}

/// Encode a row-major image (top row first) as PNG bytes.
pub fn encode(width: usize, height: usize, pixels: Pixels<'_>) -> Vec<u8> {
    match pixels {
        Pixels::Gray8(d) => encode_as::<Luma<u8>>(width, height, d),
        Pixels::Gray16(d) => encode_as::<Luma<u16>>(width, height, d),
        Pixels::Rgb8(d) => encode_as::<Rgb<u8>>(width, height, d),
    }
}

fn encode_as<P>(width: usize, height: usize, data: &[P::Subpixel]) -> Vec<u8>
where
    P: Pixel + PixelWithColorType,
    [P::Subpixel]: image::EncodableLayout,
{
    let img: ImageBuffer<P, &[P::Subpixel]> =
        ImageBuffer::from_raw(width as u32, height as u32, data).expect("buffer matches size");
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, ImageFormat::Png)
        .expect("PNG encoding into memory");
    out.into_inner()
}

/// Encode a gray image for a frame sequence: several times quicker than the
/// default that [`encode`] uses, for files a little larger. Each of a
/// sequence's thousands of frames pays this, where a static field's one image
/// does not care. 8-bit images (and RGB): the `png` crate's fast deflate
/// (`fdeflate`, runs of zeros and a fixed code) with the `Up` filter. 16-bit
/// images: the `Sub` filter and a Huffman code fitted to the image's bytes
/// (`deflate::zlib_literals`; a quarter smaller than `fdeflate`, whose code
/// suits filtered 8-bit images, and twice as quick), unless most filtered
/// bytes are zeros (then as 8-bit ones are). Every inflater decodes both.
pub fn encode_fast(width: usize, height: usize, pixels: Pixels<'_>) -> Vec<u8> {
    if let Pixels::Gray16(d) = pixels
        && let Some(z) = deflate::zlib_literals(&sub_filtered(width, d))
    {
        let mut out = Vec::with_capacity(z.len() + 64);
        let mut enc = png::Encoder::new(&mut out, width as u32, height as u32);
        enc.set_color(png::ColorType::Grayscale);
        enc.set_depth(png::BitDepth::Sixteen);
        let mut w = enc.write_header().expect("PNG header into memory");
        w.write_chunk(png::chunk::IDAT, &z)
            .expect("PNG encoding into memory");
        w.finish().expect("PNG encoding into memory");
        return out;
    }
    let mut out = Vec::new();
    let mut enc = png::Encoder::new(&mut out, width as u32, height as u32);
    let bytes: std::borrow::Cow<[u8]> = match pixels {
        Pixels::Gray8(d) => {
            enc.set_color(png::ColorType::Grayscale);
            enc.set_depth(png::BitDepth::Eight);
            d.into()
        }
        Pixels::Gray16(d) => {
            enc.set_color(png::ColorType::Grayscale);
            enc.set_depth(png::BitDepth::Sixteen);
            // PNG's byte order, in a straight loop (a `flat_map` collected
            // grows its vector a byte at a time).
            let mut be = vec![0u8; 2 * d.len()];
            for (b, v) in be.chunks_exact_mut(2).zip(d) {
                b.copy_from_slice(&v.to_be_bytes());
            }
            be.into()
        }
        Pixels::Rgb8(d) => {
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            d.into()
        }
    };
    enc.set_compression(png::Compression::Fast);
    enc.set_filter(png::Filter::Up);
    let mut w = enc.write_header().expect("PNG header into memory");
    w.write_image_data(&bytes)
        .expect("PNG encoding into memory");
    w.finish().expect("PNG encoding into memory");
    // A sequence holds thousands of these until they are written: without the
    // growth slack, which doubled the peak memory of 2400 frames (8.4 GB).
    out.shrink_to_fit();
    out
}

/// A 16-bit gray image's rows as PNG stores them under the `Sub` filter (type
/// 1 before each row): each sample's big-endian bytes less those of the
/// sample to its left, byte by byte, modulo 256 (the first sample as it is).
fn sub_filtered(width: usize, samples: &[u16]) -> Vec<u8> {
    let w = width.max(1);
    let mut out = vec![0u8; samples.len().div_ceil(w) * (1 + 2 * w)];
    for (row, o) in samples.chunks(w).zip(out.chunks_exact_mut(1 + 2 * w)) {
        o[0] = 1;
        let mut left = [0u8; 2];
        for (s, b) in row.iter().zip(o[1..].chunks_exact_mut(2)) {
            let v = s.to_be_bytes();
            b[0] = v[0].wrapping_sub(left[0]);
            b[1] = v[1].wrapping_sub(left[1]);
            left = v;
        }
    }
    out
}

/// An animated PNG (APNG, through the `png` crate's `set_animated`) of 8-bit gray
/// frames of one size, each shown for its delay in milliseconds (at least 1,
/// at most 65 535), looping for ever. `frames` must not be empty.
pub fn encode_apng(width: usize, height: usize, frames: &[(Vec<u8>, u16)]) -> Vec<u8> {
    let mut out = Vec::new();
    let mut enc = png::Encoder::new(&mut out, width as u32, height as u32);
    enc.set_color(png::ColorType::Grayscale);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_compression(png::Compression::Fast);
    enc.set_filter(png::Filter::Up);
    enc.set_animated(frames.len().max(1) as u32, 0)
        .expect("at least one frame");
    let mut w = enc.write_header().expect("PNG header into memory");
    for (data, ms) in frames {
        w.set_frame_delay((*ms).max(1), 1000)
            .expect("an animated image");
        w.write_image_data(data).expect("APNG frame into memory");
    }
    w.finish().expect("APNG encoding into memory");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A frame's 16-bit image decodes to its samples, coded either way (fitted
    /// literals; mostly flat, by `fdeflate`), as does its 8-bit one: rows that
    /// are not a multiple of any chunk wide, every byte value, both extremes.
    #[test]
    fn frames_decode_to_their_samples() {
        let (w, h) = (203, 37);
        let smooth: Vec<u16> = (0..w * h)
            .map(|k| {
                let (x, y) = ((k % w) as f64, (k / w) as f64);
                (32767.5 + 32767.5 * (0.05 * x + 0.031 * y * y / 37.0).sin()).round() as u16
            })
            .collect();
        let mut flat = vec![1000u16; w * h];
        flat[5] = u16::MAX;
        flat[w * h - 1] = 0;
        for (samples, literal) in [(smooth, true), (flat, false)] {
            let png = encode_fast(w, h, Pixels::Gray16(&samples));
            let img = image::load_from_memory(&png).unwrap();
            assert_eq!(img.color(), image::ColorType::L16);
            assert_eq!(img.to_luma16().into_raw(), samples);
            assert_eq!(
                deflate::zlib_literals(&sub_filtered(w, &samples)).is_some(),
                literal
            );
            let g8: Vec<u8> = samples.iter().map(|&v| (v >> 8) as u8).collect();
            let png = encode_fast(w, h, Pixels::Gray8(&g8));
            let img = image::load_from_memory(&png).unwrap();
            assert_eq!(img.to_luma8().into_raw(), g8);
        }
    }

    /// The filtered rows, read back as a decoder undoes `Sub`, are the samples.
    #[test]
    fn sub_filtered_rows_add_back_up() {
        let (w, h) = (5usize, 3usize);
        let samples: Vec<u16> = (0..(w * h) as u16)
            .map(|k| k.wrapping_mul(40_503))
            .collect();
        let rows = sub_filtered(w, &samples);
        assert_eq!(rows.len(), h * (1 + 2 * w));
        for (row, o) in samples.chunks(w).zip(rows.chunks(1 + 2 * w)) {
            assert_eq!(o[0], 1);
            let mut bytes = o[1..].to_vec();
            for i in 2..bytes.len() {
                bytes[i] = bytes[i].wrapping_add(bytes[i - 2]);
            }
            let back: Vec<u16> = bytes
                .chunks(2)
                .map(|b| u16::from_be_bytes([b[0], b[1]]))
                .collect();
            assert_eq!(back, row);
        }
    }
}
