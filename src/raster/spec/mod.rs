//! The specification engine: the rasterizer's rules, written to be read (docs/raster.md).
//!
//! Scalar, on one thread, one primitive at a time in API order, one fragment at a time over
//! the whole target: vertex shading → primitive assembly → clipping (`clip`, shared) →
//! divide, viewport, snap (`setup::to_window`) → facing and culling (`setup::cull`) →
//! canonical order and planes (`setup::setup`) → for each 2×2 quad of the pixel box, each
//! covered pixel (`setup::covers`) → its depth (`depth`), varyings (`interpolate`) and
//! shading → the per-fragment operations in GL's order (`fragment_ops`). Lines follow
//! `line::Line`'s rule (shared).
//!
//! What it draws is the definition of what `raster::draw` draws: the fast engine
//! (`raster::fast`) must give the same colour, depth and stencil bytes for every draw, which
//! `tests/raster_equivalence.rs` checks. Nothing here is tuned for speed beyond skipping work
//! whose result nobody can see (a shader whose colour is not written and which cannot
//! discard is not run).

pub mod setup;

use super::clip::{ClipVert, MAX_POLY, clip_line, clip_triangle, finite_position, outcode, to_clip};
use super::line::Line;
use super::shader::{Fragment, FragmentShader, VertexShader, VsOut, all_varyings};
use super::state::{PolygonMode, RasterState};
use super::target::Framebuffer;
use super::window::{Plane, WinVert};
use super::{DrawStats, Topology};
use setup::{Triangle, area2, covers, cull, pixel_box, to_window};

/// What the fragment stage needs of a draw, decided once.
struct Frag<'a, FS> {
    fs: &'a FS,
    /// Bit k: varying k is flat (the vertex shader's `FLAT`).
    flat: u64,
    /// Bit k: the fragment shader reads varying k (`FragmentShader::varyings_read`).
    read: u64,
    /// Whether a colour is written (a colour buffer and some channel in the mask).
    color: bool,
    /// [x0, y0, x1, y1): the target ∩ the scissor box (GL 4.6 §14.9.2).
    clamp: [i64; 4],
}

/// `raster::draw` for `Engine::Spec` (the caller has checked the indices and the viewport).
pub(crate) fn draw<const V: usize, VS: VertexShader<V>, FS: FragmentShader<V>>(
    fb: &mut Framebuffer,
    state: &RasterState,
    vs: &VS,
    fs: &FS,
    vertices: &[VS::Vertex],
    indices: &[u32],
    topology: Topology,
) -> DrawStats {
    let per = topology.indices_per_primitive();
    let all = all_varyings(V);
    let f = Frag {
        fs,
        flat: VS::FLAT & all,
        read: fs.varyings_read() & all,
        color: fb.attachments.color && state.color_mask.iter().any(|&m| m),
        clamp: scissor_box(fb, state),
    };
    // Fragments are written straight into the target's storage: its pending clears first.
    fb.resolve_clears();
    let mut stats = DrawStats { primitives: indices.len() / per, ..DrawStats::default() };
    for prim in indices.chunks_exact(per) {
        let out: Vec<VsOut<V>> = prim.iter().map(|&i| vs.shade(&vertices[i as usize])).collect();
        if !out.iter().all(finite_position) {
            // GL leaves non-finite positions undefined; prtref drops the primitive.
            stats.non_finite += 1;
            continue;
        }
        let clip: Vec<ClipVert<V>> = out.iter().map(to_clip).collect();
        match topology {
            Topology::Triangles => {
                let provoking = out[2].varyings;
                triangle(fb, state, &f, [clip[0], clip[1], clip[2]], provoking, &mut stats);
            }
            Topology::Lines => {
                if let Some(l) = clipped_line(state, &f, clip[0], clip[1], out[1].varyings, true, 0.0) {
                    stats.rasterized += 1;
                    draw_line(fb, state, &f, &l);
                }
            }
        }
    }
    stats
}

