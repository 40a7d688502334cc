//! The numerical-stability suite (docs/stability.md lists every case, its tolerance and what it
//! caught): SH at high bands, poles and denormal directions; Legendre near ±1; the cone at
//! α → 0 and α → π; the clamped cosine at grazing angles; pow(x, 64) at its extremes; lights
//! along the axes; rasterisation of slivers, edge-on and scaled geometry, depth with near/far =
//! 1e-4/1e4 and vertices at w = 0; shadow acne and peter-panning at grazing light; hemi-cube
//! visibility on creases, in cavities, on thin walls, at the ε limits and on dirty meshes; Monte
//! Carlo with N = 1, non-square N and N = 10⁷.

mod common;

use std::f64::consts::PI;

use common::prt::{bvh_of, methods, sigma, transfer_at};
use common::{ClipVs, incr_state};
use glam::{DMat4, DVec3};
use prtref::prt::transfer::Method;
use prtref::raster::texture::Sampler;
use prtref::raster::*;
use prtref::render::hybrid::HybridVertex;
use prtref::render::shadow;
use prtref::scene::{Mesh, ShadowSpec, procedural};
use prtref::sh::basis::{self, DirectionError, Y00, index};
use prtref::sh::rotate::ShRotation;
use prtref::sh::sampling::{StratifiedIter, isqrt};
use prtref::sh::{SampleSet, ShTable, lights::Light, quadrature, zonal};

// ---------------------------------------------------------------- SH

/// Σ_m y_lm(s)² = (2l+1)/4π for every l ≤ 1000 (relative 1e-12), at both poles, 1e-12 and 1e-6
/// from them, on the equator, at directions with denormal and 1e-300 components, and at random
/// directions: the high-band test of the recurrences.
#[test]
fn addition_theorem_to_l_1000() {
    let bands = 1001;
    let mut y = vec![0.0; bands * bands];
    let mut dirs = vec![
        [0.0, 0.0, 1.0],
        [0.0, 0.0, -1.0],
        [1.0, 0.0, 0.0],
        [0.0, -1.0, 0.0],
        [5e-324, 0.0, 1.0],
        [1e-300, -1e-300, 1.0],
        [0.0, 1e-300, -1.0],
    ];
    for eps in [1e-12, 1e-6] {
        dirs.push(basis::normalize([eps, 0.0, 1.0]).unwrap());
        dirs.push(basis::normalize([0.0, eps, -1.0]).unwrap());
        dirs.push(basis::normalize([eps, -eps, 1.0]).unwrap());
    }
    dirs.extend(SampleSet::stratified(16, 99).samples.iter().map(|s| s.dir));
    let mut worst: f64 = 0.0;
    for d in dirs {
        basis::eval(bands, d, &mut y).unwrap();
        for l in 0..bands {
            let mut sum = 0.0;
            for m in -(l as i64)..=(l as i64) {
                let v = y[index(l, m)];
                assert!(v.is_finite(), "non-finite y at l={l} m={m} dir={d:?}");
                sum += v * v;
            }
            let want = (2 * l + 1) as f64 / (4.0 * PI);
            let rel = (sum - want).abs() / want;
            assert!(rel < 1e-12, "l={l} dir={d:?}: Σ y² = {sum} vs {want} (rel {rel:e})");
            worst = worst.max(rel);
        }
    }
    println!("addition theorem, l ≤ 1000: worst relative error {worst:.3e}");
}

/// At the poles every m ≠ 0 vanishes exactly and y_l^0(±z) = (±1)^l K_l.
#[test]
fn poles_are_exact() {
    let mut y = vec![0.0; 64 * 64];
    for (z, sign) in [(1.0, 1.0f64), (-1.0, -1.0)] {
        basis::eval(64, [0.0, 0.0, z], &mut y).unwrap();
        for l in 0..64 {
            for m in -(l as i64)..=(l as i64) {
                let v = y[index(l, m)];
                if m == 0 {
                    let k = ((2 * l + 1) as f64 / (4.0 * PI)).sqrt() * sign.powi(l as i32);
                    assert!((v - k).abs() < 1e-13 * k.abs(), "l={l} z={z}");
                } else {
                    assert_eq!(v, 0.0, "l={l} m={m} must vanish at the pole z={z}");
                }
            }
        }
    }
}

/// Directions are normalised, whatever their magnitude (no overflow at 1e300, no loss at
/// denormals); zero and non-finite directions are errors, never NaN coefficients.
#[test]
fn tiny_huge_zero_and_non_finite_directions() {
    let eval = |d: [f64; 3]| {
        let mut y = vec![0.0; 64];
        basis::eval(8, d, &mut y).map(|_| y)
    };
    let unit = eval([0.6, 0.8, 0.0]).unwrap();
    for d in [[3e300, 4e300, 0.0], [3e-300, 4e-300, 0.0], [6.0, 8.0, 0.0], [3e-310, 4e-310, 0.0]] {
        let y = eval(d).unwrap();
        for i in 0..64 {
            // Denormal inputs carry fewer bits: 3e-310 has about 44 significant bits.
            assert!((y[i] - unit[i]).abs() < 1e-11, "{d:?} i={i}: {} vs {}", y[i], unit[i]);
        }
    }
    assert_eq!(eval([2.0, 0.0, 0.0]).unwrap(), eval([1.0, 0.0, 0.0]).unwrap(), "exact scaling");
    assert_eq!(eval([1e-300, 0.0, 0.0]).unwrap(), eval([1.0, 0.0, 0.0]).unwrap());
    assert_eq!(eval([0.0, 0.0, 0.0]), Err(DirectionError::Zero));
    assert_eq!(eval([-0.0, 0.0, -0.0]), Err(DirectionError::Zero));
    assert_eq!(eval([f64::NAN, 0.0, 1.0]), Err(DirectionError::NotFinite));
    assert_eq!(eval([f64::INFINITY, 0.0, 1.0]), Err(DirectionError::NotFinite));
}

