//! The real spherical-harmonics basis y_l^m, docs/paper.md eqs 4–6, index i = l(l+1) + m.
//!
//! y_l^m = √2 K_l^m cos(mφ) P_l^m(cosθ) (m > 0), √2 K_l^m sin(−mφ) P_l^{−m}(cosθ) (m < 0),
//! K_l^0 P_l^0(cosθ) (m = 0), with the Condon–Shortley phase (−1)^m inside P_m^m (eq 6-2).
//!
//! Why it is built this way (see docs/sh.md for the tested range):
//! - No factorial is ever formed. The recurrences run on the *normalised* Legendre functions
//!   P̄_l^m = K_l^m P_l^m, whose diagonal step is −√((2m+1)/(2m)) and whose three-term step
//!   (eq 6-1 divided through by the normalisations) has coefficients a_lm = √((4l²−1)/(l²−m²))
//!   and b_lm = 1/a_{l−1,m}. Their magnitudes stay near 1, so nothing overflows for l ≥ 1000.
//! - The factor sin^m θ is never taken from √(1 − cos²θ). The recurrence is run on
//!   P̄_l^m / sin^m θ, and sin^m θ·cos(mφ), sin^m θ·sin(mφ) are the real and imaginary parts of
//!   (x + iy)^m, built by complex multiplication from the direction's own x and y. At the poles
//!   x = y = 0 and every m ≠ 0 term is exactly zero.
//! - f64 in and out; the recurrence itself is carried in double-double (dd.rs) because at the
//!   poles it amplifies rounding linearly in l.
//! - The hand-written l ≤ 3 path (the paper's 16 values) is tested equal to the
//!   recurrence.

use std::f64::consts::PI;

use crate::math::dd::DoubleDouble;

/// 1/(2√π) = y_0^0.
pub const Y00: f64 = 0.282_094_791_773_878_14;

/// The coefficient index of (l, m): i = l(l+1) + m (docs/paper.md §2.1).
#[inline]
pub const fn index(l: usize, m: i64) -> usize {
    ((l * (l + 1)) as i64 + m) as usize
}

/// The (l, m) of coefficient index i.
pub fn lm(i: usize) -> (usize, i64) {
    let l = crate::sh::sampling::isqrt(i);
    (l, i as i64 - (l * (l + 1)) as i64)
}

/// Why a direction cannot be evaluated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DirectionError {
    /// A component is NaN or infinite.
    NotFinite,
    /// The direction has zero length (after scaling, all components are zero).
    Zero,
}

impl std::fmt::Display for DirectionError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DirectionError::NotFinite => write!(f, "direction has a NaN or infinite component"),
            DirectionError::Zero => write!(f, "direction has zero length"),
        }
    }
}

impl std::error::Error for DirectionError {}

/// Scales a direction to unit length without overflow or underflow: components of 1e-300 or
/// denormals are first scaled by the largest magnitude, so |v| is never computed from squares
/// that underflow to zero or overflow to infinity.
pub fn normalize(d: [f64; 3]) -> Result<[f64; 3], DirectionError> {
    if !d.iter().all(|c| c.is_finite()) {
        return Err(DirectionError::NotFinite);
    }
    let big = d[0].abs().max(d[1].abs()).max(d[2].abs());
    if big == 0.0 {
        return Err(DirectionError::Zero);
    }
    let s = [d[0] / big, d[1] / big, d[2] / big];
    let len = libm::sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2]);
    Ok([s[0] / len, s[1] / len, s[2] / len])
}

/// Evaluates every y_l^m with l < `bands` at `dir` into `out[..bands²]`, by the general
/// recurrence. `dir` is normalised first; an invalid direction is an error.
pub fn eval(bands: usize, dir: [f64; 3], out: &mut [f64]) -> Result<(), DirectionError> {
    let d = normalize(dir)?;
    eval_unit(bands, d, out);
    Ok(())
}

