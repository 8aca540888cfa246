//! `stmc build --sensitivity` on a volume: each sampled block analysed on a
//! field's rules (`verify::sensitivity::analyse_block`: one quantity varied at a
//! time over the same draws, tolerances by doubling and bisection), its samples
//! run as the build runs them (`sample::run_samples3`, on the analytic field and
//! on the slices as emitted).

use super::judge::Setup;
use super::sample::run_samples3;
use super::voxels::VoxelField;
use crate::place::volume::VolumeModel;
use crate::resolve::program::{Noise, Variation};
use crate::resolve::volume::{Verify3, Volume};
use crate::verify::sensitivity::{BlockSensitivity, Judging, Sensitivity, analyse_block};

/// Analyse every sampled block of a volume; `white` is the intensity that drives
/// a robot at its full speed (the slices' white, as in the build).
pub fn analyse_volume(
    vol: &Volume,
    field: &VolumeModel,
    image: &VoxelField,
    white: f64,
) -> Sensitivity {
    let k = vol.robot.speed_um_per_s / white;
    let mut blocks = Vec::new();
    for (b, v) in vol.verifies.iter().enumerate() {
        let Some(per_start) = v.samples else { continue };
        let su = Setup::new(vol, v, k);
        let run = |variation: Variation, noise: Noise| {
            let w = Verify3 {
                variation,
                noise,
                ..v.clone()
            };
            let s = run_samples3(vol, &w, &su, field, image, per_start);
            (0..v.expects.len())
                .map(|k| [s.tally(k, false, None), s.tally(k, true, None)])
                .collect()
        };
        let expects: Vec<Judging> = v
            .expects
            .iter()
            .map(|e| Judging::new(&e.text, e.quantifier, e.confidence, e.on))
            .collect();
        blocks.push(BlockSensitivity {
            block: b,
            name: v.name.clone(),
            samples: per_start,
            expectations: analyse_block(&v.variation, &v.noise, &expects, &run),
        });
    }
    Sensitivity {
        field: vol.name.clone(),
        blocks,
    }
}
