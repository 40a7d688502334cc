//! Golden images of small scenes, compared byte for byte with tests/golden/*.png.
//!
//! After an intended change to the rasterizer, regenerate them with
//!     PRTREF_BLESS=1 cargo test --release --test golden
//! and review the new PNGs before committing them.

mod common;

use glam::{DMat4, DVec3};
use prtref::io::FramebufferImages;
use prtref::raster::texture::{Filter, Sampler, Texture};
use prtref::raster::*;

fn check(name: &str, fb: &Framebuffer) {
    common::golden(name, &fb.to_image());
}

/// Position + colour/uv, transformed by one matrix.
struct MvpVs {
    mvp: DMat4,
}

impl VertexShader<3> for MvpVs {
    type Vertex = ([f64; 3], [f32; 3]);
    fn shade(&self, v: &Self::Vertex) -> VsOut<3> {
        let p = self.mvp * DVec3::from(v.0).extend(1.0);
        VsOut { position: [p.x as f32, p.y as f32, p.z as f32, p.w as f32], varyings: v.1 }
    }
}

struct ColorFs;
impl FragmentShader<3> for ColorFs {
    fn shade(&self, f: &Fragment<3>) -> Option<[f32; 4]> {
        Some([f.varyings[0], f.varyings[1], f.varyings[2], 1.0])
    }
}

struct TexFs<'a> {
    tex: &'a Texture,
    sampler: Sampler,
}
impl FragmentShader<3> for TexFs<'_> {
    fn shade(&self, f: &Fragment<3>) -> Option<[f32; 4]> {
        let uv = [f.varyings[0], f.varyings[1]];
        Some(self.tex.sample(&self.sampler, uv, [f.dfdx(0), f.dfdx(1)], [f.dfdy(0), f.dfdy(1)]))
    }
}

fn camera(w: usize, h: usize) -> DMat4 {
    let proj = prtref::math::perspective(0.9, w as f64 / h as f64, 0.1, 50.0);
    let view = prtref::math::look_at(DVec3::new(0.3, 1.2, 3.0), DVec3::ZERO, DVec3::Y);
    proj * view
}

#[test]
fn golden_overlapping_triangles() {
    let (w, h) = (64, 48);
    let verts = vec![
        ([-1.0, -0.5, 0.0], [1.0, 0.2, 0.2]),
        ([1.0, -0.5, -0.5], [1.0, 0.8, 0.2]),
        ([0.0, 1.0, 0.2], [0.9, 0.1, 0.5]),
        ([-1.2, 0.6, -0.8], [0.2, 0.9, 0.3]),
        ([0.2, -1.0, 0.6], [0.1, 0.6, 1.0]),
        ([1.1, 0.9, -0.2], [0.7, 1.0, 1.0]),
    ];
    let mut fb = Framebuffer::new(w, h, Attachments::COLOR_DEPTH).unwrap();
    fb.clear_color([0.05, 0.05, 0.1, 1.0]);
    let st = RasterState::new(w, h).with_depth(CompareFunc::Less, true);
    draw(
        &mut fb,
        &st,
        &MvpVs { mvp: camera(w, h) },
        &ColorFs,
        &verts,
        &[0, 1, 2, 3, 4, 5],
        Topology::Triangles,
        Exec::Parallel,
    )
    .unwrap();
    check("overlapping_triangles", &fb);
}

fn checker(n: usize) -> Texture {
    let mut t = vec![];
    for j in 0..n {
        for i in 0..n {
            let on = ((i / 4) + (j / 4)) % 2 == 0;
            t.push(if on { [230, 220, 200, 255] } else { [40, 60, 120, 255] });
        }
    }
    Texture::rgba8(n, n, &t, true).unwrap()
}

#[test]
fn golden_trilinear_floor() {
    let (w, h) = (96, 64);
    let s = 6.0;
    let verts = vec![
        ([-s, -0.5, -s], [0.0, 0.0, 0.0]),
        ([s, -0.5, -s], [8.0, 0.0, 0.0]),
        ([s, -0.5, s], [8.0, 8.0, 0.0]),
        ([-s, -0.5, s], [0.0, 8.0, 0.0]),
    ];
    let tex = checker(32);
    let mut fb = Framebuffer::new(w, h, Attachments::COLOR_DEPTH).unwrap();
    let st = RasterState::new(w, h).with_depth(CompareFunc::Less, true);
    let fs = TexFs { tex: &tex, sampler: Sampler::LINEAR_REPEAT };
    draw(
        &mut fb,
        &st,
        &MvpVs { mvp: camera(w, h) },
        &fs,
        &verts,
        &[0, 1, 2, 0, 2, 3],
        Topology::Triangles,
        Exec::Parallel,
    )
    .unwrap();
    check("trilinear_floor", &fb);
}

