//! A legend: entries (a swatch and its label) flowing left to right in rows as wide
//! as the picture allows, then a scale bar, on a translucent white card placed
//! along the edge of the picture where it hides least of what is drawn.

use super::canvas::{Canvas, Ink, Pen};
use super::scale_bar::ScaleBar;
use super::stroke_font::Lettering;

/// What an entry shows before its label.
#[derive(Clone, Copy, Debug)]
pub enum Swatch {
    /// A short stroke.
    Line(Pen),
    /// A dot with a dark rim (radius in pixels).
    Dot(f32, [u8; 3]),
    /// A square with a dark rim (half-side in pixels).
    Square(f32, [u8; 3]),
    /// A filled patch.
    Patch(Ink),
}

pub struct Legend {
    pub entries: Vec<(Swatch, String)>,
    pub scale: Option<ScaleBar>,
    pub font: Lettering,
}

const RIM: [u8; 3] = [20, 20, 20];
const TEXT: Ink = Ink::solid([30, 30, 30]);

/// Where each entry goes: its offset from the card's top-left corner.
struct Layout {
    at: Vec<(f32, f32)>,
    /// The scale bar's offset, if any.
    scale_at: Option<(f32, f32)>,
    size: (f32, f32),
}

impl Legend {
    fn pad(&self) -> f32 {
        0.6 * self.font.size
    }

    fn row_height(&self) -> f32 {
        1.7 * self.font.size
    }

    fn swatch_width(&self) -> f32 {
        2.4 * self.font.size
    }

    fn entry_width(&self, label: &str) -> f32 {
        self.swatch_width() + self.pad() + self.font.width(label)
    }

    fn scale_width(&self, s: &ScaleBar) -> f32 {
        s.px + self.pad() + self.font.width(&s.text)
    }

    /// Entries in rows no wider than `max_w` (an entry wider than that gets a row
    /// of its own).
    fn layout(&self, max_w: f32) -> Layout {
        let (pad, gap, rh) = (self.pad(), 1.6 * self.font.size, self.row_height());
        let inner = (max_w - 2.0 * pad).max(0.0);
        let mut widths: Vec<f32> = self
            .entries
            .iter()
            .map(|(_, l)| self.entry_width(l))
            .collect();
        if let Some(s) = &self.scale {
            widths.push(self.scale_width(s));
        }
        let (mut x, mut row, mut widest) = (0.0_f32, 0usize, 0.0_f32);
        let mut at = Vec::with_capacity(widths.len());
        for w in widths {
            if x > 0.0 && x + w > inner {
                x = 0.0;
                row += 1;
            }
            at.push((pad + x, pad + row as f32 * rh));
            widest = widest.max(x + w);
            x += w + gap;
        }
        let rows = if at.is_empty() { 0 } else { row + 1 };
        let scale_at = self.scale.as_ref().and_then(|_| at.pop());
        Layout {
            at,
            scale_at,
            size: (widest + 2.0 * pad, rows as f32 * rh + 2.0 * pad),
        }
    }

    /// The card's width and height on a canvas `canvas_w` pixels wide.
    pub fn size(&self, canvas_w: f32) -> (f32, f32) {
        self.layout(canvas_w - 2.0 * self.pad()).size
    }

    /// The card's top-left corner on `canvas`: in the corner along the bottom or
    /// top edge where `covered(x, y, w, h)` (how much drawn lies under the card) is
    /// least; ties go to bottom-left, top-left, bottom-right, top-right.
    pub fn place(
        &self,
        canvas: &Canvas,
        covered: impl Fn(f32, f32, f32, f32) -> usize,
    ) -> (f32, f32) {
        let m = self.pad();
        let (w, h) = self.layout(canvas.width() - 2.0 * m).size;
        let (cw, ch) = (canvas.width(), canvas.height());
        let corners = [
            (m, ch - h - m),
            (m, m),
            (cw - w - m, ch - h - m),
            (cw - w - m, m),
        ];
        let mut best = corners[0];
        let mut least = covered(best.0, best.1, w, h);
        for &c in &corners[1..] {
            let n = covered(c.0, c.1, w, h);
            if n < least {
                (best, least) = (c, n);
            }
        }
        best
    }

