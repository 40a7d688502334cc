//! Setup of four triangles at once (docs/engine.md): the common case of a
//! draw whose vertices are shaded where they are used (a triangle soup: `draw`'s
//! `in_assembly`) — filled, no polygon offset, every vertex finite and inside every clip
//! plane — with the perspective divide, the viewport transform, the snapping and the attribute
//! planes (GL 4.6 §13.8.1 and §14.6; the spec engine's `to_window` and `setup`) computed in f64
//! lanes, one triangle a lane. The arithmetic is `to_window`'s and `setup_triangle`'s, operation for
//! operation and in their order: IEEE +, −, ×, ÷ are correctly rounded lane by lane whatever
//! the register width, so every lane has the bits the one-triangle path gives it. The integer
//! decisions — culling, the pixel box, the canonical vertex order — are `coverage_xy`'s and
//! `canonical_order`'s, made in lanes too: the snapped coordinates are kept as the exact f64
//! integers `snap`'s rounding makes (below 2^25 for the ±2^17 pixels the lanes take), so the
//! doubled area, below 2^53, is exact as well, and the decisions are lane masks.
//!
//! Why lanes: a small triangle's setup is a few hundred floating-point operations on data with
//! no branches between them, which one triangle at a time leaves most of the machine idle.
//! Four triangles fill a 256-bit register (AVX2; two SSE2 registers on the baseline), the
//! integer decisions included; on AVX2 the records are stored by transposing the lanes, four
//! values a store (`write_kept`).
//!
//! Anything else — a vertex outside a plane or not finite, a vertex beyond ±2^17 pixels — and
//! the caller sets the four up one at a time, in order: the lanes only ever take the cases
//! whose every step they reproduce (tests: `lanes_are_the_scalar_setup`).

use super::isa::Isa;
use super::setup::{HALF, MAX_WINDOW, Plane, SNAP_M, SUB, SUBPIXEL_BITS, TriRecord};
use super::{Assembled, RECORD, assemble_triangle};
use crate::raster::shader::{VertexShader, VsOut};
use crate::raster::state::{CullFace, FrontFace, RasterState, Viewport};

/// Window coordinates the lanes take: |xw|, |yw| below 2^17 pixels, so that the snapped
/// coordinates (below 2^25 sub-pixels) and the doubled area (below 2^53) are exact integers
/// in f64 lanes.
const LANE_PIXELS: f64 = (1u64 << 17) as f64;

/// One value for each of the four triangles.
type L = [f64; 4];

/// One value for each of the four lanes (triangles).
#[inline(always)]
fn lanes<T>(f: impl Fn(usize) -> T) -> [T; 4] {
    [f(0), f(1), f(2), f(3)]
}

/// A lane mask: all ones where `f` holds, else zero.
type M = [u64; 4];

#[inline(always)]
fn mask(f: impl Fn(usize) -> bool) -> M {
    lanes(|l| 0u64.wrapping_sub(f(l) as u64))
}

/// a where m is set, else b, bit for bit.
#[inline(always)]
fn sel(m: &M, a: &L, b: &L) -> L {
    lanes(|l| f64::from_bits((a[l].to_bits() & m[l]) | (b[l].to_bits() & !m[l])))
}

/// `a[j]` where `m[j]` is set (exactly one of the three is, in every lane), as two blends on
/// the masks' sign bits: the same bits as the bitwise picks (`setup4`'s `pick`), which took
/// three ands and two ors.
#[cfg(all(target_arch = "x86_64", not(feature = "portable-lanes")))]
#[target_feature(enable = "avx2,bmi1,bmi2,lzcnt,popcnt")]
#[inline]
unsafe fn pick_avx2(a: &[L; 3], m: &[M; 3]) -> L {
    use std::arch::x86_64::*;
    // SAFETY: each `L` and `M` is four 8-byte values, read unaligned; the result is stored
    // into a local array of four f64.
    unsafe {
        let ld = |v: &L| _mm256_loadu_pd(v.as_ptr());
        let lm = |v: &M| _mm256_loadu_pd(v.as_ptr() as *const f64);
        let r = _mm256_blendv_pd(_mm256_blendv_pd(ld(&a[0]), ld(&a[1]), lm(&m[1])), ld(&a[2]), lm(&m[2]));
        let mut out = [0.0; 4];
        _mm256_storeu_pd(out.as_mut_ptr(), r);
        out
    }
}

/// Four rows of four f32 (row l: triangle l's) as four columns of f64 lanes: column c lane l
/// is `r[l][c] as f64` (exact). On AVX2, a 4 × 4 transpose in registers (`rows4_avx2`):
/// written lane by lane, the AVX-512 copy loaded each column with a gather, which took a
/// sixth of a draw of (a).
#[inline(always)]
fn rows4<const AVX2: bool>(r: [&[f32; 4]; 4]) -> [L; 4] {
    #[cfg(all(target_arch = "x86_64", not(feature = "portable-lanes")))]
    if AVX2 {
        // SAFETY: `AVX2` is true only in code compiled for AVX2, which runs only where the
        // CPU has it (raster::isa), and in the tests, which ask `Isa::avx2`.
        return unsafe { rows4_avx2(r) };
    }
    std::array::from_fn(|c| lanes(|l| r[l][c] as f64))
}

