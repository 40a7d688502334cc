//! Properties of the SH core (docs/paper.md eqs 3–14): orthonormality, the sampler's weights and
//! strata, known values, parity, exact reconstruction, closed form vs Monte Carlo, and
//! rotation. The extreme cases (l = 1000, poles, denormal directions, N = 1 and 10⁷) are in
//! tests/stability.rs. Every assertion here can fail.

use std::f64::consts::PI;

use proptest::prelude::*;
use prtref::sh::basis::{self, index};
use prtref::sh::lights::Light;
use prtref::sh::quadrature;
use prtref::sh::rotate::{self, ShRotation};
use prtref::sh::{SampleSet, ShTable, zonal};

fn dir(theta: f64, phi: f64) -> [f64; 3] {
    [theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos()]
}

#[test]
fn gram_matrix_by_quadrature_is_identity_to_1e12() {
    let bands = 17; // l ≤ 16
    let n2 = bands * bands;
    let rule = quadrature::sphere_rule(bands + 1, 2 * bands + 1);
    let mut g = vec![0.0; n2 * n2];
    let mut y = vec![0.0; n2];
    for (d, w) in &rule {
        basis::eval_unit(bands, *d, &mut y);
        for i in 0..n2 {
            for j in 0..n2 {
                g[i * n2 + j] += w * y[i] * y[j];
            }
        }
    }
    let mut worst: f64 = 0.0;
    for i in 0..n2 {
        for j in 0..n2 {
            let want = if i == j { 1.0 } else { 0.0 };
            worst = worst.max((g[i * n2 + j] - want).abs());
        }
    }
    assert!(worst < 1e-12, "max |G − I| = {worst:e}");
}

/// The Monte Carlo Gram matrix with the paper's sampler approaches I. Prints the measured error
/// (docs/sh.md quotes these numbers; run with --nocapture).
#[test]
fn gram_matrix_by_monte_carlo_converges() {
    let mut errs = vec![];
    for &n in &[100usize, 1_000, 10_000, 100_000, 1_000_000] {
        let t = ShTable::new(SampleSet::stratified(n, 1), 4);
        let mut g = [[0.0f64; 16]; 16];
        for k in 0..n {
            let r = t.row(k);
            for i in 0..16 {
                for j in 0..16 {
                    g[i][j] += r[i] * r[j];
                }
            }
        }
        let w = t.samples.weight();
        let (mut worst, mut sq) = (0.0f64, 0.0f64);
        for (i, row) in g.iter().enumerate() {
            for (j, v) in row.iter().enumerate() {
                let e = v * w - if i == j { 1.0 } else { 0.0 };
                worst = worst.max(e.abs());
                sq += e * e;
            }
        }
        println!("MC Gram, 4 bands, N = {n:>9}: max |G − I| = {worst:.3e}, RMS = {:.3e}", (sq / 256.0).sqrt());
        errs.push(worst);
    }
    // Stratified: the error falls faster than N^-0.5 — over four decades at least 10^2.5.
    assert!(errs[4] < errs[0] / 300.0, "{errs:?}");
    assert!(errs[2] < 0.01, "at N = 10^4: {errs:?}");
    for w in errs.windows(2) {
        assert!(w[1] < w[0], "{errs:?}");
    }
}

#[test]
fn known_values_bands_0_to_2() {
    let mut y = [0.0; 9];
    for k in 0..50 {
        let d = dir(0.06 * k as f64, 0.13 * k as f64);
        basis::eval_unit(3, d, &mut y);
        let [x, yy, z] = d;
        let want = [
            0.5 / PI.sqrt(),
            -(3.0 / (4.0 * PI)).sqrt() * yy,
            (3.0 / (4.0 * PI)).sqrt() * z,
            -(3.0 / (4.0 * PI)).sqrt() * x,
            0.5 * (15.0 / PI).sqrt() * x * yy,
            -0.5 * (15.0 / PI).sqrt() * yy * z,
            0.25 * (5.0 / PI).sqrt() * (3.0 * z * z - 1.0),
            -0.5 * (15.0 / PI).sqrt() * x * z,
            0.25 * (15.0 / PI).sqrt() * (x * x - yy * yy),
        ];
        for i in 0..9 {
            assert!((y[i] - want[i]).abs() < 1e-15, "i={i}");
        }
    }
}