/// Orthonormality at the smallest exact product rule: L Gauss–Legendre nodes in z and 2L − 1
/// angles give the identity to 1e-12 for L = 24 bands; one node fewer must not (the test
/// would pass vacuously if the rule were oversized).
#[test]
fn orthonormal_at_the_smallest_exact_quadrature() {
    let bands = 24;
    let n2 = bands * bands;
    let gram = |n_z: usize, n_phi: usize| -> f64 {
        let rule = quadrature::sphere_rule(n_z, n_phi);
        let mut ys = vec![0.0; rule.len() * n2];
        for (k, (d, _)) in rule.iter().enumerate() {
            basis::eval_unit(bands, *d, &mut ys[k * n2..(k + 1) * n2]);
        }
        let mut worst = 0.0f64;
        for i in 0..n2 {
            for j in i..n2 {
                let g: f64 = rule.iter().enumerate().map(|(k, (_, w))| w * ys[k * n2 + i] * ys[k * n2 + j]).sum();
                worst = worst.max((g - if i == j { 1.0 } else { 0.0 }).abs());
            }
        }
        worst
    };
    let exact = gram(bands, 2 * bands - 1);
    assert!(exact < 1e-12, "minimal exact rule: max |G − I| = {exact:e}");
    let short = gram(bands - 1, 2 * bands - 1);
    assert!(short > 1e-6, "one node fewer should be inexact: {short:e}");
    let short_phi = gram(bands, 2 * bands - 2);
    assert!(short_phi > 1e-6, "one angle fewer should be inexact: {short_phi:e}");
}

/// P_l(±1) = (±1)^l and P_l'(±1) = (±1)^(l+1) l(l+1)/2 for l ≤ 1000, and one ulp inside ±1 the
/// first-order Taylor value, to 1e-13·l relative: no cancellation near the ends.
#[test]
fn legendre_at_and_next_to_plus_minus_one() {
    let lmax = 1000;
    for sign in [1.0f64, -1.0] {
        let (p, dp) = zonal::legendre_and_derivative(lmax, sign);
        let delta = f64::EPSILON / 2.0;
        let x = sign * (1.0 - delta);
        let (pn, _) = zonal::legendre_and_derivative(lmax, x);
        for l in 0..=lmax {
            let s = sign.powi(l as i32);
            assert_eq!(p[l], s, "P_{l}({sign})");
            let want_d = sign.powi(l as i32 + 1) * (l * (l + 1)) as f64 / 2.0;
            assert!((dp[l] - want_d).abs() <= 1e-13 * want_d.abs().max(1.0), "P'_{l}({sign}) = {} vs {want_d}", dp[l]);
            let taylor = s * (1.0 - delta * (l * (l + 1)) as f64 / 2.0);
            assert!((pn[l] - taylor).abs() <= 1e-13 * (l as f64).max(1.0), "P_{l}({x}) = {} vs {taylor}", pn[l]);
        }
    }
}

/// The unit-power cone as α → 0 is the delta: finite, and equal to y_l^0 at the pole (K_l),
/// from α = 0 itself down through 1e-300; as α → π the cone is the whole sphere: only the DC
/// term survives (√(4π) for unit radiance, K_0 for unit power).
#[test]
fn cone_limits_at_zero_and_pi() {
    let bands = 32;
    let k = |l: usize| ((2 * l + 1) as f64 / (4.0 * PI)).sqrt();
    for alpha in [0.0, 1e-300, 1e-150, 1e-12, 1e-8] {
        let z = zonal::cone_normalized(bands, alpha);
        for l in 0..bands {
            assert!(z[l].is_finite(), "α = {alpha:e}, l = {l}");
            // z_l = K_l (1 − O(l² α²)).
            let tol = 1e-14 + (l * l) as f64 * alpha * alpha;
            assert!((z[l] - k(l)).abs() <= tol * k(l), "α = {alpha:e}, l = {l}: {} vs {}", z[l], k(l));
        }
        let dir = Light::Directional { axis: [0.0, 0.0, 1.0], half_angle: alpha }.closed_form(bands).unwrap();
        let mut y = vec![0.0; bands * bands];
        basis::eval(bands, [0.0, 0.0, 1.0], &mut y).unwrap();
        for i in 0..bands * bands {
            assert!((dir[i] - y[i]).abs() < 1e-13 + 1e-12 * y[i].abs(), "directional α={alpha:e} i={i}");
        }
    }
    for alpha in [PI, PI - 1e-12, PI - 1e-6] {
        let z = zonal::cone(bands, alpha);
        let zn = zonal::cone_normalized(bands, alpha);
        let d = PI - alpha;
        assert!((z[0] - (4.0 * PI).sqrt()).abs() < 1e-13 + d * d, "α = π − {d:e}: {}", z[0]);
        assert!((zn[0] - k(0)).abs() < 1e-15, "unit power DC is K_0 for any α");
        for l in 1..bands {
            // The missing cap of half-angle d has z_l ≈ π K_l d² (P_l' = ±l(l+1)/2 at −1).
            let tol = 1e-13 + 1.01 * PI * k(l) * d * d;
            assert!(z[l].abs() < tol, "α = π − {d:e}, l = {l}: {}", z[l]);
            assert!(zn[l].abs() < tol, "α = π − {d:e}, l = {l}: {}", zn[l]);
        }
    }
}

/// The clamped cosine max(n·s, 0) at grazing angles: the light's own evaluation is exactly 0
/// below the horizon and the tiny cosine above it; its 4-band closed form is continuous
/// through the horizon, where it equals Σ Â_l K_l² P_l(0) = 1/4 − 5/32 = 3/32.
#[test]
fn clamped_cosine_at_grazing_angles() {
    let light = Light::ClampedCosine { axis: [0.0, 0.0, 1.0] };
    assert_eq!(light.eval([1.0, 0.0, -1e-300]), 0.0);
    assert_eq!(light.eval([1.0, 0.0, 0.0]), 0.0);
    assert_eq!(light.eval([1.0, 0.0, 1e-300]), 1e-300);
    let c = zonal::to_axis(&zonal::clamped_cosine(4), [0.0, 0.0, 1.0]);
    let at = |theta: f64| prtref::sh::reconstruct(&c, [libm::sin(theta), 0.0, libm::cos(theta)]);
    let horizon = at(PI / 2.0);
    assert!((horizon - 3.0 / 32.0).abs() < 1e-15, "{horizon}");
    for d in [1e-15, 1e-12, 1e-9, 1e-6] {
        // The slope of the band-limited function at the horizon is below 1.
        assert!((at(PI / 2.0 + d) - horizon).abs() <= d, "θ = π/2 + {d:e}");
        assert!((at(PI / 2.0 - d) - horizon).abs() <= d, "θ = π/2 − {d:e}");
    }
}

