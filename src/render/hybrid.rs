//! The paper's shaders (docs/paper.md §2.4 and §3, Fig. 8 and Fig. 9) as Rust vertex and fragment
//! shaders, line by line.
//!
//! Spaces: the paper works in eye space. Positions and normals here are in world space (objects
//! are placed at load), so gl_ModelViewMatrix is the camera's view matrix and the normal matrix
//! is its rotation (orthonormal, so its own inverse transpose). The light direction arrives in
//! eye space, as lightPosition0.xyz does in the paper.
//!
//! Objects without SH get, in place of the SH dot, Lambert's max(n·l, 0) (the same value an
//! unshadowed SH vertex gets from a delta light) — the paper leaves them to fixed function.

use glam::{DMat3, DMat4, DVec3};

use crate::raster::lanes::{F32x4, Mask4};
use crate::raster::texture::{Sampler, Texture};
use crate::raster::{Fragment, FragmentShader, VertexShader, VsOut};

/// A vertex of an object as the main pass sees it.
#[derive(Clone, Copy, Debug)]
pub struct HybridVertex {
    pub position: DVec3,
    pub normal: DVec3,
    pub uv: [f32; 2],
    /// The vertex's 16 transfer coefficients (zero for objects without SH).
    pub sh: [f32; 16],
}

/// Varyings: uv (0–1), shadow coordinate texcoord3 (2–5), vEye (6–8), vNormal (9–11),
/// vertexColor (12–14).
pub const VARYINGS: usize = 15;

pub struct HybridVs {
    pub view: DMat4,
    pub proj: DMat4,
    /// Texture matrix 3: bias · light projection · light view (world → shadow texture).
    pub shadow_matrix: DMat4,
    /// The light's 16 coefficients × its colour, per channel.
    pub light_sh: [[f32; 16]; 3],
    pub diffuse: [f32; 3],
    pub sh: bool,
    /// Towards the light, world space (for objects without SH).
    pub light_dir: DVec3,
    pub light_color: [f32; 3],
}

impl VertexShader<VARYINGS> for HybridVs {
    type Vertex = HybridVertex;
    fn shade(&self, v: &HybridVertex) -> VsOut<VARYINGS> {
        let eye = self.view.transform_point3(v.position);
        // gl_Position = gl_ProjectionMatrix · gl_ModelViewMatrix · gl_Vertex
        let clip = self.proj * eye.extend(1.0);
        // texcoord3 = texture matrix 3 · (eye-linear texgen of the eye position): world → shadow
        let sc = self.shadow_matrix * v.position.extend(1.0);
        // vEye = −normalize(eye position)
        let e = -eye.normalize_or_zero();
        // vNormal = normalize(gl_NormalMatrix · gl_Normal)
        let nm = DMat3::from_mat4(self.view);
        let n = (nm * v.normal).normalize_or_zero();
        // vertexColor = (light SH · vertex SH) × material diffuse
        let mut color = [0f32; 3];
        for c in 0..3 {
            let i_v = if self.sh {
                self.light_sh[c].iter().zip(&v.sh).map(|(a, b)| a * b).sum::<f32>()
            } else {
                crate::math::max_sel(v.normal.dot(self.light_dir) as f32, 0.0) * self.light_color[c]
            };
            color[c] = i_v * self.diffuse[c];
        }
        VsOut {
            position: [clip.x as f32, clip.y as f32, clip.z as f32, clip.w as f32],
            varyings: [
                v.uv[0],
                v.uv[1],
                sc.x as f32,
                sc.y as f32,
                sc.z as f32,
                sc.w as f32,
                e.x as f32,
                e.y as f32,
                e.z as f32,
                n.x as f32,
                n.y as f32,
                n.z as f32,
                color[0],
                color[1],
                color[2],
            ],
        }
    }
}