/// `rows4` by `_MM_TRANSPOSE4_PS`'s shuffles and four exact conversions to f64.
#[cfg(all(target_arch = "x86_64", not(feature = "portable-lanes")))]
#[target_feature(enable = "avx2,bmi1,bmi2,lzcnt,popcnt")]
#[inline]
unsafe fn rows4_avx2(r: [&[f32; 4]; 4]) -> [L; 4] {
    use std::arch::x86_64::*;
    // SAFETY: each row is four f32, read unaligned; the columns are stored into local arrays
    // of four f64.
    unsafe {
        let [a, b, c, d] = r.map(|r| _mm_loadu_ps(r.as_ptr()));
        let (t0, t1) = (_mm_unpacklo_ps(a, b), _mm_unpacklo_ps(c, d));
        let (t2, t3) = (_mm_unpackhi_ps(a, b), _mm_unpackhi_ps(c, d));
        let cols = [_mm_movelh_ps(t0, t1), _mm_movehl_ps(t1, t0), _mm_movelh_ps(t2, t3), _mm_movehl_ps(t3, t2)];
        cols.map(|c| {
            let mut out = [0.0; 4];
            _mm256_storeu_pd(out.as_mut_ptr(), _mm256_cvtps_pd(c));
            out
        })
    }
}

/// A snapped coordinate of the lanes (an integer below 2^25 in magnitude) as i32.
#[inline(always)]
fn exact_i32(x: f64) -> i32 {
    debug_assert!(x.abs() < (1u64 << 25) as f64 + 1.0 && x == x.round(), "{x} is not a lane's snapped coordinate");
    // SAFETY: the lanes take only |xw| < 2^17 pixels, so x is an integer of magnitude at
    // most 2^25 (or 0 for a dropped vertex): finite, inside i32.
    unsafe { x.to_int_unchecked::<i32>() }
}

/// x < y ? x : y (minsd's select; the operands here are never NaN where it matters).
#[inline(always)]
fn min_sel(x: f64, y: f64) -> f64 {
    if x < y { x } else { y }
}

