//! prtref: a deterministic, pure-CPU reference renderer for Kim (2015)'s hybrid method —
//! per-vertex SH lighting from precomputed radiance transfer, a shadow map and per-pixel Phong
//! specular. See docs/architecture.md for how the stages fit together.

pub mod compare;
pub mod conformance;
pub mod figures;
pub mod flags;
pub mod io;
pub mod math;
pub mod prt;
pub mod raster;
pub mod render;
pub mod report;
pub mod scene;
pub mod sh;
#[cfg(test)]
mod test_rng;
pub mod text;
