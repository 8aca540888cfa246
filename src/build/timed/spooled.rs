//! A built sequence's 8-bit images as its verification reads them
//! (`verify::timed::FrameImages`): the first few held from the render pass, up
//! to [`HELD_GRAY8`] bytes, the rest read back from the spool they were written
//! into and decoded (PNG is lossless: the very bytes emitted), so verifying a
//! long sequence holds no more of its images than a short one. An image the
//! spool cannot give back (a failed write: the set is then refused, but the
//! report is still made) is rendered again, the same bits.

use std::borrow::Cow;

use crate::build::files::Spool;
use crate::verify::timed::FrameImages;

/// Bytes of 8-bit images kept in memory from the render pass for the
/// verification (the first images, in order; 64 of 1280 × 800).
pub const HELD_GRAY8: usize = 64 << 20;

/// How many of a sequence's first images [`HELD_GRAY8`] holds, at least one
/// (the first, which `Built` keeps anyway).
pub fn held_count(width: usize, height: usize, held_bytes: usize) -> usize {
    (held_bytes / (width * height).max(1)).max(1)
}

/// A sequence's images: held, spooled, or made again.
pub struct Spooled<'a> {
    /// Per distinct image: its pixels if the render pass kept them.
    pub held: Vec<Option<&'a [u8]>>,
    pub spool: &'a Spool,
    /// Per distinct image: its spooled 8-bit PNG's name.
    pub names: Vec<&'a str>,
    pub width: usize,
    pub height: usize,
    /// Image `k` rendered again, as the render pass made it.
    pub again: &'a (dyn Fn(usize) -> Vec<u8> + Sync),
}

impl Spooled<'_> {
    /// Image `k` read back from the spool, if it is there whole and of the
    /// sequence's size and kind.
    fn read_back(&self, k: usize) -> Option<Vec<u8>> {
        let file = std::fs::File::open(self.spool.path(self.names.get(k)?)).ok()?;
        decode_gray8(std::io::BufReader::new(file), self.width, self.height)
    }
}

impl FrameImages for Spooled<'_> {
    fn count(&self) -> usize {
        self.held.len()
    }

    fn gray8(&self, i: usize) -> Cow<'_, [u8]> {
        match self.held[i] {
            Some(g) => Cow::Borrowed(g),
            None => Cow::Owned(self.read_back(i).unwrap_or_else(|| (self.again)(i))),
        }
    }
}

/// An 8-bit gray PNG of `width` × `height` pixels, decoded; `None` for anything
/// else (another size or kind, a truncated file).
fn decode_gray8(
    from: impl std::io::BufRead + std::io::Seek,
    width: usize,
    height: usize,
) -> Option<Vec<u8>> {
    let mut reader = png::Decoder::new(from).read_info().ok()?;
    let info = reader.info();
    let fits = info.width as usize == width
        && info.height as usize == height
        && info.color_type == png::ColorType::Grayscale
        && info.bit_depth == png::BitDepth::Eight
        && !info.interlaced;
    if !fits {
        return None;
    }
    let mut pixels = vec![0u8; width * height];
    let out = reader.next_frame(&mut pixels).ok()?;
    (out.width as usize == width && out.height as usize == height && out.line_size == width)
        .then_some(pixels)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::png::{Pixels, encode_fast};

    #[test]
    fn a_spooled_image_reads_back_as_emitted() {
        let (w, h) = (37, 11);
        let img: Vec<u8> = (0..w * h).map(|k| (k * 7 % 251) as u8).collect();
        let png = encode_fast(w, h, Pixels::Gray8(&img));
        let cursor = || std::io::Cursor::new(png.as_slice());
        assert_eq!(decode_gray8(cursor(), w, h), Some(img.clone()));
        // Another size, a 16-bit image, a truncated file: refused, not misread.
        assert_eq!(decode_gray8(cursor(), w + 1, h), None);
        let wide: Vec<u16> = img.iter().map(|&g| u16::from(g) * 257).collect();
        let png16 = encode_fast(w, h, Pixels::Gray16(&wide));
        assert_eq!(
            decode_gray8(std::io::Cursor::new(png16.as_slice()), w, h),
            None
        );
        let cut = &png[..png.len() / 2];
        assert_eq!(decode_gray8(std::io::Cursor::new(cut), w, h), None);
    }

    #[test]
    fn held_spooled_and_remade_images_are_the_same() {
        let (w, h) = (8, 5);
        let images: Vec<Vec<u8>> = (0..3u8)
            .map(|s| (0..w * h).map(|k| (k as u8).wrapping_mul(s + 3)).collect())
            .collect();
        let dir = std::env::temp_dir().join(format!("stmc-spooled-{}", std::process::id()));
        let spool = Spool::new(&dir);
        let names: Vec<String> = (0..3).map(|k| format!("{k:05}.png")).collect();
        for (n, g) in names.iter().zip(&images) {
            spool.put(n, &encode_fast(w, h, Pixels::Gray8(g)));
        }
        // Image 1 spooled whole, image 2 truncated (made again), image 0 held.
        let full = std::fs::read(spool.path(&names[2])).unwrap();
        std::fs::write(spool.path(&names[2]), &full[..full.len() - 20]).unwrap();
        let made = std::sync::atomic::AtomicUsize::new(0);
        let again = |k: usize| {
            made.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            images[k].clone()
        };
        let s = Spooled {
            held: vec![Some(images[0].as_slice()), None, None],
            spool: &spool,
            names: names.iter().map(String::as_str).collect(),
            width: w,
            height: h,
            again: &again,
        };
        assert!(matches!(s.gray8(0), Cow::Borrowed(_)));
        for (k, g) in images.iter().enumerate() {
            assert_eq!(&*s.gray8(k), g.as_slice(), "image {k}");
        }
        assert_eq!(made.load(std::sync::atomic::Ordering::Relaxed), 1);
        drop(s);
        drop(spool);
        let _ = std::fs::remove_dir_all(&dir);
        assert_eq!(held_count(1280, 800, HELD_GRAY8), 65);
        assert_eq!(held_count(1280, 800, 0), 1);
    }
}
