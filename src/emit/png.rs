//! PNG encoding and atomic file writes: a failed build never leaves half a file.

use std::io::Write;
use std::path::Path;

use image::{ImageBuffer, ImageFormat, Luma};

pub fn encode_gray8(width: usize, height: usize, data: &[u8]) -> Vec<u8> {
    let img: ImageBuffer<Luma<u8>, &[u8]> =
        ImageBuffer::from_raw(width as u32, height as u32, data).expect("buffer matches size");
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, ImageFormat::Png)
        .expect("PNG encoding into memory");
    out.into_inner()
}

pub fn encode_gray16(width: usize, height: usize, data: &[u16]) -> Vec<u8> {
    let img: ImageBuffer<Luma<u16>, &[u16]> =
        ImageBuffer::from_raw(width as u32, height as u32, data).expect("buffer matches size");
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, ImageFormat::Png)
        .expect("PNG encoding into memory");
    out.into_inner()
}

/// Write a whole file or nothing: a temporary file beside it, then a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

pub fn encode_rgb8(width: usize, height: usize, data: &[u8]) -> Vec<u8> {
    let img: ImageBuffer<image::Rgb<u8>, &[u8]> =
        ImageBuffer::from_raw(width as u32, height as u32, data).expect("buffer matches size");
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, ImageFormat::Png)
        .expect("PNG encoding into memory");
    out.into_inner()
}
