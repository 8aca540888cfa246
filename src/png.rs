//! The one PNG encoder: gray 8-bit and 16-bit images and RGB pictures, in memory.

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

/// Encode a gray image for a frame sequence: the `png` crate's fast deflate
/// (`fdeflate`) with the `Up` filter, several times quicker than the default
/// that [`encode`] uses, for files a little larger. Each of a sequence's thousands
/// of frames pays this, where a static field's one image does not care.
pub fn encode_fast(width: usize, height: usize, pixels: Pixels<'_>) -> Vec<u8> {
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
