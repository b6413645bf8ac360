//! The noise vector z of chunk `k` as a pure function of `(seed, k)`.
//!
//! A counter-based generator: each pair of normals comes from hashing `(seed, chunk, pair)` with
//! the SplitMix64 finaliser, so chunk `k` can be drawn without drawing chunks `0..k`, and the
//! result does not depend on threading or batch order. Uniforms become normals by Box-Muller in
//! f64 with the `libm` crate's pure-Rust `log`, `cos` and `sin`, so native builds and wasm give
//! bit-identical z (no platform maths library is involved).

/// SplitMix64's finaliser: a bijective mix of 64 bits.
fn mix64(mut x: u64) -> u64 {
    x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    x ^ (x >> 31)
}

/// 64 random bits for `(seed, chunk, counter)`.
fn random_bits(seed: u64, chunk: u64, counter: u64) -> u64 {
    let a = mix64(seed.wrapping_add(0x9e37_79b9_7f4a_7c15));
    let b = mix64(a ^ chunk.wrapping_mul(0xd1b5_4a32_d192_ed03));
    mix64(b ^ counter.wrapping_mul(0x8cb9_2ba7_2f3d_8dd7).wrapping_add(1))
}

/// A uniform in `(0, 1]` from the top 53 bits (never 0, so `ln` is finite).
fn uniform_open0(bits: u64) -> f64 {
    ((bits >> 11) + 1) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// `dim` standard normal values for chunk `chunk` of the gesture drawn with `seed`.
pub fn chunk_noise(seed: u64, chunk: u64, dim: usize) -> Vec<f32> {
    let mut out = Vec::with_capacity(dim + 1);
    for pair in 0..dim.div_ceil(2) as u64 {
        let u1 = uniform_open0(random_bits(seed, chunk, 2 * pair));
        let u2 = uniform_open0(random_bits(seed, chunk, 2 * pair + 1));
        let radius = libm::sqrt(-2.0 * libm::log(u1));
        let angle = 2.0 * std::f64::consts::PI * u2;
        out.push((radius * libm::cos(angle)) as f32);
        out.push((radius * libm::sin(angle)) as f32);
    }
    out.truncate(dim);
    out
}

/// `count` chunk inputs drawn from `chunk_noise` with `salt` (audio, noise and seed poses, the
/// seed poses zero after the seed frames as the model expects): inputs of the right shape for
/// tests and benchmarks of the generators.
pub fn random_chunk_inputs(
    arch: &crate::manifest::Architecture,
    count: usize,
    salt: u64,
) -> Vec<crate::ChunkInput> {
    (0..count as u64)
        .map(|k| {
            let mut seed = chunk_noise(salt + 3, k, arch.chunk_frames * arch.pose_dim);
            seed[arch.seed_frames * arch.pose_dim..].fill(0.0);
            crate::ChunkInput {
                audio: chunk_noise(salt + 1, k, arch.chunk_frames * arch.audio_dim),
                z: chunk_noise(salt + 2, k, arch.noise_dim),
                seed,
            }
        })
        .collect()
}

/// A chained sequence of `count` chunks for tests and benchmarks of the generators' sequence
/// path: the first chunk's seed poses (drawn with `seed_salt`, zero after the seed frames) and
/// each chunk's audio and noise (from [`random_chunk_inputs`] with `salt`).
pub fn random_sequence(
    arch: &crate::manifest::Architecture,
    count: usize,
    salt: u64,
    seed_salt: u64,
) -> (Vec<f32>, Vec<crate::SequenceChunk>) {
    let mut first_seed = chunk_noise(seed_salt, 0, arch.chunk_frames * arch.pose_dim);
    first_seed[arch.seed_frames * arch.pose_dim..].fill(0.0);
    let chunks = random_chunk_inputs(arch, count, salt)
        .into_iter()
        .map(|i| crate::SequenceChunk {
            audio: i.audio,
            z: i.z,
        })
        .collect();
    (first_seed, chunks)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_and_chunk_give_the_same_noise() {
        assert_eq!(chunk_noise(7, 3, 20), chunk_noise(7, 3, 20));
        assert_ne!(chunk_noise(7, 3, 20), chunk_noise(8, 3, 20));
        assert_ne!(chunk_noise(7, 3, 20), chunk_noise(7, 4, 20));
        // A prefix of a longer draw is the shorter draw (odd dims included).
        assert_eq!(chunk_noise(1, 0, 21)[..20], chunk_noise(1, 0, 20)[..]);
    }

    #[test]
    fn noise_is_standard_normal() {
        let values: Vec<f64> = (0..2000)
            .flat_map(|k| chunk_noise(42, k, 20))
            .map(f64::from)
            .collect();
        let n = values.len() as f64;
        let mean = values.iter().sum::<f64>() / n;
        let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
        let within_1 = values.iter().filter(|v| v.abs() < 1.0).count() as f64 / n;
        assert!(mean.abs() < 0.02, "mean {mean}");
        assert!((var - 1.0).abs() < 0.03, "variance {var}");
        assert!((within_1 - 0.6827).abs() < 0.01, "P(|x|<1) = {within_1}");
    }
}