/// The four triangles `o` (each its three shaded vertices, in submission order) set up:
/// the drawn ones' values in lanes handed to `sink` (once, when one is drawn). Returns false,
/// having handed nothing, when one of them is not a case the lanes take (see the module
/// comment); the caller then sets them up one by one. A triangle dropped here (w ≤ 0 or a
/// window coordinate past the limit, culled, or empty in `clamp`) is dropped by the
/// one-triangle path too. `AVX2`: the copy
/// compiled for AVX2 (it picks the canonical vertices by blends on lane masks, the baseline
/// by gathering; the same bits), true only where the CPU has AVX2.
#[inline(always)]
pub(crate) fn setup4<const V: usize, const AVX2: bool>(
    o: &[[VsOut<V>; 3]; 4],
    vp: &Viewport,
    cull: CullFace,
    front_face: FrontFace,
    clamp: [i64; 4],
    flat_mask: u64,
    read: u64,
    sink: &mut impl FourSink<V>,
) -> bool {
    // Window positions, vertex j of triangle l at [j][l] (`to_window`'s values), in
    // submission order, snapped (`snap`'s rounding, kept as the f64 integer it makes); the
    // lanes are written without branches so that they vectorise.
    let s = SUB as f64;
    let mut sx = [[0f64; 4]; 3];
    let mut sy = [[0f64; 4]; 3];
    let mut zw = [[0f64; 4]; 3];
    let mut iw = [[0f64; 4]; 3];
    let mut refuse = [false; 4];
    let mut dead = [false; 4];
    for j in 0..3 {
        let [px, py, pz, pw] =
            rows4::<AVX2>([&o[0][j].position, &o[1][j].position, &o[2][j].position, &o[3][j].position]);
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
        let mut ok = [false; 4];
        for l in 0..4 {
            refuse[l] |= !(zero[l] == 0.0) | (dmin[l] < 0.0);
            ok[l] = (pw[l] > 0.0)
                & (xw[l].abs() < MAX_WINDOW)
                & (yw[l].abs() < MAX_WINDOW)
                & (z[l] * 0.0 == 0.0)
                & (inv_w[l] * 0.0 == 0.0);
            dead[l] |= !ok[l];
            // Beyond ±2^17 pixels the lanes' f64 integers (below) may not be exact, and the
            // four take the other path.
            refuse[l] |= ok[l] & !((xw[l].abs() < LANE_PIXELS) & (yw[l].abs() < LANE_PIXELS));
        }
        // `snap`'s rounding; a dropped lane snaps 0, as `snap` is given only coordinates
        // inside the limit.
        sx[j] = lanes(|l| (if ok[l] { xw[l] } else { 0.0 } * s + SNAP_M) - SNAP_M);
        sy[j] = lanes(|l| (if ok[l] { yw[l] } else { 0.0 } * s + SNAP_M) - SNAP_M);
        zw[j] = z;
        iw[j] = inv_w;
    }
    if refuse.iter().any(|&r| r) {
        return false;
    }

    // `coverage_xy` in lanes. The snapped coordinates are integers below 2^25 in magnitude,
    // their differences below 2^26, so every product below is exact and the doubled area
    // (below 2^53) too: each lane has the i64 arithmetic's values.
    let a2 = lanes(|l| (sx[1][l] - sx[0][l]) * (sy[2][l] - sy[0][l]) - (sx[2][l] - sx[0][l]) * (sy[1][l] - sy[0][l]));
    let ccw_front = front_face == FrontFace::Ccw;
    // `spec::setup::cull`: zero area always, else by the cull face (a dropped lane is not drawn
    // either: `live` below).
    let front = lanes(|l| (a2[l] > 0.0) == ccw_front);
    let drawn_face = lanes(|l| match cull {
        CullFace::None => true,
        CullFace::Front => !front[l],
        CullFace::Back => front[l],
        CullFace::FrontAndBack => false,
    });
    // The pixel box in i32 lanes: pixel x is a candidate iff its centre SUB·x + HALF lies in
    // [xmin, xmax] (`coverage_xy`'s floor divisions as arithmetic shifts).
    let int = |a: &L| -> [i32; 4] { std::array::from_fn(|l| exact_i32(a[l])) };
    let (ix, iy) = ([int(&sx[0]), int(&sx[1]), int(&sx[2])], [int(&sy[0]), int(&sy[1]), int(&sy[2])]);
    let c32 = clamp.map(|c| c.clamp(i32::MIN as i64, i32::MAX as i64) as i32);
    let (half, sub) = (HALF as i32, SUB as i32);
    let bits = SUBPIXEL_BITS;
    let bx0 = lanes(|l| ((ix[0][l].min(ix[1][l]).min(ix[2][l]) - half + sub - 1) >> bits).max(c32[0]));
    let by0 = lanes(|l| ((iy[0][l].min(iy[1][l]).min(iy[2][l]) - half + sub - 1) >> bits).max(c32[1]));
    let bx1 = lanes(|l| (((ix[0][l].max(ix[1][l]).max(ix[2][l]) - half) >> bits) + 1).min(c32[2]));
    let by1 = lanes(|l| (((iy[0][l].max(iy[1][l]).max(iy[2][l]) - half) >> bits) + 1).min(c32[3]));
    let live = lanes(|l| !dead[l] & (a2[l] != 0.0) & drawn_face[l] & (bx0[l] < bx1[l]) & (by0[l] < by1[l]));
    if !live.iter().any(|&d| d) {
        return true;
    }

    // `canonical_order` in lanes: counter-clockwise (vertices 1 and 2 swapped where the area
    // is negative), then rotated so that the first lowest (y, then x) vertex comes first.
    // Decisions are lane masks (all ones or zero), and the canonical vertex k is picked from
    // the submission vertices by them, with bitwise operations, which vectorise (compares and
    // selects on numbers did not).
    let neg = mask(|l| a2[l] < 0.0);
    let ccw = |a: &[L; 3]| [a[0], sel(&neg, &a[2], &a[1]), sel(&neg, &a[1], &a[2])];
    let (cwx, cwy) = (ccw(&sx), ccw(&sy));
    let below = |xi: &L, yi: &L, xj: &L, yj: &L| {
        let (lt, eq, xlt) = (mask(|l| yi[l] < yj[l]), mask(|l| yi[l] == yj[l]), mask(|l| xi[l] < xj[l]));
        std::array::from_fn(|l| lt[l] | (eq[l] & xlt[l]))
    };
    let b10: M = below(&cwx[1], &cwy[1], &cwx[0], &cwy[0]);
    let (xl, yl) = (sel(&b10, &cwx[1], &cwx[0]), sel(&b10, &cwy[1], &cwy[0]));
    let b2: M = below(&cwx[2], &cwy[2], &xl, &yl);
    // The first vertex's counter-clockwise position: 0, 1 or 2.
    let f: [M; 3] = [std::array::from_fn(|l| !b2[l] & !b10[l]), std::array::from_fn(|l| !b2[l] & b10[l]), b2];
    // Canonical vertex k is counter-clockwise position (first + k) mod 3, which is
    // submission vertex 0, or 1 and 2 (swapped where the area is negative).
    let vertex_masks = |k: usize| -> [M; 3] {
        let p = |i: usize| &f[(i + 3 - k) % 3];
        let (p1, p2) = (p(1), p(2));
        [
            *p(0),
            std::array::from_fn(|l| (p1[l] & !neg[l]) | (p2[l] & neg[l])),
            std::array::from_fn(|l| (p2[l] & !neg[l]) | (p1[l] & neg[l])),
        ]
    };
    let vm = [vertex_masks(0), vertex_masks(1), vertex_masks(2)];
    // On AVX2 each value is two blends on the masks' signs (`pick_avx2`); the portable lanes
    // keep the bitwise picks below, three ands and two ors a value. Without AVX2 (SSE2 has no
    // 64-bit integer compares) the bitwise picks do not vectorise: there each lane's value is
    // gathered by its vertex's number instead (the same value every way: exactly one of the
    // masks is set).
    let pick = |a: &[L; 3], k: usize| -> L {
        #[cfg(all(target_arch = "x86_64", not(feature = "portable-lanes")))]
        if AVX2 {
            // SAFETY: `AVX2` is true only where the CPU has AVX2: in the copy compiled for it,
            // which raster::isa runs only there, and in the test, which asks `Isa::avx2`.
            return unsafe { pick_avx2(a, &vm[k]) };
        }
        if AVX2 {
            // (The portable lanes' copy: the bitwise picks.)
            let m = &vm[k];
            lanes(|l| {
                let b = |j: usize| a[j][l].to_bits() & m[j][l];
                f64::from_bits(b(0) | b(1) | b(2))
            })
        } else {
            let m = &vm[k];
            lanes(|l| a[((m[1][l] & 1) | (m[2][l] & 2)) as usize][l])
        }
    };
    let (cx, cy) = ([pick(&sx, 0), pick(&sx, 1), pick(&sx, 2)], [pick(&sy, 0), pick(&sy, 1), pick(&sy, 2)]);
    // `setup_geometry`'s plane factors (the differences of exact integers: `as f64` of the
    // i64 differences).
    let x1 = lanes(|l| (cx[1][l] - cx[0][l]) / s);
    let y1 = lanes(|l| (cy[1][l] - cy[0][l]) / s);
    let x2 = lanes(|l| (cx[2][l] - cx[0][l]) / s);
    let y2 = lanes(|l| (cy[2][l] - cy[0][l]) / s);
    let inv_d = lanes(|l| (s * s) / a2[l].abs());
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
    // Each varying at the three vertices in lanes: four varyings at a time by `rows4`, for
    // each group of four that holds one the shader reads (the last group ends at the last
    // varying, overlapping the one before).
    let mut vals = [[[0f64; 4]; 3]; V];
    if V >= 4 {
        for g in 0..V.div_ceil(4) {
            let at = (4 * g).min(V - 4);
            if read >> at & 0xf == 0 {
                continue;
            }
            let rows = |j: usize| {
                rows4::<AVX2>(std::array::from_fn(|l| {
                    let r: &[f32; 4] = o[l][j].varyings[at..at + 4].try_into().expect("four varyings");
                    r
                }))
            };
            let (r0, r1, r2) = (rows(0), rows(1), rows(2));
            for i in 0..4 {
                vals[at + i] = [r0[i], r1[i], r2[i]];
            }
        }
    } else {
        for k in 0..V {
            if read & (1 << k) != 0 {
                vals[k] = std::array::from_fn(|j| lanes(|l| o[l][j].varyings[k] as f64));
            }
        }
    }
    // The varyings' planes, each varying's four triangles in lanes (`PlaneSource::fill`'s
    // operations per lane: f/w at the canonical vertices, then `plane_of`'s in its order).
    // A varying the fragment shader does not read has no plane.
    let mut var = [[[0f64; 4]; 3]; V];
    for k in 0..V {
        if read & (1 << k) != 0 {
            let sv = vals[k];
            let f = |j: usize| {
                let p = pick(&sv, j);
                lanes(|l| p[l] * w[j][l])
            };
            var[k] = plane(f(0), f(1), f(2));
        }
    }
    // A flat varying: the provoking (last) vertex's value (`Tri::set_flat`).
    for k in 0..V {
        if flat_mask & read & (1 << k) != 0 {
            var[k] = [lanes(|l| o[l][2].varyings[k] as f64), [0.0; 4], [0.0; 4]];
        }
    }
    let (cxi, cyi) = ([int(&cx[0]), int(&cx[1]), int(&cx[2])], [int(&cy[0]), int(&cy[1]), int(&cy[2])]);
    let xy = [cxi[0], cyi[0], cxi[1], cyi[1], cxi[2], cyi[2]];
    // (Handed by reference to a sink rather than returned: moved out of `setup4`, the
    // baseline's copy copied it, 700 bytes, by a call to memcpy.)
    sink.take(&Fours { live, xy, bbox: [bx0, by0, bx1, by1], front, z: zp, w: wp, var });
    true
}

