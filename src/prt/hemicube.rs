//! Per-vertex visibility by hemi-cube (docs/paper.md §2.1.7 and §3.2), rendered by the project's own
//! rasterizer: the same triangle setup, clipping, fill rule and stencil operations as the frames.
//!
//! For a vertex x with normal n the eye is x + ε·n. A front face R×R looks along n; four half
//! side faces R×R/2 look along ±t, ±b (the tangent frame) and keep only their upper half, above
//! the tangent plane. Each face is a 90° perspective frustum with a small near plane. The
//! stencil is cleared to 0; every fragment sets it to 1 (REPLACE, ALWAYS); colour and depth are
//! off and culling is off, so any surface occludes. The five faces are packed into one R×3R
//! stencil target (front in rows [0, R), side k in rows [R + kR/2, R + (k+1)R/2), its viewport
//! shifted down by R/2 and scissored to its upper half). A sample direction s with n·s > 0 maps
//! to the face with the largest component of s in (t, b, n) and to the pixel its projection
//! falls in; V(s) = 1 where that pixel's stencil is 0.
//!
//! Sending less: a BVH walk rejects nodes wholly below the tangent plane, and triangles wholly
//! below it or wholly outside a face's frustum, each by a strict margin (1e-6 of the distance)
//! that is far inside the half pixel between any pixel centre and a frustum boundary, and
//! triangles whose widened projected box holds no pixel centre. A rejected triangle therefore
//! could not have covered any pixel centre, and the stencil is identical to sending every
//! triangle to every face (tested).

use glam::{DMat4, DVec3};

use super::bvh::Bvh;
use crate::raster::{
    self, Attachments, CompareFunc, Exec, Framebuffer, NoColor, RasterState, Rect, StencilFace, StencilOp, Topology,
    Viewport, VsOut,
};
use crate::sh::sampling::Sample;

/// The default hemi-cube resolution R (front face R×R); chosen from the error-against-time
/// measurements in docs/precompute.md.
pub const DEFAULT_RES: usize = 64;

/// Near plane, as a fraction of ε: geometry closer to the eye than this is clipped (the ray
/// caster ignores hits closer than the same distance).
pub const NEAR_OVER_EPS: f64 = 0.01;
const MARGIN: f64 = 1e-6;

/// An orthonormal tangent frame (t, b) for unit n with t × b = n (Duff et al. 2017): branch-free
/// but for the sign, continuous except across n.z = 0's sign change, deterministic.
pub fn tangent_frame(n: DVec3) -> (DVec3, DVec3) {
    let sign = if n.z >= 0.0 { 1.0 } else { -1.0 };
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    let t = DVec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
    let bt = DVec3::new(b, sign + n.y * n.y * a, -n.y);
    (t, bt)
}

/// One face's camera: forward, right, up (gluLookAt's f, s, u).
#[derive(Clone, Copy, Debug)]
pub struct Face {
    pub f: DVec3,
    pub s: DVec3,
    pub u: DVec3,
}

/// The five faces: front (f = n, up = b) then the sides +t, −t, +b, −b (up = n); right is
/// f × up, exactly as gluLookAt builds it, so the lookup below and the rendering agree.
pub fn faces(n: DVec3) -> [Face; 5] {
    let (t, b) = tangent_frame(n);
    let face = |f: DVec3, up: DVec3| {
        let s = f.cross(up);
        Face { f, s, u: s.cross(f) }
    };
    [face(n, b), face(t, n), face(-t, n), face(b, n), face(-b, n)]
}

struct FaceVs {
    mvp: DMat4,
}

impl raster::VertexShader<0> for FaceVs {
    type Vertex = DVec3;
    #[inline]
    fn shade(&self, p: &DVec3) -> VsOut<0> {
        let c = self.mvp * p.extend(1.0);
        VsOut { position: [c.x as f32, c.y as f32, c.z as f32, c.w as f32], varyings: [] }
    }
}