/// pow(x, 64) by repeated squaring, as the Phong term uses it: exact at 0, 1, 1/2 and 1/4
/// (where it is the f32 denormal 2^−128), flushed to 0 only by genuine underflow, and within
/// 8 ulps of the f64 value just below 1.
#[test]
fn pow_64_at_its_extremes() {
    use prtref::math::powi_f32;
    assert_eq!(powi_f32(0.0, 64), 0.0);
    assert_eq!(powi_f32(1.0, 64), 1.0);
    assert_eq!(powi_f32(0.5, 64), 2f32.powi(-64));
    let d = powi_f32(0.25, 64);
    assert_eq!(d, f32::from_bits(1 << 21), "2^-128 is the denormal 2^21 · 2^-149");
    assert!(d > 0.0 && !d.is_normal());
    for x in [1e-3f32, f32::MIN_POSITIVE, 1e-45, f32::EPSILON] {
        let p = powi_f32(x, 64);
        assert!(p == 0.0 && p.is_sign_positive(), "{x:e}^64 underflows to +0, got {p:e}");
    }
    for k in 1..=64u32 {
        let x = 1.0f32 - k as f32 * f32::EPSILON / 2.0;
        let want = (x as f64).powi(64);
        let got = powi_f32(x, 64) as f64;
        let ulp = f32::EPSILON as f64 / 2.0;
        assert!((got - want).abs() <= 8.0 * ulp * want, "x = 1 − {k}·2^-24: {got} vs {want}");
        assert!(got < 1.0);
    }
}

/// Lights exactly along ±x, ±y, ±z: the closed form turned to the axis equals SH rotation of
/// the zonal coefficients, including the antipodal turn +z → −z (where a rotation "between"
/// two vectors is degenerate); reconstructed at its axis it gives Σ z_l K_l, and at the
/// opposite point Σ (−1)^l z_l K_l.
#[test]
fn lights_along_the_axes_and_poles() {
    let bands = 6;
    let z = zonal::cone_normalized(bands, 10f64.to_radians());
    let k = |l: usize| ((2 * l + 1) as f64 / (4.0 * PI)).sqrt();
    let at_axis: f64 = (0..bands).map(|l| z[l] * k(l)).sum();
    let at_anti: f64 = (0..bands).map(|l| z[l] * k(l) * (-1f64).powi(l as i32)).sum();
    let zc = zonal::to_axis(&z, [0.0, 0.0, 1.0]);
    for a in [[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0]] {
        let c = zonal::to_axis(&z, a);
        let r = ShRotation::between(bands, [0.0, 0.0, 1.0], a).apply(&zc);
        for i in 0..bands * bands {
            assert!(c[i].is_finite() && (c[i] - r[i]).abs() < 1e-14, "axis {a:?} i={i}: {} vs {}", c[i], r[i]);
        }
        let v = prtref::sh::reconstruct(&c, a);
        let w = prtref::sh::reconstruct(&c, [-a[0], -a[1], -a[2]]);
        assert!((v - at_axis).abs() < 1e-13 && (w - at_anti).abs() < 1e-13, "axis {a:?}: {v} {w}");
    }
}

/// Rotations between nearly opposite directions (where Rodrigues' 1/(1 + a·b) loses its
/// digits): from +z to directions 10^−1 … 10^−9 rad from −z, and the case a random search
/// found (θ = 3.1390139…, 0.15° from the pole, 3e-11 off before the half-turn split). Each
/// rotation takes +z to its target, is orthonormal, and rotates a zonal cone onto the cone
/// projected along the target.
#[test]
fn rotations_between_nearly_opposite_directions() {
    use prtref::sh::rotate;
    let bands = 6;
    let z = zonal::cone(bands, 2.113521953275619);
    let from = [0.0, 0.0, 1.0];
    let zc = zonal::to_axis(&z, from);
    let mut offsets: Vec<f64> = (1..=9).map(|e| 10f64.powi(-e)).collect();
    offsets.push(PI - 3.1390139045006986);
    for (k, d) in offsets.iter().enumerate() {
        let (t, p) = (PI - d, k as f64 * 0.7);
        let to = [libm::sin(t) * libm::cos(p), libm::sin(t) * libm::sin(p), libm::cos(t)];
        let r = rotate::rotation_between(from, to);
        let img = rotate::mat_vec(&r, from);
        for i in 0..3 {
            assert!((img[i] - to[i]).abs() < 1e-14, "offset {d:e}: R·a = {img:?}, want {to:?}");
            for j in 0..3 {
                let dot: f64 = (0..3).map(|m| r[m][i] * r[m][j]).sum();
                let want = if i == j { 1.0 } else { 0.0 };
                assert!((dot - want).abs() < 1e-14, "offset {d:e}: RᵀR[{i}][{j}] = {dot}");
            }
        }
        let rotated = ShRotation::between(bands, from, to).apply(&zc);
        let direct = zonal::to_axis(&z, to);
        for i in 0..bands * bands {
            assert!((rotated[i] - direct[i]).abs() < 1e-12, "offset {d:e} i={i}: {} vs {}", rotated[i], direct[i]);
        }
    }
}

// ---------------------------------------------------------------- rasterisation

fn stencil_of(w: usize, h: usize, verts: &[([f32; 4], f32)], idx: &[u32]) -> Vec<u8> {
    let mut fb = Framebuffer::new(w, h, Attachments::STENCIL).unwrap();
    draw(&mut fb, &incr_state(w, h), &ClipVs, &NoColor, verts, idx, Topology::Triangles, Exec::Serial).unwrap();
    fb.read_stencil()
}

fn window_to_clip(w: usize, h: usize, p: [f64; 2]) -> ([f32; 4], f32) {
    ([(2.0 * p[0] / w as f64 - 1.0) as f32, (2.0 * p[1] / h as f64 - 1.0) as f32, 0.0, 1.0], 0.0)
}

