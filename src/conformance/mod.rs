//! The conformance kit (`prtref conformance`): small cases, each isolating one rule of
//! docs/raster.md or docs/backends.md, with prtref's reference image, the GL section, and the
//! tolerance a conformant backend must meet; and the check that tells a backend which rule
//! its images break (docs/conformance.md).
//!
//! A case is a list of draws in GL's own terms (`case.json`): clip-space positions and up to
//! 16 attributes per vertex, fixed-function state by GL's names, and one of five fragment
//! shaders (a scaled colour, a constant, texture2D, shadow2DProj, and paper.md's Fig. 9).
//! The reference images are drawn from the written files, so the files are proved to hold
//! everything a case needs.
//!
//! `Emulation` draws the kit as a backend with one known mistake (or one allowed latitude)
//! would: what `conformance --draw --emulate` shows, and what the tests use to prove that each
//! mistake fails its own rule and no other.

pub mod cases;

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::io::FramebufferImages;
use crate::raster::texture::{Filter, Sampler, Texture, Wrap};
use crate::raster::{
    self, Attachments, CompareFunc, CullFace, Exec, Fragment, FragmentShader, Framebuffer, FrontFace, PolygonOffset,
    RasterState, StencilFace, Topology, VertexShader, VsOut,
};

/// Attributes per vertex (varyings of the kit's vertex shader).
pub const ATTRIBUTES: usize = 16;

/// What a backend must meet for a case: at most `max_bad_pixels` pixels whose largest channel
/// differs from the reference by more than `levels` 8-bit levels.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Tolerance {
    pub levels: f64,
    pub max_bad_pixels: usize,
}

/// One case of the kit.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    /// The rule's name, also the case's folder and the backend's image name (`RULE.png`).
    pub rule: String,
    pub title: String,
    /// Where the rule is specified: the GL 4.6 section, or the paper's figure.
    pub section: String,
    /// Where prtref writes the rule down.
    pub doc: String,
    /// What the case draws and what must come out.
    pub expect: String,
    pub tolerance: Tolerance,
    /// Why the tolerance is what it is.
    pub reason: String,
    pub width: usize,
    pub height: usize,
    pub clear: Clear,
    #[serde(default)]
    pub textures: Vec<TextureDesc>,
    pub draws: Vec<Draw>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Clear {
    pub color: [f32; 4],
    pub depth: f32,
    pub stencil: u8,
}

/// A texture: `rgba8` levels as PNG files (level 0 first, each glTexImage2D'd at its level;
/// a file's top row is t = 1), or one `r32f` level as an .npy array [height, width] of f32
/// whose row 0 is t = 0 (a GL_DEPTH_COMPONENT32F texture's contents, for shadow2DProj).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TextureDesc {
    pub format: TextureFormat,
    pub files: Vec<String>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TextureFormat {
    Rgba8,
    R32f,
}

/// glDrawElements of `indices` over `vertices`, with this state and shader.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Draw {
    pub state: State,
    pub shader: Shader,
    pub vertices: Vec<Vertex>,
    pub indices: Vec<u32>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Vertex {
    /// gl_Position, clip space.
    pub position: [f32; 4],
    /// The shader's inputs (missing ones are 0), interpolated perspective-correctly.
    #[serde(default)]
    pub attributes: Vec<f32>,
}

impl Vertex {
    /// The kit vertex shader's input: the position and the attributes padded with zeros.
    fn varyings(&self) -> ([f32; 4], [f32; ATTRIBUTES]) {
        let mut a = [0f32; ATTRIBUTES];
        a[..self.attributes.len()].copy_from_slice(&self.attributes);
        (self.position, a)
    }
}

/// The fixed-function state of a draw, by GL's names; anything left out is GL's initial
/// value (depth test off, LESS, writes on; stencil test off; no culling, CCW; no offset).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct State {
    pub depth_test: bool,
    pub depth_func: CompareFunc,
    pub depth_write: bool,
    /// glStencilFuncSeparate/OpSeparate/MaskSeparate for (front, back); None: test off.
    pub stencil: Option<[StencilFace; 2]>,
    pub cull: CullFace,
    pub front_face: FrontFace,
    /// GL_POLYGON_OFFSET_FILL with (factor, units); None: disabled.
    pub polygon_offset: Option<PolygonOffset>,
    pub color_mask: [bool; 4],
}

