//! Closed-form projections of rotationally symmetric (zonal) functions, and their rotation to
//! any axis: the exact counterparts of eq 9 for the cone light, the clamped cosine H(x, s) of
//! eq 12, the sky and Green's test light.
//!
//! A zonal function f(s) = g(s·a) has only m = 0 coefficients about its axis a:
//! z_l = 2π K_l ∫ g(t) P_l(t) dt with K_l = √((2l+1)/4π), and about any other frame
//! c_l^m = √(4π/(2l+1)) z_l y_l^m(a) (the addition theorem).
//!
//! Why these formulas: cap integrals ∫_{t0}^1 P_l are taken as (1 − t0²) P_l'(t0) / (l(l+1))
//! (from d/dt[(1 − t²)P_l'] = −l(l+1)P_l), with 1 − t0² supplied as sin²α by the caller. The
//! textbook form (P_{l−1} − P_{l+1})/(2l+1) cancels catastrophically as the cap shrinks; this
//! one has no subtraction, so the cone stays accurate down to α → 0, where its normalised
//! coefficients tend to the delta's y_l^0(a) = K_l.

use std::f64::consts::PI;

use super::basis;

/// P_0..P_{lmax}(x) and their derivatives P_l'(x), by Bonnet's recurrence
/// (l+1)P_{l+1} = (2l+1)x P_l − l P_{l−1} and P_{l+1}' = P_{l−1}' + (2l+1) P_l.
pub fn legendre_and_derivative(lmax: usize, x: f64) -> (Vec<f64>, Vec<f64>) {
    let mut p = vec![0.0; lmax + 1];
    let mut dp = vec![0.0; lmax + 1];
    p[0] = 1.0;
    if lmax >= 1 {
        p[1] = x;
        dp[1] = 1.0;
    }
    for l in 1..lmax {
        let lf = l as f64;
        p[l + 1] = ((2.0 * lf + 1.0) * x * p[l] - lf * p[l - 1]) / (lf + 1.0);
        dp[l + 1] = dp[l - 1] + (2.0 * lf + 1.0) * p[l];
    }
    (p, dp)
}

fn k_l(l: usize) -> f64 {
    libm::sqrt((2 * l + 1) as f64 / (4.0 * PI))
}

/// ∫_{t0}^1 P_l(t) dt for l = 0..=lmax, with t0 = cos α and 1 − t0² = sin²α given separately
/// (so the caller can supply it without cancellation) and 1 − t0 = 2 sin²(α/2).
fn cap_integrals(lmax: usize, t0: f64, one_minus_t0: f64, one_minus_t0_sq: f64) -> Vec<f64> {
    let (_, dp) = legendre_and_derivative(lmax, t0);
    (0..=lmax).map(|l| if l == 0 { one_minus_t0 } else { one_minus_t0_sq * dp[l] / (l * (l + 1)) as f64 }).collect()
}

/// Zonal coefficients of a cone of half-angle α (radians, 0 ≤ α ≤ π) with uniform radiance 1
/// inside: z_l = 2π K_l ∫_{cos α}^1 P_l.
pub fn cone(bands: usize, alpha: f64) -> Vec<f64> {
    let t0 = libm::cos(alpha);
    let h = libm::sin(alpha / 2.0);
    let s = libm::sin(alpha);
    let caps = cap_integrals(bands, t0, 2.0 * h * h, s * s);
    (0..bands).map(|l| 2.0 * PI * k_l(l) * caps[l]).collect()
}

/// The same cone scaled to unit total power (∫ f ds = 1). Finite as α → 0, where it becomes
/// the directional (delta) light with z_l = K_l; computed without the 0/0 of dividing by the
/// solid angle: sin²α / (1 − cos α) = 1 + cos α.
pub fn cone_normalized(bands: usize, alpha: f64) -> Vec<f64> {
    let t0 = libm::cos(alpha);
    let (_, dp) = legendre_and_derivative(bands, t0);
    (0..bands).map(|l| if l == 0 { k_l(0) } else { k_l(l) * (1.0 + t0) * dp[l] / (l * (l + 1)) as f64 }).collect()
}

/// Zonal coefficients of the clamped cosine max(t, 0) (eq 12's H about the normal):
/// z_l = Â_l K_l with Â_0 = π, Â_1 = 2π/3, Â_l = 0 for odd l > 1 and
/// Â_l = 2π (−1)^{l/2−1} / ((l+2)(l−1)) · C(l, l/2)/2^l for even l, the central binomial
/// ratio built as a product so no factorial appears.
pub fn clamped_cosine(bands: usize) -> Vec<f64> {
    (0..bands).map(|l| clamped_cosine_conv(l) * k_l(l)).collect()
}

