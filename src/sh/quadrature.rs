//! Deterministic quadrature on the sphere: Gauss–Legendre in z = cos θ × uniform φ. Exact for
//! band-limited integrands, so the tests can check the basis (eq 14) and projections (eq 7)
//! without Monte Carlo noise, and the reports can compute reference projections.
//!
//! An (n_z, n_φ) rule integrates exactly every spherical polynomial of degree < min(2n_z, n_φ):
//! the product of two functions of band < L needs n_z ≥ L and n_φ ≥ 2L − 1.

use std::f64::consts::PI;

/// Nodes and weights of the n-point Gauss–Legendre rule on [−1, 1], by Newton's iteration on
/// P_n from the Chebyshev-like initial guesses; converged to machine precision.
pub fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut x = vec![0.0; n];
    let mut w = vec![0.0; n];
    for i in 0..n.div_ceil(2) {
        let mut z = libm::cos(PI * (i as f64 + 0.75) / (n as f64 + 0.5));
        let mut dp = 1.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0f64, z);
            for k in 2..=n {
                let kf = k as f64;
                let p2 = ((2.0 * kf - 1.0) * z * p1 - (kf - 1.0) * p0) / kf;
                p0 = p1;
                p1 = p2;
            }
            if n == 1 {
                p0 = 1.0;
                p1 = z;
            }
            dp = n as f64 * (z * p1 - p0) / (z * z - 1.0);
            let dz = p1 / dp;
            z -= dz;
            if dz.abs() < 1e-16 {
                break;
            }
        }
        x[i] = z;
        x[n - 1 - i] = -z;
        w[i] = 2.0 / ((1.0 - z * z) * dp * dp);
        w[n - 1 - i] = w[i];
    }
    (x, w)
}

/// Directions and weights of the product rule (weights sum to 4π).
pub fn sphere_rule(n_z: usize, n_phi: usize) -> Vec<([f64; 3], f64)> {
    let (zs, ws) = gauss_legendre(n_z);
    let mut out = Vec::with_capacity(n_z * n_phi);
    for (&z, &wz) in zs.iter().zip(&ws) {
        let s = libm::sqrt((1.0 - z) * (1.0 + z));
        for j in 0..n_phi {
            let phi = 2.0 * PI * (j as f64 + 0.5) / n_phi as f64;
            out.push(([s * libm::cos(phi), s * libm::sin(phi), z], wz * 2.0 * PI / n_phi as f64));
        }
    }
    out
}

/// Exact projection (eq 7) of a function whose band is below `bands`, or the best
/// quadrature estimate otherwise, with a rule sized for products of band < `bands` and the
/// function's own band `f_band`.
pub fn project(bands: usize, f_band: usize, f: impl Fn([f64; 3]) -> f64) -> Vec<f64> {
    let l = bands.max(f_band);
    let rule = sphere_rule(l + 1, 2 * l + 2);
    let mut c = vec![0.0; bands * bands];
    let mut y = vec![0.0; bands * bands];
    for (d, w) in rule {
        let v = f(d) * w;
        super::basis::eval_unit(bands, d, &mut y);
        for (ci, yi) in c.iter_mut().zip(&y) {
            *ci += v * yi;
        }
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_legendre_integrates_polynomials() {
        let (x, w) = gauss_legendre(10);
        for deg in 0..20 {
            let got: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(deg)).sum();
            let want = if deg % 2 == 1 { 0.0 } else { 2.0 / (deg as f64 + 1.0) };
            assert!((got - want).abs() < 1e-14, "deg {deg}: {got} vs {want}");
        }
    }
}