impl Default for State {
    fn default() -> State {
        State {
            depth_test: false,
            depth_func: CompareFunc::Less,
            depth_write: true,
            stencil: None,
            cull: CullFace::None,
            front_face: FrontFace::Ccw,
            polygon_offset: None,
            color_mask: [true; 4],
        }
    }
}

/// The fragment shaders. Attribute k is `a[k]`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Shader {
    /// vec4(a[0..3] · scale, a[3]): a user varying, unclamped until the framebuffer write.
    Color { scale: f32 },
    /// One colour.
    Constant { color: [f32; 4] },
    /// texture2D(textures[texture], a[0..2]), λ from the quad's derivatives (GL §8.14).
    Texture { texture: usize, min_filter: Filter, mag_filter: Filter, wrap: Wrap },
    /// vec4(vec3(shadow2DProj(textures[texture], a[0..4])), 1): LEQUAL, CLAMP_TO_EDGE.
    Shadow { texture: usize, filter: Filter },
    /// paper.md Fig. 9 with its varyings as attributes: uv a[0..2] (unused without a decal),
    /// texcoord3 a[2..6], vEye a[6..9], vNormal a[9..12], vertexColor a[12..15].
    Fig9 {
        shadow_texture: Option<usize>,
        shadow_filter: Filter,
        calc_specular: bool,
        material_specular: [f32; 3],
        light_specular: [f32; 3],
        light_eye: [f32; 3],
    },
}

/// A way of drawing the kit other than prtref's rules: one mistake a backend makes (each
/// breaks exactly the rule `breaks` names), or a latitude GL allows (`MirroredWindow`,
/// `FourBitSnapping`), which every case must pass.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Emulation {
    /// D3D's conventions: y down, so the top-left tie rule mirrored and the front face turned.
    MirroredWindow,
    /// GL's least sub-pixel precision: 4 bits.
    FourBitSnapping,
    InclusiveEdges,
    CoarseSnapping,
    NoNearFarClipping,
    DivideBeforeClipping,
    GuardBandOverflow,
    DepthNotRemapped,
    NoPolygonOffset,
    SwappedStencilOps,
    NoPerspective,
    LodOffByOne,
    NearestMip,
    FilterThenCompare,
    ClampedReference,
    ClampedVertexColor,
    InexactShadowLookup,
}

impl Emulation {
    pub const ALL: [Emulation; 17] = [
        Emulation::MirroredWindow,
        Emulation::FourBitSnapping,
        Emulation::InclusiveEdges,
        Emulation::CoarseSnapping,
        Emulation::NoNearFarClipping,
        Emulation::DivideBeforeClipping,
        Emulation::GuardBandOverflow,
        Emulation::DepthNotRemapped,
        Emulation::NoPolygonOffset,
        Emulation::SwappedStencilOps,
        Emulation::NoPerspective,
        Emulation::LodOffByOne,
        Emulation::NearestMip,
        Emulation::FilterThenCompare,
        Emulation::ClampedReference,
        Emulation::ClampedVertexColor,
        Emulation::InexactShadowLookup,
    ];

