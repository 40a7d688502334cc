//! The hybrid frame renderer (docs/paper.md §2.2–2.4, §3.1–3.4): frame plan → per-frame light SH →
//! shadow-map pass → main pass with the paper's Fig. 8/9 shaders, all on the reference
//! rasterizer. The transfer comes from the precompute (loaded from its cache or computed).

pub mod bundle;
pub mod fixed_function;
pub mod frame;
pub mod hybrid;
pub mod light;
pub mod plan;
pub mod shadow;

use std::path::{Path, PathBuf};

use crate::prt::{self, coeffs};
use crate::scene::Scene;

/// Per object (scene order): its transfer coefficients, bands² per vertex, where it has SH.
pub type Transfer = Vec<Option<Vec<f32>>>;

/// Loads each planned object's transfer from `cache` (NAME.prt), recomputing all of them when
/// any is missing or no longer matches its mesh (fingerprint, sample count, bands, seed).
/// Returns the per-object coefficients and a line saying what happened.
pub fn load_or_precompute(scene: &Scene, cache: &Path) -> Result<(Transfer, String), String> {
    let plan = plan::FramePlan::new(scene);
    let opts = prt::Options::from_scene(scene);
    let mut out: Transfer = vec![None; scene.objects.len()];
    let mut stale = vec![];
    for &i in &plan.transfer {
        let o = &scene.objects[i];
        let path = cache.join(format!("{}.prt", o.name));
        let fp = coeffs::fingerprint(&o.mesh.positions, &o.mesh.normals, &o.transform);
        match coeffs::CoeffFile::load(&path, Some(&fp)) {
            Ok(f)
                if f.header.bands as usize == opts.bands
                    && f.header.samples as usize == opts.samples
                    && f.header.seed == opts.seed =>
            {
                out[i] = Some(f.coeffs)
            }
            Ok(_) => stale.push(format!("{}: other precompute settings", path.display())),
            Err(e) => stale.push(e),
        }
    }
    if stale.is_empty() {
        return Ok((out, format!("transfer loaded from {}", cache.display())));
    }
    let (results, t, _) = prt::precompute(scene, &opts, &|| {})?;
    for r in results {
        let path: PathBuf = cache.join(format!("{}.prt", scene.objects[r.object].name));
        r.file.write(&path)?;
        out[r.object] = Some(r.file.coeffs);
    }
    Ok((
        out,
        format!("transfer precomputed in {:.2} s ({}), cached in {}", t.transfer, stale.join("; "), cache.display()),
    ))
}
