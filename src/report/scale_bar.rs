//! A scale bar: a bar of a round length in mm (1, 2 or 5 × 10^k), its length in
//! pixels true to the frame's pixel size, labelled with the stroke font.

use super::canvas::{Canvas, Ink, Pen};
use super::stroke_font::Lettering;

/// The bar's length in mm: the longest round length not over `max_um`.
pub fn round_length_mm(max_um: f64) -> f64 {
    let max_mm = max_um / 1000.0;
    if !(max_mm > 0.0 && max_mm.is_finite()) {
        return 0.0;
    }
    let decade = 10f64.powf(max_mm.log10().floor());
    let best = [5.0, 2.0, 1.0]
        .into_iter()
        .map(|m| m * decade)
        .find(|&l| l <= max_mm * (1.0 + 1e-12))
        .unwrap_or(decade);
    // Round away the decade's representation error (0.5 not 0.5000000000000001).
    let digits = (-decade.log10()).max(0.0) as i32 + 1;
    let f = 10f64.powi(digits);
    (best * f).round() / f
}

/// "0.5 mm", "2 mm", "0.02 mm": the shortest decimal that prints `mm`.
pub fn label(mm: f64) -> String {
    format!("{mm} mm")
}

/// A scale bar for pixels of `pixel_um`, no longer than `max_px`.
pub struct ScaleBar {
    pub mm: f64,
    pub px: f32,
    pub text: String,
}

impl ScaleBar {
    pub fn new(pixel_um: f64, max_px: f32) -> ScaleBar {
        let mm = round_length_mm(f64::from(max_px) * pixel_um);
        ScaleBar {
            mm,
            px: (mm * 1000.0 / pixel_um) as f32,
            text: label(mm),
        }
    }

    /// Draw the bar alone, its base line at height `base`, from `x`, with end
    /// ticks rising half the font's size (the ticks' centres mark the length).
    pub fn draw_bar(&self, canvas: &mut Canvas, font: Lettering, x: f32, base: f32, ink: Ink) {
        let tick = 0.5 * font.size;
        let pen = Pen {
            width: font.weight(),
            ink,
        };
        canvas.stroke(pen, |pb| {
            pb.move_to(x, base - tick);
            pb.line_to(x, base);
            pb.line_to(x + self.px, base);
            pb.line_to(x + self.px, base - tick);
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_lengths() {
        assert_eq!(round_length_mm(800.0), 0.5);
        assert_eq!(round_length_mm(1000.0), 1.0);
        assert_eq!(round_length_mm(1999.0), 1.0);
        assert_eq!(round_length_mm(4200.0), 2.0);
        assert_eq!(round_length_mm(60.0), 0.05);
        assert_eq!(round_length_mm(25_000.0), 20.0);
        assert_eq!(label(0.05), "0.05 mm");
        assert_eq!(label(2.0), "2 mm");
    }

    #[test]
    fn the_bar_is_its_length_in_pixels() {
        // 5 um pixels, at most 160 px (0.8 mm): a 0.5 mm bar is 100 px.
        let b = ScaleBar::new(5.0, 160.0);
        assert_eq!(b.mm, 0.5);
        assert!((b.px - 100.0).abs() < 1e-4);
        assert_eq!(b.text, "0.5 mm");
    }
}
