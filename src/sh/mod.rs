//! Spherical harmonics: the math of docs/paper.md §2.1.2–2.1.6.
//!
//! sampling (eq 3) → basis (eqs 4–6) → table + projection (eqs 7–9, 13) → lights (closed forms
//! in zonal) → rotation. Everything is f64; conventions are in docs/sh.md.

pub mod basis;
pub mod lights;
pub mod project;
pub mod quadrature;
pub mod rotate;
pub mod sampling;
pub mod zonal;

pub use basis::{index, lm};
pub use lights::Light;
pub use project::{ShTable, dot, reconstruct};
pub use rotate::ShRotation;
pub use sampling::{DEFAULT_SEED, PAPER_SAMPLES, SampleSet};