    /// `--emulate`'s name.
    pub fn name(self) -> &'static str {
        match self {
            Emulation::MirroredWindow => "mirrored-window",
            Emulation::FourBitSnapping => "four-bit-snapping",
            Emulation::InclusiveEdges => "inclusive-edges",
            Emulation::CoarseSnapping => "coarse-snapping",
            Emulation::NoNearFarClipping => "no-near-far-clipping",
            Emulation::DivideBeforeClipping => "divide-before-clipping",
            Emulation::GuardBandOverflow => "guard-band-overflow",
            Emulation::DepthNotRemapped => "depth-not-remapped",
            Emulation::NoPolygonOffset => "no-polygon-offset",
            Emulation::SwappedStencilOps => "swapped-stencil-ops",
            Emulation::NoPerspective => "no-perspective",
            Emulation::LodOffByOne => "lod-off-by-one",
            Emulation::NearestMip => "nearest-mip",
            Emulation::FilterThenCompare => "filter-then-compare",
            Emulation::ClampedReference => "clamped-reference",
            Emulation::ClampedVertexColor => "clamped-vertex-color",
            Emulation::InexactShadowLookup => "inexact-shadow-lookup",
        }
    }

    pub fn parse(s: &str) -> Option<Emulation> {
        Emulation::ALL.into_iter().find(|e| e.name() == s)
    }

    /// The rule this mistake breaks (None for the allowed latitude).
    pub fn breaks(self) -> Option<&'static str> {
        Some(match self {
            Emulation::MirroredWindow | Emulation::FourBitSnapping => return None,
            Emulation::InclusiveEdges => "coverage.shared_edges",
            Emulation::CoarseSnapping => "coverage.subpixel_precision",
            Emulation::NoNearFarClipping => "clip.near_far",
            Emulation::DivideBeforeClipping => "clip.w_negative",
            Emulation::GuardBandOverflow => "clip.guard_band",
            Emulation::DepthNotRemapped => "depth.window_mapping",
            Emulation::NoPolygonOffset => "depth.polygon_offset",
            Emulation::SwappedStencilOps => "stencil.operations",
            Emulation::NoPerspective => "varying.perspective",
            Emulation::LodOffByOne => "texture.lod",
            Emulation::NearestMip => "texture.trilinear",
            Emulation::FilterThenCompare => "shadow.pcf",
            Emulation::ClampedReference => "shadow.reference_unclamped",
            Emulation::ClampedVertexColor => "fig8.unclamped_vertex_color",
            Emulation::InexactShadowLookup => "fig9.specular_test",
        })
    }

    /// What the emulated backend does.
    pub fn what(self) -> &'static str {
        match self {
            Emulation::MirroredWindow => {
                "draws in a y-down window (D3D, Vulkan): the tie rule mirrored, front faces turned"
            }
            Emulation::FourBitSnapping => "snaps vertices to 4 sub-pixel bits, the least GL allows",
            Emulation::InclusiveEdges => "has no tie rule: a centre on a shared edge is drawn by both triangles",
            Emulation::CoarseSnapping => "snaps vertices to 2 sub-pixel bits (GL asks for at least 4)",
            Emulation::NoNearFarClipping => "does not clip against the near and far planes (depth clamp left on)",
            Emulation::DivideBeforeClipping => "divides by w before clipping: a vertex behind the eye flips over",
            Emulation::GuardBandOverflow => "saturates coordinates past a ±16× guard band instead of clipping",
            Emulation::DepthNotRemapped => "writes z/w as window depth (a GL projection on a [0, 1] depth API)",
            Emulation::NoPolygonOffset => "ignores glPolygonOffset",
            Emulation::SwappedStencilOps => "swaps the stencil-fail and depth-fail operations",
            Emulation::NoPerspective => "interpolates varyings linearly in screen space",
            Emulation::LodOffByOne => "adds 1 to the level of detail (texture size or derivative scale off by 2)",
            Emulation::NearestMip => "picks the nearest mip level (LINEAR_MIPMAP_NEAREST) instead of blending two",
            Emulation::FilterThenCompare => "filters the depth texture, then compares once (no PCF)",
            Emulation::ClampedReference => "clamps the shadow reference to [0, 1] (a fixed-point depth texture)",
            Emulation::ClampedVertexColor => "clamps the vertex colour to [0, 1] (gl_FrontColor's clamp)",
            Emulation::InexactShadowLookup => "returns 1 − 2⁻¹⁶ for a lit shadow lookup",
        }
    }
}

/// Writes the kit into `dir`: `kit.json` (the rules, their tolerances and sections) and per
/// case `RULE/case.json`, its textures and `RULE/reference.png`. Returns the cases.
pub fn write_kit(dir: &Path) -> Result<Vec<Case>, String> {
    let mut written = vec![];
    for (case, files) in cases::all() {
        let cdir = dir.join(&case.rule);
        for f in &files {
            f.write(&cdir)?;
        }
        let json = serde_json::to_string_pretty(&case).map_err(|e| format!("{}: {e}", case.rule))?;
        crate::io::write_atomic(&cdir.join("case.json"), json.as_bytes())?;
        // Drawn from the files just written, as a backend would read them.
        let loaded = load_case(&cdir)?;
        crate::io::write_png_atomic(&draw(&loaded, &cdir, None)?, &cdir.join("reference.png"))?;
        written.push(loaded);
    }
    let index: Vec<serde_json::Value> = written
        .iter()
        .map(|c| {
            serde_json::json!({
                "rule": c.rule, "title": c.title, "section": c.section, "doc": c.doc,
                "tolerance": c.tolerance, "reason": c.reason,
            })
        })
        .collect();
    let kit = serde_json::json!({ "prtref_version": env!("CARGO_PKG_VERSION"), "cases": index });
    let text = serde_json::to_string_pretty(&kit).map_err(|e| e.to_string())?;
    crate::io::write_atomic(&dir.join("kit.json"), text.as_bytes())?;
    Ok(written)
}