pub struct HybridFs<'a> {
    pub texture: Option<(&'a Texture, Sampler)>,
    pub shadow_map: Option<(&'a Texture, Sampler)>,
    pub calc_specular: bool,
    pub material_specular: [f32; 3],
    pub light_specular: [f32; 3],
    /// lightPosition0.xyz: towards the light, eye space, unit.
    pub light_eye: [f32; 3],
}

fn dot3(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn normalize3(a: [f32; 3]) -> [f32; 3] {
    let l = dot3(a, a).sqrt();
    if l > 0.0 { [a[0] / l, a[1] / l, a[2] / l] } else { a }
}

/// GLSL reflect(I, N) = I − 2·dot(N, I)·N.
fn reflect(i: [f32; 3], n: [f32; 3]) -> [f32; 3] {
    let d = 2.0 * dot3(n, i);
    [i[0] - d * n[0], i[1] - d * n[1], i[2] - d * n[2]]
}

/// Fig. 9 given its inputs: the blend of one fragment. `shadow_lookup` is shadow2DProj's result
/// when the object is shadow-mapped.
pub fn fig9(
    surface: [f32; 3],
    shadow_lookup: Option<f32>,
    calc_specular: bool,
    material_specular: [f32; 3],
    light_specular: [f32; 3],
    light_eye: [f32; 3],
    v_eye: [f32; 3],
    v_normal: [f32; 3],
    vertex_color: [f32; 3],
) -> [f32; 4] {
    // reflectVec0 = normalize(reflect(-lightPosition0.xyz, vNormal));
    let l = light_eye;
    let reflect_vec0 = normalize3(reflect([-l[0], -l[1], -l[2]], v_normal));
    // specular0 = vec3(0); lightDimming = vec3(0.6); shadow = vec3(0.4);
    let mut specular0 = [0.0f32; 3];
    let light_dimming = 0.6f32;
    let mut shadow = 0.4f32;
    // if (shadowMapped) shadow = shadow2DProj(shadowMap, texcoord3).rgb * vec3(0.4);
    if let Some(s) = shadow_lookup {
        shadow = s * 0.4;
    }
    // if (calcSpecular && shadow.r == 0.4 && frontMaterial.specular.r > 0.1)
    //     specular0 = pow(max(dot(vEye, reflectVec0), 0.0), 64) * frontMaterial.specular.rgb;
    if calc_specular && shadow == 0.4 && material_specular[0] > 0.1 {
        // max as GLSL's select (x > 0 ? x : 0), the form the quad shader's lanes compute
        let p = crate::math::powi_f32(crate::math::max_sel(dot3(v_eye, reflect_vec0), 0.0), 64);
        specular0 = [p * material_specular[0], p * material_specular[1], p * material_specular[2]];
    }
    // fragColor.rgb = (lightDimming + shadow) * (specular0 * light0.specular.rgb + vertexColor * surfaceColor.rgb);
    let mut c = [0f32; 4];
    for k in 0..3 {
        c[k] = (light_dimming + shadow) * (specular0[k] * light_specular[k] + vertex_color[k] * surface[k]);
    }
    // fragColor.a = 1.0;
    c[3] = 1.0;
    c
}

impl FragmentShader<VARYINGS> for HybridFs<'_> {
    /// What Fig. 9 reads for this object: uv with a decal texture, the shadow coordinate when
    /// shadow-mapped, vEye and vNormal when its specular term can be on (the condition `fig9`
    /// tests besides the shadow), vertexColor always. The planes of the others are not set up
    /// (a scene leaves out what it does not need; the same pixels: `fig9` never uses them).
    #[inline]
    fn varyings_read(&self) -> u64 {
        let uv = if self.texture.is_some() { 0b11 } else { 0 };
        let shadow = if self.shadow_map.is_some() { 0b1111 << 2 } else { 0 };
        let specular = if self.calc_specular && self.material_specular[0] > 0.1 { 0b11_1111 << 6 } else { 0 };
        uv | shadow | specular | 0b111 << 12
    }

    fn shade(&self, f: &Fragment<VARYINGS>) -> Option<[f32; 4]> {
        let v = &f.varyings;
        // surfaceColor = texEnabled ? texture2D(decalMap, uv) : vec4(1.0);
        let surface = match &self.texture {
            Some((t, s)) => {
                let c = t.sample(s, [v[0], v[1]], [f.dfdx(0), f.dfdx(1)], [f.dfdy(0), f.dfdy(1)]);
                [c[0], c[1], c[2]]
            }
            None => [1.0; 3],
        };
        let lookup = self.shadow_map.as_ref().map(|(t, s)| t.shadow_proj(s, [v[2], v[3], v[4], v[5]]));
        Some(fig9(
            surface,
            lookup,
            self.calc_specular,
            self.material_specular,
            self.light_specular,
            self.light_eye,
            [v[6], v[7], v[8]],
            [v[9], v[10], v[11]],
            [v[12], v[13], v[14]],
        ))
    }

    // Inlined into the rasterizer's quad loop: the quad's values then stay in registers
    // (handed over through memory, their wide reloads stalled on the narrow stores).
    #[inline(always)]
    fn shade_quad(&self, quad: &crate::raster::Quad<VARYINGS>, alive: [bool; 4]) -> [Option<[f32; 4]>; 4] {
        // surfaceColor: the decal texture at each alive lane (texture2D, its LOD from the quad's
        // differences of uv as `Fragment::dfdx`/`dfdy` take them), or none (1.0).
        let surface = match &self.texture {
            Some((t, s)) => {
                let (u, v) = (quad.varying(0), quad.varying(1));
                let mut c = [[1.0f32; 4]; 3];
                for l in 0..4 {
                    if alive[l] {
                        let (row, col) = (l & 2, l & 1);
                        let dx = [u[row + 1] - u[row], v[row + 1] - v[row]];
                        let dy = [u[col + 2] - u[col], v[col + 2] - v[col]];
                        let texel = t.sample(s, [u[l], v[l]], dx, dy);
                        for k in 0..3 {
                            c[k][l] = texel[k];
                        }
                    }
                }
                Some(c)
            }
            None => None,
        };
        // Each varying is interpolated where it is first needed: the shadow coordinate only
        // when shadow-mapped, vEye and vNormal only where some lane's specular is used.
        // A match, not `Option::map` with a closure: LLVM did not inline the closure (and then
        // the shadow coordinates' planes were evaluated without vector instructions).
        #[allow(clippy::manual_map)]
        let lookup = match &self.shadow_map {
            Some((t, s)) => {
                Some(t.shadow_proj4(s, [quad.varying(2), quad.varying(3), quad.varying(4), quad.varying(5)], alive))
            }
            None => None,
        };
        let c = self.fig9_quad(lookup, surface, quad);
        [Some(c[0]), Some(c[1]), Some(c[2]), Some(c[3])]
    }
}

impl HybridFs<'_> {
    /// `fig9` for the four lanes of a quad, in `F32x4` lanes: per lane the same operations in the
    /// same order as `fig9` (so the same bits: `quad_shading_matches_the_scalar_shader`), with
    /// its two branches as selects.
    #[inline(always)]
    fn fig9_quad(
        &self,
        lookup: Option<[f32; 4]>,
        surface: Option<[[f32; 4]; 3]>,
        quad: &crate::raster::Quad<VARYINGS>,
    ) -> [[f32; 4]; 4] {
        let shadow = match lookup {
            Some(s) => F32x4::new(s) * 0.4,
            None => F32x4::splat(0.4),
        };
        let ms = self.material_specular;
        let spec_on = self.calc_specular && ms[0] > 0.1;
        let lit = Mask4::from_bits(if spec_on { 0b1111 } else { 0 }) & shadow.eq(F32x4::splat(0.4));
        // The reflection and the power only where some lane's specular term is used (a matte
        // object or a quad wholly in shadow skips them, and their varyings are not read).
        let mut p = F32x4::splat(0.0);
        if lit.any() {
            let l = self.light_eye;
            let i = [-l[0], -l[1], -l[2]];
            let n = [F32x4::new(quad.varying(9)), F32x4::new(quad.varying(10)), F32x4::new(quad.varying(11))];
            let e = [F32x4::new(quad.varying(6)), F32x4::new(quad.varying(7)), F32x4::new(quad.varying(8))];
            // reflect(−L, N) = I − 2·dot(N, I)·N, then normalize
            let d = 2.0 * (n[0] * i[0] + n[1] * i[1] + n[2] * i[2]);
            let r = [i[0] - d * n[0], i[1] - d * n[1], i[2] - d * n[2]];
            let len = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
            let positive = len.gt(F32x4::splat(0.0));
            let rn = [
                positive.select(r[0] / len, r[0]),
                positive.select(r[1] / len, r[1]),
                positive.select(r[2] / len, r[2]),
            ];
            p = (e[0] * rn[0] + e[1] * rn[1] + e[2] * rn[2]).max(F32x4::splat(0.0)).powi(64);
        }
        let ls = self.light_specular;
        let dim = 0.6 + shadow;
        // (Functions, not closures or `array::map`: LLVM does not always inline those, and
        // then the lanes go through memory; `diffuse` as a closure stopped being inlined when
        // the triangle loop grew a path for small triangles.)
        #[inline(always)]
        fn channel(dim: F32x4, lit: Mask4, p: F32x4, ms: f32, ls: f32, diffuse: F32x4) -> [f32; 4] {
            (dim * (lit.select(p * ms, F32x4::splat(0.0)) * ls + diffuse)).to_array()
        }
        // vertexColor × surfaceColor (without a texture the product with 1.0 is left out: it
        // is the vertex colour exactly).
        #[inline(always)]
        fn diffuse(quad: &crate::raster::Quad<VARYINGS>, surface: &Option<[[f32; 4]; 3]>, k: usize) -> F32x4 {
            match surface {
                Some(sc) => F32x4::new(quad.varying(12 + k)) * F32x4::new(sc[k]),
                None => F32x4::new(quad.varying(12 + k)),
            }
        }
        // (Plain functions, not closures: the quad loop needs them inlined, and a closure
        // here is not reliably.)
        let c = [
            channel(dim, lit, p, ms[0], ls[0], diffuse(quad, &surface, 0)),
            channel(dim, lit, p, ms[1], ls[1], diffuse(quad, &surface, 1)),
            channel(dim, lit, p, ms[2], ls[2], diffuse(quad, &surface, 2)),
        ];
        [
            [c[0][0], c[1][0], c[2][0], 1.0],
            [c[0][1], c[1][1], c[2][1], 1.0],
            [c[0][2], c[1][2], c[2][2], 1.0],
            [c[0][3], c[1][3], c[2][3], 1.0],
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const UP: [f32; 3] = [0.0, 0.0, 1.0];

    #[test]
    fn quad_shading_matches_the_scalar_shader() {
        use crate::raster::texture::Filter;
        use crate::raster::{FragmentShader, Quad};
        let depth: Vec<f32> = (0..64 * 64).map(|i| ((i * 37) % 101) as f32 / 100.0).collect();
        let map = Texture::r32f(64, 64, &depth, false).unwrap();
        let texels: Vec<[u8; 4]> =
            (0..32 * 32).map(|i| [(i * 7) as u8, (i * 13) as u8, (i * 29 + 5) as u8, 255]).collect();
        let decal = Texture::rgba8(32, 32, &texels, true).unwrap();
        let mut rng = crate::test_rng::XorShift::new(0x9e37_79b9_7f4a_7c15u64);
        // (x / 2^24)·2 − 1 is x / 2^23 − 1 exactly: uniform on [−1, 1).
        let mut rnd = move || rng.unit() * 2.0 - 1.0;
        let mut checked = 0;
        for case in 0..4000 {
            let shadow_map = match case % 3 {
                0 => None,
                1 => Some((&map, Sampler::shadow(Filter::Linear))),
                _ => Some((&map, Sampler::shadow(Filter::Nearest))),
            };
            let l = normalize3([rnd(), rnd(), rnd()]);
            let fs = HybridFs {
                // Textured in one case of four: per-lane LOD from the quad's uv differences.
                texture: (case % 4 == 1).then_some((&decal, Sampler::LINEAR_REPEAT)),
                shadow_map,
                calc_specular: case % 5 != 0,
                material_specular: [0.05 + (rnd() + 1.0) * 0.3, 0.5, 0.25],
                light_specular: [1.0, rnd(), 0.5],
                light_eye: l,
            };
            let mut v = [[0f32; VARYINGS]; 4];
            for lane in &mut v {
                for (k, x) in lane.iter_mut().enumerate() {
                    *x = rnd();
                    if (2..4).contains(&k) {
                        *x = *x * 0.7 + 0.5;
                    }
                }
                lane[5] = 1.0;
                // Some normals along the mirror direction (specular at its peak), one zero.
                if case % 7 == 0 {
                    lane[9..12].copy_from_slice(&[0.0; 3]);
                } else if case % 11 == 0 {
                    lane[9..12].copy_from_slice(&l);
                    lane[6..9].copy_from_slice(&l);
                }
            }
            let alive = [case % 2 == 0, true, case % 3 != 1, case % 4 != 3];
            let mut by_var = [[0f32; 4]; VARYINGS];
            for k in 0..VARYINGS {
                by_var[k] = [v[0][k], v[1][k], v[2][k], v[3][k]];
            }
            let q = Quad::new([[0.5; 4]; 4], true, &by_var);
            assert_eq!(q.by_lane(), v);
            let got = fs.shade_quad(&q, alive);
            for lane in 0..4 {
                if alive[lane] {
                    let want = fs.shade(&q.fragment(lane, &v)).unwrap();
                    let g = got[lane].unwrap();
                    assert_eq!(
                        g.map(f32::to_bits),
                        want.map(f32::to_bits),
                        "case {case} lane {lane}: {g:?} vs {want:?}"
                    );
                    checked += 1;
                }
            }
        }
        assert!(checked > 10_000);
    }

    #[test]
    fn lit_pixel_without_specular_is_the_vertex_colour() {
        let c = fig9([1.0; 3], None, false, [0.0; 3], [1.0; 3], UP, UP, UP, [0.5, 0.25, 0.125]);
        assert_eq!(c, [0.5, 0.25, 0.125, 1.0]); // (0.6 + 0.4) × colour
    }

    #[test]
    fn shadow_mapped_pixel_keeps_sixty_percent() {
        let c = fig9([0.5; 3], Some(0.0), true, [1.0; 3], [1.0; 3], UP, UP, UP, [1.0, 0.5, 0.0]);
        assert_eq!(c, [0.6 * 0.5, 0.6 * 0.25, 0.0, 1.0]); // no specular in shadow
        let lit = fig9([0.5; 3], Some(1.0), false, [1.0; 3], [1.0; 3], UP, UP, UP, [1.0, 0.5, 0.0]);
        assert_eq!(lit, [0.5, 0.25, 0.0, 1.0]);
        // In a PCF penumbra shadow ≠ 0.4: partly dimmed, and no specular either.
        let pen = fig9([1.0; 3], Some(0.5), true, [1.0; 3], [1.0; 3], UP, UP, UP, [1.0; 3]);
        assert!((pen[0] - 0.8).abs() < 1e-7);
    }

    #[test]
    fn specular_at_the_mirror_direction() {
        // Light and eye both along the normal: reflect(−L, N) = N, dot = 1, pow = 1.
        let c = fig9([1.0; 3], None, true, [0.5, 0.2, 0.2], [1.0, 1.0, 0.5], UP, UP, UP, [0.1; 3]);
        assert!(
            (c[0] - (0.5 + 0.1)).abs() < 1e-6 && (c[1] - (0.2 + 0.1)).abs() < 1e-6 && (c[2] - (0.1 + 0.1)).abs() < 1e-6,
            "{c:?}"
        );
        // specular.r ≤ 0.1: the paper's test turns it off.
        let d = fig9([1.0; 3], None, true, [0.1, 0.9, 0.9], [1.0; 3], UP, UP, UP, [0.1; 3]);
        assert_eq!(d, [0.1, 0.1, 0.1, 1.0]);
        // Off the mirror direction by 60°: cos = 0.5, 0.5^64.
        let eye = [0.0, (60f32.to_radians()).sin(), (60f32.to_radians()).cos()];
        let e = fig9([1.0; 3], None, true, [1.0; 3], [1.0; 3], UP, eye, UP, [0.0; 3]);
        assert!((e[0] - 0.5f32.powi(64)).abs() < 1e-22, "{e:?}");
    }
}
