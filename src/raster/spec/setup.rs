//! Vertex and triangle rules of the specification engine: the perspective divide and viewport
//! transform, snapping, facing and culling, the canonical vertex order, the edge functions with
//! the top-left tie rule, the attribute planes and polygon offset (docs/raster.md
//! §Primitives, §Coverage, §Attributes). Each rule is one function named as GL names it; the
//! fast engine (`raster::fast`) computes the same values by other means, and
//! `tests/raster_equivalence.rs` holds the two to the same bytes.

use crate::raster::clip::ClipVert;
use crate::raster::state::{CullFace, FrontFace, PolygonOffset, Viewport};
use crate::raster::window::{HALF, MAX_WINDOW, Plane, SUB, WinVert};

/// The perspective divide and viewport transform (GL 4.6 §13.8.1, depth range [0, 1]):
/// x_w = (x/w + 1)·width/2 + x_vp, likewise y; z_w = z/w · ½ + ½. The varyings are divided by
/// w too (the numerators of the perspective-correct formula, `interpolate`). None for w ≤ 0 or
/// a result that is not finite or lies beyond `MAX_WINDOW` (only a polygon through the eye, or
/// a viewport far off the target, gets there; the polygon is then dropped).
pub fn to_window<const V: usize>(c: &ClipVert<V>, vp: &Viewport) -> Option<WinVert<V>> {
    let w = c.pos[3];
    if !(w > 0.0) {
        return None;
    }
    let inv_w = 1.0 / w;
    let ndc = [c.pos[0] * inv_w, c.pos[1] * inv_w, c.pos[2] * inv_w];
    let xw = (ndc[0] + 1.0) * 0.5 * vp.width + vp.x;
    let yw = (ndc[1] + 1.0) * 0.5 * vp.height + vp.y;
    let zw = 0.5 * ndc[2] + 0.5;
    if !(xw.abs() < MAX_WINDOW && yw.abs() < MAX_WINDOW && zw.is_finite() && inv_w.is_finite()) {
        return None;
    }
    Some(WinVert { x: snap(xw), y: snap(yw), z: zw, inv_w, var_w: c.var.map(|f| f * inv_w) })
}

/// Sub-pixel snapping (GL 4.6 §14.6 leaves the precision to the implementation; prtref takes
/// 8 bits, as D3D10+ and llvmpipe do): a window coordinate in 1/256 pixels, rounded to the
/// nearest, ties to even.
pub fn snap(xw: f64) -> i64 {
    (xw * SUB as f64).round_ties_even() as i64
}

/// Twice the signed area of a triangle of snapped vertices (sub-pixels², y up, so a
/// counter-clockwise triangle is positive), exact.
pub fn area2(v: [[i64; 2]; 3]) -> i128 {
    let [a, b, c] = v.map(|p| p.map(|x| x as i128));
    (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1])
}

/// Facing and culling (GL 4.6 §14.6.1): a polygon is front-facing when its signed area has
/// the sign glFrontFace names (positive for CCW); one of zero area is always culled. Returns
/// the facing of a polygon that is drawn, None for a culled one. (The fast engine decides by
/// this function too.)
#[inline]
pub fn cull(area2: i128, cull: CullFace, front_face: FrontFace) -> Option<bool> {
    if area2 == 0 {
        return None;
    }
    let front = (area2 > 0) == (front_face == FrontFace::Ccw);
    let culled = match cull {
        CullFace::None => false,
        CullFace::Front => front,
        CullFace::Back => !front,
        CullFace::FrontAndBack => true,
    };
    (!culled).then_some(front)
}