/// The rules a kit holds, in its order (from `kit.json`).
pub fn kit_rules(dir: &Path) -> Result<Vec<String>, String> {
    let path = dir.join("kit.json");
    let text = crate::io::read_text(&path, crate::io::MAX_TEXT_BYTES)?;
    let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    let cases = v["cases"].as_array().ok_or_else(|| format!("{}: no \"cases\" list", path.display()))?;
    cases
        .iter()
        .map(|c| {
            c["rule"].as_str().map(String::from).ok_or_else(|| format!("{}: a case without a rule", path.display()))
        })
        .collect()
}

/// Reads `dir/case.json`, checking what a draw would otherwise trip on.
pub fn load_case(dir: &Path) -> Result<Case, String> {
    let path = dir.join("case.json");
    let text = crate::io::read_text(&path, crate::io::MAX_TEXT_BYTES)?;
    let case: Case = serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    let bad = |what: String| Err(format!("{}: {what}", path.display()));
    if Framebuffer::new(case.width, case.height, Attachments::ALL).is_err() {
        return bad(format!("size {}×{} is not drawable", case.width, case.height));
    }
    for (k, d) in case.draws.iter().enumerate() {
        if d.vertices.iter().any(|v| v.attributes.len() > ATTRIBUTES) {
            return bad(format!("draw {k}: more than {ATTRIBUTES} attributes"));
        }
        if !d.indices.len().is_multiple_of(3) || d.indices.iter().any(|&i| i as usize >= d.vertices.len()) {
            return bad(format!("draw {k}: indices are not whole triangles of its vertices"));
        }
        let tex = match d.shader {
            Shader::Texture { texture, .. } | Shader::Shadow { texture, .. } => Some(texture),
            Shader::Fig9 { shadow_texture, .. } => shadow_texture,
            _ => None,
        };
        if tex.is_some_and(|t| t >= case.textures.len()) {
            return bad(format!("draw {k}: names a texture the case does not have"));
        }
    }
    Ok(case)
}

fn load_texture(dir: &Path, t: &TextureDesc) -> Result<Texture, String> {
    match t.format {
        TextureFormat::Rgba8 => {
            let levels = t
                .files
                .iter()
                .map(|f| crate::raster::texture::read_rgba8_level(&dir.join(f)))
                .collect::<Result<Vec<_>, _>>()?;
            Texture::rgba8_levels(&levels).map_err(|e| format!("{}: {e}", dir.display()))
        }
        TextureFormat::R32f => {
            let f = t.files.first().ok_or_else(|| format!("{}: an r32f texture without a file", dir.display()))?;
            let (shape, data) = crate::prt::npy::read_f32(&dir.join(f))?;
            match shape.as_slice() {
                [h, w] => Texture::r32f(*w, *h, &data, false).map_err(|e| format!("{}: {e}", dir.join(f).display())),
                _ => Err(format!("{}: expected a [height, width] array", dir.join(f).display())),
            }
        }
    }
}

/// A file a case needs besides case.json.
pub enum KitFile {
    Png(String, image::RgbaImage),
    /// Name, [height, width], data (row 0 = t = 0).
    Npy(String, [usize; 2], Vec<f32>),
}

impl KitFile {
    fn write(&self, dir: &Path) -> Result<(), String> {
        match self {
            KitFile::Png(name, img) => crate::io::write_png_atomic(img, &dir.join(name)),
            KitFile::Npy(name, shape, data) => crate::prt::npy::write_f32(&dir.join(name), shape, data),
        }
    }
}

struct KitVs;

impl VertexShader<ATTRIBUTES> for KitVs {
    type Vertex = ([f32; 4], [f32; ATTRIBUTES]);
    fn shade(&self, v: &Self::Vertex) -> VsOut<ATTRIBUTES> {
        VsOut { position: v.0, varyings: v.1 }
    }
}

struct KitFs<'a> {
    shader: &'a Shader,
    textures: &'a [Texture],
    emulate: Option<Emulation>,
}

