//! The precompute against analytic answers (docs/paper.md eq 13-2): an open plane, a closed box, the
//! corner of three walls, the bottom of a well; hemi-cube against ray casting as R grows;
//! culled against brute-force hemi-cubes; thread-count independence.

use std::f64::consts::PI;

use glam::DVec3;
mod common;

use common::prt::{bvh_of, methods, sigma, transfer_at};
use prtref::prt::bvh::Bvh;
use prtref::prt::hemicube::Hemicube;
use prtref::prt::transfer::{self, Method, TransferInput, TransferStats};
use prtref::scene::{Mesh, procedural};
use prtref::sh::basis::Y00;
use prtref::sh::lights::Light;
use prtref::sh::{SampleSet, ShTable};

#[test]
fn open_plane_gets_the_clamped_cosine() {
    let table = ShTable::new(SampleSet::stratified(10_000, 3), 4);
    let floor = procedural::floor(20.0, 8, 0.0, 0.0, 0.0).unwrap();
    let bvh = bvh_of(&[&floor]);
    let n = DVec3::new(0.0, 1.0, 0.0);
    let exact = Light::ClampedCosine { axis: [0.0, 1.0, 0.0] }.closed_form(4).unwrap();
    let mc = Light::ClampedCosine { axis: [0.0, 1.0, 0.0] }.project_mc(&table).unwrap();
    for m in methods() {
        let q = transfer_at(&table, &bvh, m, DVec3::new(0.3, 0.0, -0.2), n, 1e-3);
        for i in 0..16 {
            // Nothing occludes: the transfer is the Monte Carlo projection of max(n·s, 0)
            // itself, and that is the closed form within the Monte Carlo error.
            assert!((q[i] - mc[i]).abs() < 1e-12, "{m:?} i={i}: {} vs MC {}", q[i], mc[i]);
            let s = sigma(&table, |d| d[1].max(0.0), i);
            assert!(
                (q[i] - exact[i]).abs() < 4.0 * s + 1e-12,
                "{m:?} i={i}: {} vs closed form {} (σ {s})",
                q[i],
                exact[i]
            );
        }
    }
}

#[test]
fn closed_box_gets_zero() {
    let table = ShTable::new(SampleSet::stratified(2_500, 5), 4);
    let b = procedural::boxed([-1.0, 0.0, -1.0], [1.0, 2.0, 1.0], true).unwrap();
    let bvh = bvh_of(&[&b]);
    for m in methods() {
        for (p, n) in
            [(DVec3::new(0.0, 0.0, 0.0), DVec3::Y), (DVec3::new(0.2, 1.0, 0.3), DVec3::new(0.3, 0.5, -0.8).normalize())]
        {
            let q = transfer_at(&table, &bvh, m, p, n, 1e-3);
            assert!(q.iter().all(|&c| c == 0.0), "{m:?}: {q:?}");
        }
    }
}

#[test]
fn corner_of_three_walls() {
    // Walls x = 0, y = 0, z = 0 (10 units square) facing into the positive octant; the vertex at
    // the corner with normal (1,1,1)/√3 sees exactly the octant as ε → 0:
    // ∫_octant n·s ds = 3·(π/4)/√3, visible solid angle π/2.
    let l = 10.0;
    let mut p = vec![];
    let mut t = vec![];
    for (k, (a, b)) in [(1usize, 2usize), (2, 0), (0, 1)].iter().enumerate() {
        let base = p.len() as u32;
        for (u, v) in [(0.0, 0.0), (l, 0.0), (l, l), (0.0, l)] {
            let mut q = [0.0; 3];
            q[*a] = u;
            q[*b] = v;
            p.push(q);
        }
        let _ = k;
        t.push([base, base + 1, base + 2]);
        t.push([base, base + 2, base + 3]);
    }
    let walls = Mesh::from_triangles("corner", p, t).unwrap();
    let bvh = bvh_of(&[&walls]);
    let table = ShTable::new(SampleSet::stratified(40_000, 9), 2);
    let n = DVec3::ONE.normalize();
    let analytic = Y00 * 3.0 * (PI / 4.0) / 3f64.sqrt();
    // The Monte Carlo reference: the same samples, V = 1 exactly on the open octant.
    let octant: f64 = (0..table.len())
        .filter(|&k| table.samples.samples[k].dir.iter().all(|&c| c > 0.0))
        .map(|k| DVec3::from(table.samples.samples[k].dir).dot(n) * table.row(k)[0])
        .sum::<f64>()
        * table.samples.weight();
    assert!((octant - analytic).abs() < 2e-3 * analytic, "sampler: {octant} vs {analytic}");
    for (m, tol) in [(Method::Raycast, 1e-3), (Method::Hemicube { res: 128 }, 2e-2)] {
        let q = transfer_at(&table, &bvh, m, DVec3::ZERO, n, 1e-5);
        assert!((q[0] - octant).abs() < tol * octant, "{m:?}: q0 = {} vs {octant}", q[0]);
    }
}