#[test]
fn projection_of_a_constant() {
    let c = quadrature::project(6, 0, |_| 3.0);
    assert!((c[0] - 3.0 * 2.0 * PI.sqrt()).abs() < 1e-13);
    assert!(c[1..].iter().all(|v| v.abs() < 1e-13));
}

#[test]
fn band_limited_function_is_reconstructed_exactly() {
    let bands = 8;
    let n2 = bands * bands;
    let truth: Vec<f64> = (0..n2).map(|i| ((i * 7919) % 101) as f64 / 50.0 - 1.0).collect();
    let f = |d: [f64; 3]| prtref::sh::reconstruct(&truth, d);
    let c = quadrature::project(bands, bands, f);
    for i in 0..n2 {
        assert!((c[i] - truth[i]).abs() < 1e-10, "i={i}: {} vs {}", c[i], truth[i]);
    }
}

/// Standard error of eq 9's estimate of coefficient i under plain Monte Carlo, which bounds
/// the stratified estimator's error from above.
fn mc_sigma(t: &ShTable, light: &Light, c: &[f64]) -> Vec<f64> {
    let n = t.len() as f64;
    let w = 4.0 * PI;
    (0..t.coeff_count())
        .map(|i| {
            let m2: f64 =
                (0..t.len()).map(|k| (light.eval(t.samples.samples[k].dir) * t.row(k)[i]).powi(2)).sum::<f64>() / n;
            ((w * w * m2 - c[i] * c[i]).max(0.0) / n).sqrt()
        })
        .collect()
}

#[test]
fn closed_form_agrees_with_monte_carlo() {
    let t = ShTable::new(SampleSet::stratified(10_000, 5), 6);
    let lights = [
        Light::parse("cone:0.2,-0.4,0.9,25,2.0").unwrap(),
        Light::parse("directional:1,1,1,10").unwrap(),
        Light::parse("cosine:-0.3,0.5,0.2").unwrap(),
        Light::parse("sky:0.3,1.5,0,1,0.2").unwrap(),
        Light::Green,
    ];
    for light in &lights {
        let cf = light.closed_form(6).unwrap();
        let mc = light.project_mc(&t).unwrap();
        let sig = mc_sigma(&t, light, &cf);
        for i in 0..36 {
            assert!(
                (cf[i] - mc[i]).abs() <= 4.0 * sig[i] + 1e-12,
                "{light:?} i={i}: closed {} vs MC {} (σ {})",
                cf[i],
                mc[i],
                sig[i]
            );
        }
    }
}

#[test]
fn closed_forms_match_exact_quadrature() {
    // The smooth lights, integrated by a dense product rule (not exact: the integrands have
    // kinks), agree with the closed forms far below Monte Carlo error.
    for light in [Light::parse("cosine:0.3,0.4,0.5").unwrap(), Light::Green, Light::parse("sky:1,2,0,0,1").unwrap()] {
        let cf = light.closed_form(5).unwrap();
        let q = quadrature::project(5, 1000, |d| light.eval(d));
        for i in 0..25 {
            assert!((cf[i] - q[i]).abs() < 2e-5, "{light:?} i={i}: {} vs {}", cf[i], q[i]);
        }
    }
}

