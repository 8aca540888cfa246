//! A small stroke font for labels in pictures (tiny-skia draws no text, and no font
//! file is bundled): lowercase letters, digits and a few symbols, each glyph a set of
//! polylines on a grid 4 units wide, 7 from the top of a digit to the baseline
//! (x-height 4, descenders 2 below). Capitals are drawn as lowercase; a character
//! without a glyph leaves a gap.

use super::canvas::{Canvas, Ink, Pen};

/// Horizontal advance per character, in grid units (monospaced).
const ADVANCE: f32 = 5.5;
/// Grid units from the top of a digit to the baseline.
const HEIGHT: f32 = 7.0;

/// Strokes of one glyph: polylines as "x,y x,y …", separated by ';'.
fn glyph(c: char) -> Option<&'static str> {
    Some(match c {
        '0' => "1,0 3,0 4,1 4,6 3,7 1,7 0,6 0,1 1,0",
        '1' => "1,1 2,0 2,7;1,7 3,7",
        '2' => "0,1 1,0 3,0 4,1 4,2.5 0,7 4,7",
        '3' => "0,0 4,0 2,3 3,3 4,4 4,6 3,7 1,7 0,6",
        '4' => "3,7 3,0 0,5 4,5",
        '5' => "4,0 0,0 0,3 3,3 4,4 4,6 3,7 0,7",
        '6' => "3.5,0 1.5,0 0,1.5 0,6 1,7 3,7 4,6 4,4 3,3 0,3",
        '7' => "0,0 4,0 1.5,7",
        '8' => "1,3 0,2 0,1 1,0 3,0 4,1 4,2 3,3 1,3 0,4 0,6 1,7 3,7 4,6 4,4 3,3",
        '9' => "4,4 1,4 0,3 0,1 1,0 3,0 4,1 4,6 3,7 0.5,7",
        'a' | 'A' => "4,3 4,7;4,4 3,3 1,3 0,4 0,6 1,7 3,7 4,6",
        'b' | 'B' => "0,0 0,7;0,4 1,3 3,3 4,4 4,6 3,7 1,7 0,6",
        'c' | 'C' => "4,3.7 3.3,3 1,3 0,4 0,6 1,7 3.3,7 4,6.3",
        'd' | 'D' => "4,0 4,7;4,4 3,3 1,3 0,4 0,6 1,7 3,7 4,6",
        'e' | 'E' => "0,5 4,5 4,4 3,3 1,3 0,4 0,6 1,7 3.5,7",
        'f' | 'F' => "3.5,0 2.5,0 1.5,1 1.5,7;0,3 3,3",
        'g' | 'G' => "4,3 4,8 3,9 0.5,9;4,4 3,3 1,3 0,4 0,6 1,7 3,7 4,6",
        'h' | 'H' => "0,0 0,7;0,4 1,3 3,3 4,4 4,7",
        'i' | 'I' => "2,3 2,7;2,1 2,1.4",
        'j' | 'J' => "2.5,3 2.5,8 1.5,9 0.5,9;2.5,1 2.5,1.4",
        'k' | 'K' => "0,0 0,7;3.5,3 0,5.5;1.3,4.6 4,7",
        'l' | 'L' => "1.5,0 1.5,6 2.5,7",
        'm' | 'M' => "0,3 0,7;0,4 1,3 2,4 2,7;2,4 3,3 4,4 4,7",
        'n' | 'N' => "0,3 0,7;0,4 1,3 3,3 4,4 4,7",
        'o' | 'O' => "1,3 3,3 4,4 4,6 3,7 1,7 0,6 0,4 1,3",
        'p' | 'P' => "0,3 0,9;0,4 1,3 3,3 4,4 4,6 3,7 1,7 0,6",
        'q' | 'Q' => "4,3 4,9;4,4 3,3 1,3 0,4 0,6 1,7 3,7 4,6",
        'r' | 'R' => "0,3 0,7;0,4.7 1.7,3 3.5,3",
        's' | 'S' => "4,3.5 3.5,3 0.5,3 0,3.5 0,4.5 0.5,5 3.5,5 4,5.5 4,6.5 3.5,7 0,7",
        't' | 'T' => "1.5,1 1.5,6 2.5,7 3.5,7;0,3 3.5,3",
        'u' | 'U' => "0,3 0,6 1,7 3,7 4,6;4,3 4,7",
        'v' | 'V' => "0,3 2,7 4,3",
        'w' | 'W' => "0,3 1,7 2,4.5 3,7 4,3",
        'x' | 'X' => "0,3 4,7;4,3 0,7",
        'y' | 'Y' => "0,3 2,7;4,3 1,9",
        'z' | 'Z' => "0,3 4,3 0,7 4,7",
        '.' => "2,6.6 2,7",
        ',' => "2,6.5 2,7 1.4,8",
        ':' => "2,3.6 2,4;2,6.6 2,7",
        '-' => "0.5,5 3.5,5",
        '+' => "0.5,5 3.5,5;2,3.5 2,6.5",
        '=' => "0.5,4 3.5,4;0.5,6 3.5,6",
        '/' => "0.5,8 3.5,0",
        '(' => "2.7,0 1.5,1.5 1.5,6.5 2.7,8",
        ')' => "1.3,0 2.5,1.5 2.5,6.5 1.3,8",
        '%' => "0,7 4,0;0.4,0 1.4,0 1.4,1.6 0.4,1.6 0.4,0;2.6,5.4 3.6,5.4 3.6,7 2.6,7 2.6,5.4",
        'µ' | 'μ' => "0,3 0,9;0,6 1,7 3,7 4,6;4,3 4,7",
        '×' => "0.5,3.5 3.5,6.5;3.5,3.5 0.5,6.5",
        '°' => "1,0 2,0 2.5,0.6 2.5,1.4 2,2 1,2 0.5,1.4 0.5,0.6 1,0",
        _ => return None,
    })
}

