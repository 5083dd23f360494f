//! Sorting the simplified scheme's candidates into the order of their keys (contact
//! time, then particle, then partner), as `sort_unstable` would, but faster: the
//! candidates are ranked by plain `u64` keys, each the top 33 bits of the time key with
//! the candidate's index below, and each run of tied truncated times (times within a
//! relative 5e-7, or equal, as for particles resting on a floor) is then sorted by full
//! key. Keys are distinct, so the order is the full key order, however it is reached.

use super::simplified::Candidate;

/// Bits of a sort key that hold the candidate's index; the rest holds the top of its
/// time key.
const INDEX_BITS: u32 = 20;
/// Digit width of the radix sort: three digits cover the 33 time bits above the index
/// (sign, exponent and 21 bits of mantissa: a dense bed's contact times rarely tie there,
/// and one pass fewer than 44 bits saved 1 % of its step).
const DIGIT_BITS: u32 = 11;
const DIGITS: usize = 3;
const TIME_BITS: u32 = DIGIT_BITS * DIGITS as u32;
const BUCKETS: usize = 1 << DIGIT_BITS;
/// From this many candidates on, the radix sort beats the comparison sort of the keys
/// (a dense bed has thousands a step; free fall a few dozen).
const RADIX_FROM: usize = 512;

/// Workspaces of the candidate sort, sized by use (the largest step so far).
#[derive(Debug, Clone, Default)]
pub(crate) struct CandidateOrder {
    keys: Vec<u64>,
    spare_keys: Vec<u64>,
    /// Per digit, the keys with each value, then where they go.
    counts: Vec<u32>,
    scratch: Vec<Candidate>,
}

impl CandidateOrder {
    /// Bytes held (capacity included).
    pub(crate) fn bytes(&self) -> usize {
        8 * (self.keys.capacity() + self.spare_keys.capacity())
            + 4 * self.counts.capacity()
            + std::mem::size_of::<Candidate>() * self.scratch.capacity()
    }

    /// Sorts `candidates` into key order.
    pub(crate) fn sort(&mut self, candidates: &mut Vec<Candidate>) {
        let len = candidates.len();
        if !(64..1 << INDEX_BITS).contains(&len) {
            candidates.sort_unstable();
            return;
        }
        let coarse = |c: &Candidate| ((c.key() >> 64) as u64 >> (64 - TIME_BITS)) << INDEX_BITS;
        self.keys.clear();
        (self.keys).extend((candidates.iter().enumerate()).map(|(i, c)| coarse(c) | i as u64));
        if len >= RADIX_FROM {
            self.radix_sort_keys();
        } else {
            self.keys.sort_unstable();
        }
        let index_mask = (1u64 << INDEX_BITS) - 1;
        let scratch = &mut self.scratch;
        scratch.clear();
        scratch.extend(
            self.keys
                .iter()
                .map(|&k| candidates[(k & index_mask) as usize]),
        );
        let keys = &self.keys;
        let mut start = 0;
        for end in 1..=len {
            if end == len || keys[end] >> INDEX_BITS != keys[start] >> INDEX_BITS {
                if end - start > 1 {
                    scratch[start..end].sort_unstable();
                }
                start = end;
            }
        }
        std::mem::swap(candidates, scratch);
    }

    /// Stable least-significant-digit radix sort of `keys` by their bits above the
    /// index (the index bits stay in input order within ties, which the tie sort then
    /// settles). A digit that all keys share is skipped.
    fn radix_sort_keys(&mut self) {
        let len = self.keys.len();
        self.counts.clear();
        self.counts.resize(DIGITS * BUCKETS, 0);
        let counts = &mut self.counts[..DIGITS * BUCKETS];
        for &k in &self.keys {
            for d in 0..DIGITS {
                counts[d * BUCKETS + digit(k, d)] += 1;
            }
        }
        self.spare_keys.clear();
        self.spare_keys.resize(len, 0);
        for d in 0..DIGITS {
            let count = &mut counts[d * BUCKETS..(d + 1) * BUCKETS];
            if count[digit(self.keys[0], d)] as usize == len {
                continue;
            }
            // Counts -> first position of each digit value (sum in a register).
            let mut sum = 0;
            for c in count.iter_mut() {
                (*c, sum) = (sum, sum + *c);
            }
            let spare = &mut self.spare_keys[..len];
            for &k in &self.keys {
                let slot = &mut count[digit(k, d)];
                spare[*slot as usize] = k;
                *slot += 1;
            }
            std::mem::swap(&mut self.keys, &mut self.spare_keys);
        }
    }
}

/// Digit `d` (0 = least significant) of the bits of `key` above the index.
#[inline(always)]
fn digit(key: u64, d: usize) -> usize {
    (key >> (INDEX_BITS + d as u32 * DIGIT_BITS)) as usize & (BUCKETS - 1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::Random;

    #[test]
    fn candidates_come_out_in_key_order_from_every_sort_path() {
        // Contact times as a dense bed gives them: negative (overlaps found at the
        // start), ties (resting contacts), and spread over the sub-step; every length
        // class (plain sort, comparison sort of the keys, radix sort) must give
        // exactly the full key order.
        let mut random = Random::new(5);
        let mut order = CandidateOrder::default();
        for len in [0, 1, 63, 64, 300, 511, 512, 4000] {
            let mut candidates: Vec<Candidate> = (0..len)
                .map(|i| {
                    let time = match i % 4 {
                        0 => -random.uniform(0.0, 1e-6),
                        1 => 0.0,
                        2 => 2.5e-6,
                        _ => random.uniform(0.0, 1e-5),
                    };
                    let a = (random.uniform(0.0, 4000.0)) as u32;
                    Candidate::new(time, a, i as u32)
                })
                .collect();
            let mut expected = candidates.clone();
            expected.sort_unstable();
            order.sort(&mut candidates);
            assert_eq!(candidates, expected, "{len}");
        }
    }
}