impl KitFs<'_> {
    fn shadow_lookup(&self, t: &Texture, filter: Filter, stpq: [f32; 4]) -> f32 {
        let s = Sampler::shadow(filter);
        match self.emulate {
            Some(Emulation::ClampedReference) if stpq[3] != 0.0 => {
                let r = (stpq[2] / stpq[3]).clamp(0.0, 1.0);
                t.shadow_proj(&s, [stpq[0], stpq[1], r * stpq[3], stpq[3]])
            }
            Some(Emulation::FilterThenCompare) if stpq[3] != 0.0 => {
                let plain = Sampler { compare: None, min: filter, ..s };
                let q = stpq[3];
                let d = t.sample_lod(&plain, [stpq[0] / q, stpq[1] / q], 0.0)[0];
                if stpq[2] / q <= d { 1.0 } else { 0.0 }
            }
            _ => t.shadow_proj(&s, stpq),
        }
    }
}

impl FragmentShader<ATTRIBUTES> for KitFs<'_> {
    fn shade(&self, f: &Fragment<ATTRIBUTES>) -> Option<[f32; 4]> {
        let a = &f.varyings;
        Some(match self.shader {
            Shader::Color { scale } => [a[0] * scale, a[1] * scale, a[2] * scale, a[3]],
            Shader::Constant { color } => *color,
            Shader::Texture { texture, min_filter, mag_filter, wrap } => {
                let t = &self.textures[*texture];
                let s = Sampler { wrap_s: *wrap, wrap_t: *wrap, min: *min_filter, mag: *mag_filter, compare: None };
                let lambda = t.lod([f.dfdx(0), f.dfdx(1)], [f.dfdy(0), f.dfdy(1)]);
                let lambda = match self.emulate {
                    Some(Emulation::LodOffByOne) => lambda + 1.0,
                    Some(Emulation::NearestMip) => lambda.round(),
                    _ => lambda,
                };
                t.sample_lod(&s, [a[0], a[1]], lambda)
            }
            Shader::Shadow { texture, filter } => {
                let v = self.shadow_lookup(&self.textures[*texture], *filter, [a[0], a[1], a[2], a[3]]);
                [v, v, v, 1.0]
            }
            Shader::Fig9 {
                shadow_texture,
                shadow_filter,
                calc_specular,
                material_specular,
                light_specular,
                light_eye,
            } => {
                let lookup = shadow_texture.map(|t| {
                    let v = self.shadow_lookup(&self.textures[t], *shadow_filter, [a[2], a[3], a[4], a[5]]);
                    if self.emulate == Some(Emulation::InexactShadowLookup) && v == 1.0 {
                        1.0 - 1.0 / 65536.0
                    } else {
                        v
                    }
                });
                crate::render::hybrid::fig9(
                    [1.0; 3],
                    lookup,
                    *calc_specular,
                    *material_specular,
                    *light_specular,
                    *light_eye,
                    [a[6], a[7], a[8]],
                    [a[9], a[10], a[11]],
                    [a[12], a[13], a[14]],
                )
            }
        })
    }
}

fn inside(p: &[f32; 4]) -> bool {
    p[3] > 0.0 && p[..3].iter().all(|c| c.abs() <= p[3])
}

