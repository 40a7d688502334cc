//! Setup of four triangles at once (docs/raster.md §Setup in lanes): the common case of a
//! draw whose vertices are shaded where they are used (a triangle soup: `draw`'s
//! `in_assembly`) — filled, no polygon offset, every vertex finite and inside every clip
//! plane — with the perspective divide, the viewport transform, the snapping and the attribute
//! planes (PAPER.md's rasterisation stage; GL 4.6 §13.8.1 and §14.6) computed in f64 lanes, one
//! triangle a lane. The arithmetic is `to_window`'s and `setup_triangle`'s, operation for
//! operation and in their order: IEEE +, −, ×, ÷ are correctly rounded lane by lane whatever
//! the register width, so every lane has the bits the one-triangle path gives it. The integer
//! decisions — culling, the pixel box, the canonical vertex order — are setup's own functions
//! (`coverage_xy`, `canonical_order`) called per lane.
//!
//! Why lanes: a small triangle's setup is a few hundred floating-point operations on data with
//! no branches between them, and one triangle at a time they ran one or two to an
//! instruction. Four triangles fill a 256-bit register (AVX2; two SSE2 registers on the
//! baseline): the benchmark's (a) went from 111 to 68 M instructions of assembly and binning a
//! draw (what remains is mostly the integer decisions per lane, the gathers into canonical
//! order and the records' stores).
//!
//! Anything else — a vertex outside a plane or not finite, a vertex beyond ±2^22 pixels — and
//! the caller sets the four up one at a time, in order: the lanes only ever take the cases
//! whose every step they reproduce (tests: `lanes_are_the_scalar_setup`).

use super::isa::Isa;
use super::setup::{MAX_WINDOW, Plane, SUB, TriRecord, canonical_order, coverage_xy, snap};
use super::shader::{VertexShader, VsOut};
use super::state::{CullFace, FrontFace, RasterState, Viewport};
use super::{Assembled, RECORD, assemble_triangle};

/// Window coordinates the lanes take: snapped, they fit i32 with room to spare.
const I32_PIXELS: f64 = (1u64 << 22) as f64;

/// One value for each of the four triangles.
type L = [f64; 4];

#[inline(always)]
fn lanes(f: impl Fn(usize) -> f64) -> L {
    [f(0), f(1), f(2), f(3)]
}

/// x < y ? x : y (minsd's select; the operands here are never NaN where it matters).
#[inline(always)]
fn min_sel(x: f64, y: f64) -> f64 {
    if x < y { x } else { y }
}

