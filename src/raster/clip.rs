//! Homogeneous clipping (GL 4.6 §13.7): triangles are clipped as polygons in clip space against
//! the six planes −w ≤ x, y, z ≤ w (Sutherland–Hodgman), varyings interpolated linearly in clip
//! space, which is exact for them. There is no guard band: whatever crosses a plane is cut.
//!
//! Why the interpolation always runs from the inside vertex to the outside one: two triangles
//! sharing an edge that crosses a plane then compute the same new vertex bit for bit, so the
//! clipped edge stays shared and the pair stays watertight.

use super::shader::VsOut;
use crate::math::dd::DoubleDouble;

/// A vertex in clip space with its varyings, in f64.
#[derive(Clone, Copy, Debug)]
pub struct ClipVert<const V: usize> {
    pub pos: [f64; 4],
    pub var: [f64; V],
}

/// Whether a vertex shader's clip position has no NaN or infinity; a primitive with one that
/// has is dropped (GL leaves its result undefined). All four are tested without an early exit:
/// almost every vertex is finite, and a branch per coordinate costs more than the test.
#[inline(always)]
pub fn finite_position<const V: usize>(o: &VsOut<V>) -> bool {
    o.position.iter().fold(true, |all, c| all & c.is_finite())
}

/// A vertex shader's output widened to f64 for clipping (exactly: every f32 is an f64).
#[inline(always)]
pub fn to_clip<const V: usize>(o: &VsOut<V>) -> ClipVert<V> {
    ClipVert { pos: o.position.map(|c| c as f64), var: o.varyings.map(|c| c as f64) }
}

/// Clip-plane distances d ≥ 0 inside, in the fixed order x ≥ −w, x ≤ w, y ≥ −w, y ≤ w,
/// z ≥ −w, z ≤ w.
#[inline]
pub fn plane_dist(p: &[f64; 4], plane: usize) -> f64 {
    match plane {
        0 => p[3] + p[0],
        1 => p[3] - p[0],
        2 => p[3] + p[1],
        3 => p[3] - p[1],
        4 => p[3] + p[2],
        _ => p[3] - p[2],
    }
}

/// Bit k set: the point is outside plane k (`plane_dist` < 0), the six distances written out
/// in lane order and the bits gathered without branches.
#[inline]
pub fn outcode(p: &[f64; 4]) -> u8 {
    let w = p[3];
    let d = [w + p[0], w - p[0], w + p[1], w - p[1], w + p[2], w - p[2]];
    let mut c = 0;
    for (k, d) in d.iter().enumerate() {
        c |= ((*d < 0.0) as u8) << k;
    }
    c
}

/// `outcode` of a vertex shader's f32 clip position (as f64, as `to_clip` widens it), in four
/// f32 lanes: w + (x, y, z) and w − (x, y, z) rounded to f32 have the sign and the zeroness of
/// the exact sums (rounding never changes a sign, an f32 sum is zero only when exact, and
/// overflow keeps the sign), as their f64 forms do, so `< 0` says the same for every finite
/// input (non-finite positions never get here: assembly drops them first).
#[inline(always)]
pub fn outcode_f32(p: &[f32; 4]) -> u8 {
    use super::lanes::F32x4;
    let (v, w) = (F32x4::new(*p), F32x4::splat(p[3]));
    let zero = F32x4::splat(0.0);
    // Bits 0–2: x, y, z below −w; the fourth lane (w ± w) is masked off.
    let (low, high) = ((w + v).lt(zero).bits() & 7, (w - v).lt(zero).bits() & 7);
    // Plane 2i is x_i ≥ −w, plane 2i + 1 is x_i ≤ w: the three bits spread to even places.
    const SPREAD: [u8; 8] = [0, 1, 4, 5, 16, 17, 20, 21];
    SPREAD[low as usize] | SPREAD[high as usize] << 1
}

/// Sutherland–Hodgman's output never exceeds the input's size plus one per plane.
pub const MAX_POLY: usize = 9;

/// A small fixed-capacity polygon.
#[derive(Clone, Copy)]
pub struct Poly<const V: usize> {
    pub v: [ClipVert<V>; MAX_POLY],
    pub n: usize,
}

/// The plane distance in double-double: the exact sum or difference of two f64.
#[inline]
fn plane_dist_dd(p: &[f64; 4], plane: usize) -> DoubleDouble {
    let c = p[plane / 2];
    if plane % 2 == 0 { DoubleDouble::sum(p[3], c) } else { DoubleDouble::sum(p[3], -c) }
}

