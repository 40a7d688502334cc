//! The precompute (docs/paper.md §2.1.6–2.1.7, §3.2): per-vertex shadowed transfer from hemi-cube
//! visibility rendered on the reference rasterizer (hemicube.rs), an exact ray-cast oracle
//! (raycast.rs over bvh.rs), the projection of eq 13-2 (transfer.rs), and the integrity-checked
//! coefficient file (coeffs.rs) with .npy exports (npy.rs), and the transfer cache (cache.rs).
//!
//! The precompute knows nothing of scene files: it takes world-space objects (`Object`) and
//! its own `Options`; `scene` builds both from a scene file.

pub mod bvh;
pub mod cache;
pub mod coeffs;
pub mod hemicube;
pub mod npy;
pub mod raycast;
pub mod transfer;

use glam::{DMat4, DVec3};
use serde::Deserialize;

/// Which transfer an object receives (docs/paper.md eq 13-2).
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum TransferKind {
    /// V from the hemi-cube (or ray casting): self- and inter-object shadows.
    Shadowed,
    /// V ≡ 1: the clamped cosine only.
    Unshadowed,
    /// No SH lighting, no precompute.
    #[default]
    None,
}

/// One object as the precompute sees it: its world-space geometry, the transform that placed
/// it (part of its fingerprint) and the transfer it receives. Every object occludes.
#[derive(Clone, Copy, Debug)]
pub struct Object<'a> {
    /// Its name: the cache file is NAME.prt.
    pub name: &'a str,
    pub positions: &'a [[f64; 3]],
    /// Unit normals, one per position.
    pub normals: &'a [[f64; 3]],
    pub indices: &'a [[u32; 3]],
    pub transform: &'a DMat4,
    pub transfer: TransferKind,
}

/// ε, the eye's offset along the vertex normal, as a fraction of the scene's bounding-box
/// diagonal (docs/precompute.md says how it was chosen).
pub const DEFAULT_EPSILON: f64 = 1e-4;
/// The allowed range of ε (fractions of the diagonal), docs/stability.md: below 10⁻⁹ the offset
/// comes within a few million ulps of the coordinates of a vertex and the near plane (ε/100)
/// within ten thousand; above 0.1 the eye is no longer near its vertex.
pub const EPSILON_RANGE: (f64, f64) = (1e-9, 0.1);

/// Checks ε against [`EPSILON_RANGE`].
pub fn check_epsilon(e: f64) -> Result<(), String> {
    let (lo, hi) = EPSILON_RANGE;
    if e >= lo && e <= hi {
        Ok(())
    } else {
        Err(format!("epsilon must be in [{lo:e}, {hi}] (a fraction of the scene diagonal), got {e}"))
    }
}

/// The band counts the precompute computes transfer in: n² f32 coefficients per vertex; above
/// 32 bands (1,024 per vertex) the files outgrow any use the paper makes of them.
pub const BANDS: std::ops::RangeInclusive<usize> = 1..=32;
/// The sample table holds at most this many values (samples × bands², f64: 1.6 GB).
pub const MAX_TABLE: usize = 200_000_000;

/// The sample count N: at least 1 and, with one band, within [`MAX_TABLE`].
pub fn check_samples(n: usize) -> Result<(), String> {
    if n == 0 || n > MAX_TABLE {
        return Err(format!("samples must be in 1..={MAX_TABLE}, got {n}"));
    }
    Ok(())
}

/// The band count, in [`BANDS`].
pub fn check_bands(b: usize) -> Result<(), String> {
    if !BANDS.contains(&b) {
        return Err(format!("bands must be in {}..={}, got {b}", BANDS.start(), BANDS.end()));
    }
    Ok(())
}

/// The hemi-cube resolution R: even (the side faces are R × R/2) and in 2..=4096.
pub fn check_hemicube_res(r: usize) -> Result<(), String> {
    if r < 2 || r % 2 != 0 || r > 4096 {
        return Err(format!("hemicube_res must be even and in 2..=4096, got {r}"));
    }
    Ok(())
}

