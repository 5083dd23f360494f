//! A stable least-significant-digit radix sort by a `u64` key, for the collision
//! step's long lists of candidates and overlapping pairs (a comparison sort of them
//! was a third of a resting bed's step).

/// Bits of one digit: 2048 counters, which stay in the first-level cache.
const DIGIT: u32 = 11;

/// Sorts `items` by `key` (stable: equal keys keep their order), looking at the low
/// `bits` bits of the keys only (their higher bits must be zero, or equal for all
/// items); `work` is scratch. A digit that is the same in every key costs one
/// counting pass and no move.
pub fn sort_by_key<T: Copy>(
    items: &mut Vec<T>,
    work: &mut Vec<T>,
    bits: u32,
    key: impl Fn(&T) -> u64,
) {
    if items.len() < 64 {
        items.sort_by_key(&key);
        return;
    }
    let mut counts = [0usize; 1 << DIGIT];
    let mut shift = 0;
    while shift < bits.min(u64::BITS) {
        let digit = |t: &T| ((key(t) >> shift) & ((1 << DIGIT) - 1)) as usize;
        counts.fill(0);
        for t in items.iter() {
            counts[digit(t)] += 1;
        }
        if counts.contains(&items.len()) {
            shift += DIGIT;
            continue;
        }
        let mut start = 0;
        for c in counts.iter_mut() {
            let here = *c;
            *c = start;
            start += here;
        }
        work.clear();
        work.resize(items.len(), items[0]);
        for t in items.iter() {
            let d = digit(t);
            work[counts[d]] = *t;
            counts[d] += 1;
        }
        std::mem::swap(items, work);
        shift += DIGIT;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn it_sorts_as_a_stable_comparison_sort(
            keys in proptest::collection::vec(any::<u64>(), 0..3000),
            narrow in 0u32..3,
        ) {
            // Wide keys, keys of a few distinct values (many ties), and keys whose
            // middle digits are all equal (skipped passes).
            let keys: Vec<u64> = match narrow {
                0 => keys,
                1 => keys.iter().map(|k| k % 7).collect(),
                _ => keys.iter().map(|k| (k & 0xff) | (k >> 60) << 40).collect(),
            };
            let mut items: Vec<(u64, usize)> = keys.iter().copied().zip(0..).collect();
            let mut expected = items.clone();
            expected.sort_by_key(|t| t.0);
            sort_by_key(&mut items, &mut Vec::new(), 64, |t| t.0);
            prop_assert_eq!(items, expected);
        }
    }

    #[test]
    fn only_the_given_low_bits_are_looked_at() {
        let mut items: Vec<u64> = (0..1000u64).rev().map(|k| k | 1 << 40).collect();
        sort_by_key(&mut items, &mut Vec::new(), 10, |&k| k);
        assert!(items.windows(2).all(|w| w[0] < w[1]));
    }
}
