//! A volume sampled at voxel centres and quantised to 16-bit slices, one PNG per
//! z layer. Gray is linear in intensity: 65535 is white, the brightest voxel
//! centre (what drives a robot at its full speed).

use rayon::prelude::*;

use crate::place::volume::VolumeModel;
use crate::resolve::volume::{Vec3, Volume};

#[derive(Clone, Debug)]
pub struct Slices {
    /// Voxels along x, y, z.
    pub size: [usize; 3],
    /// Intensity per voxel: slice by slice from the bottom (z0), each row-major
    /// from its top row (y1), like the 2D images; NaN where the index is not
    /// positive and finite.
    pub values: Vec<f64>,
    /// The brightest valid voxel centre (0 if none is lit).
    pub white: f64,
    pub min: f64,
    /// Voxels whose intensity is not positive and finite (shown black).
    pub invalid: usize,
}

/// The centre of voxel `(i, j, k)` (`j` counts rows from the top), µm.
pub fn voxel_centre(v: &Volume, i: usize, j: usize, k: usize) -> Vec3 {
    let [ex, ey, ez] = v.extent_um;
    let h = v.voxel_um;
    Vec3::new(
        ex[0] + (i as f64 + 0.5) * h,
        ey[1] - (j as f64 + 0.5) * h,
        ez[0] + (k as f64 + 0.5) * h,
    )
}

/// Sample every voxel centre (slices in parallel, the same values on any number
/// of threads). Each row evaluates only the layers whose footprint reaches it:
/// in a box of lenses most rows meet none.
pub fn sample(model: &VolumeModel, v: &Volume) -> Slices {
    let [nx, ny, nz] = v.size_vox.map(|n| n as usize);
    let slices: Vec<Vec<f64>> = (0..nz)
        .into_par_iter()
        .map(|k| {
            let mut out = Vec::with_capacity(nx * ny);
            let mut layers = Vec::with_capacity(model.layers.len());
            for j in 0..ny {
                let c = voxel_centre(v, 0, j, k);
                let (y, z) = (c.y, c.z);
                layers.clear();
                layers
                    .extend((0..model.layers.len()).filter(|&l| model.layers[l].reaches_row(y, z)));
                for i in 0..nx {
                    let x = model.intensity_among(voxel_centre(v, i, j, k), &layers);
                    out.push(if x.is_finite() && x > 0.0 {
                        x
                    } else {
                        f64::NAN
                    });
                }
            }
            out
        })
        .collect();
    let values: Vec<f64> = slices.concat();
    let valid = || values.iter().copied().filter(|x| !x.is_nan());
    let white = valid().fold(0.0, f64::max);
    let min = valid().fold(f64::INFINITY, f64::min);
    let invalid = values.iter().filter(|x| x.is_nan()).count();
    Slices {
        size: [nx, ny, nz],
        values,
        white,
        min: if min.is_finite() { min } else { 0.0 },
        invalid,
    }
}

impl Slices {
    /// Every slice's gray levels, in order: what the files hold.
    pub fn gray16_all(&self) -> Vec<u16> {
        (0..self.size[2]).flat_map(|k| self.gray16(k)).collect()
    }

    /// Slice `k` as 16-bit gray levels (invalid voxels black).
    pub fn gray16(&self, k: usize) -> Vec<u16> {
        let n = self.size[0] * self.size[1];
        self.values[k * n..(k + 1) * n]
            .iter()
            .map(|&x| {
                if x.is_nan() || self.white <= 0.0 {
                    0
                } else {
                    ((x / self.white).min(1.0) * 65535.0).round() as u16
                }
            })
            .collect()
    }
}
