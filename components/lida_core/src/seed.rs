//! Seed derivation: every random draw comes from a stream derived from (seed, component, trial).

/// Derives the seed of the random stream of `component` in `trial` of a run seeded with `seed`.
///
/// The derivation is a fixed function (FNV-1a of the name, then SplitMix64 mixing), so it is the
/// same in every process, on every platform, in every language that reimplements it.
pub fn derive_seed(seed: u64, component: &str, trial: u32) -> u64 {
    let mut name_hash: u64 = 0xcbf2_9ce4_8422_2325;
    for byte in component.bytes() {
        name_hash ^= u64::from(byte);
        name_hash = name_hash.wrapping_mul(0x0100_0000_01b3);
    }
    let mixed = splitmix64(seed ^ splitmix64(name_hash));
    splitmix64(mixed ^ u64::from(trial).wrapping_mul(0x9e37_79b9_7f4a_7c15))
}

fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_differ_by_component_trial_and_seed() {
        let base = derive_seed(7, "sms", 0);
        assert_eq!(base, derive_seed(7, "sms", 0));
        assert_ne!(base, derive_seed(7, "sms", 1));
        assert_ne!(base, derive_seed(7, "environment", 0));
        assert_ne!(base, derive_seed(8, "sms", 0));
    }
}
