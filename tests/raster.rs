//! The rasterizer against its rules (docs/raster.md): watertightness, invariance, clipping,
//! perspective-correct interpolation, depth, per-fragment operations, lines, determinism.

mod common;

use common::*;
use proptest::prelude::*;
use prtref::raster::*;

/// A grid of (n+1)² vertices over [x0, x1]×[y0, y1] with jittered interior vertices (some put
/// exactly on pixel centres), as 2n² triangles of alternating winding.
fn grid(n: usize, rect: [f32; 4], rng: &mut TestRng) -> (Vec<[f32; 4]>, Vec<u32>) {
    let mut v = vec![];
    for j in 0..=n {
        for i in 0..=n {
            let mut x = rect[0] + (rect[2] - rect[0]) * i as f32 / n as f32;
            let mut y = rect[1] + (rect[3] - rect[1]) * j as f32 / n as f32;
            if i > 0 && i < n && j > 0 && j < n {
                let (cw, ch) = ((rect[2] - rect[0]) / n as f32, (rect[3] - rect[1]) / n as f32);
                // Jitter and snapping stay within 0.15 cell on each axis, so no triangle folds.
                let base = (x, y);
                x += (rng.f() - 0.5) * 0.3 * cw;
                y += (rng.f() - 0.5) * 0.3 * ch;
                let (sx, sy) = (x.floor() + 0.5, y.floor() + 0.5);
                if rng.next() % 3 == 0 && (sx - base.0).abs() < 0.15 * cw && (sy - base.1).abs() < 0.15 * ch {
                    (x, y) = (sx, sy);
                }
            }
            v.push([x, y, 0.5, 0.0]);
        }
    }
    let mut idx = vec![];
    let k = |i: usize, j: usize| (j * (n + 1) + i) as u32;
    for j in 0..n {
        for i in 0..n {
            if (i + j) % 2 == 0 {
                idx.extend([k(i, j), k(i + 1, j), k(i + 1, j + 1), k(i, j), k(i + 1, j + 1), k(i, j + 1)]);
            } else {
                idx.extend([k(i, j), k(i + 1, j + 1), k(i + 1, j), k(i, j), k(i, j + 1), k(i + 1, j + 1)]);
            }
        }
    }
    (v, idx)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// Every pixel centre strictly inside a gridded rectangle is covered exactly once; none
    /// anywhere twice.
    #[test]
    fn grids_are_watertight(seed in any::<u64>(), n in 2usize..9, x0 in 1.0f32..10.0, y0 in 1.0f32..10.0, sx in 10.0f32..50.0, sy in 10.0f32..50.0) {
        each_engine_prop(|| {
        let (w, h) = (64, 64);
        let rect = [x0, y0, x0 + sx, y0 + sy];
        let (v, idx) = grid(n, rect, &mut TestRng(seed));
        let s = stencil_count(w, h, &v, &idx);
        for y in 0..h {
            for x in 0..w {
                let (cx, cy) = (x as f32 + 0.5, y as f32 + 0.5);
                let c = s[y * w + x];
                prop_assert!(c <= 1, "pixel ({x}, {y}) covered {c} times");
                // Away from the outer boundary by more than the 1/512-pixel snap.
                let m = 1.0 / 256.0;
                let inside = cx > rect[0] + m && cx < rect[2] - m && cy > rect[1] + m && cy < rect[3] - m;
                if inside { prop_assert_eq!(c, 1, "pixel ({}, {}) inside but not covered", x, y); }
            }
        }
            Ok(())
        })?;
    }

    /// Fans around a centre (star polygons, spokes possibly through pixel centres).
    #[test]
    fn fans_are_watertight(seed in any::<u64>(), spokes in 3usize..24, cx in 20.0f32..44.0, cy in 20.0f32..44.0) {
        each_engine_prop(|| {
        let (w, h) = (64, 64);
        let mut rng = TestRng(seed);
        let mut v = vec![[cx, cy, 0.5, 0.0]];
        let mut ring = vec![];
        for k in 0..spokes {
            let a = 2.0 * std::f32::consts::PI * (k as f32 + 0.3 * rng.f()) / spokes as f32;
            let r = 8.0 + 10.0 * rng.f();
            let mut p = [cx + r * a.cos(), cy + r * a.sin()];
            if rng.next() % 4 == 0 { p = [p[0].floor() + 0.5, p[1].floor() + 0.5]; }
            ring.push(p);
            v.push([p[0], p[1], 0.5, 0.0]);
        }
        let mut idx = vec![];
        for k in 0..spokes {
            idx.extend([0, 1 + k as u32, 1 + ((k + 1) % spokes) as u32]);
        }
        let s = stencil_count(w, h, &v, &idx);
        // Inside the star polygon (by the winding of its ring) and away from its boundary.
        let inside = |px: f32, py: f32| {
            let mut wind = 0i32;
            let mut near = false;
            for k in 0..spokes {
                let (a, b) = (ring[k], ring[(k + 1) % spokes]);
                let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
                let t = (((px - a[0]) * ex + (py - a[1]) * ey) / (ex * ex + ey * ey)).clamp(0.0, 1.0);
                let (dx, dy) = (a[0] + t * ex - px, a[1] + t * ey - py);
                if dx * dx + dy * dy < 1e-4 { near = true; }
                if (a[1] <= py) != (b[1] <= py) {
                    let xi = a[0] + (py - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
                    if xi > px { wind += 1; }
                }
            }
            (wind % 2 == 1, near)
        };
        for y in 0..h {
            for x in 0..w {
                let c = s[y * w + x];
                prop_assert!(c <= 1, "pixel ({x}, {y}) covered {c} times");
                let (ins, near) = inside(x as f32 + 0.5, y as f32 + 0.5);
                if ins && !near { prop_assert_eq!(c, 1, "pixel ({}, {}) inside, uncovered", x, y); }
            }
        }
            Ok(())
        })?;
    }

    /// Rotating a triangle's vertex order (and reversing it, with culling off) changes no byte.
    #[test]
    fn vertex_order_does_not_matter(seed in any::<u64>()) {
        each_engine_prop(|| {
        let (w, h) = (32, 32);
        let mut rng = TestRng(seed);
        let v: Vec<[f32; 4]> = (0..3).map(|_| [rng.f() * 32.0, rng.f() * 32.0, rng.f(), rng.f()]).collect();
        let render = |idx: &[u32]| {
            let mut fb = Framebuffer::new(w, h, Attachments::COLOR_DEPTH).unwrap();
            let st = RasterState::new(w, h).with_depth(CompareFunc::Less, true);
            draw(&mut fb, &st, &WinVs { w: 32.0, h: 32.0 }, &AttrFs, &v, idx, Topology::Triangles, Exec::Serial).unwrap();
            (fb.read_color(), fb.read_depth())
        };
        let a = render(&[0, 1, 2]);
        for idx in [[1, 2, 0], [2, 0, 1], [0, 2, 1], [2, 1, 0], [1, 0, 2]] {
            let b = render(&idx);
            prop_assert!(a.0.iter().zip(&b.0).all(|(p, q)| p.map(f32::to_bits) == q.map(f32::to_bits)));
            prop_assert!(a.1.iter().zip(&b.1).all(|(p, q)| p.to_bits() == q.to_bits()));
        }
            Ok(())
        })?;
    }

    /// Translating the input by whole pixels translates the output exactly. (Positions are on
    /// the 1/256 grid and the target is 64 wide, so the window→clip→window round trip is exact
    /// in f32 and the input really is translated.)
    #[test]
    fn whole_pixel_translation(seed in any::<u64>(), dx in 0i32..16, dy in 0i32..16) {
        each_engine_prop(|| {
        let (w, h) = (64, 64);
        let mut rng = TestRng(seed);
        let g = |v: f32| (v * 256.0).round() / 256.0;
        let base: Vec<[f32; 4]> = (0..6).map(|_| [g(4.0 + rng.f() * 32.0), g(4.0 + rng.f() * 32.0), rng.f(), rng.f()]).collect();
        let moved: Vec<[f32; 4]> = base.iter().map(|p| [p[0] + dx as f32, p[1] + dy as f32, p[2], p[3]]).collect();
        let render = |v: &[[f32; 4]]| {
            let mut fb = Framebuffer::new(w, h, Attachments::COLOR_DEPTH).unwrap();
            let st = RasterState::new(w, h).with_depth(CompareFunc::Less, true);
            draw(&mut fb, &st, &WinVs { w: 64.0, h: 64.0 }, &AttrFs, v, &[0, 1, 2, 3, 4, 5], Topology::Triangles, Exec::Serial).unwrap();
            fb.read_rgba8()
        };
        let (a, b) = (render(&base), render(&moved));
        for y in 0..(h - dy as usize) {
            for x in 0..(w - dx as usize) {
                prop_assert_eq!(a[y * w + x], b[(y + dy as usize) * w + x + dx as usize], "at ({}, {})", x, y);
            }
        }
            Ok(())
        })?;
    }
}

#[test]
fn top_left_rule_on_a_shared_diagonal() {
    each_engine(|| {
        // A 4×4 square split along its diagonal, with pixel centres exactly on it.
        let v = [[0.0, 0.0, 0.5, 0.0], [4.0, 0.0, 0.5, 0.0], [4.0, 4.0, 0.5, 0.0], [0.0, 4.0, 0.5, 0.0]];
        let s = stencil_count(4, 4, &v.map(|p| [p[0] + 0.5, p[1] + 0.5, p[2], p[3]]), &[0, 1, 2, 0, 2, 3]);
        // Square [0.5, 4.5]²: centres 0.5 (on the left and bottom edges) and 1.5..3.5 inside.
        // Left edge is inclusive, bottom edge exclusive: row 0 empty, column 0 covered for rows 1..3.
        let want = [0, 0, 0, 0, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1];
        assert_eq!(s, want);
    });
}

/// Every triangle of this draw crosses the near plane and is clipped to a quadrilateral, two
/// records: a chunk of 1,024 triangles (the smallest) makes 2,048, past its window of the
/// draw's record arena (room for 1,152), and the rest go on in the chunk's `extra` records.
/// Drawn in draws of 40 triangles (80 records, all in the window), the same bytes; with
/// depth test ALWAYS, so that the last triangle over a pixel must be the last submitted.
#[test]
fn records_past_a_chunks_window_draw_in_order() {
    let (w, h) = (256, 160);
    let mut rng = TestRng(23);
    let mut v: Vec<([f32; 4], f32)> = vec![];
    for _ in 0..3000 {
        let (x, y) = (rng.f() * 1.8 - 0.9, rng.f() * 1.8 - 0.9);
        let (dx, dy) = (0.03 + rng.f() * 0.1, 0.03 + rng.f() * 0.1);
        let a = rng.f();
        // The third vertex behind the near plane (z < −w).
        v.extend([([x, y, 0.5, 1.0], a), ([x + dx, y, 0.5, 1.0], a), ([x, y + dy, -3.0, 1.0], a)]);
    }
    let st = RasterState::new(w, h).with_depth(CompareFunc::Always, true);
    let whole = |exec: Exec| {
        let mut fb = Framebuffer::new(w, h, Attachments::COLOR_DEPTH).unwrap();
        let idx: Vec<u32> = (0..v.len() as u32).collect();
        let stats = draw(&mut fb, &st, &ClipVs, &AttrFs, &v, &idx, Topology::Triangles, exec).unwrap();
        // (Two each, three for a few that also cross a side plane.)
        assert!(stats.rasterized >= 2 * 3000, "each triangle clipped to two or more: {stats:?}");
        color_depth_bits(&fb)
    };
    let mut fb = Framebuffer::new(w, h, Attachments::COLOR_DEPTH).unwrap();
    for part in v.chunks(3 * 40) {
        let idx: Vec<u32> = (0..part.len() as u32).collect();
        draw(&mut fb, &st, &ClipVs, &AttrFs, part, &idx, Topology::Triangles, Exec::Serial).unwrap();
    }
    let parts = color_depth_bits(&fb);
    let drawn = parts.1.iter().filter(|&&d| d != 1f32.to_bits()).count();
    assert!(drawn > w * h / 3, "{drawn} pixels drawn");
    assert!(whole(Exec::Serial) == parts, "one draw and draws of 40 differ");
    assert!(in_pool(2, || whole(Exec::Parallel)) == parts, "one draw on two threads and draws of 40 differ");
}

/// Eye space: camera at the origin looking down −z. The floor y = −1 is a triangle with a
/// vertex behind the camera, so it crosses the near plane and has a w < 0 vertex.
struct Persp {
    m: [[f64; 4]; 4],
}

impl Persp {
    fn new(fovy: f64, aspect: f64, n: f64, f: f64) -> Persp {
        let t = 1.0 / (fovy / 2.0).tan();
        Persp {
            m: [
                [t / aspect, 0.0, 0.0, 0.0],
                [0.0, t, 0.0, 0.0],
                [0.0, 0.0, (f + n) / (n - f), 2.0 * f * n / (n - f)],
                [0.0, 0.0, -1.0, 0.0],
            ],
        }
    }
    fn clip(&self, p: [f64; 3]) -> [f32; 4] {
        let mut c = [0f32; 4];
        for i in 0..4 {
            c[i] = (self.m[i][0] * p[0] + self.m[i][1] * p[1] + self.m[i][2] * p[2] + self.m[i][3]) as f32;
        }
        c
    }
}

#[test]
fn near_plane_clipping_interpolation_and_depth_are_analytic() {
    each_engine(|| {
        let (w, h) = (96, 64);
        let (fovy, n, f) = (1.0f64, 0.1, 100.0);
        let aspect = w as f64 / h as f64;
        let p = Persp::new(fovy, aspect, n, f);
        let tri = [[-5.0, -1.0, 2.0], [5.0, -1.0, 2.0], [0.0, -1.0, -50.0]];
        // Attribute: the eye-space x of the point (linear on the triangle, so perspective-correct
        // interpolation must reproduce it exactly at every hit point).
        let verts: Vec<([f32; 4], f32)> = tri.iter().map(|q| (p.clip(*q), q[0] as f32)).collect();
        let mut fb = Framebuffer::new(w, h, Attachments::COLOR_DEPTH).unwrap();
        let st = RasterState::new(w, h).with_depth(CompareFunc::Less, true);
        draw(&mut fb, &st, &ClipVs, &AttrFsLate, &verts, &[0, 1, 2], Topology::Triangles, Exec::Serial).unwrap();
        let color = fb.read_color();
        let depth = fb.read_depth();
        let t = (fovy / 2.0).tan();
        // The analytic answer at a window point: ray through it, hit on y = −1, inside the triangle?
        let hit = |wx: f64, wy: f64| -> Option<(f64, f64)> {
            let (xn, yn) = (2.0 * wx / w as f64 - 1.0, 2.0 * wy / h as f64 - 1.0);
            let d = [xn * t * aspect, yn * t, -1.0];
            if d[1] >= 0.0 {
                return None;
            }
            let s = -1.0 / d[1];
            let q = [s * d[0], -1.0, s * d[2]];
            if s < n || s > f {
                return None;
            }
            let e = |a: [f64; 3], b: [f64; 3]| (b[0] - a[0]) * (q[2] - a[2]) - (b[2] - a[2]) * (q[0] - a[0]);
            let (e0, e1, e2) = (e(tri[0], tri[1]), e(tri[1], tri[2]), e(tri[2], tri[0]));
            let inside = (e0 >= 0.0 && e1 >= 0.0 && e2 >= 0.0) || (e0 <= 0.0 && e1 <= 0.0 && e2 <= 0.0);
            inside.then_some((q[0], s))
        };
        let (mut checked, mut covered) = (0, 0);
        for y in 0..h {
            for x in 0..w {
                let (cx, cy) = (x as f64 + 0.5, y as f64 + 0.5);
                let want = hit(cx, cy);
                // Skip pixels within 0.01 px of a boundary: their coverage is the tie rule's call.
                let ambiguous = [(0.01, 0.0), (-0.01, 0.0), (0.0, 0.01), (0.0, -0.01)]
                    .iter()
                    .any(|(ox, oy)| hit(cx + ox, cy + oy).is_some() != want.is_some());
                if ambiguous {
                    continue;
                }
                checked += 1;
                let i = y * w + x;
                let got = depth[i] < 1.0;
                assert_eq!(got, want.is_some(), "coverage at ({x}, {y})");
                if let Some((ex, s)) = want {
                    covered += 1;
                    let attr = color[i][0] as f64;
                    // Snapping moves vertices by up to 1/512 px, which moves the attribute by up to
                    // its window-space gradient times that; allow twice it plus f32 rounding.
                    let grad = [(0.01, 0.0), (0.0, 0.01)]
                        .iter()
                        .filter_map(|(ox, oy)| hit(cx + ox, cy + oy).map(|(v, _)| ((v - ex) / 0.01).abs()))
                        .fold(0.0, f64::max);
                    let tol = 2e-6 * (1.0 + ex.abs()) + 2.0 * grad / 256.0;
                    assert!((attr - ex).abs() < tol, "attribute at ({x}, {y}): {attr} vs {ex} (tol {tol})");
                    // Window depth of eye depth s: z_ndc = (f + n)/(f − n) − 2fn/((f − n)s).
                    let zn = (f + n) / (f - n) - 2.0 * f * n / ((f - n) * s);
                    let zw = 0.5 * zn + 0.5;
                    assert!((depth[i] as f64 - zw).abs() < 2e-6, "depth at ({x}, {y}): {} vs {zw}", depth[i]);
                }
            }
        }
        assert!(covered > 1500 && checked > 5000, "covered {covered}, checked {checked}");
    });
}

#[test]
fn huge_coordinates_are_clipped_to_the_analytic_coverage() {
    each_engine(|| {
        let (w, h) = (64, 64);
        // Clip-space triangle (ortho, w = 1) with vertices at ±1e20: the half-plane y ≥ x·0.5 + c
        // restricted to the viewport (the third vertex far away keeps the region a half-plane).
        // (In f32 the line through them is y = x/2 exactly; no pixel centre lies on it.)
        let a = ([-1e20f32, -0.5e20, 0.0, 1.0], 0.0);
        let b = ([1e20f32, 0.5e20, 0.0, 1.0], 0.0);
        let c = ([0.0f32, 1e20, 0.0, 1.0], 0.0);
        let mut fb = Framebuffer::new(w, h, Attachments::STENCIL).unwrap();
        draw(&mut fb, &incr_state(w, h), &ClipVs, &NoColor, &[a, b, c], &[0, 1, 2], Topology::Triangles, Exec::Serial)
            .unwrap();
        let s = fb.read_stencil();
        for y in 0..h {
            for x in 0..w {
                let (xn, yn) = (2.0 * (x as f64 + 0.5) / w as f64 - 1.0, 2.0 * (y as f64 + 0.5) / h as f64 - 1.0);
                let d = yn - 0.5 * xn;
                assert_eq!(s[y * w + x] == 1, d > 0.0, "({x}, {y})");
            }
        }
    });
}

/// A triangle whose snapped window coordinates do not fit i32 (a viewport ten million pixels
/// wide, the widest accepted, placed so that the target sees one corner of it) keeps its full
/// setup as its record instead of a compact one: its edge through the target covers exactly
/// the pixel centres on its side, found from the vertices' own window coordinates (centres
/// within 0.01 pixel of the edge, where snapping could decide, are not checked).
#[test]
fn triangles_past_i32_window_coordinates_cover_analytically() {
    each_engine(|| {
        let (w, h) = (64, 64);
        let vp = Viewport { x: -9.9e6, y: -9.9e6, width: 1e7, height: 1e7 };
        let mut st = incr_state(w, h);
        st.viewport = vp;
        let clip = |xw: f64, yw: f64| {
            [((xw - vp.x) / vp.width * 2.0 - 1.0) as f32, ((yw - vp.y) / vp.height * 2.0 - 1.0) as f32, 0.0, 1.0]
        };
        // The edge a → b runs along y = x/2 + 10.3 through the target; c is far above it, so in
        // the target the triangle is the half-plane above the edge.
        let (a, b, c) = (clip(-9.9e6, -4.95e6 + 10.3), clip(9.0e4, 4.5e4 + 10.3), clip(-9.9e6, 9.0e4));
        let window = |p: [f32; 4]| {
            let (xn, yn) = (p[0] as f64, p[1] as f64);
            ((xn + 1.0) * 0.5 * vp.width + vp.x, (yn + 1.0) * 0.5 * vp.height + vp.y)
        };
        let ((ax, ay), (bx, by)) = (window(a), window(b));
        assert!(ax * 256.0 < i32::MIN as f64, "the far vertex must lie past i32 in sub-pixels");
        let mut fb = Framebuffer::new(w, h, Attachments::STENCIL).unwrap();
        let verts = [(a, 0.0), (b, 0.0), (c, 0.0)];
        draw(&mut fb, &st, &ClipVs, &NoColor, &verts, &[0, 1, 2], Topology::Triangles, Exec::Serial).unwrap();
        let s = fb.read_stencil();
        let len = ((bx - ax).powi(2) + (by - ay).powi(2)).sqrt();
        let (mut checked, mut covered) = (0, 0);
        for y in 0..h {
            for x in 0..w {
                let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
                let d = ((bx - ax) * (py - ay) - (by - ay) * (px - ax)) / len;
                if d.abs() < 0.01 {
                    continue;
                }
                checked += 1;
                covered += (d > 0.0) as usize;
                assert_eq!(s[y * w + x] == 1, d > 0.0, "({x}, {y}): {d} from the edge");
            }
        }
        assert!(checked > 4000 && covered > 1000 && covered < 3500, "checked {checked}, covered {covered}");
    });
}

#[test]
fn degenerate_and_non_finite_are_dropped() {
    each_engine(|| {
        let (w, h) = (16, 16);
        let verts = vec![
            ([0.0f32, 0.0, 0.0, 1.0], 0.0),
            ([0.5, 0.5, 0.0, 1.0], 0.0),
            ([1.0, 1.0, 0.0, 1.0], 0.0), // collinear with the first two: zero area
            ([f32::NAN, 0.0, 0.0, 1.0], 0.0),
            ([f32::INFINITY, 0.0, 0.0, 1.0], 0.0),
            ([0.0, 0.0, 0.0, 0.0], 0.0), // w = 0 at the eye
        ];
        let idx = [0, 1, 2, 3, 1, 0, 4, 1, 0, 5, 1, 2, 5, 5, 5];
        let mut fb = Framebuffer::new(w, h, Attachments::STENCIL).unwrap();
        let stats =
            draw(&mut fb, &incr_state(w, h), &ClipVs, &NoColor, &verts, &idx, Topology::Triangles, Exec::Serial)
                .unwrap();
        assert_eq!(stats.non_finite, 2);
        assert!(fb.read_stencil().iter().all(|&s| s == 0));
    });
}

/// Polygon mode LINE with polygon offset sets the whole clipped polygon up for its depth slope,
/// wherever the viewport lies: with the viewport ten million pixels off the target, that setup's
/// edge functions (never used) overflowed i64, which a build with overflow checks (`cargo test`
/// without `--release`) turned into a panic. Nothing of the triangle reaches the target.
#[test]
fn far_viewport_offset_lines_set_up_without_overflow() {
    each_engine(|| {
        let mut fb = Framebuffer::new(64, 64, Attachments::COLOR_DEPTH).unwrap();
        let mut st = RasterState::new(64, 64).with_depth(CompareFunc::Less, true);
        st.viewport = Viewport { x: 1e7, y: 1e7, width: 1e7, height: 1e7 };
        st.polygon_mode = PolygonMode::Line;
        st.polygon_offset = Some(PolygonOffset { factor: 1.0, units: 1.0 });
        let v = [([-1.0f32, -1.0, 0.5, 1.0], 0.5f32), ([1.0, -1.0, 0.5, 1.0], 0.5), ([-1.0, 1.0, 0.5, 1.0], 0.5)];
        let stats = draw(&mut fb, &st, &ClipVs, &AttrFs, &v, &[0, 1, 2], Topology::Triangles, Exec::Serial).unwrap();
        assert_eq!(stats.rasterized, 0);
        assert!(fb.read_depth().iter().all(|&d| d == 1.0));
    });
}

#[test]
fn bad_indices_are_errors() {
    each_engine(|| {
        let mut fb = Framebuffer::new(4, 4, Attachments::STENCIL).unwrap();
        let v = [([0.0f32, 0.0, 0.0, 1.0], 0.0)];
        let st = incr_state(4, 4);
        let e = draw(&mut fb, &st, &ClipVs, &NoColor, &v, &[0, 0, 3], Topology::Triangles, Exec::Serial).unwrap_err();
        assert_eq!(e, DrawError::IndexOutOfRange { position: 2, index: 3, vertices: 1 });
        // The first bad index is named: one just past the last vertex, the largest u32.
        let e =
            draw(&mut fb, &st, &ClipVs, &NoColor, &v, &[0, 0, 0, 0, 1, u32::MAX], Topology::Triangles, Exec::Serial)
                .unwrap_err();
        assert_eq!(e, DrawError::IndexOutOfRange { position: 4, index: 1, vertices: 1 });
        let e = draw(&mut fb, &st, &ClipVs, &NoColor, &v, &[u32::MAX, 0, 0], Topology::Triangles, Exec::Serial)
            .unwrap_err();
        assert_eq!(e, DrawError::IndexOutOfRange { position: 0, index: u32::MAX, vertices: 1 });
        let e = draw(&mut fb, &st, &ClipVs, &NoColor, &v, &[0, 0], Topology::Triangles, Exec::Serial).unwrap_err();
        assert!(matches!(e, DrawError::IndexCount { .. }));
    });
}

#[test]
fn depth_funcs_through_draws() {
    each_engine(|| {
        use CompareFunc::*;
        let (w, h) = (8, 8);
        // A full-screen pair at window depth 0.5 against a buffer cleared to 0.25 / 0.5 / 0.75.
        let v = [[0.0, 0.0, 0.5, 1.0], [8.0, 0.0, 0.5, 1.0], [8.0, 8.0, 0.5, 1.0], [0.0, 8.0, 0.5, 1.0]];
        for (func, want) in [
            (Never, [false, false, false]),
            (Less, [false, false, true]),
            (Equal, [false, true, false]),
            (LessEqual, [false, true, true]),
            (Greater, [true, false, false]),
            (NotEqual, [true, false, true]),
            (GreaterEqual, [true, true, false]),
            (Always, [true, true, true]),
        ] {
            for (clear, w_) in [0.25f32, 0.5, 0.75].iter().zip(want) {
                let mut fb = Framebuffer::new(w, h, Attachments::COLOR_DEPTH).unwrap();
                fb.clear_depth(*clear);
                let st = RasterState::new(w, h).with_depth(func, true);
                draw(
                    &mut fb,
                    &st,
                    &WinVs { w: 8.0, h: 8.0 },
                    &AttrFs,
                    &v,
                    &[0, 1, 2, 0, 2, 3],
                    Topology::Triangles,
                    Exec::Serial,
                )
                .unwrap();
                assert!(fb.read_rgba8().iter().all(|p| (p[0] == 255) == w_), "{func:?} against {clear}");
                let d = fb.read_depth()[0];
                assert_eq!(d, if w_ { 0.5 } else { *clear }, "{func:?} depth write");
            }
        }
    });
}

#[test]
fn culling_and_facing() {
    each_engine(|| {
        let (w, h) = (8, 8);
        let ccw = [[0.0, 0.0, 0.5, 1.0], [8.0, 0.0, 0.5, 1.0], [0.0, 8.0, 0.5, 1.0]];
        let count = |cull: CullFace, ff: FrontFace, idx: &[u32]| {
            let mut fb = Framebuffer::new(w, h, Attachments::STENCIL).unwrap();
            let mut st = incr_state(w, h);
            st.cull = cull;
            st.front_face = ff;
            draw(&mut fb, &st, &WinVs { w: 8.0, h: 8.0 }, &NoColor, &ccw, idx, Topology::Triangles, Exec::Serial)
                .unwrap();
            fb.read_stencil().iter().filter(|&&s| s > 0).count()
        };
        assert!(count(CullFace::None, FrontFace::Ccw, &[0, 1, 2]) > 0);
        assert_eq!(count(CullFace::Back, FrontFace::Ccw, &[0, 2, 1]), 0);
        assert!(count(CullFace::Back, FrontFace::Ccw, &[0, 1, 2]) > 0);
        assert_eq!(count(CullFace::Front, FrontFace::Ccw, &[0, 1, 2]), 0);
        assert!(count(CullFace::Front, FrontFace::Cw, &[0, 1, 2]) > 0);
        assert_eq!(count(CullFace::FrontAndBack, FrontFace::Ccw, &[0, 1, 2]), 0);
    });
}

#[test]
fn polygon_offset_moves_depth_by_gl_formula() {
    each_engine(|| {
        let (w, h) = (8, 8);
        // A slope of 0.01 per pixel in x: depth 0.5 + 0.01·(x − 0).
        let v = [[0.0, 0.0, 0.5, 0.0], [8.0, 0.0, 0.58, 0.0], [0.0, 8.0, 0.5, 0.0]];
        let depth = |off: Option<PolygonOffset>| {
            let mut fb = Framebuffer::new(w, h, Attachments::DEPTH).unwrap();
            let mut st = RasterState::new(w, h).with_depth(CompareFunc::Always, true);
            st.polygon_offset = off;
            draw(&mut fb, &st, &WinVs { w: 8.0, h: 8.0 }, &NoColor, &v, &[0, 1, 2], Topology::Triangles, Exec::Serial)
                .unwrap();
            fb.read_depth()[0]
        };
        let base = depth(None);
        let off = depth(Some(PolygonOffset { factor: 2.0, units: 4.0 }));
        // m = 0.01 (f32 vertex rounding aside), r = 2^-24 for z in [0.5, 1).
        let want = 2.0 * 0.01 + 4.0 * 2f64.powi(-24);
        assert!(((off - base) as f64 - want).abs() < 2e-6, "{} vs {want}", off - base);
    });
}

#[test]
fn scissor_and_color_mask() {
    each_engine(|| {
        // Scissor boxes starting at odd and even columns and rows: the two triangles are small
        // enough to be drawn from their coverage masks, whose quads start at even coordinates,
        // so a box's first column or row may cut a quad.
        let (w, h) = (8, 8);
        let v = [[0.0, 0.0, 0.5, 1.0], [8.0, 0.0, 0.5, 1.0], [8.0, 8.0, 0.5, 1.0], [0.0, 8.0, 0.5, 1.0]];
        for (x0, y0, sw, sh) in [(2, 1, 3, 2), (3, 2, 4, 3), (1, 3, 6, 5), (5, 0, 1, 8)] {
            let mut fb = Framebuffer::new(w, h, Attachments::COLOR_DEPTH).unwrap();
            fb.clear_color([0.0, 0.0, 0.5, 0.25]);
            let mut st = RasterState::new(w, h);
            st.scissor = Some(Rect { x: x0, y: y0, width: sw, height: sh });
            st.color_mask = [true, true, false, false];
            let (vs, idx) = (WinVs { w: 8.0, h: 8.0 }, [0, 1, 2, 0, 2, 3]);
            draw(&mut fb, &st, &vs, &AttrFs, &v, &idx, Topology::Triangles, Exec::Serial).unwrap();
            let c = fb.read_color();
            for y in 0..h {
                for x in 0..w {
                    let inside = (x0..x0 + sw).contains(&(x as i64)) && (y0..y0 + sh).contains(&(y as i64));
                    let want = if inside { [1.0, 0.0, 0.5, 0.25] } else { [0.0, 0.0, 0.5, 0.25] };
                    assert_eq!(c[y * w + x], want, "({x}, {y}) with the box at ({x0}, {y0})");
                }
            }
        }
    });
}

#[test]
fn lines_one_pixel_per_column() {
    each_engine(|| {
        let (w, h) = (16, 16);
        let v = [[0.5, 0.5, 0.5, 1.0], [12.5, 4.5, 0.5, 1.0], [3.2, 1.0, 0.5, 1.0], [3.7, 14.0, 0.5, 1.0]];
        let mut fb = Framebuffer::new(w, h, Attachments::STENCIL).unwrap();
        draw(
            &mut fb,
            &incr_state(w, h),
            &WinVs { w: 16.0, h: 16.0 },
            &NoColor,
            &v,
            &[0, 1, 2, 3],
            Topology::Lines,
            Exec::Serial,
        )
        .unwrap();
        let s = fb.read_stencil();
        let mut want = vec![0u8; w * h];
        // x-major segment: columns with centre x in [0.5, 12.5), i.e. 0..=11 (the end column is
        // left out), one pixel each, on the row containing y(x + 0.5) = 0.5 + x/3.
        for x in 0..12usize {
            want[(0.5 + x as f64 / 3.0).floor() as usize * w + x] += 1;
        }
        // y-major segment: rows with centre y in [1, 14), i.e. 1..=13, all in column 3.
        for y in 1..14 {
            want[y * w + 3] += 1;
        }
        assert_eq!(s, want);
    });
}

#[test]
fn polygon_mode_line_draws_edges() {
    each_engine(|| {
        let (w, h) = (16, 16);
        let v = [[1.5, 1.5, 0.5, 1.0], [13.5, 1.5, 0.5, 1.0], [1.5, 13.5, 0.5, 1.0]];
        let mut fb = Framebuffer::new(w, h, Attachments::STENCIL).unwrap();
        let mut st = incr_state(w, h);
        st.polygon_mode = PolygonMode::Line;
        draw(&mut fb, &st, &WinVs { w: 16.0, h: 16.0 }, &NoColor, &v, &[0, 1, 2], Topology::Triangles, Exec::Serial)
            .unwrap();
        let s = fb.read_stencil();
        assert!(s[w + 5] > 0, "bottom edge");
        assert!(s[5 * w + 1] > 0, "left edge");
        assert_eq!(s[4 * w + 4], 0, "interior stays empty");
        // Back-face culling applies in LINE mode too.
        let mut fb = Framebuffer::new(w, h, Attachments::STENCIL).unwrap();
        st.cull = CullFace::Back;
        draw(&mut fb, &st, &WinVs { w: 16.0, h: 16.0 }, &NoColor, &v, &[0, 2, 1], Topology::Triangles, Exec::Serial)
            .unwrap();
        assert!(fb.read_stencil().iter().all(|&s| s == 0));
    });
}

/// dFdx/dFdy of a varying u = x/8 (window) is 1/8 per pixel in x and 0 in y, helpers included.
#[test]
fn derivatives_from_quads() {
    each_engine(|| {
        struct DerivFs;
        impl FragmentShader<1> for DerivFs {
            fn shade(&self, f: &Fragment<1>) -> Option<[f32; 4]> {
                Some([f.dfdx(0), f.dfdy(0), f.dfdx_of(|v| v[0] * v[0]), 1.0])
            }
        }
        let (w, h) = (16, 16);
        // One thin triangle: most of its quads have helper lanes.
        let v = [[0.0, 0.0, 0.5, 0.0], [16.0, 0.0, 0.5, 2.0], [0.0, 3.0, 0.5, 0.0]];
        let mut fb = Framebuffer::new(w, h, Attachments::COLOR_DEPTH).unwrap();
        draw(
            &mut fb,
            &RasterState::new(w, h),
            &WinVs { w: 16.0, h: 16.0 },
            &DerivFs,
            &v,
            &[0, 1, 2],
            Topology::Triangles,
            Exec::Serial,
        )
        .unwrap();
        let c = fb.read_color();
        let mut n = 0;
        for y in 0..h {
            for x in 0..w {
                let p = c[y * w + x];
                if p[3] == 1.0 {
                    n += 1;
                    assert!((p[0] - 0.125).abs() < 1e-6, "dFdx at ({x}, {y}) = {}", p[0]);
                    assert!(p[1].abs() < 1e-6, "dFdy at ({x}, {y}) = {}", p[1]);
                    // d(u²)/dx over the quad's row: (u+1/8)² − u² with u at the row's left lane.
                    let u0 = ((x & !1) as f32 + 0.5) / 8.0;
                    assert!((p[2] - ((u0 + 0.125).powi(2) - u0 * u0)).abs() < 1e-5);
                }
            }
        }
        assert!(n > 10);
    });
}

#[test]
fn shared_vertices_prepared_once_draw_what_unshared_ones_draw() {
    // Grids of shared vertices (each used by up to six triangles, so the draw prepares every
    // vertex once and bins unclipped triangles of up to four tiles by their boxes alone, to be
    // set up in each tile), some pushed outside the frustum, behind the eye or to NaN, against
    // the same triangles with every corner its own vertex (set up once, in assembly). Three
    // grids: 10-pixel cells, 2-pixel cells (the small-triangle coverage masks), and cells
    // wider than two tiles (records even with shared vertices); one varying flat. (The
    // unshared corners are shaded in assembly; a third form shares each cell's diagonal and
    // is shaded before it.) A fourth grid has its corners exactly on pixel centres, 2 pixels
    // apart (w = 1): every edge runs through centres, so the tie rule decides on every one —
    // the small triangles' block masks from their records among them.
    for (case, (n, w, h)) in [(12, 96, 80), (60, 150, 120), (4, 420, 300), (44, 96, 96)].into_iter().enumerate() {
        let mut rng = TestRng(17 + case as u64);
        let mut v: Vec<[f32; 8]> = vec![];
        let centres = case == 3;
        for j in 0..n {
            for i in 0..n {
                let (x, y) = if centres {
                    let at = |k: usize, size: usize| ((3 + 2 * k) as f32 + 0.5) * 2.0 / size as f32 - 1.0;
                    (at(i, w), at(j, h))
                } else {
                    (i as f32 / (n - 1) as f32 * 2.4 - 1.2, j as f32 / (n - 1) as f32 * 2.4 - 1.2)
                };
                let w = if centres { 1.0 } else { 1.0 + rng.f() * 0.5 };
                let z = rng.f() * 2.0 - 1.0;
                let mut p = [x * w, y * w, z * w, w, rng.f(), rng.f(), 0.0, 0.0];
                match (i * 7 + j * 3) % 29 {
                    0 => p[3] = -0.5,
                    1 => p[0] = f32::NAN,
                    2 => p[2] = 3.0 * w,
                    _ => {}
                }
                v.push(p);
            }
        }
        let mut idx = vec![];
        for j in 0..n - 1 {
            for i in 0..n - 1 {
                let a = (j * n + i) as u32;
                idx.extend_from_slice(&[a, a + 1, a + n as u32 + 1, a, a + n as u32 + 1, a + n as u32]);
            }
        }
        let unshared: Vec<[f32; 8]> = idx.iter().map(|&i| v[i as usize]).collect();
        let seq: Vec<u32> = (0..unshared.len() as u32).collect();
        // Each cell's two triangles sharing their diagonal's two corners (1.5 indices a
        // vertex: shaded before assembly, not prepared).
        let (mut partly, mut pidx) = (vec![], vec![]);
        for c in idx.chunks(6) {
            let k = partly.len() as u32;
            partly.extend([c[0], c[1], c[2], c[5]].map(|i| v[i as usize]));
            pidx.extend_from_slice(&[k, k + 1, k + 2, k, k + 2, k + 3]);
        }
        struct Pass;
        impl VertexShader<2> for Pass {
            type Vertex = [f32; 8];
            const FLAT: u64 = 0b10;
            fn shade(&self, v: &[f32; 8]) -> VsOut<2> {
                VsOut { position: [v[0], v[1], v[2], v[3]], varyings: [v[4], v[5]] }
            }
        }
        struct Show;
        impl FragmentShader<2> for Show {
            fn shade(&self, f: &Fragment<2>) -> Option<[f32; 4]> {
                Some([f.varyings[0], f.varyings[1], f.frag_coord[2], 1.0])
            }
        }
        // With polygon offset and without: without, the unshared corners are set up four
        // triangles at a time in lanes (setup_lanes.rs) — every four of a grid with a bad
        // vertex refused and set up one by one.
        for offset in [Some(PolygonOffset { factor: 1.0, units: 2.0 }), None] {
            let mut st = RasterState::new(w, h).with_depth(CompareFunc::LessEqual, true);
            st.cull = CullFace::Back;
            st.polygon_offset = offset;
            let run = |verts: &[[f32; 8]], ix: &[u32]| {
                let mut fb = Framebuffer::new(w, h, Attachments::COLOR_DEPTH).unwrap();
                let stats = draw(&mut fb, &st, &Pass, &Show, verts, ix, Topology::Triangles, Exec::Parallel).unwrap();
                (stats, fb.read_rgba8(), fb.read_depth().iter().map(|d| d.to_bits()).collect::<Vec<_>>())
            };
            let (sa, ca, da) = run(&v, &idx);
            let (sb, cb, db) = run(&unshared, &seq);
            let (sc, cc, dc) = run(&partly, &pidx);
            assert_eq!(sa, sb, "grid {case}");
            assert_eq!(sa, sc, "grid {case}");
            assert!(ca == cc && da == dc, "grid {case}: vertices shaded before assembly draw differently");
            assert!(sa.non_finite > 0 && sa.rasterized > 4, "grid {case}: {sa:?}");
            let background = ca.iter().filter(|p| **p == [0, 0, 0, 0]).count();
            assert!(background < w * h / 2, "grid {case}: {background} background pixels");
            assert!(ca == cb && da == db, "grid {case}: shared and unshared vertices draw differently");
        }
    }
}

/// Clip position and four varyings, passed through (vertex = the eight values).
struct Vs4;
impl VertexShader<4> for Vs4 {
    type Vertex = [f32; 8];
    fn shade(&self, v: &[f32; 8]) -> VsOut<4> {
        VsOut { position: [v[0], v[1], v[2], v[3]], varyings: [v[4], v[5], v[6], v[7]] }
    }
}

/// Writes (v0, v1, v2, v3) and reads varyings `reads` (a mask over the four), declaring
/// `declares`: a shader reading more than it declares sees 0.0 for the rest.
struct Fs4 {
    reads: u64,
    declares: u64,
}
impl FragmentShader<4> for Fs4 {
    fn varyings_read(&self) -> u64 {
        self.declares
    }
    fn shade(&self, f: &Fragment<4>) -> Option<[f32; 4]> {
        let v = |k: usize| if self.reads & (1 << k) != 0 { f.varyings[k] } else { 0.25 };
        Some([v(0), v(1), v(2), v(3)])
    }
    fn shade_quad(&self, q: &Quad<4>, _alive: [bool; 4]) -> [Option<[f32; 4]>; 4] {
        let v = |k: usize| if self.reads & (1 << k) != 0 { q.varying(k) } else { [0.25; 4] };
        let c = [v(0), v(1), v(2), v(3)];
        std::array::from_fn(|l| Some([c[0][l], c[1][l], c[2][l], c[3][l]]))
    }
}

/// `FragmentShader::varyings_read`: a shader declaring only the varyings it reads draws the
/// bytes it draws declaring all of them, on every path — small triangles from records (their
/// later lines, holding only undeclared planes, left unwritten over the kept slots of earlier
/// draws), large ones, clipped ones, and shared vertices set up in the tiles; and a varying
/// read but not declared reads as 0.0 everywhere, never as a plane left by an earlier draw
/// that did read it (each case drawn right after a draw of all four, with other values).
#[test]
fn undeclared_varyings_are_left_out_and_read_as_zero() {
    let (w, h) = (320, 200);
    let mut rng = TestRng(91);
    let mut soup: Vec<[f32; 8]> = vec![];
    for k in 0..6000 {
        // Mostly ~10-pixel triangles, some wide, some crossing the near plane (w < 0 corners).
        let (x, y, z) = (rng.f() * 2.2 - 1.1, rng.f() * 2.2 - 1.1, rng.f() * 1.8 - 0.9);
        let s = if k % 50 == 0 { 0.6 } else { 0.03 };
        let wq = if k % 97 == 0 { [1.0, -0.5, 2.0] } else { [1.0, 1.0 + rng.f(), 1.0] };
        let mut corner =
            |dx: f32, dy: f32, w: f32| [(x + dx) * w, (y + dy) * w, z * w, w, rng.f(), rng.f(), rng.f(), rng.f()];
        let c = [corner(0.0, 0.0, wq[0]), corner(s, 0.0, wq[1]), corner(0.0, s, wq[2])];
        soup.extend(c);
    }
    let soup_idx: Vec<u32> = (0..soup.len() as u32).collect();
    // A grid of shared vertices (prepared once, triangles set up in their tiles).
    let n = 40;
    let mut grid: Vec<[f32; 8]> = vec![];
    for j in 0..n {
        for i in 0..n {
            let (x, y) = (i as f32 / (n - 1) as f32 * 2.2 - 1.1, j as f32 / (n - 1) as f32 * 2.2 - 1.1);
            let w = 1.0 + rng.f() * 0.5;
            grid.push([x * w, y * w, (rng.f() * 1.8 - 0.9) * w, w, rng.f(), rng.f(), rng.f(), rng.f()]);
        }
    }
    let mut grid_idx = vec![];
    for j in 0..n as u32 - 1 {
        for i in 0..n as u32 - 1 {
            let a = j * n as u32 + i;
            grid_idx.extend([a, a + 1, a + n as u32 + 1, a, a + n as u32 + 1, a + n as u32]);
        }
    }
    let st = RasterState::new(w, h).with_depth(CompareFunc::Less, true);
    for (name, verts, idx) in [("soup", &soup, &soup_idx), ("grid", &grid, &grid_idx)] {
        let render = |fs: &Fs4, vs: &[[f32; 8]]| {
            let mut fb = Framebuffer::new(w, h, Attachments::COLOR_DEPTH).unwrap();
            draw(&mut fb, &st, &Vs4, fs, vs, idx, Topology::Triangles, Exec::Parallel).unwrap();
            fb.read_color().iter().map(|c| c.map(f32::to_bits)).collect::<Vec<_>>()
        };
        // Other varying values for the draw of all four before each case.
        let other: Vec<[f32; 8]> = verts.iter().map(|v| [v[0], v[1], v[2], v[3], 0.9, 0.8, 0.7, 0.6]).collect();
        let all = Fs4 { reads: 0b1111, declares: u64::MAX };
        for reads in [0b0001, 0b0011, 0b0101, 0b1000] {
            render(&all, &other);
            let declared = render(&Fs4 { reads, declares: reads }, verts);
            render(&all, &other);
            let undeclared = render(&Fs4 { reads, declares: u64::MAX }, verts);
            assert!(declared == undeclared, "{name}, reads {reads:04b}: declaring fewer varyings changed the image");
            let drawn = declared.iter().filter(|c| c[3] != 0).count();
            assert!(drawn > w * h / 4, "{name}: {drawn} pixels drawn");
            // Reading one more varying than declared: 0.0 there, the rest unchanged.
            let extra = if reads & 0b0010 == 0 { 0b0010 } else { 0b0100 };
            render(&all, &other);
            let liar = render(&Fs4 { reads: reads | extra, declares: reads }, verts);
            let k = extra.trailing_zeros() as usize;
            for (p, (a, b)) in liar.iter().zip(&declared).enumerate() {
                if b[3] == 0 {
                    continue;
                }
                assert_eq!(
                    a[k],
                    0,
                    "{name}, reads {reads:04b}: pixel {p}'s undeclared varying {k} is {}",
                    f32::from_bits(a[k])
                );
                for c in (0..4).filter(|&c| c != k) {
                    assert_eq!(a[c], b[c], "{name}, reads {reads:04b}: pixel {p}, channel {c}");
                }
            }
        }
    }
}
