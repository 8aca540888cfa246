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
