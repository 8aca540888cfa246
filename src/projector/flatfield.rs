//! The projector's flat field: how much of the light asked for reaches each place
//! of the sample (`projector flatfield "flat.png"`), measured as an image of any
//! size and normalised to its maximum.

/// Largest flat-field side read, in pixels (the largest frame's).
pub const MAX_SIDE: u32 = 8192;

/// A measured illumination image, row-major from the top, normalised so that its
/// brightest pixel is 1; every pixel positive.
#[derive(Clone, Debug, PartialEq)]
pub struct FlatField {
    pub width: usize,
    pub height: usize,
    pub values: Vec<f64>,
}

/// Why an image is not a usable flat field.
#[derive(Clone, Debug, PartialEq)]
pub enum FlatError {
    /// Not a PNG the decoder reads (the decoder's words).
    NotPng(String),
    /// Wider or higher than [`MAX_SIDE`] pixels, or more to decode than the
    /// decoder's memory limit.
    TooLarge,
    /// No pixel is lit.
    Dark,
    /// Some pixels are 0: no light reaches them, so nothing can be delivered there.
    ZeroPixels { count: usize, first: (usize, usize) },
}

impl FlatField {
    /// Decode a PNG (gray or colour, 8 or 16 bits; colour is reduced to luminance
    /// with Rec. 709 weights). Values are read as linear light, as a camera's linear
    /// (raw, dark-corrected) frame gives them; no sRGB curve is undone.
    pub fn from_png(bytes: &[u8]) -> Result<FlatField, FlatError> {
        let mut reader =
            image::ImageReader::with_format(std::io::Cursor::new(bytes), image::ImageFormat::Png);
        let mut limits = image::Limits::default();
        limits.max_image_width = Some(MAX_SIDE);
        limits.max_image_height = Some(MAX_SIDE);
        reader.limits(limits);
        let img = reader.decode().map_err(|e| match e {
            image::ImageError::Limits(_) => FlatError::TooLarge,
            e => FlatError::NotPng(e.to_string()),
        })?;
        let luma = img.to_luma32f();
        let (width, height) = (luma.width() as usize, luma.height() as usize);
        let raw: Vec<f64> = luma.into_raw().into_iter().map(f64::from).collect();
        FlatField::from_values(width, height, raw)
    }

    /// A flat field from raw (any scale) values, row-major from the top.
    pub fn from_values(width: usize, height: usize, raw: Vec<f64>) -> Result<FlatField, FlatError> {
        let max = raw
            .iter()
            .copied()
            .filter(|v| v.is_finite())
            .fold(0.0, f64::max);
        if width == 0 || height == 0 || max <= 0.0 {
            return Err(FlatError::Dark);
        }
        let zero: Vec<usize> = (0..raw.len())
            .filter(|&k| !(raw[k] > 0.0 && raw[k].is_finite()))
            .collect();
        if let Some(&k) = zero.first() {
            return Err(FlatError::ZeroPixels {
                count: zero.len(),
                first: (k % width, k / width),
            });
        }
        Ok(FlatField {
            width,
            height,
            values: raw.into_iter().map(|v| v / max).collect(),
        })
    }

    /// The flat field at the centres of a `w x h` frame, bilinearly: the image is
    /// stretched over the frame (centres of corner pixels aligned to corner pixel
    /// centres by the same `(i + ½) / w` fraction), constant beyond its outermost
    /// pixel centres.
    pub fn resample(&self, w: usize, h: usize) -> Vec<f64> {
        let at = |i: usize, n: usize, m: usize| -> (usize, usize, f64) {
            let x = ((i as f64 + 0.5) * m as f64 / n as f64 - 0.5).clamp(0.0, (m - 1) as f64);
            let i0 = (x.floor() as usize).min(m.saturating_sub(2));
            let i1 = (i0 + 1).min(m - 1);
            (i0, i1, x - i0 as f64)
        };
        use rayon::prelude::*;
        let v = |i: usize, j: usize| self.values[j * self.width + i];
        // Every row reads the same columns: found once (the same values).
        let columns: Vec<(usize, usize, f64)> = (0..w).map(|i| at(i, w, self.width)).collect();
        let mut out = vec![0.0; w * h];
        if w == 0 {
            return out;
        }
        // Rows are independent: on rayon's threads, each pixel computed alone.
        out.par_chunks_mut(w).enumerate().for_each(|(j, row)| {
            let (j0, j1, ty) = at(j, h, self.height);
            for (o, &(i0, i1, tx)) in row.iter_mut().zip(&columns) {
                let top = v(i0, j0) * (1.0 - tx) + v(i1, j0) * tx;
                let bottom = v(i0, j1) * (1.0 - tx) + v(i1, j1) * tx;
                *o = top * (1.0 - ty) + bottom * ty;
            }
        });
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resampling_a_linear_ramp_is_exact_and_same_size_is_identity() {
        // 4 x 3 ramp in x: values 1..4 (normalised by 4).
        let raw: Vec<f64> = (0..12).map(|k| (k % 4 + 1) as f64).collect();
        let f = FlatField::from_values(4, 3, raw.clone()).unwrap();
        assert_eq!(
            f.resample(4, 3),
            raw.iter().map(|v| v / 4.0).collect::<Vec<_>>()
        );
        // 8 wide: centre (i + ½)/8 of the frame is at x = (i + ½)/2 - ½ in the image.
        let r = f.resample(8, 3);
        for (i, v) in r.iter().enumerate().take(7).skip(1) {
            let x = (i as f64 + 0.5) / 2.0 - 0.5;
            assert!((v - (x + 1.0) / 4.0).abs() < 1e-15, "{i}");
        }
        // Beyond the outermost centres it is constant.
        assert_eq!(r[0], 0.25);
        assert_eq!(r[7], 1.0);
    }

    #[test]
    fn dark_and_zero_fields_are_refused() {
        assert_eq!(
            FlatField::from_values(2, 1, vec![0.0, 0.0]),
            Err(FlatError::Dark)
        );
        assert_eq!(
            FlatField::from_values(2, 2, vec![1.0, 0.0, 1.0, 0.0]),
            Err(FlatError::ZeroPixels {
                count: 2,
                first: (1, 0)
            })
        );
        assert!(matches!(
            FlatField::from_png(b"not a png"),
            Err(FlatError::NotPng(_))
        ));
    }

    #[test]
    fn a_sixteen_bit_png_keeps_its_precision() {
        let data: Vec<u16> = vec![65535, 32768, 1, 40000];
        let img = image::ImageBuffer::<image::Luma<u16>, _>::from_raw(2, 2, data.clone()).unwrap();
        let mut png = std::io::Cursor::new(Vec::new());
        img.write_to(&mut png, image::ImageFormat::Png).unwrap();
        let png = png.into_inner();
        let f = FlatField::from_png(&png).unwrap();
        for (v, d) in f.values.iter().zip(&data) {
            assert!((v - f64::from(*d) / 65535.0).abs() < 1e-6, "{v} {d}");
        }
    }
}