/// The general recurrence for a unit direction. Panics if `out` is shorter than bands².
pub fn eval_unit(bands: usize, d: [f64; 3], out: &mut [f64]) {
    let n2 = bands * bands;
    assert!(out.len() >= n2, "output holds {} values, {} needed", out.len(), n2);
    if bands == 0 {
        return;
    }
    let (x, y, z) = (d[0], d[1], d[2]);
    let sqrt2 = std::f64::consts::SQRT_2;
    // (x + iy)^m = sin^m θ · (cos mφ + i sin mφ), and P̄_m^m / sin^m θ: both in double-double
    // (dd.rs explains why), rounded to f64 only when a value is written.
    let (mut cm, mut sm) = (DoubleDouble::from(1.0), DoubleDouble::ZERO);
    let mut pmm = DoubleDouble::from(Y00);
    // Near the poles the Legendre recurrence is sensitive to z at the rate l²/2, so a z that
    // disagrees with x² + y² by one rounding of 1.0 would cost 1e-11 at l = 1000. There z is
    // re-derived in double-double from the exact x² + y² (an error-free sum of products): the
    // direction evaluated is then unit to ~1e-32 and within one f64 rounding of the input.
    let zd = if z.abs() >= 0.5 {
        let s2 = DoubleDouble::prod(x, x) + DoubleDouble::prod(y, y);
        let c = (DoubleDouble::from(1.0) - s2).sqrt();
        if z < 0.0 { -c } else { c }
    } else {
        DoubleDouble::from(z)
    };
    for m in 0..bands {
        if m > 0 {
            let mf = m as f64;
            pmm = -(pmm * DoubleDouble::div_f64(2.0 * mf + 1.0, 2.0 * mf).sqrt());
            let c = cm.mul_f64(x) - sm.mul_f64(y);
            sm = cm.mul_f64(y) + sm.mul_f64(x);
            cm = c;
        }
        let put = |out: &mut [f64], l: usize, p: DoubleDouble| {
            if m == 0 {
                out[index(l, 0)] = p.to_f64();
            } else {
                let q = p.mul_f64(sqrt2);
                out[index(l, m as i64)] = (q * cm).to_f64();
                out[index(l, -(m as i64))] = (q * sm).to_f64();
            }
        };
        put(out, m, pmm);
        if m + 1 >= bands {
            continue;
        }
        let mut p2 = pmm;
        let mut p1 = pmm * DoubleDouble::from(2.0 * m as f64 + 3.0).sqrt() * zd;
        put(out, m + 1, p1);
        let m2 = (m * m) as f64;
        for l in m + 2..bands {
            let lf = l as f64;
            let a = DoubleDouble::div_f64(4.0 * lf * lf - 1.0, lf * lf - m2).sqrt();
            let lm1 = lf - 1.0;
            let b = DoubleDouble::div_f64(lm1 * lm1 - m2, 4.0 * lm1 * lm1 - 1.0).sqrt();
            let p = a * (p1 * zd - b * p2);
            p2 = p1;
            p1 = p;
            put(out, l, p);
        }
    }
}

/// The paper's 16 values (l ≤ 3) for a unit direction, written out by hand: the hot path of
/// every light projection and transfer. Equal to [`eval_unit`] with 4 bands to rounding.
#[inline]
pub fn eval_l3(d: [f64; 3]) -> [f64; 16] {
    let (x, y, z) = (d[0], d[1], d[2]);
    const C1: f64 = 0.488_602_511_902_919_9; // √(3/4π)
    const C2A: f64 = 1.092_548_430_592_079_2; // √(15/4π)
    const C20: f64 = 0.315_391_565_252_520_05; // √(5/16π)
    const C22: f64 = 0.546_274_215_296_039_6; // √(15/16π)
    const C33: f64 = 0.590_043_589_926_643_5; // √(35/32π)
    const C32: f64 = 2.890_611_442_640_554; // √(105/4π)
    const C31: f64 = 0.457_045_799_464_465_8; // √(21/32π)
    const C30: f64 = 0.373_176_332_590_115_4; // √(7/16π)
    const C322: f64 = 1.445_305_721_320_277; // √(105/16π)
    let (xx, yy, zz) = (x * x, y * y, z * z);
    let f31 = 5.0 * zz - 1.0;
    [
        Y00,
        -C1 * y,
        C1 * z,
        -C1 * x,
        C2A * x * y,
        -C2A * y * z,
        C20 * (3.0 * zz - 1.0),
        -C2A * x * z,
        C22 * (xx - yy),
        -C33 * y * (3.0 * xx - yy),
        C32 * x * y * z,
        -C31 * y * f31,
        C30 * z * (5.0 * zz - 3.0),
        -C31 * x * f31,
        C322 * z * (xx - yy),
        -C33 * x * (xx - 3.0 * yy),
    ]
}