#[test]
fn band_3_of_clamped_cosine_tends_to_zero() {
    let light = Light::parse("cosine:0,0,1").unwrap();
    let mut prev = f64::INFINITY;
    for &n in &[100usize, 10_000, 1_000_000] {
        let c = light.project_mc(&ShTable::new(SampleSet::stratified(n, 11), 4)).unwrap();
        let band3 = (9..16).map(|i| c[i] * c[i]).sum::<f64>().sqrt();
        assert!(band3 < prev, "N={n}: {band3}");
        prev = band3;
    }
    assert!(prev < 1e-4, "band 3 energy at N = 10^6: {prev}");
    assert_eq!(zonal::clamped_cosine(4)[3], 0.0);
}

#[test]
fn sampler_weights_strata_and_uniformity() {
    for &n in &[1usize, 2, 10, 99, 100, 10_000] {
        let s = SampleSet::stratified(n, 3);
        assert_eq!(s.len(), n);
        // Neumaier-compensated, so the check measures the weights and not the summation.
        let (mut total, mut comp) = (0.0f64, 0.0f64);
        for _ in 0..n {
            let w = s.weight();
            let t = total + w;
            comp += if total.abs() >= w.abs() { (total - t) + w } else { (w - t) + total };
            total = t;
        }
        let total = total + comp;
        assert!((total - 4.0 * PI).abs() < 1e-14, "N={n}: weights sum to {total}");
    }
    // One sample per stratum: invert eq 3 (ξx = sin²(θ/2), ξy = φ/2π).
    let n = 10_000;
    let s = SampleSet::stratified(n, 3);
    let k = s.strata_per_side;
    assert_eq!(k, 100);
    let mut seen = vec![false; k * k];
    for smp in &s.samples {
        let xi_x = (smp.theta / 2.0).sin().powi(2);
        let xi_y = smp.phi / (2.0 * PI);
        let (i, j) = ((xi_x * k as f64) as usize, (xi_y * k as f64) as usize);
        assert!(!seen[j * k + i], "two samples in stratum ({i}, {j})");
        seen[j * k + i] = true;
    }
    assert!(seen.iter().all(|&b| b));
    // z uniform on [−1, 1]: Kolmogorov–Smirnov distance far below the 1% critical value.
    let mut z: Vec<f64> = s.samples.iter().map(|s| s.dir[2]).collect();
    z.sort_by(f64::total_cmp);
    let ks = z.iter().enumerate().map(|(i, &zi)| ((zi + 1.0) / 2.0 - i as f64 / n as f64).abs()).fold(0.0, f64::max);
    assert!(ks < 1.63 / (n as f64).sqrt(), "KS distance {ks}");
    // Mean direction → 0: under plain sampling each component's mean has σ = 1/√(3N).
    for c in 0..3 {
        let mean = s.samples.iter().map(|s| s.dir[c]).sum::<f64>() / n as f64;
        assert!(mean.abs() < 4.0 / (3.0 * n as f64).sqrt(), "component {c} mean {mean}");
    }
}

fn random_rotation(a: f64, b: f64, c: f64) -> [[f64; 3]; 3] {
    let r1 = rotate::axis_angle([0.0, 0.0, 1.0], a);
    let r2 = rotate::axis_angle([0.0, 1.0, 0.0], b);
    let r3 = rotate::axis_angle([0.0, 0.0, 1.0], c);
    rotate::mat_mul(&r1, &rotate::mat_mul(&r2, &r3))
}