/// A long thin quad (60 px by 0.02–0.5 px) split along either diagonal covers the same pixels,
/// each at most once: the inner edge of two slivers follows the tie rule, the outer edges are
/// the same edges in both splits.
#[test]
fn sliver_quads_cover_the_same_pixels_whichever_way_they_are_split() {
    let (w, h) = (64, 64);
    for (k, width) in [0.5, 0.1, 0.02, 1.0 / 256.0].iter().enumerate() {
        let (a, b) = ([2.3 + 0.1 * k as f64, 3.1], [61.7, 57.9 - 0.3 * k as f64]);
        let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        let nrm = [-(b[1] - a[1]) / len * width, (b[0] - a[0]) / len * width];
        let q = [a, b, [b[0] + nrm[0], b[1] + nrm[1]], [a[0] + nrm[0], a[1] + nrm[1]]];
        let v: Vec<_> = q.iter().map(|&p| window_to_clip(w, h, p)).collect();
        let s1 = stencil_of(w, h, &v, &[0, 1, 2, 0, 2, 3]);
        let s2 = stencil_of(w, h, &v, &[0, 1, 3, 1, 2, 3]);
        assert!(s1.iter().all(|&c| c <= 1), "width {width}: a pixel covered twice");
        assert_eq!(s1, s2, "width {width}: the two splits differ");
        let covered = s1.iter().filter(|&&c| c == 1).count();
        // A strip of width w covers about w pixel centres per unit length (± the ends).
        assert!((covered as f64) <= width * len + 4.0, "width {width}: {covered} pixels");
        println!("sliver {width} px × {len:.1} px: {covered} pixels");
    }
}

/// A quad turned to within 1e-6 rad of edge-on in a perspective view: no NaN, depth in [0, 1]
/// and between the depths of its corners, and at most a line of pixels covered.
#[test]
fn nearly_edge_on_triangles() {
    let (w, h) = (64, 64);
    let proj = prtref::math::perspective(60f64.to_radians(), 1.0, 0.1, 10.0);
    for tilt in [1e-6, 1e-4, 1e-2] {
        // The plane x = −z·tan(tilt) through the view axis, seen almost exactly edge-on.
        let (s, c) = (libm::sin(tilt), libm::cos(tilt));
        let corners = [[-1.0, -1.0, 1.0], [1.0, -1.0, 1.0], [1.0, 1.0, 1.0], [-1.0, 1.0, 1.0]].map(|[u, v, d]| {
            let p = DVec3::new(u * s * 2.0, v, -(3.0 + u * c * 2.0 * d));
            let q = proj * p.extend(1.0);
            [q.x as f32, q.y as f32, q.z as f32, q.w as f32]
        });
        let zw: Vec<f64> = corners.iter().map(|q| 0.5 * (q[2] / q[3]) as f64 + 0.5).collect();
        let (zlo, zhi) = (zw.iter().cloned().fold(1.0, f64::min), zw.iter().cloned().fold(0.0, f64::max));
        let mut fb = Framebuffer::new(w, h, Attachments { color: false, depth: true, stencil: true }).unwrap();
        fb.clear_depth(1.0);
        let st = incr_state(w, h).with_depth(CompareFunc::Always, true);
        let v: Vec<_> = corners.iter().map(|&q| (q, 0.0)).collect();
        draw(&mut fb, &st, &ClipVs, &NoColor, &v, &[0, 1, 2, 0, 2, 3], Topology::Triangles, Exec::Serial).unwrap();
        let (st_img, depth) = (fb.read_stencil(), fb.read_depth());
        let mut covered = 0;
        for i in 0..w * h {
            if st_img[i] > 0 {
                covered += 1;
                let d = depth[i] as f64;
                assert!(d.is_finite() && (zlo - 1e-6..=zhi + 1e-6).contains(&d), "tilt {tilt:e}: depth {d}");
            }
        }
        assert!(covered <= 2 * h, "tilt {tilt:e}: {covered} pixels of an edge-on quad");
    }
}

fn some_triangles() -> Vec<([f32; 4], f32)> {
    // Perspective-like clip coordinates, one vertex behind the near plane (z < −w) and one
    // behind the eye (w < 0).
    vec![
        ([-0.9, -0.8, 0.1, 1.0], 0.0),
        ([0.7, -0.6, 0.3, 1.0], 0.0),
        ([0.1, 0.9, 0.5, 1.0], 0.0),
        ([-0.3, 0.2, -2.0, 1.5], 0.0),
        ([0.8, 0.4, 0.2, -0.5], 0.0),
        ([1.7, 1.3, 1.2, 2.0], 0.0),
    ]
}

/// Homogeneous coordinates scaled by any positive factor are the same points: at 1e-30 and
/// 1e30 the coverage and depth equal those at 1 (no absolute thresholds in clipping).
#[test]
fn clip_coordinates_at_huge_and_tiny_magnitudes() {
    let (w, h) = (48, 48);
    let idx = [0, 1, 2, 0, 3, 1, 2, 4, 5, 3, 4, 5];
    let render = |s: f32| {
        let v: Vec<_> = some_triangles().into_iter().map(|(p, a)| (p.map(|c| c * s), a)).collect();
        let mut fb = Framebuffer::new(w, h, Attachments { color: false, depth: true, stencil: true }).unwrap();
        fb.clear_depth(1.0);
        let st = incr_state(w, h).with_depth(CompareFunc::Less, true);
        draw(&mut fb, &st, &ClipVs, &NoColor, &v, &idx, Topology::Triangles, Exec::Serial).unwrap();
        (fb.read_stencil(), fb.read_depth())
    };
    let (s1, d1) = render(1.0);
    assert!(s1.iter().filter(|&&c| c > 0).count() > 300);
    for s in [1e-30f32, 1e-10, 1e10, 1e30] {
        let (ss, ds) = render(s);
        assert_eq!(ss, s1, "scale {s:e}: coverage differs");
        for (a, b) in ds.iter().zip(&d1) {
            assert!((a - b).abs() <= 4.0 * f32::EPSILON, "scale {s:e}: depth {a} vs {b}");
        }
    }
}

