//! The random numbers of robot populations: xoshiro256** seeded by SplitMix64,
//! normals by Box–Muller. Written out (a few lines) so that the streams are fixed
//! by this file alone: the same program draws the same robots on every platform
//! and release.

/// SplitMix64's step: a bijective mix of a 64-bit state (Steele, Lea & Flood 2014).
fn splitmix(x: &mut u64) -> u64 {
    *x = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    let mut z = *x;
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Combine a stream root with the integers that name one draw (seed, robot,
/// sample): each word is folded in through SplitMix64, so neighbouring indices give
/// unrelated seeds.
pub fn derive(root: u64, words: &[u64]) -> u64 {
    let mut h = root;
    for &w in words {
        let mut s = h ^ w.wrapping_mul(0xd6e8_feb8_6659_fd93);
        h = splitmix(&mut s);
    }
    h
}

/// xoshiro256** (Blackman & Vigna 2018).
#[derive(Clone, Debug)]
pub struct Rng {
    s: [u64; 4],
    spare: Option<f64>,
}

impl Rng {
    pub fn new(seed: u64) -> Rng {
        let mut x = seed;
        Rng {
            s: std::array::from_fn(|_| splitmix(&mut x)),
            spare: None,
        }
    }

    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let out = s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        out
    }

    /// Uniform on (0, 1]: never 0, so `ln` below stays finite.
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) + 1) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// A standard normal (Box–Muller; the second of each pair is kept for the next call).
    pub fn normal(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        let r = (-2.0 * self.uniform().ln()).sqrt();
        let a = std::f64::consts::TAU * self.uniform();
        let (sin, cos) = a.sin_cos();
        self.spare = Some(r * sin);
        r * cos
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normals_have_unit_moments_and_streams_are_reproducible() {
        let mut a = Rng::new(derive(7, &[1, 2]));
        let n = 200_000;
        let z: Vec<f64> = (0..n).map(|_| a.normal()).collect();
        let mean = z.iter().sum::<f64>() / n as f64;
        let var = z.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        let kurt = z.iter().map(|x| (x - mean).powi(4)).sum::<f64>() / n as f64 / var.powi(2);
        // standard errors: mean 1/sqrt(n) = 0.0022, var sqrt(2/n) = 0.0032, kurtosis sqrt(24/n) = 0.011
        assert!(mean.abs() < 0.01, "{mean}");
        assert!((var - 1.0).abs() < 0.015, "{var}");
        assert!((kurt - 3.0).abs() < 0.06, "{kurt}");
        let tail = z.iter().filter(|x| x.abs() > 1.959964).count() as f64 / n as f64;
        assert!((tail - 0.05).abs() < 0.003, "{tail}");
        let mut b = Rng::new(derive(7, &[1, 2]));
        assert!(z[..100].iter().all(|&x| x == b.normal()));
        let mut c = Rng::new(derive(7, &[1, 3]));
        assert_ne!(z[0], c.normal());
        assert_ne!(derive(7, &[1, 2]), derive(7, &[2, 1]));
    }
}
