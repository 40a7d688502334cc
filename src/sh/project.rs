//! Projection onto SH and back: docs/paper.md eq 7 (projection), eq 8 (reconstruction), eq 9 (its
//! Monte Carlo estimate) and the dot product of eq 13 that gives a vertex its diffuse light.
//!
//! The basis is evaluated once per sample into an [`ShTable`] (N × n² values, 160,000 for the
//! paper's N = 10,000 and n = 4) and reused for every function projected, as the paper does.
//! Every sum runs over the samples in their fixed order, so a projection is a pure function of
//! (samples, values), whatever the thread count of the caller.

use std::sync::Arc;

use super::basis;
use super::sampling::{Sample, SampleSet};

/// The SH basis evaluated at every sample of a [`SampleSet`]: row k holds y_0..y_{n²−1}(s_k).
#[derive(Debug)]
pub struct ShTable {
    pub bands: usize,
    pub samples: SampleSet,
    values: Vec<f64>,
}

impl ShTable {
    /// Builds the table; rows come from the l ≤ 3 fast path when `bands` is 4.
    pub fn new(samples: SampleSet, bands: usize) -> ShTable {
        let n2 = bands * bands;
        let mut values = vec![0.0; samples.len() * n2];
        if n2 > 0 {
            for (row, s) in values.chunks_exact_mut(n2).zip(&samples.samples) {
                basis::eval_fast(bands, s.dir, row);
            }
        }
        ShTable { bands, samples, values }
    }

    /// A shared table, the form every stage receives.
    pub fn shared(samples: SampleSet, bands: usize) -> Arc<ShTable> {
        Arc::new(ShTable::new(samples, bands))
    }

    pub fn coeff_count(&self) -> usize {
        self.bands * self.bands
    }

    /// The basis values of sample k.
    #[inline]
    pub fn row(&self, k: usize) -> &[f64] {
        let n2 = self.coeff_count();
        &self.values[k * n2..(k + 1) * n2]
    }

    /// All rows, sample-major.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    pub fn len(&self) -> usize {
        self.samples.len()
    }

    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// eq 9: c_i ≈ (4π/N) Σ_k f(s_k) y_i(s_k), for f given at every sample.
    pub fn project_values(&self, f: &[f64]) -> Vec<f64> {
        assert_eq!(f.len(), self.len(), "one value per sample");
        let n2 = self.coeff_count();
        let mut c = vec![0.0; n2];
        for (k, &fk) in f.iter().enumerate() {
            if fk != 0.0 {
                for (ci, yi) in c.iter_mut().zip(self.row(k)) {
                    *ci += fk * yi;
                }
            }
        }
        let w = self.samples.weight();
        c.iter_mut().for_each(|ci| *ci *= w);
        c
    }

    /// eq 9 for a function evaluated at each sample.
    pub fn project<F: Fn(&Sample) -> f64>(&self, f: F) -> Vec<f64> {
        let vals: Vec<f64> = self.samples.samples.iter().map(f).collect();
        self.project_values(&vals)
    }
}

/// eq 8: f̃(s) = Σ_i c_i y_i(s) at a unit direction; the band count is taken from `c.len()`.
pub fn reconstruct(c: &[f64], dir: [f64; 3]) -> f64 {
    let bands = crate::sh::sampling::isqrt(c.len());
    assert_eq!(bands * bands, c.len(), "coefficient count must be a square");
    let mut y = vec![0.0; c.len()];
    basis::eval_fast(bands, dir, &mut y);
    dot(c, &y)
}

/// eq 13: ∫ L T ds ≈ Σ_i p_i q_i. Summed in index order.
#[inline]
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len(), "coefficient vectors of different lengths");
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_projects_to_y00() {
        let t = ShTable::new(SampleSet::stratified(2500, 1), 3);
        let c = t.project(|_| 1.0);
        // ∫ 1·y00 = 4π/(2√π) = 2√π; Monte Carlo of a constant against y00 is exact.
        assert!((c[0] - 2.0 * std::f64::consts::PI.sqrt()).abs() < 1e-12);
        for &ci in &c[1..] {
            assert!(ci.abs() < 0.05, "{ci}");
        }
    }

    #[test]
    fn table_rows_match_basis() {
        let t = ShTable::new(SampleSet::stratified(10, 3), 5);
        let mut y = vec![0.0; 25];
        for k in 0..10 {
            basis::eval_unit(5, t.samples.samples[k].dir, &mut y);
            assert_eq!(t.row(k), &y[..]);
        }
    }
}
