//! The benchmark's shaders are held to the rule every quad shader follows: `shade_quad` gives,
//! lane by lane, the bits `shade` gives. Rendered both ways (the quad form, and the same shader
//! behind a wrapper that has only `shade`) on the bench's own workloads, compared as f32 bits.

#[path = "../benches/workloads/mod.rs"]
mod workloads;

use prtref::raster::*;
use workloads::*;

/// A shader without its `shade_quad`: the rasterizer's default runs `shade` per lane.
struct PerLane<F>(F);

impl<F: FragmentShader<4>> FragmentShader<4> for PerLane<F> {
    fn shade(&self, f: &Fragment<4>) -> Option<[f32; 4]> {
        self.0.shade(f)
    }
}

fn render(fs: &impl FragmentShader<4>, verts: &[[f32; 8]], idx: &[u32], w: usize, h: usize) -> Vec<[u32; 4]> {
    let mut fb = Framebuffer::new(w, h, Attachments::COLOR_DEPTH).unwrap();
    let st = RasterState::new(w, h).with_depth(CompareFunc::Less, true);
    fb.clear_depth(1.0);
    draw(&mut fb, &st, &PassVs, fs, verts, idx, Topology::Triangles, Exec::Serial).unwrap();
    fb.read_color().iter().map(|c| c.map(f32::to_bits)).collect()
}

#[test]
fn phong_quad_form_matches_its_fragment_form() {
    let shadow = ramp_shadow_map();
    let (w, h) = (160, 90);
    // (c)'s full-screen quad, and (a)'s small triangles (partly covered quads, depth-tested),
    // with their varyings spread over [−0.5, 1.5] so N·L, the clamp and the power all vary,
    // and some lanes outside the shadow map's [0, 1].
    let (qv, qi) = quad(0.0);
    let (mut tv, ti) = small_triangles(w, h);
    for (k, v) in tv.iter_mut().enumerate() {
        v[4] = (k % 17) as f32 / 8.0 - 0.5;
        v[5] = (k % 23) as f32 / 11.0 - 0.5;
        v[6] = (k % 7) as f32 / 6.0;
    }
    let mut lit = 0;
    for (verts, idx) in [(&qv, &qi), (&tv, &ti)] {
        let quad_form = render(&phong(&shadow), verts, idx, w, h);
        let per_lane = render(&PerLane(phong(&shadow)), verts, idx, w, h);
        for (i, (a, b)) in quad_form.iter().zip(&per_lane).enumerate() {
            assert_eq!(a, b, "pixel {i}: {:?} vs {:?}", a.map(f32::from_bits), b.map(f32::from_bits));
        }
        lit += quad_form.iter().filter(|c| f32::from_bits(c[0]) > 0.0).count();
    }
    assert!(lit > w * h, "the workloads should shade most pixels ({lit})");
}

#[test]
fn flat_quad_form_matches_its_fragment_form() {
    let (w, h) = (160, 90);
    let (verts, idx) = small_triangles(w, h);
    let quad_form = render(&FlatFs, &verts, &idx, w, h);
    assert_eq!(quad_form, render(&PerLane(FlatFs), &verts, &idx, w, h));
    assert!(quad_form.iter().filter(|c| c[3] == 1f32.to_bits()).count() > w * h / 2);
}