/// gluPerspective with near/far = 1e-4/1e4: window depth is monotonic in distance over the
/// whole range, and two facing planes are resolved wherever their depth separation n·r/d is
/// at least 40 ulps of f32 at 1 (r ≥ 2.4e-2·d, 10× the resolvable limit).
#[test]
fn depth_precision_with_near_1e_4_and_far_1e4() {
    let (near, far) = (1e-4, 1e4);
    let proj = prtref::math::perspective(60f64.to_radians(), 1.0, near, far);
    let (w, h) = (16, 16);
    let plane = |d: f64, tag: f32| -> Vec<([f32; 4], f32)> {
        [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]]
            .iter()
            .map(|&[u, v]| {
                let q = proj * DVec3::new(u * d, v * d, -d).extend(1.0);
                ([q.x as f32, q.y as f32, q.z as f32, q.w as f32], tag)
            })
            .collect()
    };
    let mut last = 0.0f32;
    let mut d = 2e-4;
    while d < 5e3 {
        let mut fb = Framebuffer::new(w, h, Attachments::COLOR_DEPTH).unwrap();
        fb.clear_depth(1.0);
        let st = RasterState::new(w, h).with_depth(CompareFunc::Less, true);
        draw(
            &mut fb,
            &st,
            &ClipVs,
            &common::AttrFs,
            &plane(d, 1.0),
            &[0, 1, 2, 0, 2, 3],
            Topology::Triangles,
            Exec::Serial,
        )
        .unwrap();
        let z = fb.depth_at(8, 8);
        assert!(z >= last && (0.0..=1.0).contains(&z), "d = {d:e}: depth {z} after {last}");
        last = z;
        d *= 1.37;
    }
    for d in [1e-3, 1e-2, 0.1, 1.0, 10.0] {
        let r = 2.4e-2 * d;
        let mut fb = Framebuffer::new(w, h, Attachments::COLOR_DEPTH).unwrap();
        fb.clear_depth(1.0);
        let st = RasterState::new(w, h).with_depth(CompareFunc::Less, true);
        let (far_p, near_p) = (plane(d * (1.0 + r), 0.25), plane(d, 0.75));
        for (p, order) in [(&far_p, 0), (&near_p, 1), (&far_p, 2)] {
            draw(&mut fb, &st, &ClipVs, &common::AttrFs, p, &[0, 1, 2, 0, 2, 3], Topology::Triangles, Exec::Serial)
                .unwrap_or_else(|e| panic!("{order}: {e:?}"));
        }
        for y in 0..h {
            for x in 0..w {
                assert_eq!(fb.color_at(x, y)[0], 0.75, "d = {d}: pixel ({x}, {y}) shows the farther plane");
            }
        }
    }
}

/// A vertex exactly at w = 0 (a point at infinity in direction (x, y)) with two finite ones:
/// the clipped triangle is the strip swept from their segment along that direction, no pixel
/// is covered outside it, none inside is missed; tiny |w| behaves the same.
#[test]
fn triangles_with_a_vertex_at_w_zero() {
    let (w, h) = (64, 64);
    for w1 in [0.0f32, 1e-30, -1e-30] {
        let v = vec![([-0.5, -0.5, 0.0, 1.0], 0.0), ([1.0, 0.25, 0.0, w1], 0.0), ([-0.5, 0.0, 0.0, 1.0], 0.0)];
        let s = stencil_of(w, h, &v, &[0, 1, 2]);
        for y in 0..h {
            for x in 0..w {
                let (cx, cy) = (2.0 * (x as f64 + 0.5) / w as f64 - 1.0, 2.0 * (y as f64 + 0.5) / h as f64 - 1.0);
                // c = P0 + s·(P2 − P0) + t·(1, 0.25), s ∈ [0, 1], t ≥ 0.
                let t = cx + 0.5;
                let sv = (cy + 0.5 - 0.25 * t) / 0.5;
                let margin = 0.02;
                let inside = t > margin && sv > margin && sv < 1.0 - margin;
                let outside = t < -margin || sv < -margin || sv > 1.0 + margin;
                let c = s[y * w + x];
                assert!(c <= 1);
                if inside {
                    assert_eq!(c, 1, "w1 = {w1:e}: ({x}, {y}) inside the strip but not covered");
                }
                if outside {
                    assert_eq!(c, 0, "w1 = {w1:e}: ({x}, {y}) outside the strip but covered");
                }
            }
        }
    }
}

/// Shadow acne and peter-panning with the default polygon offset (factor 2, units 4) and 2×2
/// PCF, a 1024² map, light elevations from 3° to 80°: (a) a floor that casts onto itself is
/// lit everywhere; (b) behind a thin upright plate standing on it (the worst case: a solid box
/// hides the offset in its thickness), the shadow starts within the distance the offset
/// predicts, Δ·cos e for a depth offset Δ (world units) at elevation e, plus one texel
/// footprint. (Near 90° the plate is edge-on to the light, the slope term grows as tan e, and
/// at 89° the offset, about 0.011, exceeds the plate's whole 0.009-long shadow: it vanishes, as
/// it would in GL with these settings.)
#[test]
fn shadow_acne_and_peter_panning_at_grazing_light() {
    let floor = procedural::floor(4.0, 16, 0.0, 0.0, 0.0).unwrap();
    let plate = Mesh::from_triangles(
        "plate",
        vec![[0.0, 0.0, -0.25], [0.0, 0.0, 0.25], [0.0, 0.5, 0.25], [0.0, 0.5, -0.25]],
        vec![[0, 1, 2], [0, 2, 3]],
    )
    .unwrap();
    let verts = |m: &Mesh| -> (Vec<HybridVertex>, Vec<u32>) {
        (
            m.positions
                .iter()
                .zip(&m.normals)
                .map(|(p, n)| HybridVertex {
                    position: DVec3::from(*p),
                    normal: DVec3::from(*n),
                    uv: [0.0; 2],
                    sh: [0.0; 16],
                })
                .collect(),
            m.indices.iter().flatten().copied().collect(),
        )
    };
    let (fv, fi) = verts(&floor);
    let (bv, bi) = verts(&plate);
    let spec = ShadowSpec { size: 1024, ..Default::default() };
    let sampler = Sampler::shadow(prtref::raster::texture::Filter::Linear);
    let bounds = (DVec3::new(-2.0, 0.0, -2.0), DVec3::new(2.0, 0.5, 2.0));
    for elev_deg in [3.0f64, 10.0, 30.0, 60.0, 80.0] {
        let e = elev_deg.to_radians();
        let dir = DVec3::new(libm::cos(e), libm::sin(e), 0.0);
        let (view, proj) = shadow::light_matrices(bounds, dir);
        let vp = proj * view;
        let bias = DMat4::from_translation(DVec3::splat(0.5)) * DMat4::from_scale(DVec3::splat(0.5));
        let lookup = |map: &shadow::ShadowMap, p: DVec3| {
            let c = bias * vp * p.extend(1.0);
            map.texture.shadow_proj(&sampler, [c.x as f32, c.y as f32, c.z as f32, c.w as f32])
        };
        // (a) The floor alone, casting and receiving: no acne.
        let map = shadow::render(&[(&fv, &fi)], vp, &spec);
        let mut dark = 0;
        for i in 0..60 {
            for j in 0..60 {
                let p = DVec3::new(-1.8 + 3.6 * i as f64 / 59.0, 0.0, -1.8 + 3.6 * j as f64 / 59.0);
                if lookup(&map, p) < 1.0 {
                    dark += 1;
                }
            }
        }
        assert_eq!(dark, 0, "elevation {elev_deg}°: {dark} of 3600 floor points in their own shadow (acne)");
        // (b) The plate on the floor: the shadow behind it (−x side, away from the light).
        let map = shadow::render(&[(&fv, &fi), (&bv, &bi)], vp, &spec);
        let r = (bounds.1 - bounds.0).length() * 0.5;
        let texel = 2.0 * r / spec.size as f64;
        let footprint = texel / libm::sin(e).max(1e-3);
        // GL's offset o = m·factor + r·units in window depth; the plate's depth slope per pixel
        // is texel·tan(angle to the light) / depth range (3r), r = 2^−24 near depth 1/2..1.
        let range = 3.0 * r;
        let m = texel * libm::tan(e) / range;
        let o = m * spec.offset_factor as f64 + 2f64.powi(-24) * spec.offset_units as f64;
        let predicted = o * range * libm::cos(e);
        let shadow_len = (0.5 / libm::tan(e)).min(1.5);
        let mut gap = None;
        let steps = 400;
        for k in 0..steps {
            let g = shadow_len * 0.5 * k as f64 / steps as f64;
            if lookup(&map, DVec3::new(-g, 0.0, 0.0)) <= 0.5 {
                gap = Some(g);
                break;
            }
        }
        let gap = gap.unwrap_or_else(|| panic!("elevation {elev_deg}°: no shadow behind the plate"));
        println!(
            "elevation {elev_deg}°: shadow starts {gap:.4} behind the plate (offset predicts {predicted:.4}, texel footprint {footprint:.4})"
        );
        assert!(
            gap <= predicted + footprint,
            "elevation {elev_deg}°: peter-panning gap {gap} > {predicted} + {footprint}"
        );
    }
}

