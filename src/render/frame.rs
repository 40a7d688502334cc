//! One frame, end to end (docs/paper.md §3.1, Fig. 7 steps 4–12): light SH for the frame → shadow
//! pass (only when planned) → main pass with the paper's shaders, per object with its flags →
//! the framebuffer; with the time of each pass.

use std::time::Instant;

use glam::{DMat3, DMat4, DVec3};

use super::hybrid::{HybridFs, HybridVertex, HybridVs};
use super::light::LightSh;
use super::plan::FramePlan;
use super::shadow;
use crate::raster::texture::{Filter, Sampler, Texture};
use crate::raster::{self, Attachments, CompareFunc, Exec, Framebuffer, RasterState, Topology};
use crate::scene::{Scene, TextureSource};

/// The shadow pass of one frame, as an exported bundle stores it.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ShadowInputs {
    /// Column-major 4×4 matrices (GL conventions).
    pub light_view: [f64; 16],
    pub light_projection: [f64; 16],
    /// Clip → texture coordinates (GL's bias matrix).
    pub bias: [f64; 16],
    pub size: usize,
    pub offset_factor: f32,
    pub offset_units: f32,
    pub pcf: bool,
}

/// Everything a hybrid frame needs besides the objects' arrays (docs/paper.md Fig. 8/9's uniforms).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FrameInputs {
    pub width: usize,
    pub height: usize,
    pub background: [f32; 3],
    pub model: [f64; 16],
    pub view: [f64; 16],
    pub projection: [f64; 16],
    /// Column-major 3×3: the view's rotation (world-space normals).
    pub normal_matrix: [f64; 9],
    /// Towards the light, world space and eye space (lightPosition0.xyz).
    pub light_direction_world: [f64; 3],
    pub light_direction_eye: [f32; 3],
    /// The light's 16 SH coefficients × its colour, per channel (r, g, b).
    pub light_sh: [[f32; 16]; 3],
    pub light_color: [f32; 3],
    pub light_specular: [f32; 3],
    pub shadow: Option<ShadowInputs>,
}

/// An object's draw flags and material, as an exported bundle stores them: the uniforms of
/// Fig. 8/9 (docs/backends.md §Inputs maps each). The material's shininess is not among them:
/// Fig. 9's exponent is the constant 64 (the fixed-function looks use the scene's shininess).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ObjectInputs {
    pub name: String,
    pub sh: bool,
    pub shadow_lookup: bool,
    pub specular: bool,
    pub casts_shadow: bool,
    pub texture: bool,
    /// How many mip levels the bundle ships (`objects/NAME.texture.png` is level 0, then
    /// `NAME.texture.mipK.png`); 0 in bundles that shipped level 0 alone.
    #[serde(default)]
    pub texture_levels: usize,
    pub diffuse: [f32; 3],
    pub specular_color: [f32; 3],
}

/// Draws one hybrid frame from its inputs: the shadow pass when `inputs.shadow` is set (casters
/// are the objects with `casts_shadow`), then the main pass with the paper's shaders. Returns the
/// frame and the (shadow, main) times in ms. Both the renderer and a re-loaded bundle call this.
pub fn draw_hybrid(inputs: &FrameInputs, objects: &[(ObjectInputs, &DrawObject)]) -> (Framebuffer, Option<f64>, f64) {
    let mut scratch = FrameTargets::default();
    let (shadow_ms, main_ms) = draw_hybrid_into(inputs, objects, &mut scratch);
    (scratch.image.take().expect("drawn"), shadow_ms, main_ms)
}

/// The render targets of a frame, kept between frames so that a sequence allocates (and
/// page-faults) its 2048² shadow map and its image once. Every pass clears what it reuses, so
/// a frame's bytes do not depend on the frame before it.
#[derive(Default)]
pub struct FrameTargets {
    /// The last frame's image (COLOR_DEPTH, the frame's size).
    pub image: Option<Framebuffer>,
    shadow: Option<Framebuffer>,
}