#[test]
fn golden_wireframe_and_lines() {
    let (w, h) = (64, 64);
    // An icosahedron-ish band: a ring of triangles around the y axis.
    let mut verts = vec![];
    let mut idx = vec![];
    for k in 0..8 {
        let a = k as f64 * std::f64::consts::TAU / 8.0;
        verts.push(([a.cos(), -0.6, a.sin()], [1.0, 1.0, 1.0]));
        verts.push(([(a + 0.4).cos() * 0.7, 0.6, (a + 0.4).sin() * 0.7], [1.0, 0.6, 0.2]));
    }
    for k in 0..8u32 {
        let (a, b, c, d) = (2 * k, 2 * k + 1, (2 * k + 2) % 16, (2 * k + 3) % 16);
        idx.extend([a, c, b, b, c, d]);
    }
    let mut fb = Framebuffer::new(w, h, Attachments::COLOR_DEPTH).unwrap();
    fb.clear_color([0.1, 0.1, 0.15, 1.0]);
    let mut st = RasterState::new(w, h).with_depth(CompareFunc::LessEqual, true);
    st.polygon_mode = PolygonMode::Line;
    st.cull = CullFace::Back;
    draw(&mut fb, &st, &MvpVs { mvp: camera(w, h) }, &ColorFs, &verts, &idx, Topology::Triangles, Exec::Parallel)
        .unwrap();
    check("wireframe", &fb);
}

#[test]
fn golden_pcf_shadow_lookup() {
    // A depth texture with a disc "occluder" at 0.3 over a background at 1.0, looked up by a
    // full-screen quad at reference depth 0.5 with NEAREST (left half) and LINEAR (right half).
    let n = 16;
    let mut d = vec![1.0f32; n * n];
    for j in 0..n {
        for i in 0..n {
            let (x, y) = (i as f32 + 0.5 - 8.0, j as f32 + 0.5 - 8.0);
            if x * x + y * y < 20.0 {
                d[j * n + i] = 0.3;
            }
        }
    }
    let depth = Texture::r32f(n, n, &d, false).unwrap();
    struct ShadowFs<'a> {
        t: &'a Texture,
    }
    impl FragmentShader<3> for ShadowFs<'_> {
        fn shade(&self, f: &Fragment<3>) -> Option<[f32; 4]> {
            let filter = if f.frag_coord[0] < 32.0 { Filter::Nearest } else { Filter::Linear };
            let u = (f.frag_coord[0] % 32.0) / 32.0;
            let v = f.frag_coord[1] / 32.0;
            let lit = self.t.shadow_proj(&Sampler::shadow(filter), [u, v, 0.5, 1.0]);
            Some([lit, lit, lit, 1.0])
        }
    }
    let verts = vec![
        ([-1.0, -1.0, 0.0], [0.0; 3]),
        ([1.0, -1.0, 0.0], [0.0; 3]),
        ([1.0, 1.0, 0.0], [0.0; 3]),
        ([-1.0, 1.0, 0.0], [0.0; 3]),
    ];
    let mut fb = Framebuffer::new(64, 32, Attachments::COLOR_DEPTH).unwrap();
    let st = RasterState::new(64, 32);
    draw(
        &mut fb,
        &st,
        &MvpVs { mvp: DMat4::IDENTITY },
        &ShadowFs { t: &depth },
        &verts,
        &[0, 1, 2, 0, 2, 3],
        Topology::Triangles,
        Exec::Parallel,
    )
    .unwrap();
    check("pcf_shadow", &fb);
}

/// The conformance kit's unclamped-colour case: vertex colours up to 1.9, halved in the
/// fragment shader. A pipeline that clamps the varying draws this at most half bright.
#[test]
fn golden_unclamped_vertex_color() {
    let (case, _) = prtref::conformance::cases::all()
        .into_iter()
        .find(|(c, _)| c.rule == "fig8.unclamped_vertex_color")
        .expect("the kit has the case");
    let img = prtref::conformance::draw(&case, std::path::Path::new("."), None).unwrap();
    assert!(img.pixels().any(|p| p.0[..3].iter().any(|&c| c > 200)), "colours above 1 survived to the write");
    common::golden("unclamped_vertex_color", &img);
}