#[test]
fn bottom_of_a_well() {
    // Radius 0.5, depth 2: the bottom centre sees a cap of half-angle α = atan(r/d) (of the
    // 256-gon's inradius), so q_0 = Y00·π·sin²α.
    let (r, d) = (0.5, 2.0);
    let w = procedural::well(r, d, 3.0, 256).unwrap();
    let bvh = bvh_of(&[&w]);
    let table = ShTable::new(SampleSet::stratified(90_000, 11), 2);
    let rin = r * (PI / 256.0).cos();
    let alpha = (rin / d).atan();
    let analytic = Y00 * PI * alpha.sin().powi(2);
    let cap: f64 = (0..table.len())
        .filter(|&k| table.samples.samples[k].dir[1] > alpha.cos())
        .map(|k| table.samples.samples[k].dir[1] * table.row(k)[0])
        .sum::<f64>()
        * table.samples.weight();
    assert!((cap - analytic).abs() < 0.03 * analytic, "sampler: {cap} vs {analytic}");
    for (m, tol) in [(Method::Raycast, 0.01), (Method::Hemicube { res: 128 }, 0.05)] {
        let q = transfer_at(&table, &bvh, m, DVec3::new(0.0, -d, 0.0), DVec3::Y, 1e-4);
        assert!((q[0] - cap).abs() < tol * cap, "{m:?}: q0 = {} vs {cap} (analytic {analytic})", q[0]);
        // Symmetric about +y: of band 1 only y_1^{-1} = −√(3/4π)·y survives (negative).
        assert!(q[1] < 0.0 && q[2].abs() < 0.02 * -q[1] && q[3].abs() < 0.02 * -q[1], "{m:?}: {q:?}");
    }
}

/// A small scene with self-shadowing: a box standing on a floor, and a second box overhead.
fn test_scene() -> (Vec<Mesh>, Bvh) {
    let floor = procedural::floor(4.0, 16, 0.0, 0.0, 0.0).unwrap();
    let a = procedural::boxed([-0.5, 0.0, -0.5], [0.5, 1.0, 0.5], false).unwrap();
    let b = procedural::boxed([0.2, 1.5, -1.0], [1.4, 1.7, 0.3], false).unwrap();
    let bvh = bvh_of(&[&floor, &a, &b]);
    (vec![floor, a, b], bvh)
}

#[test]
fn culled_and_brute_force_hemicubes_give_identical_stencils() {
    let (meshes, bvh) = test_scene();
    let table = ShTable::new(SampleSet::stratified(400, 1), 2);
    let mut culled = Hemicube::new(32).unwrap();
    let mut brute = Hemicube::new(32).unwrap();
    let mut vis = vec![false; table.len()];
    let mut n_checked = 0;
    for m in &meshes {
        for (p, n) in m.positions.iter().zip(&m.normals).step_by(3) {
            let (p, n) = (DVec3::from(*p), DVec3::from(*n));
            let eye = p + n * 1e-3;
            culled.visibility(&bvh, eye, n, 1e-3, 20.0, &table.samples.samples, true, &mut vis);
            brute.visibility(&bvh, eye, n, 1e-3, 20.0, &table.samples.samples, false, &mut vis);
            assert_eq!(culled.stencil(), brute.stencil(), "vertex at {p:?}");
            assert!(culled.last_drawn <= brute.last_drawn);
            n_checked += 1;
        }
    }
    assert!(n_checked > 50);
}

