//! Per-run seed derivation: a run depends on the batch's seed and its index only.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// SplitMix64 step (Steele et al.): a well-mixed 64-bit hash of a counter.
pub fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The dispersion stream of run `index` of a batch seeded `seed`: ChaCha8 keyed by
/// SplitMix64(seed), stream number `index`.
pub fn run_rng(seed: u64, index: u64) -> ChaCha8Rng {
    let mut s = seed;
    let mut key = [0u8; 32];
    for c in key.chunks_mut(8) {
        c.copy_from_slice(&splitmix64(&mut s).to_le_bytes());
    }
    let mut r = ChaCha8Rng::from_seed(key);
    r.set_stream(index);
    r
}

/// The scenario seed (current, noise) of run `index` of a batch seeded `seed`.
pub fn run_seed(seed: u64, index: u64) -> u64 {
    let mut s = seed ^ 0x6A09_E667_F3BC_C909;
    let a = splitmix64(&mut s);
    let mut t = a ^ index.wrapping_mul(0xD6E8_FEB8_6659_FD93);
    splitmix64(&mut t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngCore;

    #[test]
    fn streams_are_independent_of_each_other() {
        let mut a = run_rng(1, 0);
        let mut b = run_rng(1, 1);
        let mut c = run_rng(2, 0);
        let (x, y, z) = (a.next_u64(), b.next_u64(), c.next_u64());
        assert!(x != y && x != z && y != z);
        assert_ne!(run_seed(1, 0), run_seed(1, 1));
        assert_ne!(run_seed(1, 0), run_seed(2, 0));
    }
}
