//! The comparison looks of the paper's figures: the OpenGL 1.x fixed-function pipeline
//! (Fig. 12's "fixed function"), evaluated per vertex (Gouraud) or per pixel (Phong, Fig. 6),
//! and a flat colour for wireframes (Fig. 10's first panel).
//!
//! Fixed-function lighting, GL 1.x §2.14.1 with the defaults a program gets: light model ambient
//! (0.2, 0.2, 0.2), light 0 directional with ambient 0, diffuse = the scene's light colour,
//! specular = its specular colour; glColorMaterial(GL_AMBIENT_AND_DIFFUSE) so the material's
//! ambient is its diffuse; local viewer off, so the half vector is normalize(l + (0, 0, 1)) in eye
//! space; the specular term only where n·l > 0:
//!     c = 0.2·d + d·L_d·max(n·l, 0) + s·L_s·max(n·h, 0)^shininess.

use glam::{DMat3, DMat4, DVec3};

use super::hybrid::{HybridVertex, VARYINGS};
use crate::math::max_sel;
use crate::raster::{Fragment, FragmentShader, VertexShader, VsOut};

#[derive(Clone, Copy, Debug)]
pub struct FixedLight {
    /// Towards the light, eye space, unit.
    pub l_eye: [f32; 3],
    pub diffuse: [f32; 3],
    pub specular: [f32; 3],
}

#[derive(Clone, Copy, Debug)]
pub struct FixedMaterial {
    pub diffuse: [f32; 3],
    pub specular: [f32; 3],
    pub shininess: f32,
}

/// GL 1.x's lighting equation for a unit eye-space normal.
pub fn gl_lighting(n: [f32; 3], light: &FixedLight, m: &FixedMaterial) -> [f32; 3] {
    let l = light.l_eye;
    // max as GLSL's select (f32::max may give either zero for ±0, differently per machine)
    let ndl = max_sel(n[0] * l[0] + n[1] * l[1] + n[2] * l[2], 0.0);
    let h = [l[0], l[1], l[2] + 1.0];
    let hl = (h[0] * h[0] + h[1] * h[1] + h[2] * h[2]).sqrt().max(1e-30);
    let ndh = max_sel((n[0] * h[0] + n[1] * h[1] + n[2] * h[2]) / hl, 0.0);
    let spec = if ndl > 0.0 && m.specular.iter().any(|&c| c > 0.0) { libm::powf(ndh, m.shininess) } else { 0.0 };
    let mut c = [0f32; 3];
    for k in 0..3 {
        c[k] = 0.2 * m.diffuse[k] + m.diffuse[k] * light.diffuse[k] * ndl + m.specular[k] * light.specular[k] * spec;
    }
    c
}

/// Passes the eye-space normal (9–11) and, for Gouraud, the lit colour (12–14); the other
/// varyings of the hybrid layout are unused.
pub struct FixedVs {
    pub view: DMat4,
    pub proj: DMat4,
    pub light: FixedLight,
    pub material: FixedMaterial,
    /// Light per vertex (Gouraud) or leave it to the fragment shader (Phong).
    pub per_vertex: bool,
}

impl VertexShader<VARYINGS> for FixedVs {
    type Vertex = HybridVertex;
    fn shade(&self, v: &HybridVertex) -> VsOut<VARYINGS> {
        let eye = self.view.transform_point3(v.position);
        let clip = self.proj * eye.extend(1.0);
        let n = (DMat3::from_mat4(self.view) * v.normal).normalize_or(DVec3::Z);
        let nf = [n.x as f32, n.y as f32, n.z as f32];
        let c = if self.per_vertex { gl_lighting(nf, &self.light, &self.material) } else { [0.0; 3] };
        let mut var = [0f32; VARYINGS];
        var[0..2].copy_from_slice(&v.uv);
        var[9..12].copy_from_slice(&nf);
        var[12..15].copy_from_slice(&c);
        VsOut { position: [clip.x as f32, clip.y as f32, clip.z as f32, clip.w as f32], varyings: var }
    }
}

/// With a decal texture the lit colour is modulated by it (GL_MODULATE, uv in varyings 0–1).
pub struct FixedFs<'a> {
    pub light: FixedLight,
    pub material: FixedMaterial,
    pub per_vertex: bool,
    pub texture: Option<(&'a crate::raster::texture::Texture, crate::raster::texture::Sampler)>,
}

impl FragmentShader<VARYINGS> for FixedFs<'_> {
    fn shade(&self, f: &Fragment<VARYINGS>) -> Option<[f32; 4]> {
        let v = &f.varyings;
        let c = if self.per_vertex {
            [v[12], v[13], v[14]]
        } else {
            let n = [v[9], v[10], v[11]];
            let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt().max(1e-30);
            gl_lighting([n[0] / l, n[1] / l, n[2] / l], &self.light, &self.material)
        };
        let t = match &self.texture {
            Some((tex, s)) => tex.sample(s, [v[0], v[1]], [f.dfdx(0), f.dfdx(1)], [f.dfdy(0), f.dfdy(1)]),
            None => [1.0; 4],
        };
        Some([c[0] * t[0], c[1] * t[1], c[2] * t[2], 1.0])
    }
}

/// A flat colour (wireframes).
pub struct FlatFs(pub [f32; 3]);

impl FragmentShader<VARYINGS> for FlatFs {
    fn shade(&self, _: &Fragment<VARYINGS>) -> Option<[f32; 4]> {
        Some([self.0[0], self.0[1], self.0[2], 1.0])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gl_lighting_by_hand() {
        let light = FixedLight { l_eye: [0.0, 0.0, 1.0], diffuse: [1.0; 3], specular: [1.0; 3] };
        let m = FixedMaterial { diffuse: [0.5, 0.25, 0.0], specular: [0.5; 3], shininess: 10.0 };
        // Facing light and viewer: ambient 0.2·d + d + full specular 0.5.
        let c = gl_lighting([0.0, 0.0, 1.0], &light, &m);
        assert!((c[0] - (0.1 + 0.5 + 0.5)).abs() < 1e-6 && (c[2] - 0.5).abs() < 1e-6, "{c:?}");
        // Facing away: ambient only, no specular.
        let c = gl_lighting([0.0, 0.0, -1.0], &light, &m);
        assert_eq!(c, [0.1, 0.05, 0.0]);
    }
}