fn transpose(r: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut t = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            t[i][j] = r[j][i];
        }
    }
    t
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn parity(theta in 0.0f64..PI, phi in 0.0f64..(2.0 * PI), bands in 1usize..20) {
        let d = dir(theta, phi);
        let mut a = vec![0.0; bands * bands];
        let mut b = vec![0.0; bands * bands];
        basis::eval_unit(bands, d, &mut a);
        basis::eval_unit(bands, [-d[0], -d[1], -d[2]], &mut b);
        for l in 0..bands {
            let sign = if l % 2 == 0 { 1.0 } else { -1.0 };
            for m in -(l as i64)..=(l as i64) {
                let i = index(l, m);
                prop_assert!((b[i] - sign * a[i]).abs() < 1e-12 * (1.0 + a[i].abs()));
            }
        }
    }

    #[test]
    fn fast_path_equals_general(theta in 0.0f64..PI, phi in 0.0f64..(2.0 * PI)) {
        let d = dir(theta, phi);
        let mut g = [0.0; 16];
        basis::eval_unit(4, d, &mut g);
        let f = basis::eval_l3(d);
        for i in 0..16 { prop_assert!((g[i] - f[i]).abs() < 4e-15); }
    }

    #[test]
    fn rotation_preserves_band_energy(a in 0.0f64..6.3, b in 0.0f64..3.2, c in 0.0f64..6.3, bands in 1usize..12, seed in 0u64..1000) {
        let n2 = bands * bands;
        let coeffs: Vec<f64> = (0..n2).map(|i| (((i as u64 + 1) * (seed + 7919)) % 211) as f64 / 105.0 - 1.0).collect();
        let rot = ShRotation::new(bands, random_rotation(a, b, c));
        let out = rot.apply(&coeffs);
        for l in 0..bands {
            let r = index(l, -(l as i64))..=index(l, l as i64);
            let e0: f64 = coeffs[r.clone()].iter().map(|x| x * x).sum();
            let e1: f64 = out[r].iter().map(|x| x * x).sum();
            prop_assert!((e0 - e1).abs() < 1e-11 * (1.0 + e0), "band {} energy {} → {}", l, e0, e1);
        }
    }

    #[test]
    fn rotation_composes(a in 0.0f64..6.3, b in 0.0f64..3.2, c in 0.0f64..6.3, d in 0.0f64..6.3, e in 0.0f64..3.2, bands in 1usize..10) {
        let ra = random_rotation(a, b, c);
        let rb = random_rotation(d, e, a);
        let n2 = bands * bands;
        let coeffs: Vec<f64> = (0..n2).map(|i| (i as f64 * 0.37).sin()).collect();
        let two = ShRotation::new(bands, ra).apply(&ShRotation::new(bands, rb).apply(&coeffs));
        let one = ShRotation::new(bands, rotate::mat_mul(&ra, &rb)).apply(&coeffs);
        for i in 0..n2 { prop_assert!((two[i] - one[i]).abs() < 1e-11); }
    }

    #[test]
    fn rotation_equals_reprojection(a in 0.0f64..6.3, b in 0.0f64..3.2, c in 0.0f64..6.3, bands in 1usize..8) {
        let r = random_rotation(a, b, c);
        let rt = transpose(&r);
        let n2 = bands * bands;
        let coeffs: Vec<f64> = (0..n2).map(|i| (i as f64 * 1.3 + 0.2).cos()).collect();
        let rotated = ShRotation::new(bands, r).apply(&coeffs);
        // g(s) = f(Rᵀ s), projected exactly by quadrature.
        let g = |s: [f64; 3]| prtref::sh::reconstruct(&coeffs, rotate::mat_vec(&rt, s));
        let q = quadrature::project(bands, bands, g);
        for i in 0..n2 { prop_assert!((rotated[i] - q[i]).abs() < 1e-10, "i={}: {} vs {}", i, rotated[i], q[i]); }
    }

    #[test]
    fn rotating_zonal_cone_equals_cone_pointed_elsewhere(t in 0.0f64..PI, p in 0.0f64..(2.0 * PI), alpha in 0.01f64..3.1) {
        let bands = 6;
        let z = zonal::cone(bands, alpha);
        let to = dir(t, p);
        let from = [0.0, 0.0, 1.0];
        let rotated = ShRotation::between(bands, from, to).apply(&zonal::to_axis(&z, from));
        let direct = zonal::to_axis(&z, to);
        for i in 0..bands * bands { prop_assert!((rotated[i] - direct[i]).abs() < 1e-11); }
    }
}