/// Evaluates bands² values for a unit direction, taking the l ≤ 3 fast path when it applies.
#[inline]
pub fn eval_fast(bands: usize, d: [f64; 3], out: &mut [f64]) {
    if bands == 4 {
        out[..16].copy_from_slice(&eval_l3(d));
    } else {
        eval_unit(bands, d, out);
    }
}

/// y_l^m at (θ, φ) by the textbook definition with explicit factorials (small l only): the
/// independent oracle the tests compare the recurrences with.
pub fn textbook(l: usize, m: i64, theta: f64, phi: f64) -> f64 {
    let am = m.unsigned_abs() as usize;
    let x = theta.cos();
    let mut fact_ratio = 1.0; // (l−|m|)!/(l+|m|)!
    for k in (l - am + 1)..=(l + am) {
        fact_ratio /= k as f64;
    }
    let k = ((2 * l + 1) as f64 / (4.0 * PI) * fact_ratio).sqrt();
    let p = legendre_textbook(l, am, x);
    if m == 0 {
        k * p
    } else if m > 0 {
        std::f64::consts::SQRT_2 * k * (m as f64 * phi).cos() * p
    } else {
        std::f64::consts::SQRT_2 * k * (-(m as f64) * phi).sin() * p
    }
}

/// P_l^m(x) by eqs 6-1..6-3 exactly as printed (with the double factorial); small l only.
pub fn legendre_textbook(l: usize, m: usize, x: f64) -> f64 {
    let mut pmm = 1.0;
    let s = ((1.0 - x) * (1.0 + x)).sqrt();
    let mut odd = 1.0;
    for _ in 0..m {
        pmm *= -odd * s;
        odd += 2.0;
    }
    if l == m {
        return pmm;
    }
    let mut pmmp1 = x * (2 * m + 1) as f64 * pmm;
    if l == m + 1 {
        return pmmp1;
    }
    let mut pll = 0.0;
    for ll in (m + 2)..=l {
        pll = (x * (2 * ll - 1) as f64 * pmmp1 - (ll + m - 1) as f64 * pmm) / (ll - m) as f64;
        pmm = pmmp1;
        pmmp1 = pll;
    }
    pll
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(theta: f64, phi: f64) -> [f64; 3] {
        [theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos()]
    }

    #[test]
    fn index_roundtrip() {
        for i in 0..10_000 {
            let (l, m) = lm(i);
            assert!(m.unsigned_abs() as usize <= l);
            assert_eq!(index(l, m), i);
        }
    }

    #[test]
    fn recurrence_matches_textbook() {
        let mut out = vec![0.0; 100];
        for &(t, p) in &[(0.3, 1.1), (1.2, -2.0), (2.9, 0.4), (std::f64::consts::FRAC_PI_2, 3.0)] {
            eval_unit(10, dir(t, p), &mut out);
            for l in 0..10 {
                for m in -(l as i64)..=(l as i64) {
                    let want = textbook(l, m, t, p);
                    let got = out[index(l, m)];
                    assert!((got - want).abs() < 1e-12 * (1.0 + want.abs()), "l={l} m={m}: {got} vs {want}");
                }
            }
        }
    }

    #[test]
    fn fast_path_equals_recurrence() {
        let mut out = [0.0; 16];
        for k in 0..200 {
            let t = 0.017 * k as f64;
            let p = 0.31 * k as f64;
            let d = dir(t, p);
            eval_unit(4, d, &mut out);
            let f = eval_l3(d);
            for i in 0..16 {
                assert!((out[i] - f[i]).abs() < 2e-15, "i={i} {} vs {}", out[i], f[i]);
            }
        }
    }

    #[test]
    fn normalize_handles_extremes() {
        assert_eq!(normalize([0.0, 0.0, 0.0]), Err(DirectionError::Zero));
        assert_eq!(normalize([f64::NAN, 0.0, 1.0]), Err(DirectionError::NotFinite));
        assert_eq!(normalize([1e-300, 0.0, 0.0]).unwrap(), [1.0, 0.0, 0.0]);
        assert_eq!(normalize([5e-324, 0.0, 0.0]).unwrap(), [1.0, 0.0, 0.0]);
        let d = normalize([1e300, 1e300, 0.0]).unwrap();
        assert!((d[0] - std::f64::consts::FRAC_1_SQRT_2).abs() < 3e-16);
    }
}