/// `draw_hybrid` into `targets.image`, reusing its storage; returns the shadow and main
/// pass times.
pub fn draw_hybrid_into(
    inputs: &FrameInputs,
    objects: &[(ObjectInputs, &DrawObject)],
    targets: &mut FrameTargets,
) -> (Option<f64>, f64) {
    let t1 = Instant::now();
    let shadow = inputs.shadow.as_ref().map(|s| {
        let casters: Vec<(&[HybridVertex], &[u32])> =
            objects.iter().filter(|(o, _)| o.casts_shadow).map(|(_, d)| (&d.vertices[..], &d.indices[..])).collect();
        let vp = DMat4::from_cols_array(&s.light_projection) * DMat4::from_cols_array(&s.light_view);
        let spec = crate::scene::ShadowSpec {
            size: s.size,
            offset_factor: s.offset_factor,
            offset_units: s.offset_units,
            pcf: s.pcf,
        };
        (shadow::render_into(&casters, vp, &spec, targets.shadow.take()), s.pcf)
    });
    let shadow_ms = shadow.as_ref().map(|_| t1.elapsed().as_secs_f64() * 1e3);
    let t2 = Instant::now();
    let (w, h) = (inputs.width, inputs.height);
    let mut fb = match targets.image.take() {
        Some(mut fb) if fb.width == w && fb.height == h && fb.attachments == Attachments::COLOR_DEPTH => {
            fb.clear_depth(1.0);
            fb
        }
        _ => Framebuffer::new(w, h, Attachments::COLOR_DEPTH).expect("image size validated"),
    };
    let bg = inputs.background;
    fb.clear_color([bg[0], bg[1], bg[2], 1.0]);
    let view = DMat4::from_cols_array(&inputs.view) * DMat4::from_cols_array(&inputs.model);
    let proj = DMat4::from_cols_array(&inputs.projection);
    let st = RasterState::new(w, h).with_depth(CompareFunc::Less, true);
    for (o, obj) in objects {
        let shadow_matrix = shadow.as_ref().map_or(DMat4::IDENTITY, |(s, _)| s.bias * s.light_vp);
        let vs = HybridVs {
            view,
            proj,
            shadow_matrix,
            light_sh: inputs.light_sh,
            diffuse: o.diffuse,
            sh: o.sh,
            light_dir: DVec3::from(inputs.light_direction_world),
            light_color: inputs.light_color,
        };
        let fs = HybridFs {
            texture: obj.texture.as_ref().map(|t| (t, Sampler::LINEAR_REPEAT)),
            shadow_map: if o.shadow_lookup {
                shadow
                    .as_ref()
                    .map(|(s, pcf)| (&s.texture, Sampler::shadow(if *pcf { Filter::Linear } else { Filter::Nearest })))
            } else {
                None
            },
            calc_specular: o.specular,
            material_specular: o.specular_color,
            light_specular: inputs.light_specular,
            light_eye: inputs.light_direction_eye,
        };
        raster::draw(&mut fb, &st, &vs, &fs, &obj.vertices, &obj.indices, Topology::Triangles, Exec::Parallel)
            .expect("indices validated");
    }
    let main_ms = t2.elapsed().as_secs_f64() * 1e3;
    targets.image = Some(fb);
    targets.shadow = shadow.and_then(|(s, _)| s.into_target());
    (shadow_ms, main_ms)
}

/// The renderer's copy of an object: vertices with their transfer, and its texture.
pub struct DrawObject {
    pub vertices: Vec<HybridVertex>,
    pub indices: Vec<u32>,
    pub texture: Option<Texture>,
}

/// What a frame shows: the paper's hybrid shading, its stages alone (the figures' panels), or
/// the comparison looks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// SH + shadow map + Phong specular, each where the plan has it (Fig. 8/9).
    Hybrid,
    /// SH lighting only: no shadow map, no specular (Fig. 10 second panel).
    ShlOnly,
    /// SH + specular, no shadow map (Fig. 10 third panel).
    ShlSpecular,
    /// OpenGL 1.x fixed function, lit per vertex (Gouraud).
    FixedFunction,
    /// The same lighting per pixel (Phong shading, Fig. 6's right half).
    FixedFunctionPhong,
    /// Polygon mode LINE in a flat colour (Fig. 10 first panel).
    Wireframe,
}

impl Mode {
    pub fn parse(s: &str) -> Option<Mode> {
        Some(match s {
            "hybrid" => Mode::Hybrid,
            "shl" => Mode::ShlOnly,
            "shl-specular" => Mode::ShlSpecular,
            "fixed-function" => Mode::FixedFunction,
            "fixed-function-phong" => Mode::FixedFunctionPhong,
            "wireframe" => Mode::Wireframe,
            _ => return None,
        })
    }
}

#[derive(Clone, Copy, Debug, Default)]
pub struct FrameTimes {
    pub light_ms: f64,
    /// None when the plan has no shadow pass.
    pub shadow_ms: Option<f64>,
    pub main_ms: f64,
    pub total_ms: f64,
}