/// The draw's vertices as the emulated backend would hand them to a GL rasterizer: one
/// triangle's three vertices at a time (so a change to one triangle cannot move another's).
fn emulated_vertices(d: &Draw, e: Emulation, size: (usize, usize)) -> Vec<([f32; 4], [f32; ATTRIBUTES])> {
    let (w, h) = (size.0 as f64, size.1 as f64);
    let to_win =
        |p: [f32; 4]| ((p[0] as f64 / p[3] as f64 + 1.0) * w / 2.0, (p[1] as f64 / p[3] as f64 + 1.0) * h / 2.0);
    let from_win = |x: f64, y: f64, p: [f32; 4]| {
        let q = p[3] as f64;
        [((2.0 * x / w - 1.0) * q) as f32, ((2.0 * y / h - 1.0) * q) as f32, p[2], p[3]]
    };
    let mut out = vec![];
    for tri in d.indices.chunks_exact(3) {
        let mut t: Vec<([f32; 4], [f32; ATTRIBUTES])> =
            tri.iter().map(|&i| d.vertices[i as usize].varyings()).collect();
        let all_inside = t.iter().all(|v| inside(&v.0));
        match e {
            Emulation::MirroredWindow => {
                for v in &mut t {
                    v.0[1] = -v.0[1];
                }
            }
            Emulation::InclusiveEdges if all_inside && !d.state.depth_test && t.iter().all(|v| v.0[3] == 1.0) => {
                // Each vertex 1/32 px further from the centroid, its depth and attributes
                // extrapolated on the triangle's own plane (w = 1: everything is affine in
                // window coordinates), so that only coverage changes. Not where the depth
                // test is on: the moved vertices' rounding would move depth by more than the
                // units of a polygon offset, a change the emulated backend does not make.
                let win: Vec<(f64, f64)> = t.iter().map(|v| to_win(v.0)).collect();
                let c = ((win[0].0 + win[1].0 + win[2].0) / 3.0, (win[0].1 + win[1].1 + win[2].1) / 3.0);
                let (e1, e2) = ((win[1].0 - win[0].0, win[1].1 - win[0].1), (win[2].0 - win[0].0, win[2].1 - win[0].1));
                let det = e1.0 * e2.1 - e1.1 * e2.0;
                if det != 0.0 {
                    let old = t.clone();
                    let at = |x: f64, y: f64, f: &dyn Fn(usize) -> f64| {
                        let (px, py) = (x - win[0].0, y - win[0].1);
                        let (b1, b2) = ((px * e2.1 - py * e2.0) / det, (e1.0 * py - e1.1 * px) / det);
                        f(0) + b1 * (f(1) - f(0)) + b2 * (f(2) - f(0))
                    };
                    for (v, p) in t.iter_mut().zip(&win) {
                        let (dx, dy) = (p.0 - c.0, p.1 - c.1);
                        let len = (dx * dx + dy * dy).sqrt().max(1e-12);
                        let (x, y) = (p.0 + dx / len / 32.0, p.1 + dy / len / 32.0);
                        v.0 = from_win(x, y, v.0);
                        v.0[2] = at(x, y, &|i| old[i].0[2] as f64) as f32;
                        for k in 0..ATTRIBUTES {
                            v.1[k] = at(x, y, &|i| old[i].1[k] as f64) as f32;
                        }
                    }
                }
            }
            Emulation::CoarseSnapping | Emulation::FourBitSnapping => {
                let steps = if e == Emulation::CoarseSnapping { 4.0 } else { 16.0 };
                for v in t.iter_mut().filter(|v| inside(&v.0)) {
                    let (x, y) = to_win(v.0);
                    v.0 = from_win((x * steps).round() / steps, (y * steps).round() / steps, v.0);
                }
            }
            Emulation::NoNearFarClipping => {
                for v in t.iter_mut().filter(|v| v.0[3] > 0.0) {
                    v.0[2] = v.0[2].clamp(-v.0[3], v.0[3]);
                }
            }
            Emulation::DivideBeforeClipping => {
                for v in t.iter_mut().filter(|v| v.0[3] < 0.0) {
                    let q = v.0[3];
                    v.0 = [v.0[0] / q, v.0[1] / q, v.0[2] / q, 1.0];
                }
            }
            Emulation::GuardBandOverflow => {
                for v in &mut t {
                    let g = 16.0 * v.0[3].abs();
                    v.0[0] = v.0[0].clamp(-g, g);
                    v.0[1] = v.0[1].clamp(-g, g);
                }
            }
            Emulation::DepthNotRemapped if d.state.depth_test => {
                for v in &mut t {
                    v.0[2] = 2.0 * v.0[2] - v.0[3];
                }
            }
            Emulation::NoPerspective if all_inside => {
                for v in &mut t {
                    let q = v.0[3];
                    v.0 = [v.0[0] / q, v.0[1] / q, v.0[2] / q, 1.0];
                }
            }
            Emulation::ClampedVertexColor => {
                let range = match d.shader {
                    Shader::Color { .. } => 0..3,
                    Shader::Fig9 { .. } => 12..15,
                    _ => 0..0,
                };
                for v in &mut t {
                    for k in range.clone() {
                        v.1[k] = v.1[k].clamp(0.0, 1.0);
                    }
                }
            }
            _ => {}
        }
        out.extend(t);
    }
    out
}