// ---------------------------------------------------------------- hemi-cube

/// Exact ∫ over φ ∈ (0, π/2) (the quadrant x > 0, y > 0) of (n·s) y_i(s), by Gauss–Legendre in
/// z and in φ (the integrand is smooth there).
fn quadrant_transfer(bands: usize, n: DVec3) -> Vec<f64> {
    let (zs, wz) = quadrature::gauss_legendre(48);
    let (ps, wp) = quadrature::gauss_legendre(48);
    let mut out = vec![0.0; bands * bands];
    let mut y = vec![0.0; bands * bands];
    for (z, a) in zs.iter().zip(&wz) {
        for (u, b) in ps.iter().zip(&wp) {
            let phi = (u + 1.0) * PI / 4.0;
            let s = libm::sqrt(1.0 - z * z);
            let d = [s * libm::cos(phi), s * libm::sin(phi), *z];
            basis::eval_unit(bands, d, &mut y);
            let c = DVec3::from(d).dot(n);
            for i in 0..out.len() {
                out[i] += a * b * (PI / 4.0) * c * y[i];
            }
        }
    }
    out
}

fn crease_walls() -> Mesh {
    // The floor y = 0 for x ∈ [0, 10] and the wall x = 0 for y ∈ [0, 10], z ∈ [−10, 10].
    let p = vec![
        [0.0, 0.0, -10.0],
        [10.0, 0.0, -10.0],
        [10.0, 0.0, 10.0],
        [0.0, 0.0, 10.0],
        [0.0, 10.0, -10.0],
        [0.0, 10.0, 10.0],
    ];
    Mesh::from_triangles("crease", p, vec![[0, 3, 2], [0, 2, 1], [0, 4, 5], [0, 5, 3]]).unwrap()
}

/// A vertex on a concave 90° crease, normal along the bisector, sees exactly the quadrant
/// x > 0, y > 0 for any ε: ray cast within 4σ of the exact integral, the hemi-cube within 4σ
/// plus 2 % (samples within a pixel of the walls' silhouettes).
#[test]
fn concave_crease_sees_a_quarter_sphere() {
    let m = crease_walls();
    let bvh = bvh_of(&[&m]);
    let table = ShTable::new(SampleSet::stratified(10_000, 17), 3);
    let n = DVec3::new(1.0, 1.0, 0.0).normalize();
    let exact = quadrant_transfer(3, n);
    let inside = |d: [f64; 3]| if d[0] > 0.0 && d[1] > 0.0 { DVec3::from(d).dot(n) } else { 0.0 };
    for eps in [1e-9 * 28.3, 1e-4 * 28.3, 1e-2] {
        for (m, rel) in [(Method::Raycast, 0.0), (Method::Hemicube { res: 64 }, 0.02)] {
            let q = transfer_at(&table, &bvh, m, DVec3::ZERO, n, eps);
            for i in 0..9 {
                let s = sigma(&table, inside, i);
                let tol = 4.0 * s + rel * exact[0].abs() + 1e-12;
                assert!(
                    (q[i] - exact[i]).abs() < tol,
                    "{m:?} ε={eps:e} i={i}: {} vs exact {} (σ {s:e})",
                    q[i],
                    exact[i]
                );
            }
        }
    }
}

/// A vertex on a convex edge of a box (normal the bisector of the two faces) is not shadowed
/// by its own box: the blocked quadrant x < 0, y < 0 lies wholly below its tangent plane, so
/// its transfer is the unshadowed one, bit for bit with the ray caster.
#[test]
fn convex_crease_is_unshadowed() {
    let b = procedural::boxed([-10.0, -10.0, -10.0], [0.0, 0.0, 10.0], false).unwrap();
    let bvh = bvh_of(&[&b]);
    let table = ShTable::new(SampleSet::stratified(10_000, 19), 4);
    let n = DVec3::new(1.0, 1.0, 0.0).normalize();
    let open = transfer_at(&table, &bvh, Method::Unshadowed, DVec3::ZERO, n, 1e-4);
    for eps in [1e-9 * 35.0, 1e-4 * 35.0] {
        let ray = transfer_at(&table, &bvh, Method::Raycast, DVec3::ZERO, n, eps);
        assert_eq!(ray, open, "ray cast ε={eps:e}");
        let hc = transfer_at(&table, &bvh, Method::Hemicube { res: 64 }, DVec3::ZERO, n, eps);
        for i in 0..16 {
            assert!((hc[i] - open[i]).abs() < 2e-3 * open[0], "hemi-cube ε={eps:e} i={i}: {} vs {}", hc[i], open[i]);
        }
    }
}

