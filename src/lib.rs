//! prtref: a deterministic, pure-CPU reference renderer for Kim (2015)'s hybrid method —
//! per-vertex SH lighting from precomputed radiance transfer, a shadow map and per-pixel Phong
//! specular. See docs/architecture.md for how the stages fit together.

// Indexed loops over parallel fixed arrays (vertex k, varying k, channel k) read closer to the
// formulas they implement than zipped iterators.
#![allow(clippy::needless_range_loop)]
// `!(x > 0.0)` is used on purpose: it is true for NaN, which must take the rejecting branch.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// `k % 2 == 0` reads as the parity it tests.
#![allow(clippy::manual_is_multiple_of)]

pub mod io;
pub mod raster;
pub mod sh;
