//! Deterministic pseudo-random numbers for the unit tests (the same sequence on every run and
//! machine).

/// Knuth's 64-bit LCG: each call advances the state and gives its top 24 bits as a float in
/// `[0, 1)`.
pub(crate) fn lcg(mut seed: u64) -> impl FnMut() -> f32 {
    move || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (seed >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// [`lcg`] scaled to `[−1, 1)`.
pub(crate) fn lcg_signed(seed: u64) -> impl FnMut() -> f32 {
    let mut next = lcg(seed);
    move || next() * 2.0 - 1.0
}

/// Marsaglia's xorshift64 (13, 7, 17): each call gives the next state.
pub(crate) fn xorshift(mut state: u64) -> impl FnMut() -> u64 {
    move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    }
}