/// Whether a triangle (corners in tangent-frame coordinates) can cover a pixel centre of face k:
/// its projected bounding box, widened by a margin far larger than the rasterizer's snapping
/// (1/512 pixel) and f32 rounding, must contain one. Most far triangles are smaller than a
/// pixel and contain none; sending them would draw nothing. Triangles reaching the near plane,
/// or with a corner projecting absurdly far out, are always kept.
fn may_cover_a_centre(k: usize, loc: &[[f64; 4]; 3], r: f64, near: f64) -> bool {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for l in loc {
        // (forward, right, up) of face k: front (n; −t, b), then +t, −t, +b, −b with up = n.
        let (f, x, y) = match k {
            0 => (l[2], -l[0], l[1]),
            1 => (l[0], -l[1], l[2]),
            2 => (-l[0], l[1], l[2]),
            3 => (l[1], l[0], l[2]),
            _ => (-l[1], -l[0], l[2]),
        };
        if !(f > 2.0 * near) {
            return true;
        }
        let (px, py) = ((x / f + 1.0) * 0.5 * r, (y / f + 1.0) * 0.5 * r);
        if !(px.abs() < 1e4 * r && py.abs() < 1e4 * r) {
            return true;
        }
        lo = [lo[0].min(px), lo[1].min(py)];
        hi = [hi[0].max(px), hi[1].max(py)];
    }
    let m = 0.01 + 1e-6 * hi[0].abs().max(hi[1].abs()).max(lo[0].abs()).max(lo[1].abs());
    // A centre i + 0.5 lies in [lo − m, hi + m].
    let has = |a: f64, b: f64| {
        let lo = crate::raster::window::floor_i64(a - m - 0.5);
        // ⌈a − m − 0.5⌉ ≤ ⌊b + m − 0.5⌋
        let first = if (lo as f64) < a - m - 0.5 { lo + 1 } else { lo };
        crate::raster::window::floor_i64(b + m - 0.5) >= first
    };
    has(lo[0], hi[0]) && has(lo[1], hi[1])
}

/// Scratch for one thread: the stencil atlas and per-face corner index lists (into the BVH's
/// triangle corners, three per triangle).
pub struct Hemicube {
    pub res: usize,
    fb: Framebuffer,
    lists: [Vec<u32>; 5],
    stack: Vec<(u32, u8)>,
    /// Triangles drawn (summed over faces) by the last call, for statistics.
    pub last_drawn: usize,
}

impl Hemicube {
    pub fn new(res: usize) -> Result<Hemicube, String> {
        if res < 2 || res % 2 != 0 || res > 4096 {
            return Err(format!("hemi-cube resolution must be even and in 2..=4096, got {res}"));
        }
        let fb = Framebuffer::new(res, 3 * res, Attachments::STENCIL).map_err(|e| e.0)?;
        Ok(Hemicube { res, fb, lists: Default::default(), stack: vec![], last_drawn: 0 })
    }

    /// Renders the hemi-cube at `eye` for normal `n` and writes V(s) (true = open) for every
    /// sample direction into `vis` (directions with n·s ≤ 0 get false). `cull` = false sends
    /// every triangle to every face (the brute-force reference of the tests).
    pub fn visibility(
        &mut self,
        bvh: &Bvh,
        eye: DVec3,
        n: DVec3,
        eps: f64,
        far: f64,
        samples: &[Sample],
        cull: bool,
        vis: &mut [bool],
    ) {
        let fcs = faces(n);
        self.gather(bvh, eye, n, cull, eps * NEAR_OVER_EPS);
        self.render(bvh, eye, eps, far, &fcs);
        self.lookup(n, samples, vis);
    }

