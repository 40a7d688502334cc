//! The hybrid frame renderer (docs/paper.md §2.2–2.4, §3.1–3.4): frame plan → per-frame light SH →
//! shadow-map pass → main pass with the paper's Fig. 8/9 shaders, all on the reference
//! rasterizer. The transfer comes from the precompute (loaded from its cache or computed).

pub mod bundle;
pub mod edges;
pub mod fixed_function;
pub mod frame;
pub mod hybrid;
pub mod light;
pub mod plan;
pub mod shadow;

use std::path::Path;

use crate::scene::Scene;

/// Per object (scene order): its transfer coefficients, bands² per vertex, where it has SH.
pub use crate::prt::cache::Transfer;

/// The scene's transfer from the cache in `cache`, or precomputed there (`prt::cache`).
pub fn load_or_precompute(scene: &Scene, cache: &Path) -> Result<(Transfer, String), String> {
    crate::prt::cache::load_or_precompute(&scene.prt_objects(), &scene.settings.options(), cache)
}