/// The four triangles `o` (each its three shaded vertices, in submission order) set up: each
/// drawn one's record handed to `push`, in order. Returns false, having pushed nothing, when
/// one of them is not a case the lanes take (see the module comment); the caller then sets
/// them up one by one. A triangle dropped here (w ≤ 0 or a window coordinate past the limit,
/// culled, or empty in `clamp`) is dropped by the one-triangle path too.
#[inline(always)]
pub(crate) fn setup4<const V: usize>(
    o: &[[VsOut<V>; 3]; 4],
    vp: &Viewport,
    cull: CullFace,
    front_face: FrontFace,
    clamp: [i64; 4],
    flat_mask: u64,
    read: u64,
    mut push: impl FnMut(TriRecord<V>),
) -> bool {
    // Window positions, vertex j of triangle l at [j][l] (`to_window`'s values), in
    // submission order; the lanes are written without branches so that they vectorise.
    let mut sx = [[0i64; 4]; 3];
    let mut sy = [[0i64; 4]; 3];
    let mut zw = [[0f64; 4]; 3];
    let mut iw = [[0f64; 4]; 3];
    let mut refuse = [false; 4];
    let mut dead = [false; 4];
    for j in 0..3 {
        let p = |c: usize| lanes(|l| o[l][j].position[c] as f64);
        let (px, py, pz, pw) = (p(0), p(1), p(2), p(3));
        // Not finite (c·0 is 0 for a finite c, NaN otherwise), or outcode not 0: some plane
        // distance below zero (`clip::outcode`'s test on the same f64 sums).
        let zero = lanes(|l| px[l] * 0.0 + py[l] * 0.0 + pz[l] * 0.0 + pw[l] * 0.0);
        let w = pw;
        let dmin = lanes(|l| {
            let dx = min_sel(w[l] + px[l], w[l] - px[l]);
            let dy = min_sel(w[l] + py[l], w[l] - py[l]);
            let dz = min_sel(w[l] + pz[l], w[l] - pz[l]);
            min_sel(min_sel(dx, dy), dz)
        });
        // `to_window`, lane by lane.
        let inv_w = lanes(|l| 1.0 / pw[l]);
        let xw = lanes(|l| (px[l] * inv_w[l] + 1.0) * 0.5 * vp.width + vp.x);
        let yw = lanes(|l| (py[l] * inv_w[l] + 1.0) * 0.5 * vp.height + vp.y);
        let z = lanes(|l| 0.5 * (pz[l] * inv_w[l]) + 0.5);
        for l in 0..4 {
            refuse[l] |= !(zero[l] == 0.0) | (dmin[l] < 0.0);
            let ok = (pw[l] > 0.0)
                & (xw[l].abs() < MAX_WINDOW)
                & (yw[l].abs() < MAX_WINDOW)
                & (z[l] * 0.0 == 0.0)
                & (inv_w[l] * 0.0 == 0.0);
            dead[l] |= !ok;
            // A record holds i32 coordinates (`TriRecord::of`): a vertex beyond ±2^22 pixels
            // (snapped, beyond ±2^30) may not fit, and its four take the other path.
            refuse[l] |= ok & !((xw[l].abs() < I32_PIXELS) & (yw[l].abs() < I32_PIXELS));
            // (A dropped lane snaps 0: `snap` takes only coordinates inside the limit.)
            sx[j][l] = snap(if ok { xw[l] } else { 0.0 });
            sy[j][l] = snap(if ok { yw[l] } else { 0.0 });
        }
        zw[j] = z;
        iw[j] = inv_w;
    }
    if refuse.iter().any(|&r| r) {
        return false;
    }

    // Culling, the box and the canonical order, per lane (setup's integers).
    let mut cov = [None; 4];
    let mut order = [[0usize; 3]; 4];
    let mut area = [1i64; 4];
    for l in 0..4 {
        if dead[l] {
            continue;
        }
        let xy = [[sx[0][l], sy[0][l]], [sx[1][l], sy[1][l]], [sx[2][l], sy[2][l]]];
        let Some(c) = coverage_xy(xy, cull, front_face, clamp) else { continue };
        order[l] = canonical_order(xy, c.area2);
        area[l] = c.area2.abs();
        cov[l] = Some(c);
    }
    if cov.iter().all(Option::is_none) {
        return true;
    }

    // The canonical vertices: vertex k of lane l is its triangle's vertex order[l][k].
    let pick = |a: &[L; 3], k: usize| lanes(|l| a[order[l][k]][l]);
    let pick_i = |a: &[[i64; 4]; 3], k: usize| -> [i64; 4] { std::array::from_fn(|l| a[order[l][k]][l]) };
    let (cx, cy) = ([pick_i(&sx, 0), pick_i(&sx, 1), pick_i(&sx, 2)], [pick_i(&sy, 0), pick_i(&sy, 1), pick_i(&sy, 2)]);
    // `setup_geometry`'s plane factors.
    let s = SUB as f64;
    let x1 = lanes(|l| (cx[1][l] - cx[0][l]) as f64 / s);
    let y1 = lanes(|l| (cy[1][l] - cy[0][l]) as f64 / s);
    let x2 = lanes(|l| (cx[2][l] - cx[0][l]) as f64 / s);
    let y2 = lanes(|l| (cy[2][l] - cy[0][l]) as f64 / s);
    let inv_d = lanes(|l| (s * s) / area[l] as f64);
    // `plane_of` in lanes: c, dx, dy of each lane's plane.
    let plane = |f0: L, f1: L, f2: L| -> [L; 3] {
        let d1 = lanes(|l| f1[l] - f0[l]);
        let d2 = lanes(|l| f2[l] - f0[l]);
        let dx = lanes(|l| (d1[l] * y2[l] - d2[l] * y1[l]) * inv_d[l]);
        let dy = lanes(|l| (d2[l] * x1[l] - d1[l] * x2[l]) * inv_d[l]);
        [f0, dx, dy]
    };
    let zp = plane(pick(&zw, 0), pick(&zw, 1), pick(&zw, 2));
    let w = [pick(&iw, 0), pick(&iw, 1), pick(&iw, 2)];
    let wp = plane(w[0], w[1], w[2]);
    let at = |p: &[L; 3], l: usize| Plane { c: p[0][l], dx: p[1][l], dy: p[2][l] };
    // The varyings' planes, each varying's four triangles in lanes (`PlaneSource::fill`'s
    // operations per lane: f/w at the canonical vertices, then `plane_of`'s in its order).
    // A varying the fragment shader does not read has no plane.
    let mut var = [[[0f64; 4]; 3]; V];
    for k in 0..V {
        if read & (1 << k) != 0 {
            let f = |j: usize| lanes(|l| o[l][order[l][j]].varyings[k] as f64 * w[j][l]);
            var[k] = plane(f(0), f(1), f(2));
        }
    }
    for (l, c) in cov.iter().enumerate() {
        let Some(c) = c else { continue };
        let mut var_w = [Plane::default(); V];
        for k in 0..V {
            if read & (1 << k) != 0 {
                var_w[k] = at(&var[k], l);
            }
        }
        // A flat varying: the provoking (last) vertex's value (`Tri::set_flat`).
        if flat_mask != 0 {
            for k in 0..V {
                if flat_mask & read & (1 << k) != 0 {
                    var_w[k] = Plane { c: o[l][2].varyings[k] as f64, dx: 0.0, dy: 0.0 };
                }
            }
        }
        let xy = |k: usize| [cx[k][l] as i32, cy[k][l] as i32];
        push(TriRecord::new([xy(0), xy(1), xy(2)], c.bbox, c.front, at(&zp, l), at(&wp, l), var_w));
    }
    true
}