    fn gather(&mut self, bvh: &Bvh, eye: DVec3, n: DVec3, cull: bool, near: f64) {
        for l in &mut self.lists {
            l.clear();
        }
        if bvh.is_empty() {
            return;
        }
        if !cull {
            for l in &mut self.lists {
                l.extend(0..3 * bvh.tris.len() as u32);
            }
            return;
        }
        let (t, b) = tangent_frame(n);
        self.stack.clear();
        self.stack.push((0, 0b11111));
        while let Some((ni, mask)) = self.stack.pop() {
            let node = &bvh.nodes[ni as usize];
            // Farthest corner distance, for the margin.
            let far_d = (node.lo - eye).abs().max((node.hi - eye).abs()).length();
            let outside = |m: DVec3| -> bool {
                // max over the box of m·(p − eye)
                let p = DVec3::select(m.cmpge(DVec3::ZERO), node.hi, node.lo);
                m.dot(p - eye) < -MARGIN * far_d
            };
            if outside(n) {
                continue;
            }
            // The five frusta together are the hemisphere above the tangent plane, so per-face
            // tests at inner nodes prune nothing the tangent test has not; the triangles are
            // tested per face instead.
            let m = mask;
            if node.count == 0 {
                self.stack.push((node.first + 1, m));
                self.stack.push((node.first, m));
                continue;
            }
            for ti in node.first..node.first + node.count {
                let tri = &bvh.tris[ti as usize];
                // Corners in the tangent frame: (along t, along b, along n) and the margin.
                let mut loc = [[0.0f64; 4]; 3];
                for c in 0..3 {
                    let r = tri[c] - eye;
                    // The L1 norm bounds the length from above: a wider, still safe margin
                    // without a square root.
                    let l1 = r.x.abs() + r.y.abs() + r.z.abs();
                    loc[c] = [r.dot(t), r.dot(b), r.dot(n), -MARGIN * l1];
                }
                // Wholly outside a plane (by the margin at every corner) → cannot cover a centre.
                #[inline(always)]
                fn outside_all(loc: &[[f64; 4]; 3], f: impl Fn(&[f64; 4]) -> f64) -> bool {
                    loc.iter().all(|l| f(l) < l[3])
                }
                let out = |f: fn(&[f64; 4]) -> f64| outside_all(&loc, f);
                if out(|l| l[2]) {
                    continue;
                }
                // The faces' bounding planes in these coordinates: front (c ≥ |a|,
                // c ≥ |b|) and the sides +t, −t, +b, −b (forward ≥ |right|, forward ≥ n, n ≥ 0).
                let keep = [
                    !(out(|l| l[2] + l[0]) || out(|l| l[2] - l[0]) || out(|l| l[2] - l[1]) || out(|l| l[2] + l[1])),
                    !(out(|l| l[0] - l[1]) || out(|l| l[0] + l[1]) || out(|l| l[0] - l[2])),
                    !(out(|l| -l[0] + l[1]) || out(|l| -l[0] - l[1]) || out(|l| -l[0] - l[2])),
                    !(out(|l| l[1] + l[0]) || out(|l| l[1] - l[0]) || out(|l| l[1] - l[2])),
                    !(out(|l| -l[1] - l[0]) || out(|l| -l[1] + l[0]) || out(|l| -l[1] - l[2])),
                ];
                for k in 0..5 {
                    if m & (1 << k) != 0 && keep[k] && may_cover_a_centre(k, &loc, self.res as f64, near) {
                        self.lists[k].extend_from_slice(&[3 * ti, 3 * ti + 1, 3 * ti + 2]);
                    }
                }
            }
        }
    }

    fn render(&mut self, bvh: &Bvh, eye: DVec3, eps: f64, far: f64, fcs: &[Face; 5]) {
        let r = self.res;
        self.fb.clear_stencil(0);
        let proj = crate::math::perspective(std::f64::consts::FRAC_PI_2, 1.0, eps * NEAR_OVER_EPS, far.max(eps * 10.0));
        let mut st = RasterState::new(r, 3 * r).with_stencil(StencilFace {
            func: CompareFunc::Always,
            reference: 1,
            dppass: StencilOp::Replace,
            ..Default::default()
        });
        st.color_mask = [false; 4];
        self.last_drawn = 0;
        let corners = bvh.tris.as_flattened();
        for (k, fc) in fcs.iter().enumerate() {
            let idx = &self.lists[k];
            if idx.is_empty() {
                continue;
            }
            let view = crate::math::look_at(eye, eye + fc.f, fc.u);
            let (rf, half) = (r as f64, (r / 2) as i64);
            if k == 0 {
                st.viewport = Viewport { x: 0.0, y: 0.0, width: rf, height: rf };
                st.scissor = Some(Rect { x: 0, y: 0, width: r as i64, height: r as i64 });
            } else {
                let y0 = r as i64 + (k as i64 - 1) * half;
                st.viewport = Viewport { x: 0.0, y: (y0 - half) as f64, width: rf, height: rf };
                st.scissor = Some(Rect { x: 0, y: y0, width: r as i64, height: half });
            }
            let vs = FaceVs { mvp: proj * view };
            // Indices are in range by construction; a failure here is a bug, not bad input.
            raster::draw(&mut self.fb, &st, &vs, &NoColor, corners, idx, Topology::Triangles, Exec::Serial)
                .expect("hemi-cube draw with in-range indices");
            self.last_drawn += idx.len() / 3;
        }
    }