/// The rectangle fragments may land in: the target ∩ the scissor box (GL 4.6 §14.9.2). (The
/// fast engine clamps its primitives' boxes to it.)
pub fn scissor_box(fb: &Framebuffer, state: &RasterState) -> [i64; 4] {
    let mut r = [0, 0, fb.width as i64, fb.height as i64];
    if let Some(s) = state.scissor {
        r = [r[0].max(s.x), r[1].max(s.y), r[2].min(s.x + s.width.max(0)), r[3].min(s.y + s.height.max(0))];
    }
    r
}

/// One triangle: clipped to a convex polygon (GL 4.6 §13.7), taken to window coordinates,
/// culled by the whole polygon's facing (§14.6.1: its signed area is its fan's summed, so
/// snapping cannot flip one sliver of it), then filled as a fan from its first vertex, or
/// drawn as its edges (polygon mode LINE, §14.6.4).
fn triangle<const V: usize, FS: FragmentShader<V>>(
    fb: &mut Framebuffer,
    state: &RasterState,
    f: &Frag<FS>,
    tri: [ClipVert<V>; 3],
    provoking: [f32; V],
    stats: &mut DrawStats,
) {
    let codes = tri.map(|v| outcode(&v.pos));
    if codes[0] & codes[1] & codes[2] != 0 {
        return; // wholly outside one plane
    }
    // Clipping against a plane that no vertex is outside of leaves the polygon as it is.
    let poly = clip_triangle(tri, codes[0] | codes[1] | codes[2]);
    if poly.n < 3 {
        return;
    }
    let mut win: Vec<WinVert<V>> = Vec::with_capacity(MAX_POLY);
    for v in &poly.v[..poly.n] {
        let Some(w) = to_window(v, &state.viewport) else { return };
        win.push(w);
    }
    let fan = |k: usize| [[win[0].x, win[0].y], [win[k].x, win[k].y], [win[k + 1].x, win[k + 1].y]];
    let poly_area: i128 = (1..win.len() - 1).map(|k| area2(fan(k))).sum();
    let Some(front) = cull(poly_area, state.cull, state.front_face) else { return };
    match state.polygon_mode {
        PolygonMode::Fill => {
            for k in 1..win.len() - 1 {
                // A fan triangle of no area, or turned against the polygon by snapping, covers
                // nothing of it.
                let a = area2(fan(k));
                if a == 0 || (a > 0) != (poly_area > 0) {
                    continue;
                }
                let Some(t) = setup::setup([&win[0], &win[k], &win[k + 1]], front, state.polygon_offset) else {
                    continue;
                };
                let b = pixel_box(&t.xy, f.clamp);
                if b[0] < b[2] && b[1] < b[3] {
                    stats.rasterized += 1;
                    fill(fb, state, f, &t, b, &provoking);
                }
            }
        }
        PolygonMode::Line => {
            // The offset of the whole polygon: the depth slope of its first three vertices'
            // plane, r from its largest |z| (§14.6.5).
            let z_offset = state.polygon_offset.map_or(0.0, |o| {
                let m = setup::setup([&win[0], &win[1], &win[2]], front, None).map_or(0.0, |t| slope(&t.z));
                let zmax = win.iter().map(|p| p.z.abs()).fold(0.0, f64::max);
                m * o.factor as f64 + setup::offset_unit(zmax) * o.units as f64
            });
            // The triangle's own edges, each clipped as a segment: edges made by clipping are
            // not drawn.
            for e in 0..3 {
                if let Some(l) = clipped_line(state, f, tri[e], tri[(e + 1) % 3], provoking, front, z_offset) {
                    stats.rasterized += 1;
                    draw_line(fb, state, f, &l);
                }
            }
        }
    }
}

/// max(|∂z/∂x|, |∂z/∂y|) of a depth plane (polygon offset's m).
fn slope(z: &Plane) -> f64 {
    z.dx.abs().max(z.dy.abs())
}