/// Where `setup4` hands its lanes.
pub(crate) trait FourSink<const V: usize> {
    fn take(&mut self, f: &Fours<V>);
}

/// Assembly's sink: the records and list entries (`Assembled::push_fours`), written by the
/// AVX2 form (`write_kept`) in the copy compiled for it.
struct Pushed<'a, 'b, 'c, const V: usize> {
    out: &'a mut Assembled<'b, 'c, V>,
    avx2: bool,
}

impl<const V: usize> FourSink<V> for Pushed<'_, '_, '_, V> {
    #[inline(always)]
    fn take(&mut self, f: &Fours<V>) {
        self.out.push_fours(f, self.avx2);
    }
}

/// Four triangles set up in lanes (`setup4`): lane l of every array is triangle l's, and the
/// drawn ones (`live`) are pushed in lane order. (An unread varying's plane is zero, as
/// `Plane::default()`.)
#[derive(Clone, Copy)]
#[repr(C, align(32))]
pub(crate) struct Fours<const V: usize> {
    /// The z and 1/w planes and the varyings', each as c, dx, dy: in this order (`repr(C)`,
    /// no padding between), a record's f64 values from byte 32 on. (First, and the struct
    /// aligned to 32 bytes, so that each lane group is one aligned 32-byte store and load:
    /// after four bytes of flags, a group straddled cache lines every other time.)
    pub z: [L; 3],
    pub w: [L; 3],
    pub var: [[L; 3]; V],
    /// The canonical vertices' snapped coordinates: x0, y0, x1, y1, x2, y2.
    pub xy: [[i32; 4]; 6],
    /// The pixel box: x0, y0, x1, y1.
    pub bbox: [[i32; 4]; 4],
    pub live: [bool; 4],
    pub front: [bool; 4],
}

impl<const V: usize> Fours<V> {
    /// Lane l's box.
    #[inline(always)]
    pub fn bbox_of(&self, l: usize) -> [i32; 4] {
        self.bbox.map(|b| b[l])
    }

