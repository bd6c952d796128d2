//! Seed splitting: one root seed per run, one independent random stream per purpose and id.
//!
//! Every random stream in the simulator (a robot's odometry noise, a link's losses, the start
//! placement, ...) is a [`ChaCha8Rng`] seeded by [`derive_seed`]`(root, purpose, id)`. The mixer is
//! fixed and documented here so a run replays bit for bit on any machine and any Rust version
//! (std's `DefaultHasher` promises neither, so it is not used):
//!
//! ```text
//! purpose_hash = FNV-1a 64 of the purpose's UTF-8 bytes
//! seed         = splitmix64(splitmix64(splitmix64(root) ^ purpose_hash) ^ id)
//! ```
//!
//! `splitmix64` is the output function of the SplitMix64 generator of G. L. Steele, D. Lea and
//! C. H. Flood, "Fast splittable pseudorandom number generators", OOPSLA 2014 (golden-gamma
//! increment, then the two multiply–xorshift rounds); it is a bijection on `u64`
//! with good avalanche, so nearby roots and ids give unrelated streams.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Purpose tag of each robot's odometry (wheel-slip) noise stream; the id is the robot index.
pub const PURPOSE_ODOMETRY: &str = "odometry";
/// Purpose tag of the automatic start placement stream; the id is 0.
pub const PURPOSE_START: &str = "start";
/// Purpose tag of one directed network link's stream; the id is `from * endpoints + to`.
pub const PURPOSE_LINK: &str = "net-link";
/// Purpose tag of a whole network's seed (id 0), from which each link's stream is split: the
/// lockstep runner and the live fault layer both seed [`crate::net::Network`] with
/// `derive_seed(root, PURPOSE_NETWORK, 0)`.
pub const PURPOSE_NETWORK: &str = "lockstep-network";
/// Purpose tag a runner may use for each robot's laser noise stream; the id is the robot index.
pub const PURPOSE_LASER: &str = "laser";
/// Purpose tag a runner may use for each robot's localisation (pose-estimate) noise stream.
pub const PURPOSE_POSE: &str = "pose-estimate";

/// One SplitMix64 step: adds the golden gamma and mixes. A bijection on `u64`.
#[inline]
pub fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// FNV-1a, 64-bit, over the bytes of `s`. Used only to turn purpose names into numbers.
pub fn fnv1a64(s: &str) -> u64 {
    let mut h: u64 = 0xCBF2_9CE4_8422_2325;
    for b in s.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01B3);
    }
    h
}

/// The seed of stream `(purpose, id)` under `root` (formula in the module docs).
pub fn derive_seed(root: u64, purpose: &str, id: u64) -> u64 {
    splitmix64(splitmix64(splitmix64(root) ^ fnv1a64(purpose)) ^ id)
}

/// The random stream `(purpose, id)` under `root`.
pub fn stream(root: u64, purpose: &str, id: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(derive_seed(root, purpose, id))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn known_values_are_stable() {
        // Reference values of SplitMix64 seeded with 0 (first output) and of FNV-1a ("a").
        assert_eq!(splitmix64(0), 0xE220_A839_7B1D_CDAF);
        assert_eq!(fnv1a64(""), 0xCBF2_9CE4_8422_2325);
        assert_eq!(fnv1a64("a"), 0xAF63_DC4C_8601_EC8C);
    }

    #[test]
    fn streams_differ_by_purpose_and_id_and_replay() {
        let a = derive_seed(7, PURPOSE_ODOMETRY, 0);
        assert_ne!(a, derive_seed(7, PURPOSE_ODOMETRY, 1));
        assert_ne!(a, derive_seed(7, PURPOSE_LINK, 0));
        assert_ne!(a, derive_seed(8, PURPOSE_ODOMETRY, 0));
        let x: u64 = stream(7, PURPOSE_LASER, 3).random();
        let y: u64 = stream(7, PURPOSE_LASER, 3).random();
        assert_eq!(x, y);
    }
}