/// The bottom of a well 40 times deeper than wide: the opening (half-angle ρ = 0.0125 rad) is
/// about one hemi-cube pixel across at R = 64 and three at R = 256. The ray caster matches the
/// cap integral within 25 % (some 35 of 10⁶ samples fall in it). The hemi-cube sees the pixels
/// whose centres see the sky, so its visible solid angle lies between the disc eroded and
/// dilated by half a pixel diagonal h = √2/R (±30 % for the sample count): anything more would
/// be light leaking between the walls' 512 facets.
#[test]
fn deep_cavity_leaks_no_light() {
    let (r, d) = (0.05, 4.0);
    let w = procedural::well(r, d, 1.0, 512).unwrap();
    let bvh = bvh_of(&[&w]);
    let table = ShTable::new(SampleSet::stratified(1_000_000, 23), 1);
    let alpha = (r * (PI / 512.0).cos() / d).atan();
    let cap = Y00 * PI * libm::sin(alpha).powi(2);
    let bottom = DVec3::new(0.0, -d, 0.0);
    let ray = transfer_at(&table, &bvh, Method::Raycast, bottom, DVec3::Y, 1e-4);
    assert!((ray[0] - cap).abs() < 0.25 * cap, "ray cast q0 = {} vs cap {cap}", ray[0]);
    for res in [64usize, 256] {
        let hc = transfer_at(&table, &bvh, Method::Hemicube { res }, bottom, DVec3::Y, 1e-4);
        let h = 2f64.sqrt() / res as f64;
        let rho = libm::tan(alpha);
        let hi = 1.3 * Y00 * PI * (rho + h).powi(2);
        let lo = 0.7 * Y00 * PI * (rho - h).max(0.0).powi(2);
        println!("well: R = {res}: q0 = {:.3e}, cap {cap:.3e}, allowed [{lo:.3e}, {hi:.3e}]", hc[0]);
        assert!(hc[0] >= lo && hc[0] <= hi, "R = {res}: q0 = {} outside [{lo}, {hi}] (cap {cap})", hc[0]);
    }
}

/// Plates thinner than, as thick as and thicker than ε: a vertex on either face is lit like
/// an open plane (the far face lies behind the eye's tangent plane) by both methods.
#[test]
fn thin_walls_do_not_shadow_their_own_faces() {
    let table = ShTable::new(SampleSet::stratified(4_900, 29), 4);
    let eps = 1e-4;
    let up = Light::ClampedCosine { axis: [0.0, 1.0, 0.0] }.project_mc(&table).unwrap();
    let down = Light::ClampedCosine { axis: [0.0, -1.0, 0.0] }.project_mc(&table).unwrap();
    for t in [0.1 * eps, eps, 10.0 * eps] {
        let plate = procedural::boxed([-5.0, -t, -5.0], [5.0, 0.0, 5.0], false).unwrap();
        let bvh = bvh_of(&[&plate]);
        for m in methods() {
            let q = transfer_at(&table, &bvh, m, DVec3::new(0.3, 0.0, -0.2), DVec3::Y, eps);
            let p = transfer_at(&table, &bvh, m, DVec3::new(0.3, -t, -0.2), -DVec3::Y, eps);
            for i in 0..16 {
                assert!((q[i] - up[i]).abs() < 1e-12, "{m:?} t={t:e} top i={i}: {} vs {}", q[i], up[i]);
                assert!((p[i] - down[i]).abs() < 1e-12, "{m:?} t={t:e} bottom i={i}: {} vs {}", p[i], down[i]);
            }
        }
    }
}

/// ε at the ends of its allowed range (10⁻⁹ and 0.1 of the diagonal): the open plane stays
/// exact, the corner of three walls stays within tolerance of its analytic transfer at the
/// small end, and hemi-cube and ray cast agree at both ends.
#[test]
fn epsilon_at_the_ends_of_its_range() {
    let (lo, hi) = prtref::prt::EPSILON_RANGE;
    assert!(prtref::prt::check_epsilon(lo).is_ok() && prtref::prt::check_epsilon(hi).is_ok());
    assert!(prtref::prt::check_epsilon(lo / 2.0).is_err() && prtref::prt::check_epsilon(hi * 1.01).is_err());
    assert!(prtref::prt::check_epsilon(f64::NAN).is_err());
    let table = ShTable::new(SampleSet::stratified(10_000, 31), 3);
    let m = crease_walls();
    let diag = 10.0 * 6f64.sqrt();
    let bvh = bvh_of(&[&m]);
    let n = DVec3::new(1.0, 1.0, 0.0).normalize();
    for frac in [lo, hi] {
        let eps = frac * diag;
        let ray = transfer_at(&table, &bvh, Method::Raycast, DVec3::ZERO, n, eps);
        let hc = transfer_at(&table, &bvh, Method::Hemicube { res: 64 }, DVec3::ZERO, n, eps);
        for i in 0..9 {
            assert!((ray[i] - hc[i]).abs() < 0.02 * ray[0], "ε = {frac:e}·diag i={i}: {} vs {}", ray[i], hc[i]);
            assert!(ray[i].is_finite() && hc[i].is_finite());
        }
    }
}