    /// Lane l's record.
    #[inline(always)]
    pub fn record(&self, l: usize) -> TriRecord<V> {
        let at = |p: &[L; 3]| Plane { c: p[0][l], dx: p[1][l], dy: p[2][l] };
        let xy = |k: usize| [self.xy[2 * k][l], self.xy[2 * k + 1][l]];
        let var_w = std::array::from_fn(|k| at(&self.var[k]));
        TriRecord::new([xy(0), xy(1), xy(2)], self.bbox_of(l), self.front[l], at(&self.z), at(&self.w), var_w)
    }

    /// The drawn lanes' records, in lane order.
    #[cfg(test)]
    pub fn records(&self) -> Vec<TriRecord<V>> {
        (0..4).filter(|&l| self.live[l]).map(|l| self.record(l)).collect()
    }
}

/// The live lanes of `f` written over the kept records `slots` (one each, in lane order), as
/// `TriRecord::set_from` of `f.record(l)` writes them with `planes` planes, by transposing the
/// lanes in registers: each record's header (32 bytes) and its values from byte 32 on
/// (`Fours`' planes, four f64 a store) instead of one value at a time through the stack
/// (`record`). The last store may run up to 24 bytes past the first `planes` planes, into the
/// next plane, which the tiles do not read (`TriRecord::bytes_read`): never into another
/// cache line (a store of 32 bytes at a multiple of 32), nor past the record (asserted
/// below).
///
/// # Safety
/// The CPU has AVX2 and the features the AVX2 forms are compiled with (`isa::avx2_detected`),
/// and `slots` holds exactly as many records as `f` has live lanes.
#[cfg(all(target_arch = "x86_64", not(feature = "portable-lanes")))]
#[target_feature(enable = "avx2,bmi1,bmi2,lzcnt,popcnt")]
#[inline]
pub(crate) unsafe fn write_kept<const V: usize>(f: &Fours<V>, slots: &mut [TriRecord<V>], planes: usize) {
    use std::arch::x86_64::*;
    debug_assert_eq!(slots.len(), f.live.iter().filter(|&&l| l).count());
    debug_assert!(planes <= V);
    // Where each lane's record goes: the next slot, or (a lane not drawn) a scratch record.
    let mut scratch = std::mem::MaybeUninit::<TriRecord<V>>::uninit();
    let base = slots.as_mut_ptr() as *mut u8;
    let mut dst = [scratch.as_mut_ptr() as *mut u8; 4];
    let mut k = 0;
    for l in 0..4 {
        if f.live[l] {
            dst[l] = base.wrapping_add(k * std::mem::size_of::<TriRecord<V>>());
            k += 1;
        }
    }
    // The header: eight i32 columns (the coordinates, then the box as `TriRecord::new` packs
    // it, its u16s two to an i32), two 4 × 4 transposes. (Packed here in i32 lanes rather
    // than by a shared per-record function; the test compares the bytes with
    // `TriRecord::new`'s.)
    let b = &f.bbox;
    let lo: [i32; 4] = std::array::from_fn(|l| (b[0][l] | (f.front[l] as i32) << 15) | b[1][l] << 16);
    let hi: [i32; 4] = std::array::from_fn(|l| b[2][l] | b[3][l] << 16);
    let col = |c: &[i32; 4]| unsafe { _mm_loadu_si128(c.as_ptr() as *const __m128i) };
    let t4 = |c: [__m128i; 4]| {
        let (t0, t1) = (_mm_unpacklo_epi32(c[0], c[1]), _mm_unpacklo_epi32(c[2], c[3]));
        let (t2, t3) = (_mm_unpackhi_epi32(c[0], c[1]), _mm_unpackhi_epi32(c[2], c[3]));
        [_mm_unpacklo_epi64(t0, t1), _mm_unpackhi_epi64(t0, t1), _mm_unpacklo_epi64(t2, t3), _mm_unpackhi_epi64(t2, t3)]
    };
    let h0 = t4([col(&f.xy[0]), col(&f.xy[1]), col(&f.xy[2]), col(&f.xy[3])]);
    let h1 = t4([col(&f.xy[4]), col(&f.xy[5]), col(&lo), col(&hi)]);
    for l in 0..4 {
        // SAFETY: dst[l] is a record's start (a slot or the scratch), 64-byte aligned.
        unsafe {
            _mm_store_si128(dst[l] as *mut __m128i, h0[l]);
            _mm_store_si128(dst[l].add(16) as *mut __m128i, h1[l]);
        }
    }
    // The planes: `6 + 3·planes` f64 columns from `f.z` on, four at a time.
    let n = 6 + 3 * planes;
    let cols = &f.z as *const L;
    const { assert!(std::mem::offset_of!(Fours<V>, w) == std::mem::offset_of!(Fours<V>, z) + 3 * 32) };
    const { assert!(std::mem::offset_of!(Fours<V>, var) == std::mem::offset_of!(Fours<V>, w) + 3 * 32) };
    const { assert!(std::mem::offset_of!(TriRecord<V>, z) == 32) };
    // The last store's end, 32 + 8n rounded up to 32 bytes, stays inside the record.
    const { assert!(32 + 8 * (6 + 3 * V).div_ceil(4) * 4 <= std::mem::size_of::<TriRecord<V>>()) };
    let load = |i: usize| {
        if i < n {
            // SAFETY: column i < 6 + 3V of `f`'s z, w and var, contiguous (asserted above).
            unsafe { _mm256_loadu_pd(cols.add(i) as *const f64) }
        } else {
            _mm256_setzero_pd()
        }
    };
    for g in 0..(6 + 3 * V).div_ceil(4) {
        if 4 * g >= n {
            break;
        }
        let (a, b, c, d) = (load(4 * g), load(4 * g + 1), load(4 * g + 2), load(4 * g + 3));
        let (t0, t1) = (_mm256_unpacklo_pd(a, b), _mm256_unpackhi_pd(a, b));
        let (t2, t3) = (_mm256_unpacklo_pd(c, d), _mm256_unpackhi_pd(c, d));
        let r = [
            _mm256_permute2f128_pd::<0x20>(t0, t2),
            _mm256_permute2f128_pd::<0x20>(t1, t3),
            _mm256_permute2f128_pd::<0x31>(t0, t2),
            _mm256_permute2f128_pd::<0x31>(t1, t3),
        ];
        for l in 0..4 {
            // SAFETY: inside the record (asserted above), 32-byte aligned.
            unsafe { _mm256_store_pd(dst[l].add(32 + 32 * g) as *mut f64, r[l]) };
        }
    }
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
    if isa.is_avx512() {
        // SAFETY: an `Isa` says AVX-512 only where the CPU has it.
        return unsafe { assemble_fours_avx512(vs, vertices, idx, first_no, state, clamp, read, out) };
    }
    #[cfg(target_arch = "x86_64")]
    if isa.is_avx2() {
        // SAFETY: an `Isa` says AVX2 only where the CPU has it.
        return unsafe { assemble_fours_avx2(vs, vertices, idx, first_no, state, clamp, read, out) };
    }
    let _ = isa;
    assemble_fours_baseline(vs, vertices, idx, first_no, state, clamp, read, out)
}