/// Draws a case (its textures read from `dir`), by prtref's rules or as `emulate` would.
pub fn draw(case: &Case, dir: &Path, emulate: Option<Emulation>) -> Result<image::RgbaImage, String> {
    let textures = case.textures.iter().map(|t| load_texture(dir, t)).collect::<Result<Vec<_>, _>>()?;
    let mut fb = Framebuffer::new(case.width, case.height, Attachments::ALL).map_err(|e| format!("{e:?}"))?;
    fb.clear_color(case.clear.color);
    fb.clear_depth(case.clear.depth);
    fb.clear_stencil(case.clear.stencil);
    for d in &case.draws {
        let mut st = RasterState::new(case.width, case.height);
        st.depth_test = d.state.depth_test;
        st.depth_func = d.state.depth_func;
        st.depth_write = d.state.depth_write;
        if let Some([front, back]) = d.state.stencil {
            st.stencil_test = true;
            st.stencil_front = front;
            st.stencil_back = back;
        }
        st.cull = d.state.cull;
        st.front_face = d.state.front_face;
        st.polygon_offset = d.state.polygon_offset;
        st.color_mask = d.state.color_mask;
        match emulate {
            Some(Emulation::MirroredWindow) => {
                st.front_face = match st.front_face {
                    FrontFace::Ccw => FrontFace::Cw,
                    FrontFace::Cw => FrontFace::Ccw,
                }
            }
            Some(Emulation::NoPolygonOffset) => st.polygon_offset = None,
            Some(Emulation::SwappedStencilOps) => {
                for f in [&mut st.stencil_front, &mut st.stencil_back] {
                    std::mem::swap(&mut f.sfail, &mut f.dpfail);
                }
            }
            _ => {}
        }
        let fs = KitFs { shader: &d.shader, textures: &textures, emulate };
        let (vertices, indices): (Vec<_>, Vec<u32>) = match emulate {
            Some(e) => {
                let v = emulated_vertices(d, e, (case.width, case.height));
                let n = v.len() as u32;
                (v, (0..n).collect())
            }
            None => (d.vertices.iter().map(Vertex::varyings).collect(), d.indices.clone()),
        };
        raster::draw(&mut fb, &st, &KitVs, &fs, &vertices, &indices, Topology::Triangles, Exec::Parallel)
            .map_err(|e| format!("{}: {e}", case.rule))?;
    }
    let img = fb.to_image();
    Ok(if emulate == Some(Emulation::MirroredWindow) { image::imageops::flip_vertical(&img) } else { img })
}

/// Draws every case of the kit in `kit` into `out/RULE.png`, as a backend would hand its
/// images to `check`.
pub fn draw_kit(kit: &Path, out: &Path, emulate: Option<Emulation>) -> Result<Vec<PathBuf>, String> {
    let mut files = vec![];
    for rule in kit_rules(kit)? {
        let dir = kit.join(&rule);
        let case = load_case(&dir)?;
        let path = out.join(format!("{rule}.png"));
        crate::io::write_png_atomic(&draw(&case, &dir, emulate)?, &path)?;
        files.push(path);
    }
    Ok(files)
}

/// One rule's verdict.
#[derive(Clone, Debug, PartialEq)]
pub struct Verdict {
    pub rule: String,
    pub section: String,
    pub tolerance: Tolerance,
    pub bad_pixels: usize,
    /// The worst pixel (x, y from the top-left, as image viewers count) and its error.
    pub worst: Option<(u32, u32, f64)>,
    pub pass: bool,
}

/// Compares `theirs/RULE.png` with each case's reference in `kit`. An image that is missing,
/// unreadable or of the wrong size is an error (exit 2), not a failure.
pub fn check(kit: &Path, theirs: &Path) -> Result<Vec<Verdict>, String> {
    let mut out = vec![];
    for rule in kit_rules(kit)? {
        let case = load_case(&kit.join(&rule))?;
        let im = crate::compare::load(&theirs.join(format!("{rule}.png")), &kit.join(&rule).join("reference.png"))?;
        let r = crate::compare::compare(&im, case.tolerance.levels, None);
        let worst =
            im.worst().filter(|w| w.1 > 0.0).map(|(i, e)| ((i % case.width) as u32, (i / case.width) as u32, e));
        out.push(Verdict {
            rule,
            section: case.section.clone(),
            tolerance: case.tolerance,
            bad_pixels: r.over_tolerance,
            worst,
            pass: r.over_tolerance <= case.tolerance.max_bad_pixels,
        });
    }
    Ok(out)
}