    /// The atlas pixel a direction lands in, from its tangent-frame coordinates
    /// (a, b, c) = (s·t, s·b, s·n), c > 0: the face with the largest forward component (ties
    /// to the front, then +t, −t, +b, −b), then (right, up)/forward to pixels, with each face's
    /// right and up as in `faces` (front: right −t, up b; sides: up n).
    #[inline]
    pub fn pixel_of(&self, a: f64, b: f64, c: f64) -> (usize, usize) {
        let r = self.res;
        let rf = r as f64;
        let (face, f, x, y) = if c >= a.abs() && c >= b.abs() {
            (0, c, -a, b)
        } else if a.abs() >= b.abs() {
            if a > 0.0 { (1, a, -b, c) } else { (2, -a, b, c) }
        } else if b > 0.0 {
            (3, b, a, c)
        } else {
            (4, -b, -a, c)
        };
        let px = |v: f64| (((v / f + 1.0) * 0.5 * rf) as i64).clamp(0, r as i64 - 1) as usize;
        let (x, y) = (px(x), px(y));
        if face == 0 {
            (x, y)
        } else {
            let half = r / 2;
            (x, r + (face - 1) * half + y.max(half) - half)
        }
    }

    fn lookup(&self, n: DVec3, samples: &[Sample], vis: &mut [bool]) {
        let (t, b) = tangent_frame(n);
        for (v, s) in vis.iter_mut().zip(samples) {
            let s = DVec3::from(s.dir);
            let c = s.dot(n);
            *v = if c > 0.0 {
                let (x, y) = self.pixel_of(s.dot(t), s.dot(b), c);
                self.fb.stencil_at(x, y) == 0
            } else {
                false
            };
        }
    }

    /// The stencil atlas (rows bottom to top), for tests and figures.
    pub fn stencil(&self) -> Vec<u8> {
        self.fb.read_stencil()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tangent_frames_are_orthonormal() {
        for n in [
            DVec3::Z,
            -DVec3::Z,
            DVec3::X,
            DVec3::new(0.3, -0.4, 0.866).normalize(),
            DVec3::new(1e-9, 0.0, -1.0).normalize(),
        ] {
            let (t, b) = tangent_frame(n);
            assert!((t.length() - 1.0).abs() < 1e-12 && (b.length() - 1.0).abs() < 1e-12);
            assert!(t.dot(b).abs() < 1e-12 && t.dot(n).abs() < 1e-12);
            assert!((t.cross(b) - n).length() < 1e-12);
        }
    }

    #[test]
    fn local_pixel_mapping_agrees_with_the_face_cameras() {
        // For directions away from face and pixel boundaries, (s·right, s·up)/(s·forward) with
        // the faces' own vectors lands in the same pixel as the local-coordinate formula.
        let hc = Hemicube::new(16).unwrap();
        let n = DVec3::new(0.3, -0.2, 0.93).normalize();
        let (t, b) = tangent_frame(n);
        let fcs = faces(n);
        for k in 0..500 {
            let th = 0.01 + 1.5 * (k as f64 * 0.618).fract();
            let ph = std::f64::consts::TAU * (k as f64 * 0.377).fract();
            let s = (t * th.sin() * ph.cos() + b * th.sin() * ph.sin() + n * th.cos()).normalize();
            let (a, bb, c) = (s.dot(t), s.dot(b), s.dot(n));
            let face = (0..5).max_by(|&i, &j| s.dot(fcs[i].f).total_cmp(&s.dot(fcs[j].f))).unwrap();
            let f = s.dot(fcs[face].f);
            let (x, y) = ((s.dot(fcs[face].s) / f + 1.0) * 8.0, (s.dot(fcs[face].u) / f + 1.0) * 8.0);
            if (x - x.round()).abs() < 1e-6 || (y - y.round()).abs() < 1e-6 {
                continue;
            }
            let (px, py) = hc.pixel_of(a, bb, c);
            assert_eq!(px, x as usize, "{s:?}");
            let want_y = if face == 0 { y as usize } else { 16 + (face - 1) * 8 + y as usize - 8 };
            assert_eq!(py, want_y, "{s:?} face {face}");
        }
    }

    #[test]
    fn face_cameras_follow_look_at() {
        let n = DVec3::new(0.2, 0.5, -0.8).normalize();
        for fc in faces(n) {
            assert!((fc.s.cross(fc.u) + fc.f).length() < 1e-12, "right × up = back");
        }
    }

    #[test]
    fn pixel_mapping_matches_projection() {
        // The centre of each face maps to its middle pixel.
        let hc = Hemicube::new(8).unwrap();
        assert_eq!(hc.pixel_of(0.0, 0.0, 1.0), (4, 4));
        // Just above the horizon on the +t face: its first row.
        let (x, y) = hc.pixel_of(1.0, 0.0, 0.01);
        assert_eq!((x, y), (4, 8), "just above the horizon on the +t face: its first row");
    }
}
