//! Spherical sampling: docs/paper.md eq 3 with the paper's √N×√N jittered strata (Green 2003).
//!
//! (θ, φ) = (2·arccos(√(1 − ξx)), 2π·ξy) maps the unit square onto the sphere with uniform
//! density, so every sample carries the same Monte Carlo weight 4π/N (eq 2).
//!
//! Why it is built this way:
//! - The PRNG is PCG-64 (rand_pcg's `Lcg128Xsl64`) seeded explicitly, and ξ is formed from the top
//!   53 bits of each draw by hand, so the sequence does not depend on the `rand` crate's
//!   distribution code: the same seed gives the same bits on every machine and version.
//! - arccos, sin and cos come from the `libm` crate (pure Rust), never from the platform's libm,
//!   whose last-bit rounding differs between systems.
//! - When N is not a perfect square, the first k² samples (k = ⌊√N⌋) are stratified on the k×k
//!   grid and the remaining N − k² (at most 2k) are drawn uniformly on the whole square. The estimator
//!   stays unbiased and every weight stays 4π/N; only those few extra samples lose stratification.
//! - Samples are generated stratum by stratum in row-major order (ξy outer, ξx inner), with two
//!   draws per sample (ξx then ξy), so sample i is a pure function of (seed, N, i).

use rand_core::Rng;
use rand_pcg::Pcg64;

/// The paper's sample count (docs/paper.md §3).
pub const PAPER_SAMPLES: usize = 10_000;
/// The default seed for every sampler in prtref (documented in docs/sh.md).
pub const DEFAULT_SEED: u64 = 0x5052_5452_4546; // "PRTREF"

/// One sample direction on the unit sphere.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Polar angle from +z, in [0, π].
    pub theta: f64,
    /// Azimuth from +x towards +y, in [0, 2π).
    pub phi: f64,
    /// Unit direction (sinθ cosφ, sinθ sinφ, cosθ).
    pub dir: [f64; 3],
}

impl Sample {
    /// The sample for a point (ξx, ξy) of the unit square (eq 3).
    pub fn from_unit_square(xi_x: f64, xi_y: f64) -> Sample {
        let theta = 2.0 * libm::acos(libm::sqrt(1.0 - xi_x));
        let phi = 2.0 * std::f64::consts::PI * xi_y;
        let st = libm::sin(theta);
        let dir = [st * libm::cos(phi), st * libm::sin(phi), libm::cos(theta)];
        Sample { theta, phi, dir }
    }
}

/// A set of N stratified sample directions with equal weights 4π/N.
#[derive(Clone, Debug)]
pub struct SampleSet {
    pub samples: Vec<Sample>,
    pub seed: u64,
    /// k of the k×k stratification grid (k² ≤ N).
    pub strata_per_side: usize,
}

/// Uniform f64 in [0, 1) from the top 53 bits of one 64-bit draw.
fn unit_f64(rng: &mut Pcg64) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

impl SampleSet {
    /// N jittered-stratified samples from `seed`. N = 0 gives an empty set.
    pub fn stratified(n: usize, seed: u64) -> SampleSet {
        let it = StratifiedIter::new(n, seed);
        let k = it.k;
        SampleSet { samples: it.collect(), seed, strata_per_side: k }
    }

    /// Plain (unstratified) uniform random samples, for the convergence comparison in reports.
    pub fn uniform_random(n: usize, seed: u64) -> SampleSet {
        let mut rng = Pcg64::new(seed as u128 ^ 0x1234_5678_9abc_def0_u128 << 64, 0x0a02_bdbf_7bb3_c0a7_u128);
        let samples = (0..n)
            .map(|_| {
                let a = unit_f64(&mut rng);
                let b = unit_f64(&mut rng);
                Sample::from_unit_square(a, b)
            })
            .collect();
        SampleSet { samples, seed, strata_per_side: 0 }
    }

    pub fn len(&self) -> usize {
        self.samples.len()
    }

    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// The Monte Carlo weight of every sample, 4π/N (eq 2 with uniform density).
    pub fn weight(&self) -> f64 {
        if self.samples.is_empty() { 0.0 } else { 4.0 * std::f64::consts::PI / self.samples.len() as f64 }
    }
}

/// The stratified samples one at a time, in O(1) memory: the same sequence as
/// [`SampleSet::stratified`] for any N (10⁷ and beyond: nothing is allocated and every index
/// stays in u64/u128 range).
pub struct StratifiedIter {
    rng: Pcg64,
    n: usize,
    /// Strata per side: k = ⌊√N⌋.
    pub k: usize,
    i: usize,
}

impl StratifiedIter {
    pub fn new(n: usize, seed: u64) -> StratifiedIter {
        let rng = Pcg64::new(seed as u128 ^ 0xcafe_f00d_d15e_a5e5_u128 << 64, 0x0a02_bdbf_7bb3_c0a7_u128);
        StratifiedIter { rng, n, k: isqrt(n), i: 0 }
    }
}

impl Iterator for StratifiedIter {
    type Item = Sample;

    fn next(&mut self) -> Option<Sample> {
        if self.i >= self.n {
            return None;
        }
        let (k, i) = (self.k, self.i);
        self.i += 1;
        let a = unit_f64(&mut self.rng);
        let b = unit_f64(&mut self.rng);
        // k² ≤ N ≤ usize::MAX, so k·k does not overflow.
        if i < k * k {
            let inv_k = 1.0 / k as f64;
            let xi_x = ((i % k) as f64 + a) * inv_k;
            let xi_y = ((i / k) as f64 + b) * inv_k;
            Some(Sample::from_unit_square(xi_x.min(MAX_BELOW_ONE), xi_y.min(MAX_BELOW_ONE)))
        } else {
            Some(Sample::from_unit_square(a, b))
        }
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        let left = self.n - self.i;
        (left, Some(left))
    }
}

/// Largest f64 below 1: (i + a)/k can round up to exactly 1 for the last stratum.
const MAX_BELOW_ONE: f64 = 1.0 - f64::EPSILON / 2.0;

/// ⌊√n⌋ exactly, for any usize.
pub fn isqrt(n: usize) -> usize {
    if n < 2 {
        return n;
    }
    let mut x = (n as f64).sqrt() as usize;
    while x.checked_mul(x).is_none_or(|sq| sq > n) {
        x -= 1;
    }
    while (x + 1).checked_mul(x + 1).is_some_and(|sq| sq <= n) {
        x += 1;
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn isqrt_exact() {
        for n in 0..10_000usize {
            let k = isqrt(n);
            assert!(k * k <= n && (k + 1) * (k + 1) > n, "n={n}");
        }
        assert_eq!(isqrt(usize::MAX), 4_294_967_295);
    }

    #[test]
    fn same_seed_same_samples() {
        let a = SampleSet::stratified(100, 7);
        let b = SampleSet::stratified(100, 7);
        let c = SampleSet::stratified(100, 8);
        assert_eq!(a.samples, b.samples);
        assert_ne!(a.samples, c.samples);
    }

    #[test]
    fn z_is_one_minus_two_xi() {
        // cos(2·acos(√(1−ξ))) = 1 − 2ξ: the mapping is area preserving.
        for &xi in &[0.0, 0.1, 0.5, 0.9, MAX_BELOW_ONE] {
            let s = Sample::from_unit_square(xi, 0.3);
            assert!((s.dir[2] - (1.0 - 2.0 * xi)).abs() < 1e-14);
        }
    }
}
