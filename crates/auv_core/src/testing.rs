//! Helpers shared by the unit tests.

/// A xorshift64 stream (Marsaglia 2003, "Xorshift RNGs", J. Stat. Softw. 8(14), the 13/7/17
/// triple) of uniform numbers in [lo, hi): reproducible test inputs without a random-number
/// crate's stream guarantees.
pub fn xorshift(mut seed: u64) -> impl FnMut(f64, f64) -> f64 {
    move |lo: f64, hi: f64| {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        lo + (hi - lo) * ((seed >> 11) as f64 / (1u64 << 53) as f64)
    }
}