pub struct Renderer<'a> {
    pub scene: &'a Scene,
    pub plan: FramePlan,
    pub objects: Vec<DrawObject>,
    pub light: LightSh,
    pub width: usize,
    pub height: usize,
    /// What the shadow frustum is fitted to: the casters' and receivers' bounds.
    pub shadow_bounds: (DVec3, DVec3),
    /// The camera's view and projection (`camera`; found once: the default camera looks at
    /// the scene's bounds, a pass over every vertex).
    pub view_projection: (DMat4, DMat4),
}

/// The camera's view and projection: the scene's [camera], or one looking at the scene's
/// bounding box from the front-right-above.
pub fn camera(scene: &Scene, aspect: f64) -> (DMat4, DMat4) {
    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    for o in &scene.objects {
        let (a, b) = o.mesh.bounds();
        lo = lo.min(DVec3::from(a));
        hi = hi.max(DVec3::from(b));
    }
    let diag = (hi - lo).length().max(1e-9);
    match &scene.camera {
        Some(c) => {
            let (eye, target) = (DVec3::from(c.eye), DVec3::from(c.target));
            let dist = (target - eye).length();
            let near = c.near.unwrap_or((dist - diag).max(dist * 1e-3).max(diag * 1e-4));
            let far = c.far.unwrap_or(dist + diag);
            (
                crate::math::look_at(eye, target, DVec3::from(c.up)),
                crate::math::perspective(c.fovy.to_radians(), aspect, near, far),
            )
        }
        None => {
            let centre = (lo + hi) * 0.5;
            let eye = centre + DVec3::new(0.55, 0.45, 1.0).normalize() * diag * 1.3;
            let dist = (eye - centre).length();
            (
                crate::math::look_at(eye, centre, DVec3::Y),
                crate::math::perspective(40f64.to_radians(), aspect, dist * 0.05, dist + diag),
            )
        }
    }
}