macro_rules! assemble_fours_for {
    ($avx2:literal, $(#[$attr:meta])* $name:ident) => {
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
            assemble_fours_body(vs, vertices, idx, first_no, state, clamp, read, $avx2, out)
        }
    };
}

assemble_fours_for!(
    false,
    #[inline(never)]
    assemble_fours_baseline
);
assemble_fours_for!(
    true,
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,bmi1,bmi2,lzcnt,popcnt")]
    #[inline(never)]
    assemble_fours_avx2
);
assemble_fours_for!(
    true,
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,bmi1,bmi2,lzcnt,popcnt,avx512f,avx512vl,avx512bw,avx512dq,avx512cd")]
    #[inline(never)]
    assemble_fours_avx512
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
    avx2: bool,
    out: &mut Assembled<V>,
) -> usize {
    let mut bad = 0;
    for (q, four) in idx.chunks_exact(12).enumerate() {
        // (An array literal of the twelve calls, in order: `array::from_fn` here was a call,
        // not inlined, and a loop into an array first filled with the first vertex's copies
        // stored each slot twice.)
        let sh = |k: usize| vs.shade(&vertices[four[k] as usize]);
        let o = [[sh(0), sh(1), sh(2)], [sh(3), sh(4), sh(5)], [sh(6), sh(7), sh(8)], [sh(9), sh(10), sh(11)]];
        let st = state;
        // (`setup4`'s picks chosen here, by the flag the two compiled copies pass.)
        let sink = &mut Pushed { out: &mut *out, avx2 };
        let taken = if avx2 {
            setup4::<V, true>(&o, &st.viewport, st.cull, st.front_face, clamp, VS::FLAT, read, sink)
        } else {
            setup4::<V, false>(&o, &st.viewport, st.cull, st.front_face, clamp, VS::FLAT, read, sink)
        };
        if taken {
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
    use crate::raster::fast::setup::{setup_triangle, to_window};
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

    /// The record's bits, its planes of the varyings not in `read` left out.
    fn bits<const V: usize>(r: &TriRecord<V>, read: u64) -> Vec<u64> {
        let mut v: Vec<u64> = r.xy.iter().flatten().map(|&c| c as u64).collect();
        v.extend(r.bbox().iter().map(|&c| c as u64));
        v.push(r.front() as u64);
        let var = r.var_w.iter().enumerate().filter(|&(k, _)| read & (1 << k) != 0).map(|(_, p)| p);
        for p in std::iter::once(&r.z).chain(std::iter::once(&r.inv_w)).chain(var) {
            v.extend([p.c.to_bits(), p.dx.to_bits(), p.dy.to_bits()]);
        }
        v
    }

    /// The records handed over, each four also written over kept slots (`written_over_kept`).
    struct Collect {
        records: Vec<TriRecord<4>>,
        read: u64,
        case: usize,
    }

    impl FourSink<4> for Collect {
        fn take(&mut self, f: &Fours<4>) {
            let r = f.records();
            assert!(!r.is_empty(), "case {}: handed over, no lane drawn", self.case);
            written_over_kept(f, self.read, self.case);
            self.records.extend(r);
        }
    }

    /// `write_kept` over kept slots (filled with a pattern) gives what `set_from` of each
    /// live lane's record gives: the same bytes up to the planes read, and past them the same
    /// bytes but for what the last 32-byte store covers.
    fn written_over_kept<const V: usize>(f: &Fours<V>, read: u64, case: usize) {
        // (The portable build has no `write_kept`; a CPU without AVX2 skips it.)
        #[cfg(not(all(target_arch = "x86_64", not(feature = "portable-lanes"))))]
        let _ = (f, read, case);
        #[cfg(all(target_arch = "x86_64", not(feature = "portable-lanes")))]
        if crate::raster::isa::avx2_detected() {
            let planes = TriRecord::<V>::planes_read(read);
            let want: Vec<TriRecord<V>> = f.records();
            let kept = |i: usize| {
                let p = Plane { c: -(i as f64), dx: f64::NAN, dy: 1e300 };
                TriRecord::new([[i as i32, 7], [-9, 3], [1, 1 << 30]], [1, 2, 3, 4], true, p, p, [p; V])
            };
            let mut by_set = Vec::new();
            for (i, r) in want.iter().enumerate() {
                let mut slot = kept(i);
                slot.set_from(r, planes);
                by_set.push(slot);
            }
            let mut by_lanes: Vec<TriRecord<V>> = (0..want.len()).map(kept).collect();
            // SAFETY: AVX2 (and the features the AVX2 forms are compiled with) was detected, and
            // there is one slot for each live lane.
            unsafe { write_kept(f, &mut by_lanes, planes) };
            // The record's bytes up to its last plane (the padding after it is not data).
            let data = TriRecord::<V>::PLANES_AT + V * std::mem::size_of::<Plane>();
            let bytes = |r: &TriRecord<V>| -> Vec<u8> {
                // SAFETY: the first `data` bytes of a record are its fields, with no padding
                // between them (`repr(C)`: i32s, u16s, then f64s from byte 32).
                unsafe { std::slice::from_raw_parts(r as *const _ as *const u8, data) }.to_vec()
            };
            let end = TriRecord::<V>::bytes_read(read);
            for (a, b) in by_lanes.iter().zip(&by_set) {
                let (a, b) = (bytes(a), bytes(b));
                assert_eq!(a[..end], b[..end], "case {case}: the bytes read");
                // Past them, at most the rest of the last 32-byte store differs.
                let stored = end.next_multiple_of(32);
                assert_eq!(a[stored.min(data)..], b[stored.min(data)..], "case {case}: past the last store");
            }
        }
    }

    /// Whether `setup4`'s AVX2 copy may run in this test: everywhere in the portable form
    /// (plain Rust), on x86-64 only where the CPU has AVX2 (`pick_avx2`'s blends).
    fn avx2_copy_runs_here() -> bool {
        cfg!(any(not(target_arch = "x86_64"), feature = "portable-lanes")) || crate::raster::isa::Isa::avx2().is_some()
    }

    /// The varyings' lanes for other counts than `lanes_are_the_scalar_setup`'s four: fewer
    /// than four (each varying gathered lane by lane), and 6, 9 and 15 (four at a time by
    /// `rows4`, the last group overlapping the one before), with every read mask's kind —
    /// all, none, single varyings in the last group, random — give the one-triangle path's
    /// records, bit for bit, in every copy the CPU runs (the baseline's, the AVX2 source's,
    /// and that source compiled for AVX-512).
    #[test]
    fn lanes_take_every_varying_count() {
        fn check<const V: usize>(seed: u64) -> usize {
            struct Sink<const V: usize>(Vec<TriRecord<V>>);
            impl<const V: usize> FourSink<V> for Sink<V> {
                fn take(&mut self, f: &Fours<V>) {
                    self.0.extend(f.records());
                }
            }
            let mut s = seed;
            let mut rnd = move || {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                (s >> 11) as f64 / (1u64 << 53) as f64
            };
            let vp = Viewport { x: 0.0, y: 0.0, width: 640.0, height: 360.0 };
            let clamp = [0, 0, 640, 360];
            let mut drawn = 0;
            for case in 0..600 {
                let all = (1u64 << V) - 1;
                let read = [all, 0, 1 << (V - 1), (1 << (V - 1)) | 1, (rnd() * all as f64) as u64][case % 5];
                let flat = if case % 3 == 0 { 1 << (V / 2) } else { 0 };
                let o: [[VsOut<V>; 3]; 4] = std::array::from_fn(|_| {
                    let (cx, cy, w) = (rnd() * 1.8 - 0.9, rnd() * 1.8 - 0.9, 0.5 + rnd() * 2.0);
                    std::array::from_fn(|_| VsOut {
                        position: [
                            ((cx + (rnd() - 0.5) * 0.1) * w) as f32,
                            ((cy + (rnd() - 0.5) * 0.1) * w) as f32,
                            ((rnd() * 2.0 - 1.0) * w) as f32,
                            w as f32,
                        ],
                        varyings: std::array::from_fn(|_| (rnd() * 4.0 - 2.0) as f32),
                    })
                });
                let want: Vec<_> =
                    o.iter().filter_map(|t| scalar(t, &vp, CullFace::None, FrontFace::Ccw, clamp, flat)).collect();
                drawn += want.len();
                // The baseline's copy, the AVX2 source's, and that source compiled for AVX-512.
                for copy in 0..3 {
                    let mut got = Sink(Vec::new());
                    let (cull, ff) = (CullFace::None, FrontFace::Ccw);
                    let ok = match copy {
                        0 => setup4::<V, false>(&o, &vp, cull, ff, clamp, flat, read, &mut got),
                        1 if avx2_copy_runs_here() => setup4::<V, true>(&o, &vp, cull, ff, clamp, flat, read, &mut got),
                        #[cfg(all(target_arch = "x86_64", not(feature = "portable-lanes")))]
                        2 if crate::raster::isa::Isa::avx512().is_some() => {
                            #[target_feature(
                                enable = "avx2,bmi1,bmi2,lzcnt,popcnt,avx512f,avx512vl,avx512bw,avx512dq,avx512cd"
                            )]
                            fn setup4_avx512<const V: usize>(
                                o: &[[VsOut<V>; 3]; 4],
                                vp: &Viewport,
                                clamp: [i64; 4],
                                flat: u64,
                                read: u64,
                                sink: &mut impl FourSink<V>,
                            ) -> bool {
                                setup4::<V, true>(o, vp, CullFace::None, FrontFace::Ccw, clamp, flat, read, sink)
                            }
                            // SAFETY: the CPU has AVX-512 and the AVX2 set (`Isa::avx512`).
                            unsafe { setup4_avx512(&o, &vp, clamp, flat, read, &mut got) }
                        }
                        _ => continue,
                    };
                    assert!(ok, "V = {V}, case {case}: refused");
                    assert_eq!(got.0.len(), want.len(), "V = {V}, case {case}: records");
                    for (g, w) in got.0.iter().zip(&want) {
                        assert_eq!(bits(g, read), bits(w, read), "V = {V}, case {case}, copy {copy}");
                    }
                }
            }
            drawn
        }
        for drawn in [check::<1>(1), check::<3>(2), check::<6>(3), check::<9>(4), check::<15>(5)] {
            assert!(drawn > 2000, "{drawn} drawn");
        }
    }

    /// Every lane's record is the one-triangle path's, bit for bit, over random small, large,
    /// degenerate, culled, off-screen and near-limit triangles in every cull mode, with every
    /// varying read or some (and the batches the lanes refuse are refused without a record
    /// pushed). Some cases have a viewport of 260,000 × 140,000 pixels: vertices on both
    /// sides of the lanes' ±2^17-pixel limit, and doubled areas up to ~2^50; some have large
    /// triangles in one of 4,000,000² (past the limit: the lanes must refuse them).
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
        let (mut huge_drawn, mut huge_refused, mut giant_refused) = (0, 0, 0);
        for case in 0..8000 {
            let vp = Viewport { x: (case % 3) as f64 * 7.25, y: 0.0, width: 1280.0, height: 720.0 };
            let cull = [CullFace::None, CullFace::Back, CullFace::Front, CullFace::FrontAndBack][case % 4];
            let ff = if case % 5 == 0 { FrontFace::Cw } else { FrontFace::Ccw };
            let clamp = if case % 7 == 0 { [100, 50, 900, 600] } else { [0, 0, 1280, 720] };
            let flat = [0u64, 0b10, 0b1001][case % 3];
            let read = [u64::MAX, 0b11, 0b1010, 0b1][case % 4];
            let kind = case % 7;
            let huge = case % 11 == 3 && kind != 6;
            // Triangles of ~800,000 pixels near the centre of a viewport of 4,000,000² pixels,
            // over the target's corner: the lanes must refuse them (their doubled areas, ~2^55,
            // are not exact in f64), as their vertices are past ±2^17 pixels.
            let giant = case % 11 == 8 && kind != 6;
            let (vp, clamp) = if huge {
                (Viewport { x: -100_000.0, y: -70_000.0, width: 260_000.0, height: 140_000.0 }, [0, 0, 16_384, 16_384])
            } else if giant {
                (Viewport { x: -2e6, y: -2e6, width: 4e6, height: 4e6 }, [0, 0, 16_384, 16_384])
            } else {
                (vp, clamp)
            };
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
                let size = if giant { 0.4 } else { [0.01, 0.2, 2.0, 1e-6, 0.003, 0.01][kind] };
                let (cx, cy) = if giant {
                    (rnd() * 0.3 - 0.15, rnd() * 0.3 - 0.15)
                } else {
                    (rnd() * 2.2 - 1.1, rnd() * 2.2 - 1.1)
                };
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
            let mut got = Collect { records: Vec::new(), read, case };
            let ok = if avx2_copy_runs_here() {
                setup4::<4, true>(&o, &vp, cull, ff, clamp, flat, read, &mut got)
            } else {
                setup4::<4, false>(&o, &vp, cull, ff, clamp, flat, read, &mut got)
            };
            let got = got.records;
            // The baseline's gathered picks give the same records.
            let mut gathered = Collect { records: Vec::new(), read, case };
            assert_eq!(setup4::<4, false>(&o, &vp, cull, ff, clamp, flat, read, &mut gathered), ok);
            let gathered = gathered.records;
            assert_eq!(gathered.len(), got.len(), "case {case}: records");
            for (g, a) in gathered.iter().zip(&got) {
                assert_eq!(bits(g, read), bits(a, read), "case {case}");
            }
            if !ok {
                assert!(got.is_empty(), "case {case}: refused after handing lanes over");
                refused += 1;
                huge_refused += huge as usize;
                giant_refused += giant as usize;
                continue;
            }
            taken += 1;
            huge_drawn += huge as usize;
            let want: Vec<_> = o.iter().filter_map(|t| scalar(t, &vp, cull, ff, clamp, flat)).collect();
            drawn += want.len();
            assert_eq!(got.len(), want.len(), "case {case}: records");
            for (g, w) in got.iter().zip(&want) {
                assert_eq!(bits(g, read), bits(w, read), "case {case}");
            }
        }
        // The cases exercise both sides.
        assert!(taken > 2000 && refused > 600 && drawn > 2000, "{taken} taken, {refused} refused, {drawn} drawn");
        assert!(huge_drawn > 100 && huge_refused > 100, "huge viewport: {huge_drawn} taken, {huge_refused} refused");
        assert!(giant_refused > 400, "giant triangles: {giant_refused} refused");
    }
}