impl Options {
    /// Every rule these options break, one message per knob (none: the precompute may run).
    /// A scene's `[precompute]`, the flags of `prtref precompute` and [`precompute`] itself
    /// all check by this.
    pub fn problems(&self) -> Vec<String> {
        let mut out: Vec<String> = vec![];
        out.extend(check_samples(self.samples).err());
        out.extend(check_bands(self.bands).err());
        if let transfer::Method::Hemicube { res } = self.method {
            out.extend(check_hemicube_res(res).err());
        }
        out.extend(check_epsilon(self.epsilon).err());
        if out.is_empty() && self.samples.saturating_mul(self.bands * self.bands) > MAX_TABLE {
            out.push(format!(
                "samples × bands² = {} × {} is a table of more than {MAX_TABLE} values",
                self.samples,
                self.bands * self.bands
            ));
        }
        out
    }
}

/// The BVH over every triangle of the objects (all occlude, whether or not they receive
/// transfer).
pub fn bvh_of(objects: &[Object]) -> bvh::Bvh {
    let mut tris = Vec::with_capacity(objects.iter().map(|o| o.indices.len()).sum());
    for o in objects {
        for t in o.indices {
            tris.push(t.map(|i| DVec3::from(o.positions[i as usize])));
        }
    }
    bvh::Bvh::build(tris)
}

/// The diagonal of the objects' joint bounding box (ε and the far plane are fractions of it).
pub fn diagonal(objects: &[Object]) -> f64 {
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for p in objects.iter().flat_map(|o| o.positions) {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (DVec3::from(hi) - DVec3::from(lo)).length()
}

/// What to precompute.
#[derive(Clone, Debug)]
pub struct Options {
    pub samples: usize,
    pub bands: usize,
    pub seed: u64,
    pub method: transfer::Method,
    /// ε as a fraction of the scene diagonal.
    pub epsilon: f64,
}

/// One object's result.
pub struct ObjectTransfer {
    pub object: usize,
    pub file: coeffs::CoeffFile,
}

/// Wall times of the phases, in seconds.
#[derive(Clone, Debug, Default)]
pub struct Timings {
    pub table: f64,
    pub bvh: f64,
    pub transfer: f64,
}

/// Computes the transfer of every object whose `transfer` is not `none` (objects without SH
/// get none: the frame plan leaves them out), with all objects occluding.
pub fn precompute(
    objects: &[Object],
    opts: &Options,
    on_vertex: &(dyn Fn() + Sync),
) -> Result<(Vec<ObjectTransfer>, Timings, transfer::TransferStats), String> {
    use std::time::Instant;
    let problems = opts.problems();
    if !problems.is_empty() {
        return Err(problems.join("\n"));
    }
    let mut timings = Timings::default();
    let t0 = Instant::now();
    let table = crate::sh::ShTable::new(crate::sh::SampleSet::stratified(opts.samples, opts.seed), opts.bands);
    timings.table = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let bvh = bvh_of(objects);
    timings.bvh = t1.elapsed().as_secs_f64();
    let diag = diagonal(objects);
    let eps = opts.epsilon * diag;
    let stats = transfer::TransferStats::default();
    let t2 = Instant::now();
    let mut out = vec![];
    for (i, o) in objects.iter().enumerate() {
        let method = match o.transfer {
            TransferKind::None => continue,
            TransferKind::Unshadowed => transfer::Method::Unshadowed,
            TransferKind::Shadowed => opts.method,
        };
        let inp = transfer::TransferInput { table: &table, bvh: &bvh, method, eps, far: 2.0 * diag, cull: true };
        let q = transfer::compute(&inp, o.positions, o.normals, &stats, on_vertex)?;
        let (visibility, res) = match method {
            transfer::Method::Hemicube { res } => (0, res as u32),
            transfer::Method::Raycast => (1, 0),
            transfer::Method::Unshadowed => (2, 0),
        };
        let header = coeffs::Header {
            bands: opts.bands as u32,
            vertices: o.positions.len() as u64,
            samples: opts.samples as u64,
            seed: opts.seed,
            visibility,
            hemicube_res: res,
            epsilon: eps,
            fingerprint: coeffs::fingerprint(o.positions, o.normals, o.transform),
        };
        out.push(ObjectTransfer {
            object: i,
            file: coeffs::CoeffFile { header, coeffs: q.iter().map(|&c| c as f32).collect() },
        });
    }
    timings.transfer = t2.elapsed().as_secs_f64();
    Ok((out, timings, stats))
}