#[test]
fn hemicube_converges_to_raycast_as_r_grows() {
    let (meshes, bvh) = test_scene();
    let table = ShTable::new(SampleSet::stratified(2_500, 2), 4);
    let pts: Vec<[f64; 3]> = meshes.iter().flat_map(|m| m.positions.iter().copied()).collect();
    let nrm: Vec<[f64; 3]> = meshes.iter().flat_map(|m| m.normals.iter().copied()).collect();
    let stats = TransferStats::default();
    let run = |m: Method| {
        let inp = TransferInput { table: &table, bvh: &bvh, method: m, eps: 1e-3, far: 20.0, cull: true };
        transfer::compute(&inp, &pts, &nrm, &stats, &|| {}).unwrap()
    };
    let reference = run(Method::Raycast);
    let rms = |q: &[f64]| (q.iter().zip(&reference).map(|(a, b)| (a - b).powi(2)).sum::<f64>() / q.len() as f64).sqrt();
    let mut errs = vec![];
    for r in [8, 16, 32, 64, 128] {
        let e = rms(&run(Method::Hemicube { res: r }));
        println!("hemicube R = {r:>3}: RMS coefficient difference to ray casting {e:.3e}");
        errs.push(e);
    }
    assert!(errs[4] < errs[0] / 4.0, "{errs:?}");
    assert!(errs[2] < errs[0] && errs[4] < errs[2], "{errs:?}");
}

#[test]
fn one_and_two_threads_give_identical_coefficients() {
    let (meshes, bvh) = test_scene();
    let table = ShTable::new(SampleSet::stratified(900, 4), 3);
    let pts: Vec<[f64; 3]> = meshes.iter().flat_map(|m| m.positions.iter().copied()).collect();
    let nrm: Vec<[f64; 3]> = meshes.iter().flat_map(|m| m.normals.iter().copied()).collect();
    for m in [Method::Hemicube { res: 16 }, Method::Raycast] {
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap().install(|| {
                let inp = TransferInput { table: &table, bvh: &bvh, method: m, eps: 1e-3, far: 20.0, cull: true };
                transfer::compute(&inp, &pts, &nrm, &TransferStats::default(), &|| {}).unwrap()
            })
        };
        let (a, b) = (run(1), run(2));
        assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()), "{m:?}");
    }
}

/// Self-shadow acne: on a convex, smooth sphere nothing but the sky is visible, so with the
/// default ε the shadowed transfer must equal the unshadowed one at every vertex.
#[test]
fn no_self_shadow_acne_on_a_convex_surface() {
    let s = procedural::sphere(1.0, 24, 48).unwrap();
    let bvh = bvh_of(&[&s]);
    let table = ShTable::new(SampleSet::stratified(2_500, 6), 4);
    let diag = 2.0 * 3f64.sqrt();
    let eps = prtref::prt::DEFAULT_EPSILON * diag;
    let stats = TransferStats::default();
    for m in [Method::Hemicube { res: 64 }, Method::Raycast] {
        let inp = TransferInput { table: &table, bvh: &bvh, method: m, eps, far: 10.0, cull: true };
        let shadowed = transfer::compute(&inp, &s.positions, &s.normals, &stats, &|| {}).unwrap();
        let inp = TransferInput { method: Method::Unshadowed, ..inp };
        let open = transfer::compute(&inp, &s.positions, &s.normals, &stats, &|| {}).unwrap();
        let bad = shadowed.chunks(16).zip(open.chunks(16)).filter(|(a, b)| a != b).count();
        assert_eq!(bad, 0, "{m:?}: {bad} of {} vertices lose light on a convex sphere", s.positions.len());
    }
}