/// A segment clipped (Liang–Barsky, §13.7) and taken to window coordinates, None when
/// nothing of it is left or it has no length.
fn clipped_line<const V: usize, FS>(
    state: &RasterState,
    f: &Frag<FS>,
    a: ClipVert<V>,
    b: ClipVert<V>,
    provoking: [f32; V],
    front: bool,
    z_offset: f64,
) -> Option<Line<V>> {
    let (a, b) = clip_line(a, b, outcode(&a.pos) | outcode(&b.pos))?;
    let (wa, wb) = (to_window(&a, &state.viewport)?, to_window(&b, &state.viewport)?);
    Line::new(wa, wb, provoking, front, z_offset, f.clamp)
}

/// Window depth at pixel offset (rx, ry) from the triangle's vertex 0, clamped to the depth
/// range [0, 1] (only polygon offset or rounding can leave it) and stored as f32.
pub fn depth(z: &Plane, rx: f64, ry: f64) -> f32 {
    depth_clamp(z.at(rx, ry))
}

/// A depth clamped to [0, 1] as f32, NaN to +0 (and −0 to +0): two selects, so that the
/// answer is one value on every machine (f64::max and min may return either zero of ±0).
pub fn depth_clamp(z: f64) -> f32 {
    let z = if z > 0.0 { z } else { 0.0 };
    (if z < 1.0 { z } else { 1.0 }) as f32
}

/// Perspective-correct interpolation (GL 4.6 §14.6.5 eq. 14.9, VK §28.12):
/// f = Σ(a_i f_i / w_i) / Σ(a_i / w_i) with a_i the barycentric weights. The numerator is the
/// plane through the vertices' f/w (linear in window space, so it is Σ a_i f_i/w_i), the
/// denominator the plane through their 1/w; prtref evaluates f = (f/w plane) · w with
/// w = 1 / (1/w plane), in f64, rounded once to f32.
pub fn interpolate(f_over_w: &Plane, w: f64, rx: f64, ry: f64) -> f32 {
    (f_over_w.at(rx, ry) * w) as f32
}

/// Fills a set-up triangle within its pixel box `b`: the 2×2 quads aligned to even window
/// coordinates, each with every lane's values at its own centre (helper lanes, outside the
/// triangle, too: they make the derivatives, and never write).
fn fill<const V: usize, FS: FragmentShader<V>>(
    fb: &mut Framebuffer,
    state: &RasterState,
    f: &Frag<FS>,
    t: &Triangle<V>,
    b: [i64; 4],
    provoking: &[f32; V],
) {
    let shade = f.color || FS::DISCARDS;
    for yq in ((b[1] & !1)..b[3]).step_by(2) {
        for xq in ((b[0] & !1)..b[2]).step_by(2) {
            // Lane l is pixel (xq + l % 2, yq + l / 2) (Fragment::quad's order).
            let px = |l: usize| (xq + (l & 1) as i64, yq + (l >> 1) as i64);
            let inside = |x: i64, y: i64| x >= b[0] && x < b[2] && y >= b[1] && y < b[3];
            let covered: [bool; 4] = std::array::from_fn(|l| {
                let (x, y) = px(l);
                inside(x, y) && covers(&t.xy, x, y)
            });
            if !covered.iter().any(|&c| c) {
                continue;
            }
            let lanes: [Lane<V>; 4] = std::array::from_fn(|l| {
                let (x, y) = px(l);
                lane(t, f, provoking, x, y)
            });
            let quad: [[f32; V]; 4] = std::array::from_fn(|l| lanes[l].varyings);
            for l in 0..4 {
                if !covered[l] {
                    continue;
                }
                let (x, y) = px(l);
                let color = if shade {
                    let frag = Fragment {
                        frag_coord: lanes[l].frag_coord,
                        front_facing: t.front,
                        varyings: quad[l],
                        quad: &quad,
                        lane: l,
                    };
                    match f.fs.shade(&frag) {
                        Some(c) => Some(c),
                        None => continue, // discard
                    }
                } else {
                    None
                };
                fragment_ops(fb, state, t.front, x, y, lanes[l].frag_coord[2], color);
            }
        }
    }
}

/// One lane's interpolated values.
struct Lane<const V: usize> {
    /// gl_FragCoord: (x + ½, y + ½, window depth, 1/w).
    frag_coord: [f32; 4],
    varyings: [f32; V],
}

