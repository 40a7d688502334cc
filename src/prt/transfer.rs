//! Per-vertex transfer: q_i(x) = (4π/N) Σ_{s: n·s>0} max(n·s, 0) V(x, s) y_i(s)
//! (docs/paper.md eq 13-2; stored without albedo and without 1/π, as the paper does), with V from
//! the hemi-cube, from ray casting, or V ≡ 1 (unshadowed).
//!
//! Parallel over vertices (rayon, one hemi-cube and one visibility buffer per thread); each
//! vertex's sum runs over the samples in their fixed order, so the coefficients are the same
//! bits for any thread count.

use std::sync::atomic::{AtomicUsize, Ordering};

use glam::DVec3;
use rayon::prelude::*;

use super::bvh::Bvh;
use super::hemicube::Hemicube;
use super::raycast::{Ray, occluded};
use crate::sh::ShTable;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    Hemicube { res: usize },
    Raycast,
    Unshadowed,
}

impl Method {
    pub fn name(&self) -> &'static str {
        match self {
            Method::Hemicube { .. } => "hemicube",
            Method::Raycast => "raycast",
            Method::Unshadowed => "unshadowed",
        }
    }
}

/// Everything a transfer computation needs besides the geometry.
pub struct TransferInput<'a> {
    pub table: &'a ShTable,
    pub bvh: &'a Bvh,
    pub method: Method,
    /// ε in world units.
    pub eps: f64,
    /// Far plane of the hemi-cube faces, in world units.
    pub far: f64,
    /// false: send every triangle to every hemi-cube face (the tests' brute force).
    pub cull: bool,
}

/// Counters filled while computing.
#[derive(Debug, Default)]
pub struct TransferStats {
    pub vertices: AtomicUsize,
    /// Triangles sent to the rasterizer, summed over vertices and faces.
    pub triangles_drawn: AtomicUsize,
    pub rays: AtomicUsize,
}

struct Scratch {
    hc: Option<Hemicube>,
    vis: Vec<bool>,
    stack: Vec<u32>,
}

/// Visibility of every sample direction from the offset point of one vertex.
pub fn vertex_visibility(
    inp: &TransferInput,
    hc: Option<&mut Hemicube>,
    stack: &mut Vec<u32>,
    p: DVec3,
    n: DVec3,
    vis: &mut [bool],
    stats: &TransferStats,
) {
    let eye = p + n * inp.eps;
    let samples = &inp.table.samples.samples;
    match inp.method {
        Method::Hemicube { .. } => {
            let hc = hc.expect("hemi-cube scratch");
            hc.visibility(inp.bvh, eye, n, inp.eps, inp.far, samples, inp.cull, vis);
            stats.triangles_drawn.fetch_add(hc.last_drawn, Ordering::Relaxed);
        }
        Method::Raycast => {
            let mut rays = 0;
            for (v, s) in vis.iter_mut().zip(samples) {
                let d = DVec3::from(s.dir);
                *v = if d.dot(n) > 0.0 {
                    rays += 1;
                    !occluded(inp.bvh, &Ray::new(eye, d), inp.eps * super::hemicube::NEAR_OVER_EPS, stack)
                } else {
                    false
                };
            }
            stats.rays.fetch_add(rays, Ordering::Relaxed);
        }
        Method::Unshadowed => {
            for (v, s) in vis.iter_mut().zip(samples) {
                *v = DVec3::from(s.dir).dot(n) > 0.0;
            }
        }
    }
}

/// eq 13-2 for one vertex from its visibility.
pub fn project_transfer(table: &ShTable, n: DVec3, vis: &[bool], out: &mut [f64]) {
    out.iter_mut().for_each(|c| *c = 0.0);
    for (k, s) in table.samples.samples.iter().enumerate() {
        if !vis[k] {
            continue;
        }
        let cos = DVec3::from(s.dir).dot(n);
        if cos <= 0.0 {
            continue;
        }
        for (c, y) in out.iter_mut().zip(table.row(k)) {
            *c += cos * y;
        }
    }
    let w = table.samples.weight();
    out.iter_mut().for_each(|c| *c *= w);
}

/// Transfer vectors (n² per vertex, vertex-major) for the given world positions and normals.
pub fn compute(
    inp: &TransferInput,
    positions: &[[f64; 3]],
    normals: &[[f64; 3]],
    stats: &TransferStats,
    on_vertex: &(dyn Fn() + Sync),
) -> Result<Vec<f64>, String> {
    let n2 = inp.table.coeff_count();
    let ns = inp.table.len();
    let res = match inp.method {
        Method::Hemicube { res } => Some(res),
        _ => None,
    };
    if let Some(r) = res {
        Hemicube::new(r)?;
    }
    let out: Vec<Vec<f64>> = positions
        .par_iter()
        .zip(normals.par_iter())
        .map_init(
            || Scratch {
                hc: res.map(|r| Hemicube::new(r).expect("checked above")),
                vis: vec![false; ns],
                stack: Vec::new(),
            },
            |sc, (p, n)| {
                let (p, n) = (DVec3::from(*p), DVec3::from(*n));
                vertex_visibility(inp, sc.hc.as_mut(), &mut sc.stack, p, n, &mut sc.vis, stats);
                let mut q = vec![0.0; n2];
                project_transfer(inp.table, n, &sc.vis, &mut q);
                stats.vertices.fetch_add(1, Ordering::Relaxed);
                on_vertex();
                q
            },
        )
        .collect();
    Ok(out.into_iter().flatten().collect())
}