/// The convolution factor Â_l of the clamped cosine (π, 2π/3, π/4, 0, −π/24, …): z_l = Â_l K_l.
pub fn clamped_cosine_conv(l: usize) -> f64 {
    match l {
        0 => PI,
        1 => 2.0 * PI / 3.0,
        _ if l % 2 == 1 => 0.0,
        _ => {
            let half = l / 2;
            let mut central = 1.0; // C(l, l/2) / 2^l = Π_{k=1}^{l/2} (2k−1)/(2k)
            for k in 1..=half {
                central *= (2 * k - 1) as f64 / (2 * k) as f64;
            }
            let sign = if (half - 1).is_multiple_of(2) { 1.0 } else { -1.0 };
            2.0 * PI * sign / ((l + 2) * (l - 1)) as f64 * central
        }
    }
}

/// Zonal coefficients of max(0, a·t − b) with a > 0 (the two lobes of Green's test light):
/// a ∫_{t0}^1 t P_l − b ∫_{t0}^1 P_l, t0 = b/a, using t P_l = ((l+1)P_{l+1} + l P_{l−1})/(2l+1).
pub fn ramp(bands: usize, a: f64, b: f64) -> Vec<f64> {
    assert!(a > 0.0, "ramp slope must be positive");
    let t0 = (b / a).clamp(-1.0, 1.0);
    let caps = cap_integrals(bands + 1, t0, 1.0 - t0, (1.0 - t0) * (1.0 + t0));
    (0..bands)
        .map(|l| {
            let lf = l as f64;
            let above = (lf + 1.0) * caps[l + 1];
            let below = if l > 0 { lf * caps[l - 1] } else { 0.0 };
            let t_pl = (above + below) / (2.0 * lf + 1.0);
            2.0 * PI * k_l(l) * (a * t_pl - b * caps[l])
        })
        .collect()
}

/// Rotates zonal coefficients z_l (about +z) to the axis `axis` (unit):
/// c_l^m = √(4π/(2l+1)) z_l y_l^m(axis).
pub fn to_axis(zonal: &[f64], axis: [f64; 3]) -> Vec<f64> {
    let bands = zonal.len();
    let mut y = vec![0.0; bands * bands];
    basis::eval_unit(bands, axis, &mut y);
    let mut c = vec![0.0; bands * bands];
    for (l, &z) in zonal.iter().enumerate() {
        let f = z / k_l(l);
        for m in -(l as i64)..=(l as i64) {
            let i = basis::index(l, m);
            c[i] = f * y[i];
        }
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clamped_cosine_factors() {
        let want = [PI, 2.0 * PI / 3.0, PI / 4.0, 0.0, -PI / 24.0, 0.0, PI / 64.0];
        for (l, w) in want.iter().enumerate() {
            assert!((clamped_cosine_conv(l) - w).abs() < 1e-15, "l={l}");
        }
    }

    #[test]
    fn clamped_cosine_is_ramp_through_zero() {
        let a = clamped_cosine(12);
        let b = ramp(12, 1.0, 0.0);
        for l in 0..12 {
            assert!((a[l] - b[l]).abs() < 1e-14, "l={l}: {} vs {}", a[l], b[l]);
        }
    }

    #[test]
    fn cone_limits() {
        // α = π covers the sphere: only the constant survives, ∫ y00 = 2√π.
        let c = cone(6, PI);
        assert!((c[0] - 2.0 * PI.sqrt()).abs() < 1e-14);
        assert!(c[1..].iter().all(|x| x.abs() < 1e-12));
        // α → 0 normalised: the delta's K_l.
        let d = cone_normalized(30, 0.0);
        for (l, &z) in d.iter().enumerate() {
            assert!((z - k_l(l)).abs() < 1e-13 * k_l(l), "l={l}");
        }
        // A cone normalised is the cone divided by its solid angle.
        let alpha = 0.3;
        let (u, n) = (cone(8, alpha), cone_normalized(8, alpha));
        let omega = 2.0 * PI * (1.0 - alpha.cos());
        for l in 0..8 {
            assert!((u[l] / omega - n[l]).abs() < 1e-13, "l={l}");
        }
    }
}
