//! Reproducible random streams.
//!
//! Every random choice derives from the scene seed. Per-particle draws (Weibull heterogeneity)
//! use a stream keyed by (seed, purpose tag, original particle id), so a particle's property
//! does not depend on the internal order, the thread count or how many other particles exist.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// SplitMix64 finaliser: a well-mixed 64-bit hash.
pub fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A generator for (seed, tag), e.g. the packing of a scene.
pub fn stream(seed: u64, tag: &str) -> ChaCha8Rng {
    let mut h = mix64(seed);
    for b in tag.bytes() {
        h = mix64(h ^ b as u64);
    }
    ChaCha8Rng::seed_from_u64(h)
}

/// A uniform number in (0, 1) for (seed, tag, id, k), independent of any other draw.
pub fn unit(seed: u64, tag: u64, id: u64, k: u64) -> f64 {
    let h = mix64(mix64(mix64(seed ^ mix64(tag)) ^ id) ^ k);
    ((h >> 11) as f64 + 0.5) / (1u64 << 53) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_draws_are_uniform_and_keyed() {
        let n = 100_000;
        let mean: f64 = (0..n).map(|i| unit(7, 1, i, 0)).sum::<f64>() / n as f64;
        assert!((mean - 0.5).abs() < 0.005);
        assert_eq!(unit(7, 1, 5, 0), unit(7, 1, 5, 0));
        assert_ne!(unit(7, 1, 5, 0), unit(8, 1, 5, 0));
        assert!((0..1000).all(|i| {
            let u = unit(1, 2, i, 3);
            u > 0.0 && u < 1.0
        }));
    }
}