/// Assembly of the triangles `idx` (three indices each; `idx.len()` a multiple of 12), the
/// first numbered `first_no` in the draw: vertices shaded here, four triangles set up at once
/// (`setup4`), a four the lanes refuse one by one (`assemble_triangle`, in order). Returns how
/// many had a vertex that is not finite. Compiled once per instruction set (raster::isa; the
/// same bits either way).
#[inline(always)]
pub(super) fn assemble_fours<const V: usize, VS: VertexShader<V>>(
    isa: Isa,
    vs: &VS,
    vertices: &[VS::Vertex],
    idx: &[u32],
    first_no: usize,
    state: &RasterState,
    clamp: [i64; 4],
    read: u64,
    out: &mut Assembled<V>,
) -> usize {
    #[cfg(target_arch = "x86_64")]
    if isa.is_avx2() {
        // SAFETY: an `Isa` says AVX2 only where the CPU has it.
        return unsafe { assemble_fours_avx2(vs, vertices, idx, first_no, state, clamp, read, out) };
    }
    let _ = isa;
    assemble_fours_baseline(vs, vertices, idx, first_no, state, clamp, read, out)
}

macro_rules! assemble_fours_for {
    ($(#[$attr:meta])* $name:ident) => {
        $(#[$attr])*
        fn $name<const V: usize, VS: VertexShader<V>>(
            vs: &VS,
            vertices: &[VS::Vertex],
            idx: &[u32],
            first_no: usize,
            state: &RasterState,
            clamp: [i64; 4],
            read: u64,
            out: &mut Assembled<V>,
        ) -> usize {
            assemble_fours_body(vs, vertices, idx, first_no, state, clamp, read, out)
        }
    };
}

assemble_fours_for!(
    #[inline(never)]
    assemble_fours_baseline
);
assemble_fours_for!(
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline(never)]
    assemble_fours_avx2
);

#[inline(always)]
fn assemble_fours_body<const V: usize, VS: VertexShader<V>>(
    vs: &VS,
    vertices: &[VS::Vertex],
    idx: &[u32],
    first_no: usize,
    state: &RasterState,
    clamp: [i64; 4],
    read: u64,
    out: &mut Assembled<V>,
) -> usize {
    let mut bad = 0;
    for (q, four) in idx.chunks_exact(12).enumerate() {
        // (A loop into a filled array: `array::from_fn` here was a call, not inlined.)
        let first = vs.shade(&vertices[four[0] as usize]);
        let mut o = [[first; 3]; 4];
        for t in 0..4 {
            for j in 0..3 {
                if t + j > 0 {
                    o[t][j] = vs.shade(&vertices[four[3 * t + j] as usize]);
                }
            }
        }
        let st = state;
        if setup4(&o, &st.viewport, st.cull, st.front_face, clamp, VS::FLAT, read, |r| out.push_record(r)) {
            continue;
        }
        for (t, o) in o.iter().enumerate() {
            let tri_no = u32::try_from(first_no + 4 * q + t).unwrap_or(RECORD);
            if !assemble_triangle([&o[0], &o[1], &o[2]], None, tri_no, state, clamp, VS::FLAT, out) {
                bad += 1;
            }
        }
    }
    bad
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::raster::clip::ClipVert;
    use crate::raster::setup::{setup_triangle, to_window};
    use crate::raster::state::PolygonOffset;

    /// The one-triangle path for a triangle `setup4` takes: its window vertices, its setup,
    /// its flat varyings, its record.
    fn scalar<const V: usize>(
        t: &[VsOut<V>; 3],
        vp: &Viewport,
        cull: CullFace,
        ff: FrontFace,
        clamp: [i64; 4],
        flat: u64,
    ) -> Option<TriRecord<V>> {
        let win = |o: &VsOut<V>| {
            let p = o.position.map(|c| c as f64);
            to_window(&ClipVert { pos: p, var: o.varyings.map(|c| c as f64) }, vp)
        };
        let (a, b, c) = (win(&t[0])?, win(&t[1])?, win(&t[2])?);
        let none: Option<PolygonOffset> = None;
        let mut tri = setup_triangle([&a, &b, &c], cull, ff, none, clamp)?;
        tri.set_flat(flat, &t[2].varyings);
        TriRecord::of(&tri)
    }

    fn bits<const V: usize>(r: &TriRecord<V>) -> Vec<u64> {
        let mut v: Vec<u64> = r.xy.iter().flatten().map(|&c| c as u64).collect();
        v.extend(r.bbox().iter().map(|&c| c as u64));
        v.push(r.front() as u64);
        for p in std::iter::once(&r.z).chain(std::iter::once(&r.inv_w)).chain(r.var_w.iter()) {
            v.extend([p.c.to_bits(), p.dx.to_bits(), p.dy.to_bits()]);
        }
        v
    }

    /// Every lane's record is the one-triangle path's, bit for bit, over random small, large,
    /// degenerate, culled, off-screen and near-limit triangles in every cull mode (and the
    /// batches the lanes refuse are refused without a record pushed).
    #[test]
    fn lanes_are_the_scalar_setup() {
        let mut s = 0x2545_f491_4f6c_dd1du64;
        let mut rnd = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut taken, mut refused, mut drawn) = (0, 0, 0);
        for case in 0..8000 {
            let vp = Viewport { x: (case % 3) as f64 * 7.25, y: 0.0, width: 1280.0, height: 720.0 };
            let cull = [CullFace::None, CullFace::Back, CullFace::Front, CullFace::FrontAndBack][case % 4];
            let ff = if case % 5 == 0 { FrontFace::Cw } else { FrontFace::Ccw };
            let clamp = if case % 7 == 0 { [100, 50, 900, 600] } else { [0, 0, 1280, 720] };
            let flat = [0u64, 0b10, 0b1001][case % 3];
            let kind = case % 7;
            // Kind 6: right triangles with their corners on pixel centres (exactly: a
            // viewport of 1024×512 at a whole offset, w = 1), legs along rows and columns of
            // centres — equal y (the canonical order's ties) and the tie rule on every edge.
            let vp = if kind == 6 {
                Viewport { x: (case % 3) as f64 * 7.0, y: 0.0, width: 1024.0, height: 512.0 }
            } else {
                vp
            };
            let mut tri = |_: usize| -> [VsOut<4>; 3] {
                if kind == 6 {
                    let (bx, by) = ((rnd() * 1000.0).floor() + 0.5, (rnd() * 500.0).floor() + 0.5);
                    let leg = |r: f64| ((r * 12.0).floor() - 6.0).max(1.0);
                    let (l, m) = (leg(rnd()), if rnd() < 0.5 { -leg(rnd()) } else { leg(rnd()) });
                    let corner = |x: f64, y: f64| VsOut {
                        position: [((x - vp.x) / 512.0 - 1.0) as f32, (y / 256.0 - 1.0) as f32, 0.25, 1.0],
                        varyings: [0.5; 4],
                    };
                    let c = [corner(bx, by), corner(bx + l, by), corner(bx, by + m)];
                    // Every first vertex.
                    let r = (rnd() * 3.0) as usize;
                    return [c[r % 3], c[(r + 1) % 3], c[(r + 2) % 3]];
                }
                let size = [0.01, 0.2, 2.0, 1e-6, 0.003, 0.01][kind];
                let (cx, cy) = (rnd() * 2.2 - 1.1, rnd() * 2.2 - 1.1);
                let w = if kind == 5 { 1e-30 + rnd() * 1e-3 } else { 0.5 + rnd() * 3.0 };
                std::array::from_fn(|j| {
                    let mut x = cx + (rnd() - 0.5) * size;
                    let mut y = cy + (rnd() - 0.5) * size;
                    if kind == 4 && j == 2 {
                        // A degenerate (collinear) vertex now and then.
                        (x, y) = (cx, cy);
                    }
                    let z = rnd() * 2.0 - 1.0;
                    let clip = |c: f64| (c * w) as f32;
                    VsOut {
                        position: [clip(x), clip(y), clip(z), w as f32],
                        varyings: std::array::from_fn(|_| (rnd() * 4.0 - 2.0) as f32),
                    }
                })
            };
            let o: [[VsOut<4>; 3]; 4] = std::array::from_fn(&mut tri);
            let mut got = Vec::new();
            let ok = setup4(&o, &vp, cull, ff, clamp, flat, u64::MAX, |r| got.push(r));
            if !ok {
                assert!(got.is_empty(), "case {case}: refused after pushing");
                refused += 1;
                continue;
            }
            taken += 1;
            let want: Vec<_> = o.iter().filter_map(|t| scalar(t, &vp, cull, ff, clamp, flat)).collect();
            drawn += want.len();
            assert_eq!(got.len(), want.len(), "case {case}: records");
            for (g, w) in got.iter().zip(&want) {
                assert_eq!(bits(g), bits(w), "case {case}");
            }
        }
        // The cases exercise both sides.
        assert!(taken > 2000 && refused > 600 && drawn > 2000, "{taken} taken, {refused} refused, {drawn} drawn");
    }
}