impl<'a> Renderer<'a> {
    /// `transfer[i]`: object i's coefficients (bands² per vertex) where the plan gives it SH.
    pub fn new(
        scene: &'a Scene,
        transfer: &[Option<Vec<f32>>],
        width: usize,
        height: usize,
    ) -> Result<Renderer<'a>, String> {
        let plan = FramePlan::new(scene);
        let bands = scene.settings.bands;
        if bands > 4 {
            return Err(format!(
                "{}: the renderer takes at most 4 bands (the paper's 16 coefficients), the scene asks for {bands}",
                scene.path.display()
            ));
        }
        let n2 = bands * bands;
        let mut objects = vec![];
        for (i, o) in scene.objects.iter().enumerate() {
            let coeffs = transfer.get(i).and_then(|c| c.as_ref());
            if plan.objects[i].sh && coeffs.is_none_or(|c| c.len() != o.mesh.positions.len() * n2) {
                return Err(format!("object '{}': transfer missing or of the wrong size", o.name));
            }
            // Render vertices: one per (welded vertex, uv) pair, so a vertex on a UV seam is
            // split for texturing while both copies share its one transfer vector.
            let vertex = |v: usize, uv: [f32; 2]| {
                let mut sh = [0f32; 16];
                if let Some(c) = coeffs {
                    sh[..n2].copy_from_slice(&c[v * n2..(v + 1) * n2]);
                }
                HybridVertex {
                    position: DVec3::from(o.mesh.positions[v]),
                    normal: DVec3::from(o.mesh.normals[v]),
                    uv,
                    sh,
                }
            };
            let (vertices, indices): (Vec<HybridVertex>, Vec<u32>) = match &o.mesh.corner_uvs {
                None => (
                    (0..o.mesh.positions.len()).map(|v| vertex(v, [0.0; 2])).collect(),
                    o.mesh.indices.iter().flatten().copied().collect(),
                ),
                Some(cu) => {
                    let mut map: std::collections::HashMap<(u32, [u32; 2]), u32> = std::collections::HashMap::new();
                    let mut verts = vec![];
                    let mut idx = Vec::with_capacity(3 * o.mesh.indices.len());
                    for (t, tri) in o.mesh.indices.iter().enumerate() {
                        for c in 0..3 {
                            let uv = cu[3 * t + c];
                            let key = (tri[c], uv.map(f32::to_bits));
                            let id = *map.entry(key).or_insert_with(|| {
                                verts.push(vertex(tri[c] as usize, uv));
                                (verts.len() - 1) as u32
                            });
                            idx.push(id);
                        }
                    }
                    (verts, idx)
                }
            };
            let texture = match &o.texture {
                Some(TextureSource::File { path, texels: t }) if plan.objects[i].texture => Some(
                    Texture::rgba8(t.width, t.height, &t.texels, true)
                        .map_err(|e| format!("{}: {e}", path.display()))?,
                ),
                Some(TextureSource::Wood) if plan.objects[i].texture => {
                    Some(Texture::rgba8(256, 256, &crate::scene::procedural::wood_texture(256), true)?)
                }
                _ => None,
            };
            objects.push(DrawObject { vertices, indices, texture });
        }
        let light = LightSh::with_environment(&scene.light, &scene.environment, bands, scene.settings.seed);
        let fit: Vec<usize> = (0..scene.objects.len())
            .filter(|&i| scene.objects[i].casts_shadow || scene.objects[i].receives_shadow)
            .collect();
        let shadow_bounds = shadow::fit_bounds(scene, &fit);
        let view_projection = camera(scene, width as f64 / height as f64);
        Ok(Renderer { scene, plan, objects, light, width, height, shadow_bounds, view_projection })
    }

    /// The inputs of hybrid frame k (with its shadow pass when planned and `shadow`).
    pub fn frame_inputs(&self, frame: usize, shadow: bool) -> FrameInputs {
        let scene = self.scene;
        let dir = self.light.direction(frame);
        let coeffs = self.light.coefficients(frame);
        let color = scene.light.color;
        let mut light_sh = [[0f32; 16]; 3];
        for c in 0..3 {
            for (i, v) in coeffs.iter().enumerate() {
                light_sh[c][i] = (*v * color[c] as f64) as f32;
            }
        }
        let (view, proj) = self.view_projection;
        let nm = DMat3::from_mat4(view);
        let light_eye = (nm * dir).normalize();
        let shadow = (shadow && self.plan.shadow_pass).then(|| {
            let (lv, lp) = shadow::light_matrices(self.shadow_bounds, dir);
            let bias = DMat4::from_translation(DVec3::splat(0.5)) * DMat4::from_scale(DVec3::splat(0.5));
            let s = &scene.shadow;
            ShadowInputs {
                light_view: lv.to_cols_array(),
                light_projection: lp.to_cols_array(),
                bias: bias.to_cols_array(),
                size: s.size,
                offset_factor: s.offset_factor,
                offset_units: s.offset_units,
                pcf: s.pcf,
            }
        });
        FrameInputs {
            width: self.width,
            height: self.height,
            background: scene.image.background,
            model: DMat4::IDENTITY.to_cols_array(),
            view: view.to_cols_array(),
            projection: proj.to_cols_array(),
            normal_matrix: nm.to_cols_array(),
            light_direction_world: dir.to_array(),
            light_direction_eye: [light_eye.x as f32, light_eye.y as f32, light_eye.z as f32],
            light_sh,
            light_color: color,
            light_specular: scene.light.specular,
            shadow,
        }
    }

    /// Each object's flags and material (`specular` false turns specular off everywhere).
    pub fn object_inputs(&self, specular: bool) -> Vec<ObjectInputs> {
        self.plan
            .objects
            .iter()
            .map(|p| {
                let o = &self.scene.objects[p.index];
                ObjectInputs {
                    name: o.name.clone(),
                    sh: p.sh,
                    shadow_lookup: p.shadow_lookup,
                    specular: p.specular && specular,
                    casts_shadow: o.casts_shadow && self.plan.casters.contains(&p.index),
                    texture: p.texture,
                    texture_levels: self.objects[p.index].texture.as_ref().map_or(0, |t| t.levels.len()),
                    diffuse: o.material.diffuse,
                    specular_color: o.material.specular,
                }
            })
            .collect()
    }

    pub fn render(&self, frame: usize) -> (Framebuffer, FrameTimes) {
        self.render_mode(frame, Mode::Hybrid)
    }

    /// One frame in the given mode; the stages a mode leaves out do not run.
    pub fn render_mode(&self, frame: usize, mode: Mode) -> (Framebuffer, FrameTimes) {
        let mut targets = FrameTargets::default();
        let t = self.render_mode_into(frame, mode, &mut targets);
        (targets.image.take().expect("drawn"), t)
    }

    /// The same into `targets` (the image lands in `targets.image`), reusing the previous
    /// frame's targets: what an animation loop calls.
    pub fn render_mode_into(&self, frame: usize, mode: Mode, targets: &mut FrameTargets) -> FrameTimes {
        let times = self.draw_mode_into(frame, mode, targets);
        // The validator's promise (docs/robustness.md): a scene it accepts renders finite. Checked
        // here in debug builds; tests/extreme_scenes.rs and tests/scene_mutations.rs check it in
        // release.
        if cfg!(debug_assertions)
            && let Some(fb) = &targets.image
        {
            let colour = fb.read_color();
            if let Some(i) = colour.iter().position(|c| !c.iter().all(|v| v.is_finite())) {
                let (x, y) = (i % self.width, i / self.width);
                panic!("{}: frame {frame}: pixel ({x}, {y}) is {:?}", self.scene.path.display(), colour[i]);
            }
        }
        times
    }

    fn draw_mode_into(&self, frame: usize, mode: Mode, targets: &mut FrameTargets) -> FrameTimes {
        use super::fixed_function::{FixedFs, FixedLight, FixedMaterial, FixedVs, FlatFs};
        let t0 = Instant::now();
        let scene = self.scene;
        let (w, h) = (self.width, self.height);
        if !matches!(mode, Mode::FixedFunction | Mode::FixedFunctionPhong | Mode::Wireframe) {
            // 4. The light's SH (and every other input) for this frame; 5–12 in draw_hybrid.
            let inputs = self.frame_inputs(frame, mode == Mode::Hybrid);
            let light_ms = t0.elapsed().as_secs_f64() * 1e3;
            let objs = self.object_inputs(mode != Mode::ShlOnly);
            let pairs: Vec<(ObjectInputs, &DrawObject)> = objs.into_iter().zip(&self.objects).collect();
            let (shadow_ms, main_ms) = draw_hybrid_into(&inputs, &pairs, targets);
            return FrameTimes { light_ms, shadow_ms, main_ms, total_ms: t0.elapsed().as_secs_f64() * 1e3 };
        }
        let dir = self.light.direction(frame);
        let color = scene.light.color;
        let light_ms = t0.elapsed().as_secs_f64() * 1e3;
        let shadow_ms = None;
        // The comparison looks (fixed function, wireframe).
        let t2 = Instant::now();
        let mut fb = Framebuffer::new(w, h, Attachments::COLOR_DEPTH).expect("image size validated by the scene");
        let bg = scene.image.background;
        fb.clear_color([bg[0], bg[1], bg[2], 1.0]);
        let (view, proj) = self.view_projection;
        let light_eye = (DMat3::from_mat4(view) * dir).normalize();
        let mut st = RasterState::new(w, h).with_depth(CompareFunc::Less, true);
        if mode == Mode::Wireframe {
            st.polygon_mode = raster::PolygonMode::Line;
            st.depth_func = CompareFunc::LessEqual;
        }
        let l_eye = [light_eye.x as f32, light_eye.y as f32, light_eye.z as f32];
        for (p, obj) in self.plan.objects.iter().zip(&self.objects) {
            let o = &scene.objects[p.index];
            let fixed_light = FixedLight { l_eye, diffuse: color, specular: scene.light.specular };
            let fixed_mat = FixedMaterial {
                diffuse: o.material.diffuse,
                specular: o.material.specular,
                shininess: o.material.shininess,
            };
            let per_vertex = mode != Mode::FixedFunctionPhong;
            let vs = FixedVs { view, proj, light: fixed_light, material: fixed_mat, per_vertex };
            let (v, i) = (&obj.vertices, &obj.indices);
            let r = if mode == Mode::Wireframe {
                raster::draw(&mut fb, &st, &vs, &FlatFs([0.85, 0.85, 0.8]), v, i, Topology::Triangles, Exec::Parallel)
            } else {
                let texture = obj.texture.as_ref().map(|t| (t, Sampler::LINEAR_REPEAT));
                let fs = FixedFs { light: fixed_light, material: fixed_mat, per_vertex, texture };
                raster::draw(&mut fb, &st, &vs, &fs, v, i, Topology::Triangles, Exec::Parallel)
            };
            r.expect("mesh indices are validated");
        }
        let main_ms = t2.elapsed().as_secs_f64() * 1e3;
        targets.image = Some(fb);
        FrameTimes { light_ms, shadow_ms, main_ms, total_ms: t0.elapsed().as_secs_f64() * 1e3 }
    }
}