/// The canonical vertex order (prtref's choice; GL leaves setup order open): counter-
/// clockwise, then rotated to start at the lowest vertex (least y, then least x). The planes
/// are set up from vertex 0 of this order, so neither a triangle's winding nor its first
/// vertex changes a bit of what it draws. Entry k is the submission index of vertex k.
pub fn canonical_order(v: [[i64; 2]; 3]) -> [usize; 3] {
    let ccw = if area2(v) < 0 { [0, 2, 1] } else { [0, 1, 2] };
    let first = (0..3).min_by_key(|&k| (v[ccw[k]][1], v[ccw[k]][0])).expect("three vertices");
    [ccw[first], ccw[(first + 1) % 3], ccw[(first + 2) % 3]]
}

/// The edge function of the directed edge p → q at s (GL 4.6 §14.6.1's half-plane test, in
/// exact integers of sub-pixels): positive where s lies left of the edge, which is inside a
/// counter-clockwise triangle.
pub fn edge(p: [i64; 2], q: [i64; 2], s: [i64; 2]) -> i128 {
    let d = |a: i64, b: i64| b as i128 - a as i128;
    d(p[0], q[0]) * d(p[1], s[1]) - d(p[1], q[1]) * d(p[0], s[0])
}

/// The tie rule for a sample exactly on an edge (GL 4.6 §14.6.1 asks for one that gives a
/// shared edge's samples to exactly one of its triangles; prtref takes the top-left rule in
/// GL's y-up window): the edge (dx, dy) of a counter-clockwise triangle owns its samples when
/// it is a left edge (it runs downwards) or a top edge (horizontal, running right to left).
pub fn is_top_left(dx: i64, dy: i64) -> bool {
    dy < 0 || (dy == 0 && dx < 0)
}

/// Whether the pixel centre of (x, y) — (x + ½, y + ½), GL's sample point without
/// multisampling — is inside the counter-clockwise triangle `v`: on the inner side of every
/// edge, or exactly on an edge that owns it (`is_top_left`).
pub fn covers(v: &[[i64; 2]; 3], x: i64, y: i64) -> bool {
    let s = pixel_centre(x, y);
    (0..3).all(|i| {
        let (p, q) = (v[i], v[(i + 1) % 3]);
        let e = edge(p, q, s);
        e > 0 || (e == 0 && is_top_left(q[0] - p[0], q[1] - p[1]))
    })
}

/// The centre of pixel (x, y) in sub-pixels.
pub fn pixel_centre(x: i64, y: i64) -> [i64; 2] {
    [x * SUB + HALF, y * SUB + HALF]
}

/// The pixels whose centres lie in the snapped vertices' bounding box, [x0, x1) × [y0, y1)
/// as [x0, y0, x1, y1], cut to `clamp` (the target and the scissor box). Every covered pixel
/// is in it; it decides nothing but which pixels `covers` is asked about.
pub fn pixel_box(v: &[[i64; 2]; 3], clamp: [i64; 4]) -> [i64; 4] {
    // The first pixel whose centre is at or past lo, and one past the last at or before hi.
    let first = |lo: i64| (lo - HALF + SUB - 1).div_euclid(SUB);
    let end = |hi: i64| (hi - HALF).div_euclid(SUB) + 1;
    let (xs, ys) = (v.map(|p| p[0]), v.map(|p| p[1]));
    let min = |a: [i64; 3]| a[0].min(a[1]).min(a[2]);
    let max = |a: [i64; 3]| a[0].max(a[1]).max(a[2]);
    [first(min(xs)).max(clamp[0]), first(min(ys)).max(clamp[1]), end(max(xs)).min(clamp[2]), end(max(ys)).min(clamp[3])]
}

/// A triangle ready to rasterize: its vertices in canonical order (counter-clockwise), its
/// facing, and the planes of window depth, 1/w and each varying's f/w over pixel offsets
/// from vertex 0.
#[derive(Clone, Copy, Debug)]
pub struct Triangle<const V: usize> {
    pub xy: [[i64; 2]; 3],
    pub origin: [f64; 2],
    pub front: bool,
    pub z: Plane,
    pub inv_w: Plane,
    pub var_w: [Plane; V],
}

