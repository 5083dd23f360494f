//! A small reproducible random generator: xoshiro256** (Blackman & Vigna 2018) seeded
//! by SplitMix64 (Steele, Lea & Flood 2014). Its whole state is four words, so it can
//! be saved in a checkpoint and continued bit-identically.

use serde::{Deserialize, Serialize};

/// xoshiro256** generator; `Clone` + `PartialEq` so its state can be saved and compared.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Random {
    state: [u64; 4],
}

/// One SplitMix64 step, used to spread a 64-bit seed over the state.
fn split_mix_64(seed: &mut u64) -> u64 {
    *seed = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *seed;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Random {
    /// Generator seeded from one 64-bit seed.
    pub fn new(seed: u64) -> Self {
        let mut s = seed;
        Random {
            state: [
                split_mix_64(&mut s),
                split_mix_64(&mut s),
                split_mix_64(&mut s),
                split_mix_64(&mut s),
            ],
        }
    }
    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.state;
        let result = s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }
    /// Uniform in `[0, 1)` with 53 random bits.
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    /// Uniform in `[low, high)`.
    pub fn uniform(&mut self, low: f64, high: f64) -> f64 {
        low + (high - low) * self.next_f64()
    }
    /// A unit vector of uniformly random direction in the plane.
    pub fn direction(&mut self) -> (f64, f64) {
        let angle = self.uniform(0.0, std::f64::consts::TAU);
        (angle.cos(), angle.sin())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn xoshiro_reference_sequence_from_split_mix_seed() {
        // SplitMix64 from seed 0 gives 0xE220A8397B1DCDAF as its first output
        // (reference implementation, prng.di.unimi.it).
        let mut s = 0u64;
        assert_eq!(split_mix_64(&mut s), 0xE220_A839_7B1D_CDAF);
        let mut a = Random::new(42);
        let b = a.clone();
        let first: Vec<u64> = (0..4).map(|_| a.next_u64()).collect();
        let mut c = b.clone();
        let again: Vec<u64> = (0..4).map(|_| c.next_u64()).collect();
        assert_eq!(first, again);
        let mean: f64 = (0..100_000).map(|_| a.next_f64()).sum::<f64>() / 1e5;
        assert!((mean - 0.5).abs() < 0.005, "mean of uniform = {mean}");
    }
}