    /// Draw the card with its top-left corner at `(x, y)`.
    pub fn draw(&self, canvas: &mut Canvas, x: f32, y: f32) {
        let m = self.pad();
        let lay = self.layout(canvas.width() - 2.0 * m);
        let (w, h) = lay.size;
        canvas.rect(x, y, w, h, Ink::faint([255, 255, 255], 0.85));
        canvas.stroke(
            Pen {
                width: 1.0,
                ink: Ink::faint([60, 60, 60], 0.8),
            },
            |pb| {
                if let Some(r) = tiny_skia::Rect::from_xywh(x + 0.5, y + 0.5, w - 1.0, h - 1.0) {
                    pb.push_rect(r);
                }
            },
        );
        let (rh, sw, size) = (self.row_height(), self.swatch_width(), self.font.size);
        // Text top within a row, and the swatches' centre line (mid x-height).
        let ty = 0.5 * (rh - size) - 0.5 * m;
        let mid = ty + size * (5.0 / 7.0);
        for ((swatch, label), &(ex, ey)) in self.entries.iter().zip(&lay.at) {
            let (sx, sy) = (x + ex, y + ey);
            let cx = sx + 0.5 * sw;
            let cy = sy + mid;
            match *swatch {
                Swatch::Line(pen) => canvas.stroke(pen, |pb| {
                    pb.move_to(sx + 0.1 * sw, cy);
                    pb.line_to(sx + 0.9 * sw, cy);
                }),
                Swatch::Dot(r, c) => {
                    canvas.disk((cx, cy), r * 1.6, Ink::solid(RIM));
                    canvas.disk((cx, cy), r, Ink::solid(c));
                }
                Swatch::Square(r, c) => {
                    canvas.square((cx, cy), r * 1.5, Ink::solid(RIM));
                    canvas.square((cx, cy), r, Ink::solid(c));
                }
                Swatch::Patch(ink) => {
                    let ph = 0.8 * size;
                    canvas.rect(sx + 0.1 * sw, cy - 0.5 * ph, 0.8 * sw, ph, ink);
                }
            }
            self.font.draw(canvas, label, sx + sw + m, sy + ty, TEXT);
        }
        if let (Some(s), Some((ex, ey))) = (&self.scale, lay.scale_at) {
            let (sx, sy) = (x + ex, y + ey);
            // The bar's base line on the labels' baseline.
            s.draw_bar(canvas, self.font, sx, sy + ty + size, TEXT);
            self.font
                .draw(canvas, &s.text, sx + s.px + m, sy + ty, TEXT);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn legend(n: usize) -> Legend {
        Legend {
            entries: (0..n)
                .map(|i| (Swatch::Patch(Ink::solid([0, 0, 0])), format!("entry {i}")))
                .collect(),
            scale: Some(ScaleBar::new(5.0, 160.0)),
            font: Lettering { size: 10.0 },
        }
    }

    #[test]
    fn entries_wrap_into_rows_within_the_width() {
        let l = legend(12);
        let one = l.layout(10_000.0);
        assert_eq!(one.size.1, l.row_height() + 2.0 * l.pad());
        let narrow = l.layout(300.0);
        assert!(narrow.size.0 <= 300.0, "{:?}", narrow.size);
        assert!(narrow.size.1 > 3.0 * l.row_height(), "{:?}", narrow.size);
        // No two entries overlap.
        for (i, a) in narrow.at.iter().enumerate() {
            for b in &narrow.at[i + 1..] {
                assert!(a.1 != b.1 || (a.0 - b.0).abs() >= l.entry_width("entry 0"));
            }
        }
    }

    #[test]
    fn the_card_goes_where_least_is_hidden() {
        let l = legend(3);
        let c = Canvas::from_rgb(400, 300, std::iter::repeat_n([255; 3], 400 * 300));
        // Everything drawn is in the bottom half: the card goes to the top.
        let (_, y) = l.place(&c, |_, y, _, h| if y + h > 150.0 { 10 } else { 0 });
        assert!(y < 150.0);
        // Nothing drawn: bottom-left.
        let (x, y) = l.place(&c, |_, _, _, _| 0);
        assert!(x < 50.0 && y > 150.0);
    }
}
