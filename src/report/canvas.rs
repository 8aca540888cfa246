//! A raster to draw pictures on: anti-aliased strokes and fills (`tiny-skia`) over
//! an opaque background, in pixel coordinates (x right, y down, pixel `i` covering
//! `[i, i + 1)`), encoded as an RGB PNG. The drawing primitives the report's
//! pictures share: the stroke font, the legend and the scale bar draw on it.

use tiny_skia::{
    Color, FillRule, LineCap, LineJoin, Paint, PathBuilder, Pixmap, Rect, Stroke, Transform,
};

use crate::png::{Pixels, encode};

/// An sRGB colour with its opacity (0..1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ink {
    pub rgb: [u8; 3],
    pub alpha: f32,
}

impl Ink {
    pub const fn solid(rgb: [u8; 3]) -> Ink {
        Ink { rgb, alpha: 1.0 }
    }

    pub const fn faint(rgb: [u8; 3], alpha: f32) -> Ink {
        Ink { rgb, alpha }
    }

    fn paint(self) -> Paint<'static> {
        let mut p = Paint::default();
        let [r, g, b] = self.rgb;
        p.set_color(Color::from_rgba8(
            r,
            g,
            b,
            (self.alpha.clamp(0.0, 1.0) * 255.0).round() as u8,
        ));
        p.anti_alias = true;
        p
    }
}

/// A stroked line's look: its width in pixels and its ink.
#[derive(Clone, Copy, Debug)]
pub struct Pen {
    pub width: f32,
    pub ink: Ink,
}

pub struct Canvas {
    pixmap: Pixmap,
}

impl Canvas {
    /// A `w` × `h` canvas whose pixels are `rgb` (row-major, top row first).
    pub fn from_rgb(w: usize, h: usize, rgb: impl IntoIterator<Item = [u8; 3]>) -> Canvas {
        let mut pixmap = Pixmap::new(w.max(1) as u32, h.max(1) as u32).expect("a nonzero size");
        for (px, c) in pixmap.data_mut().chunks_exact_mut(4).zip(rgb) {
            px.copy_from_slice(&[c[0], c[1], c[2], 255]);
        }
        Canvas { pixmap }
    }

    pub fn width(&self) -> f32 {
        self.pixmap.width() as f32
    }

    pub fn height(&self) -> f32 {
        self.pixmap.height() as f32
    }

    /// Stroke what `build` adds to a path (nothing drawn if it adds nothing).
    pub fn stroke(&mut self, pen: Pen, build: impl FnOnce(&mut PathBuilder)) {
        let mut pb = PathBuilder::new();
        build(&mut pb);
        let Some(path) = pb.finish() else { return };
        let stroke = Stroke {
            width: pen.width,
            line_cap: LineCap::Round,
            line_join: LineJoin::Round,
            ..Stroke::default()
        };
        self.pixmap.stroke_path(
            &path,
            &pen.ink.paint(),
            &stroke,
            Transform::identity(),
            None,
        );
    }

    /// Fill what `build` adds to a path (non-zero winding).
    pub fn fill(&mut self, ink: Ink, build: impl FnOnce(&mut PathBuilder)) {
        let mut pb = PathBuilder::new();
        build(&mut pb);
        let Some(path) = pb.finish() else { return };
        self.pixmap.fill_path(
            &path,
            &ink.paint(),
            FillRule::Winding,
            Transform::identity(),
            None,
        );
    }

    pub fn disk(&mut self, c: (f32, f32), r: f32, ink: Ink) {
        self.fill(ink, |pb| pb.push_circle(c.0, c.1, r));
    }

    /// An axis-aligned rectangle from its top-left corner and size.
    pub fn rect(&mut self, x: f32, y: f32, w: f32, h: f32, ink: Ink) {
        if let Some(r) = Rect::from_xywh(x, y, w, h) {
            self.pixmap
                .fill_rect(r, &ink.paint(), Transform::identity(), None);
        }
    }

    /// A square of half-side `r` centred on `c`.
    pub fn square(&mut self, c: (f32, f32), r: f32, ink: Ink) {
        self.rect(c.0 - r, c.1 - r, 2.0 * r, 2.0 * r, ink);
    }

    /// The pixels, row-major RGB (the background is opaque, so every pixel is).
    pub fn rgb(&self) -> Vec<u8> {
        self.pixmap
            .data()
            .chunks_exact(4)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect()
    }

    pub fn png(&self) -> Vec<u8> {
        encode(
            self.pixmap.width() as usize,
            self.pixmap.height() as usize,
            Pixels::Rgb8(&self.rgb()),
        )
    }
}