/// The intersection of segment inside→outside with `plane`. The parameter and the position
/// are computed in double-double: with clip coordinates of 1e20 the f64 parameter alone would
/// be off by 1e-17 and the point by whole units. The coordinate the plane fixes is then set
/// exactly on it (x = ±w, …), so clipped edges land exactly on the viewport's boundary.
#[inline]
fn lerp_from_inside<const V: usize>(inside: &ClipVert<V>, outside: &ClipVert<V>, plane: usize) -> ClipVert<V> {
    let di = plane_dist_dd(&inside.pos, plane);
    let dout = plane_dist_dd(&outside.pos, plane);
    let t = di / (di - dout);
    let mut r = *inside;
    for k in 0..4 {
        let d = DoubleDouble::sum(outside.pos[k], -inside.pos[k]);
        r.pos[k] = (DoubleDouble::from(inside.pos[k]) + t * d).to_f64();
    }
    let c = plane / 2;
    r.pos[c] = if plane % 2 == 0 { -r.pos[3] } else { r.pos[3] };
    let tf = t.to_f64();
    for k in 0..V {
        r.var[k] = inside.var[k] + tf * (outside.var[k] - inside.var[k]);
    }
    r
}

/// Clips a triangle against the planes set in `mask` (from the vertices' outcodes). Returns
/// the convex polygon left, with 0 vertices when nothing remains.
pub fn clip_triangle<const V: usize>(tri: [ClipVert<V>; 3], mask: u8) -> Poly<V> {
    let mut cur = Poly { v: [tri[0]; MAX_POLY], n: 3 };
    cur.v[1] = tri[1];
    cur.v[2] = tri[2];
    for plane in 0..6 {
        if mask & (1 << plane) == 0 {
            continue;
        }
        let mut out = Poly { v: cur.v, n: 0 };
        for i in 0..cur.n {
            let a = cur.v[i];
            let b = cur.v[(i + 1) % cur.n];
            let da = plane_dist(&a.pos, plane);
            let db = plane_dist(&b.pos, plane);
            let (ain, bin) = (da >= 0.0, db >= 0.0);
            if ain {
                out.v[out.n] = a;
                out.n += 1;
            }
            if ain != bin {
                out.v[out.n] = if ain { lerp_from_inside(&a, &b, plane) } else { lerp_from_inside(&b, &a, plane) };
                out.n += 1;
            }
        }
        cur = out;
        if cur.n < 3 {
            cur.n = 0;
            return cur;
        }
    }
    cur
}

/// Clips a segment against the planes in `mask` (Liang–Barsky), keeping endpoint order.
/// Returns None when nothing remains.
pub fn clip_line<const V: usize>(a: ClipVert<V>, b: ClipVert<V>, mask: u8) -> Option<(ClipVert<V>, ClipVert<V>)> {
    let (mut a, mut b) = (a, b);
    for plane in 0..6 {
        if mask & (1 << plane) == 0 {
            continue;
        }
        let da = plane_dist(&a.pos, plane);
        let db = plane_dist(&b.pos, plane);
        match (da >= 0.0, db >= 0.0) {
            (true, true) => {}
            (false, false) => return None,
            (true, false) => b = lerp_from_inside(&a, &b, plane),
            (false, true) => a = lerp_from_inside(&b, &a, plane),
        }
    }
    Some((a, b))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The f32 lanes' outcode is the f64 one on every finite position: all 4-tuples of
    /// values at the edges (zeros of both signs, the smallest subnormal, neighbours of 1, the
    /// largest finite), then random bit patterns.
    #[test]
    fn f32_outcode_is_the_f64_outcode() {
        let m = f32::from_bits(1);
        let one_up = f32::from_bits(1.0f32.to_bits() + 1);
        let edge = [0.0, -0.0, m, -m, 1.0, -1.0, one_up, -one_up, 0.5, -2.0, f32::MAX, -f32::MAX, 1e-30, -3e38];
        let check = |p: [f32; 4]| {
            assert_eq!(outcode_f32(&p), outcode(&p.map(|c| c as f64)), "{p:?}");
        };
        for a in edge {
            for b in edge {
                for c in edge {
                    for d in edge {
                        check([a, b, c, d]);
                    }
                }
            }
        }
        // Random bit patterns, and coordinates within two ulps of ±w (where w ± x cancels).
        let mut rng = crate::test_rng::XorShift::new(0x000c_0de5);
        let mut n = 0;
        while n < 200_000 {
            let w = f32::from_bits(rng.next_u64() as u32);
            let mut near = || {
                let sign = if rng.next_u64() & 1 == 0 { 1.0 } else { -1.0 };
                f32::from_bits((w.abs().to_bits() as i64 + rng.below(5) - 2).max(0) as u32) * sign
            };
            let close = [near(), near(), near(), w];
            let random: [f32; 4] = std::array::from_fn(|_| f32::from_bits(rng.next_u64() as u32));
            for p in [close, random] {
                if p.iter().all(|c| c.is_finite()) {
                    check(p);
                    n += 1;
                }
            }
        }
    }
}
