//! The one random generator behind every seeded stream: the wind of a sway, the innovations
//! of a forecast, the training jitter of a phase model, the chains of every fit.
//!
//! A kiosk's frame n is a function of (model, seed, n), and a fitted model is a function of
//! its inputs and seed; both hold across builds only if the generator's stream for a seed
//! never changes. `rand`'s `StdRng` promises no such thing (its algorithm may change in any
//! release), so every stream is drawn from ChaCha with 8 rounds, whose output for a given
//! key is fixed by the ChaCha algorithm itself, and the 64-bit seed is expanded into the
//! 256-bit key here, by SplitMix64, rather than by a library's default expansion.

use chacha20::ChaCha8Rng;
use rand::SeedableRng;

/// The generator of every seeded stream in the program: ChaCha8 (the `chacha20` crate).
pub type SeededRng = ChaCha8Rng;

/// The generator for `seed`: its 256-bit key is four SplitMix64 outputs from `seed` (little
/// endian), so seeds 0, 1, 2 give unrelated streams.
pub fn seeded_rng(seed: u64) -> SeededRng {
    let mut state = seed;
    let mut key = [0u8; 32];
    for chunk in key.chunks_exact_mut(8) {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        chunk.copy_from_slice(&(z ^ (z >> 31)).to_le_bytes());
    }
    SeededRng::from_seed(key)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn one_seed_one_stream_and_seeds_apart() {
        let stream = |seed| {
            let mut rng = seeded_rng(seed);
            (0..4).map(|_| rng.next_u64()).collect::<Vec<_>>()
        };
        assert_eq!(stream(0), stream(0));
        for (a, b) in [(0, 1), (1, 2), (0, u64::MAX)] {
            let (x, y) = (stream(a), stream(b));
            assert!(
                x.iter().zip(&y).all(|(x, y)| x != y),
                "{a} and {b}: {x:x?} {y:x?}"
            );
        }
    }
}
