//! `NAME.apng`: an animated preview of a frame sequence, its real time scaled to
//! about ten seconds, downscaled so it stays small. Only a preview: the frames
//! themselves are `NAME.frames/`.

use crate::resolve::time::FrameSpec;

/// Length of the preview, s.
pub const PREVIEW_S: f64 = 10.0;
/// One preview tick, ms (25 per second: what viewers play smoothly; shorter
/// delays are clamped by many of them).
pub const TICK_MS: u32 = 40;
/// Longest side of the preview, px.
pub const MAX_SIDE: usize = 320;

/// Which image the preview shows, tick after tick, collapsed: `(image, delay ms)`
/// in order, each image the one the projector shows at the middle of its ticks.
pub fn plan(specs: &[FrameSpec], image_of: &[usize], horizon_s: f64) -> Vec<(usize, u16)> {
    let Some(first) = specs.first() else {
        return Vec::new();
    };
    let end = specs
        .iter()
        .filter_map(|s| s.duration_s.map(|d| s.start_s + d))
        .fold(horizon_s, f64::max);
    if end.is_nan() || end <= 0.0 || specs.len() == 1 {
        return vec![(image_of[first.index], 1000)];
    }
    let ticks = (PREVIEW_S * 1000.0 / TICK_MS as f64) as usize;
    let mut out: Vec<(usize, u16)> = Vec::new();
    let mut k = 0;
    for j in 0..ticks {
        let t = (j as f64 + 0.5) / ticks as f64 * end;
        while k + 1 < specs.len() && specs[k + 1].start_s <= t {
            k += 1;
        }
        let image = image_of[k];
        match out.last_mut() {
            Some((i, ms)) if *i == image && (*ms as u32 + TICK_MS) <= u16::MAX as u32 => {
                *ms += TICK_MS as u16;
            }
            _ => out.push((image, TICK_MS as u16)),
        }
    }
    out
}

/// The preview's size and the box that each of its pixels averages.
pub fn size(width: usize, height: usize) -> (usize, usize, usize) {
    let f = width.max(height).div_ceil(MAX_SIDE).max(1);
    (width.div_ceil(f), height.div_ceil(f), f)
}

/// An 8-bit image shrunk by box means over `f × f` pixels (edge boxes over the
/// pixels they hold), rounded.
pub fn downscale(gray8: &[u8], width: usize, height: usize) -> Vec<u8> {
    let (w, h, f) = size(width, height);
    if f == 1 {
        return gray8.to_vec();
    }
    // Per row of boxes: the sums of each box's columns over its rows, a row
    // of pixels at a time (a box's `f` pixels of a row are one chunk).
    let mut out = Vec::with_capacity(w * h);
    let mut sums = vec![0u32; w];
    for rows in gray8.chunks(f * width) {
        sums.fill(0);
        for row in rows.chunks(width) {
            for (s, px) in sums.iter_mut().zip(row.chunks(f)) {
                *s += px.iter().map(|&g| u32::from(g)).sum::<u32>();
            }
        }
        let n_rows = (rows.len() / width) as u32;
        for (i, &sum) in sums.iter().enumerate() {
            let n = n_rows * (width.min((i + 1) * f) - i * f) as u32;
            out.push(((sum + n / 2) / n) as u8);
        }
    }
    out
}

/// Encode the preview: `frames[k]` is the downscaled image of `plan[k].0`.
pub fn encode(
    width: usize,
    height: usize,
    plan: &[(usize, u16)],
    small: &dyn Fn(usize) -> Vec<u8>,
) -> Vec<u8> {
    let (w, h, _) = size(width, height);
    let frames: Vec<(Vec<u8>, u16)> = plan.iter().map(|&(i, ms)| (small(i), ms)).collect();
    crate::png::encode_apng(w, h, &frames)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(index: usize, start: f64, d: Option<f64>) -> FrameSpec {
        FrameSpec {
            index,
            start_s: start,
            duration_s: d,
            phase: None,
            sample_s: start,
        }
    }

    #[test]
    fn the_preview_lasts_ten_seconds_in_proportion() {
        // 30 s then 70 s: 3 s and 7 s of preview.
        let specs = [spec(0, 0.0, Some(30.0)), spec(1, 30.0, Some(70.0))];
        let p = plan(&specs, &[0, 1], 100.0);
        assert_eq!(p, vec![(0, 3000), (1, 7000)]);
        // 2400 frames of 0.25 s: one preview frame per tick, 250 of them.
        let specs: Vec<FrameSpec> = (0..2400)
            .map(|k| spec(k, k as f64 * 0.25, Some(0.25)))
            .collect();
        let ids: Vec<usize> = (0..2400).collect();
        let p = plan(&specs, &ids, 600.0);
        assert_eq!(p.len(), 250);
        assert_eq!(p.iter().map(|&(_, ms)| ms as u32).sum::<u32>(), 10_000);
    }

    #[test]
    fn downscaling_averages_boxes() {
        assert_eq!(size(1280, 800,), (320, 200, 4));
        let img = vec![0, 255, 10, 20, 255, 0, 30, 40];
        // 4 x 2 stays (f = 1) below the limit.
        assert_eq!(downscale(&img, 4, 2), img);
        let big: Vec<u8> = (0..(640 * 2))
            .map(|k| if k % 2 == 0 { 0 } else { 255 })
            .collect();
        let small = downscale(&big, 640, 2);
        assert_eq!(small.len(), 320);
        assert!(small.iter().all(|&v| v == 128));
    }

    /// Each preview pixel is the rounded mean of its box, edge boxes over the
    /// pixels they hold (1283 x 805 by 5: a partial column and row of boxes).
    #[test]
    fn edge_boxes_average_the_pixels_they_hold() {
        let (width, height) = (1283, 805);
        let img: Vec<u8> = (0..width * height)
            .map(|k| ((k * 7919) % 251) as u8)
            .collect();
        let (w, h, f) = size(width, height);
        assert_eq!((w, h, f), (257, 161, 5));
        let small = downscale(&img, width, height);
        assert_eq!(small.len(), w * h);
        for j in 0..h {
            for i in 0..w {
                let (mut sum, mut n) = (0u32, 0u32);
                for y in j * f..((j + 1) * f).min(height) {
                    for x in i * f..((i + 1) * f).min(width) {
                        sum += u32::from(img[y * width + x]);
                        n += 1;
                    }
                }
                assert_eq!(small[j * w + i], ((sum + n / 2) / n) as u8, "({i}, {j})");
            }
        }
    }
}
