//! Shared helpers for the precompute tests: a BVH over meshes, one vertex's transfer, and the
//! Monte Carlo standard error that bounds a stratified estimate.

use std::f64::consts::PI;

use glam::DVec3;
use prtref::prt::bvh::Bvh;
use prtref::prt::transfer::{self, Method, TransferInput, TransferStats};
use prtref::scene::Mesh;
use prtref::sh::ShTable;

pub fn bvh_of(meshes: &[&Mesh]) -> Bvh {
    let mut tris = vec![];
    for m in meshes {
        for t in &m.indices {
            tris.push(t.map(|i| DVec3::from(m.positions[i as usize])));
        }
    }
    Bvh::build(tris)
}

pub fn transfer_at(table: &ShTable, bvh: &Bvh, method: Method, p: DVec3, n: DVec3, eps: f64) -> Vec<f64> {
    let inp = TransferInput { table, bvh, method, eps, far: 100.0, cull: true };
    let stats = TransferStats::default();
    transfer::compute(&inp, &[p.to_array()], &[n.to_array()], &stats, &|| {}).unwrap()
}

pub fn methods() -> [Method; 2] {
    [Method::Hemicube { res: 64 }, Method::Raycast]
}

/// Plain Monte Carlo standard error of eq 9 for f at the table's samples (bounds the
/// stratified estimator's error).
pub fn sigma(table: &ShTable, f: impl Fn([f64; 3]) -> f64, i: usize) -> f64 {
    let n = table.len() as f64;
    let vals: Vec<f64> =
        (0..table.len()).map(|k| f(table.samples.samples[k].dir) * table.row(k)[i] * 4.0 * PI).collect();
    let mean = vals.iter().sum::<f64>() / n;
    (vals.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n * n)).sqrt()
}