/// The polylines of glyph `c`, in grid units.
fn strokes(c: char) -> impl Iterator<Item = Vec<(f32, f32)>> {
    glyph(c).into_iter().flat_map(|g| {
        g.split(';').map(|line| {
            line.split_whitespace()
                .map(|p| {
                    let (x, y) = p.split_once(',').expect("x,y");
                    (x.parse().expect("a number"), y.parse().expect("a number"))
                })
                .collect()
        })
    })
}

/// Lettering of one size: `size` pixels from the top of a digit to the baseline.
#[derive(Clone, Copy, Debug)]
pub struct Lettering {
    pub size: f32,
}

impl Lettering {
    fn unit(self) -> f32 {
        self.size / HEIGHT
    }

    /// Width of `text` in pixels.
    pub fn width(self, text: &str) -> f32 {
        let n = text.chars().count() as f32;
        if n == 0.0 {
            0.0
        } else {
            ((n - 1.0) * ADVANCE + 4.0) * self.unit()
        }
    }

    /// Line width of the strokes, in pixels.
    pub fn weight(self) -> f32 {
        (0.9 * self.unit()).max(1.0)
    }

    /// Draw `text` with its top-left corner (top of a digit) at `(x, y)`.
    pub fn draw(self, canvas: &mut Canvas, text: &str, x: f32, y: f32, ink: Ink) {
        let u = self.unit();
        let pen = Pen {
            width: self.weight(),
            ink,
        };
        canvas.stroke(pen, |pb| {
            for (i, c) in text.chars().enumerate() {
                let x0 = x + i as f32 * ADVANCE * u;
                for line in strokes(c) {
                    let mut pts = line.iter().map(|&(gx, gy)| (x0 + gx * u, y + gy * u));
                    if let Some((px, py)) = pts.next() {
                        pb.move_to(px, py);
                        // A dot is a stroke of (almost) no length: round caps draw it.
                        for (qx, qy) in pts {
                            pb.line_to(qx, qy);
                        }
                    }
                }
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_glyph_parses_and_stays_on_its_grid() {
        let chars = "0123456789abcdefghijklmnopqrstuvwxyz.,:-+=/()%µ×°";
        for c in chars.chars() {
            assert!(glyph(c).is_some(), "{c}");
            let lines: Vec<_> = strokes(c).collect();
            assert!(!lines.is_empty(), "{c}");
            for l in &lines {
                assert!(l.len() >= 2, "{c}: a polyline of one point");
                for &(x, y) in l {
                    assert!(
                        (0.0..=4.0).contains(&x) && (0.0..=9.0).contains(&y),
                        "{c}: {x},{y}"
                    );
                }
            }
        }
        assert!(glyph('?').is_none());
    }

    #[test]
    fn text_is_drawn_where_its_width_says() {
        let l = Lettering { size: 14.0 };
        let mut c = Canvas::from_rgb(200, 40, std::iter::repeat_n([255; 3], 200 * 40));
        l.draw(&mut c, "10 mm", 10.0, 10.0, Ink::solid([0, 0, 0]));
        let rgb = c.rgb();
        let dark = |x: usize, y: usize| rgb[3 * (y * 200 + x)] < 128;
        let cols: Vec<usize> = (0..200).filter(|&x| (0..40).any(|y| dark(x, y))).collect();
        let (first, last) = (cols[0] as f32, *cols.last().unwrap() as f32);
        let w = l.width("10 mm");
        // Within a stroke width of the stated extent.
        assert!((first - 10.0).abs() <= l.weight() + 1.0, "{first}");
        assert!(
            (last - (10.0 + w)).abs() <= l.weight() + 1.0,
            "{last} vs {}",
            10.0 + w
        );
        // Nothing above the top or below the baseline (no descenders in "10 mm").
        let rows: Vec<usize> = (0..40).filter(|&y| (0..200).any(|x| dark(x, y))).collect();
        assert!(rows[0] as f32 >= 10.0 - l.weight());
        assert!(*rows.last().unwrap() as f32 <= 24.0 + l.weight());
    }
}