/// A mesh with every face repeated, some with the other corner first, plus zero-area faces
/// (a repeated index, collinear corners): the repeats and degenerates are dropped and counted,
/// normals are those of the clean mesh, and the transfer is identical bit for bit.
#[test]
fn duplicated_and_degenerate_faces() {
    let clean = procedural::boxed([-0.5, 0.0, -0.5], [0.5, 1.0, 0.5], false).unwrap();
    let floor = procedural::floor(6.0, 6, 0.0, 0.0, 0.0).unwrap();
    let mut p = clean.positions.clone();
    let mut t: Vec<[u32; 3]> = clean.indices.clone();
    for (k, f) in clean.indices.iter().enumerate() {
        t.push(if k % 2 == 0 { *f } else { [f[1], f[2], f[0]] });
    }
    let mid = p.len() as u32;
    let (a, b) = (DVec3::from(p[0]), DVec3::from(p[1]));
    p.push(((a + b) * 0.5).to_array());
    t.push([0, 0, 1]);
    t.push([0, mid, 1]);
    let dirty = Mesh::from_triangles("dirty", p, t).unwrap();
    assert_eq!(dirty.duplicate_faces, clean.indices.len());
    assert_eq!(dirty.dropped_faces, 2);
    assert_eq!(dirty.indices, clean.indices);
    assert_eq!(dirty.normals, clean.normals);
    let table = ShTable::new(SampleSet::stratified(2_500, 37), 4);
    let (b1, b2) = (bvh_of(&[&clean, &floor]), bvh_of(&[&dirty, &floor]));
    for m in methods() {
        for (pt, n) in [(DVec3::new(0.8, 0.0, 0.1), DVec3::Y), (DVec3::new(0.5, 0.5, 0.0), DVec3::X)] {
            assert_eq!(transfer_at(&table, &b1, m, pt, n, 1e-4), transfer_at(&table, &b2, m, pt, n, 1e-4), "{m:?}");
        }
    }
}

// ---------------------------------------------------------------- Monte Carlo

/// N = 1: one sample of weight 4π, a finite projection; a precompute with one sample runs.
#[test]
fn one_sample() {
    let s = SampleSet::stratified(1, 5);
    assert_eq!((s.len(), s.strata_per_side), (1, 1));
    assert_eq!(s.weight(), 4.0 * PI);
    let t = ShTable::new(s, 4);
    let c = t.project(|_| 1.0);
    assert!((c[0] - (4.0 * PI).sqrt()).abs() < 1e-14 && c.iter().all(|x| x.is_finite()));
    let b = procedural::boxed([-0.5, 0.0, -0.5], [0.5, 1.0, 0.5], false).unwrap();
    let bvh = bvh_of(&[&b]);
    for m in methods() {
        let q = transfer_at(&t, &bvh, m, DVec3::new(0.0, 1.0, 0.0), DVec3::Y, 1e-4);
        assert!(q.iter().all(|x| x.is_finite()), "{m:?}");
    }
}

/// N not a square: k = ⌊√N⌋ strata per side plus N − k² free samples, every weight 4π/N, so
/// the projection of a constant is exact for any N.
#[test]
fn non_square_sample_counts() {
    for n in [2usize, 3, 10, 99, 9_999, 10_001] {
        let s = SampleSet::stratified(n, 1);
        assert_eq!(s.strata_per_side, isqrt(n));
        assert_eq!(s.len(), n);
        assert!(s.samples.iter().all(|x| x.dir.iter().all(|c| c.is_finite())));
        let c = ShTable::new(s, 1).project(|_| 1.0);
        // A sum of N equal terms: rounding grows at most like N·ε.
        let tol = n as f64 * f64::EPSILON * 4.0;
        assert!((c[0] - (4.0 * PI).sqrt()).abs() < tol, "N = {n}: {}", c[0]);
    }
    assert!(SampleSet::stratified(0, 1).is_empty());
}

/// N = 10⁷ streamed in O(1) memory: each of the k² = 3162² samples lies in its own stratum
/// (recovered from its direction: ξx = (1 − z)/2, ξy = φ/2π), the count is exact, the mean
/// direction of the stratified part is 0 to 1e-6 (its error is about 1/k² = 1e-7) and of all N
/// to 1e-5 (the N − k² = 1,756 unstratified samples alone give about 2.4e-6); k² stays in range at usize::MAX; the precompute refuses a table it
/// cannot hold instead of allocating it.
#[test]
fn ten_million_samples_in_bounded_memory() {
    let n = 10_000_000;
    let it = StratifiedIter::new(n, 7);
    let k = it.k;
    assert_eq!(k, 3162);
    let (mut count, mut sum, mut strat) = (0usize, DVec3::ZERO, DVec3::ZERO);
    for (i, s) in it.enumerate() {
        count += 1;
        sum += DVec3::from(s.dir);
        if i + 1 == k * k {
            strat = sum;
        }
        if i < k * k {
            let xi_x = (1.0 - s.dir[2]) / 2.0;
            let xi_y = s.phi / (2.0 * PI);
            let (ci, cj) = ((xi_x * k as f64).floor() as usize, (xi_y * k as f64).floor() as usize);
            // Rounding at a stratum boundary may move ξx by an ulp or so.
            let near = |x: f64| (x * k as f64 - (x * k as f64).round()).abs() < 1e-9;
            assert!(
                (ci == i % k || near(xi_x)) && (cj == i / k || near(xi_y)),
                "sample {i} in stratum ({ci}, {cj}), not ({}, {})",
                i % k,
                i / k
            );
        }
    }
    assert_eq!(count, n);
    assert!((strat / (k * k) as f64).length() < 1e-6, "stratified mean direction {:?}", strat / (k * k) as f64);
    assert!((sum / n as f64).length() < 1e-5, "mean direction {:?}", sum / n as f64);
    // The same sequence as the collected set, at a size that can be compared.
    let a: Vec<_> = StratifiedIter::new(1_000, 7).collect();
    assert_eq!(a, SampleSet::stratified(1_000, 7).samples);
    // usize::MAX: ⌊√N⌋² fits, and the first samples come without overflow.
    let big = StratifiedIter::new(usize::MAX, 7);
    assert_eq!(big.k, u32::MAX as usize);
    assert_eq!(big.take(3).count(), 3);
    // 10⁸ samples × 16 coefficients: refused before anything is allocated.
    let scene = prtref::scene::Scene::load(std::path::Path::new("models/boxes.toml")).unwrap();
    let opts = prtref::prt::Options {
        samples: 100_000_000,
        bands: 4,
        seed: 1,
        method: Method::Raycast,
        epsilon: prtref::prt::DEFAULT_EPSILON,
    };
    let err = prtref::prt::precompute(&scene.prt_objects(), &opts, &|| {}).err().expect("refused");
    assert!(err.contains("is a table of more than"), "{err}");
}
