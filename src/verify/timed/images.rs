//! Where the verification of a sequence reads its frames' 8-bit images: a
//! [`FrameImages`] gives each distinct image when asked, so a long sequence's
//! images need not all sit in memory (`stmc build` reads most back from its
//! spool: `build/timed/spooled.rs`). The robots ask for one image at a time, in
//! the order the projector shows them, and keep a few as `ImageField`s.

use std::borrow::Cow;

use crate::projector::Calibration;
use crate::resolve::time::FrameSpec;

/// A sequence's distinct 8-bit images, by index.
pub trait FrameImages: Sync {
    /// How many distinct images there are.
    fn count(&self) -> usize;

    /// Image `i`'s 8-bit pixels (row-major from the top, the field's size),
    /// exactly as emitted. `i < count()`.
    fn gray8(&self, i: usize) -> Cow<'_, [u8]>;
}

/// Images held in memory.
pub struct Held<'a>(pub Vec<&'a [u8]>);

impl FrameImages for Held<'_> {
    fn count(&self) -> usize {
        self.0.len()
    }

    fn gray8(&self, i: usize) -> Cow<'_, [u8]> {
        Cow::Borrowed(self.0[i])
    }
}

/// The frame sequence as the projector plays it.
pub struct Frames<'a> {
    pub specs: &'a [FrameSpec],
    /// Per frame, in `specs` order: which of `images` it shows (frames that show
    /// the same image share one).
    pub image_of: Vec<usize>,
    pub images: &'a dyn FrameImages,
    /// One grid and one calibration (white chosen over all frames) for all.
    pub cal: &'a Calibration,
}

impl<'a> Frames<'a> {
    /// Every frame its own image, `images` in `specs` order.
    pub fn each(specs: &'a [FrameSpec], images: &'a Held<'a>, cal: &'a Calibration) -> Frames<'a> {
        Frames {
            specs,
            image_of: (0..images.count()).collect(),
            images,
            cal,
        }
    }

    /// Whether every frame names an image there is.
    pub fn complete(&self) -> bool {
        !self.specs.is_empty()
            && self.image_of.len() == self.specs.len()
            && self.image_of.iter().all(|&i| i < self.images.count())
    }
}