/// Sets up a triangle that is drawn (its facing decided by the caller, `cull`): the canonical
/// order, and the planes through its vertices' window depth (with polygon offset), 1/w and
/// varyings / w. None for zero area.
pub fn setup<const V: usize>(v: [&WinVert<V>; 3], front: bool, offset: Option<PolygonOffset>) -> Option<Triangle<V>> {
    let xy = v.map(|p| [p.x, p.y]);
    let area = area2(xy).unsigned_abs();
    if area == 0 {
        return None;
    }
    let order = canonical_order(xy);
    let v = order.map(|k| v[k]);
    let plane = |f: &dyn Fn(&WinVert<V>) -> f64| plane(v, area as f64, [f(v[0]), f(v[1]), f(v[2])]);
    let mut z = plane(&|p| p.z);
    if let Some(o) = offset {
        z.c += polygon_offset(&z, v.map(|p| p.z), o);
    }
    Some(Triangle {
        xy: v.map(|p| [p.x, p.y]),
        origin: pixels(v[0].x, v[0].y),
        front,
        z,
        inv_w: plane(&|p| p.inv_w),
        var_w: std::array::from_fn(|k| plane(&|p| p.var_w[k])),
    })
}

/// A snapped point in pixels (exact: a multiple of 1/256 far below 2^53).
pub fn pixels(x: i64, y: i64) -> [f64; 2] {
    [x as f64 / SUB as f64, y as f64 / SUB as f64]
}

/// The plane f(rx, ry) = c + dx·rx + dy·ry through the values f at the canonical vertices
/// `v` (rx, ry: pixels from vertex 0), by Cramer's rule over the edges from vertex 0; `area`
/// is twice the area in sub-pixels². The operations and their order are part of the rule
/// (every engine, and a port that wants the same bits, computes exactly these): with
/// (x_k, y_k) = vertex k − vertex 0 in pixels and d_k = f_k − f_0,
/// dx = (d1·y2 − d2·y1) · (256² / area), dy = (d2·x1 − d1·x2) · (256² / area), c = f_0.
pub fn plane<const V: usize>(v: [&WinVert<V>; 3], area: f64, f: [f64; 3]) -> Plane {
    let s = SUB as f64;
    let (x1, y1) = ((v[1].x - v[0].x) as f64 / s, (v[1].y - v[0].y) as f64 / s);
    let (x2, y2) = ((v[2].x - v[0].x) as f64 / s, (v[2].y - v[0].y) as f64 / s);
    let inv_area = (s * s) / area;
    let (d1, d2) = (f[1] - f[0], f[2] - f[0]);
    Plane { c: f[0], dx: (d1 * y2 - d2 * y1) * inv_area, dy: (d2 * x1 - d1 * x2) * inv_area }
}

/// Polygon offset (GL 4.6 §14.6.5): o = m·factor + r·units, m = max(|∂z/∂x|, |∂z/∂y|) of the
/// depth plane, r the depth buffer's minimum resolvable difference at the primitive's
/// largest |z| (`offset_unit`).
pub fn polygon_offset(z: &Plane, zs: [f64; 3], o: PolygonOffset) -> f64 {
    let m = z.dx.abs().max(z.dy.abs());
    m * o.factor as f64 + offset_unit(zs.iter().map(|z| z.abs()).fold(0.0, f64::max)) * o.units as f64
}

/// r for a 32-bit float depth buffer (GL 4.6 §14.6.5): 2^(e − 23), e the exponent of the
/// largest |z| as f32 (z = m·2^e, 1 ≤ m < 2); zero and subnormals take e = −126.
pub fn offset_unit(max_abs_z: f64) -> f64 {
    let z = max_abs_z as f32;
    let e = if z < f32::MIN_POSITIVE { -126 } else { ((z.to_bits() >> 23) & 0xff) as i32 - 127 };
    2f64.powi(e - 23)
}