/// The values of pixel (x, y) of triangle `t`: its depth, 1/w and varyings at its centre. A
/// flat varying is the provoking vertex's (the last, GL's GL_LAST_VERTEX_CONVENTION); one the
/// fragment shader does not read is 0 (a GL program's inactive varyings have no value).
fn lane<const V: usize, FS>(t: &Triangle<V>, f: &Frag<FS>, provoking: &[f32; V], x: i64, y: i64) -> Lane<V> {
    let (rx, ry) = ((x as f64 + 0.5) - t.origin[0], (y as f64 + 0.5) - t.origin[1]);
    let inv_w = t.inv_w.at(rx, ry);
    let w = 1.0 / inv_w;
    let varyings = std::array::from_fn(|k| {
        if f.read & (1 << k) == 0 {
            0.0
        } else if f.flat & (1 << k) != 0 {
            provoking[k]
        } else {
            interpolate(&t.var_w[k], w, rx, ry)
        }
    });
    Lane { frag_coord: [x as f32 + 0.5, y as f32 + 0.5, depth(&t.z, rx, ry), inv_w as f32], varyings }
}

/// The per-fragment operations after shading, in GL's order (GL 4.6 §17.3): the stencil
/// test (`StencilFace::passes`, §17.3.3), the depth test (`CompareFunc::test`, §17.3.4), the
/// stencil update by their outcome (`StencilFace::update`), the depth write, then the colour
/// write through the colour mask (§17.4.2). `color` is None when no colour is written. A
/// disabled test passes and writes nothing; so does a test whose buffer the target lacks.
fn fragment_ops(
    fb: &mut Framebuffer,
    state: &RasterState,
    front: bool,
    x: i64,
    y: i64,
    z: f32,
    color: Option<[f32; 4]>,
) {
    let face = if front { &state.stencil_front } else { &state.stencil_back };
    let px = fb.pixel_mut(x as usize, y as usize);
    let mut stencil = px.stencil.filter(|_| state.stencil_test);
    if let Some(s) = stencil.as_deref_mut()
        && !face.passes(*s)
    {
        *s = face.update(*s, face.sfail);
        return;
    }
    let depth = px.depth.filter(|_| state.depth_test);
    let depth_passes = depth.as_deref().is_none_or(|&stored| state.depth_func.test(z, stored));
    if let Some(s) = stencil {
        *s = face.update(*s, if depth_passes { face.dppass } else { face.dpfail });
    }
    if !depth_passes {
        return;
    }
    if let Some(d) = depth
        && state.depth_write
    {
        *d = z;
    }
    if let (Some(dst), Some(c)) = (px.color, color) {
        for k in 0..4 {
            if state.color_mask[k] {
                dst[k] = c[k];
            }
        }
    }
}

/// A line's fragments (`Line::for_each_pixel`'s rule), each shaded alone: its derivatives
/// are 0.
fn draw_line<const V: usize, FS: FragmentShader<V>>(
    fb: &mut Framebuffer,
    state: &RasterState,
    f: &Frag<FS>,
    l: &Line<V>,
) {
    let [x0, y0, x1, y1] = l.bbox;
    let (lo, hi) = if l.x_major { (x0, x1) } else { (y0, y1) };
    l.for_each_pixel(lo, hi, |x, y, t| {
        if x < x0 || x >= x1 || y < y0 || y >= y1 {
            return;
        }
        let (z, inv_w, varyings) = l.fragment(t, f.flat);
        let color = if f.color || FS::DISCARDS {
            let quad = [varyings; 4];
            let frag = Fragment {
                frag_coord: [x as f32 + 0.5, y as f32 + 0.5, z, inv_w as f32],
                front_facing: l.front,
                varyings,
                quad: &quad,
                lane: 0,
            };
            match f.fs.shade(&frag) {
                Some(c) => Some(c),
                None => return,
            }
        } else {
            None
        };
        fragment_ops(fb, state, l.front, x, y, z, color);
    });
}
