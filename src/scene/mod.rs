//! The scene: what is drawn and what receives transfer, read from a TOML file
//! (docs/scene.md). This is the first stage of the one-way flow scene → precompute → frame plan
//! → passes → image; everything later receives a loaded `Scene` and never reads files itself.

pub mod mesh;
pub mod procedural;
pub mod view;

use std::path::{Path, PathBuf};

use glam::{DMat4, DQuat, DVec3};
use serde::Deserialize;

pub use mesh::{Mesh, MeshError};
pub use view::{CameraSpec, ImageSpec, LightProjection, LightSpec, MaterialSpec, ShadowSpec};

pub use crate::prt::TransferKind;

#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum Visibility {
    #[default]
    Hemicube,
    Raycast,
}

/// `[precompute]`: the defaults of `prtref precompute` for this scene.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct PrecomputeSettings {
    pub samples: usize,
    pub bands: usize,
    pub seed: u64,
    pub visibility: Visibility,
    pub hemicube_res: usize,
    /// The eye's offset along the normal, as a fraction of the scene's bounding-box diagonal.
    pub epsilon: f64,
}

impl Default for PrecomputeSettings {
    fn default() -> Self {
        PrecomputeSettings {
            samples: crate::sh::PAPER_SAMPLES,
            bands: 4,
            seed: crate::sh::DEFAULT_SEED,
            visibility: Visibility::Hemicube,
            hemicube_res: crate::prt::hemicube::DEFAULT_RES,
            epsilon: crate::prt::DEFAULT_EPSILON,
        }
    }
}

impl PrecomputeSettings {
    /// These settings as the precompute's options.
    pub fn options(&self) -> crate::prt::Options {
        use crate::prt::transfer::Method;
        let method = match self.visibility {
            Visibility::Hemicube => Method::Hemicube { res: self.hemicube_res },
            Visibility::Raycast => Method::Raycast,
        };
        crate::prt::Options { samples: self.samples, bands: self.bands, seed: self.seed, method, epsilon: self.epsilon }
    }
}

#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct TransformSpec {
    /// Centre the bounding box on the origin and scale uniformly so its largest side is this.
    pub fit: Option<f64>,
    pub scale: Option<f64>,
    /// Axis x, y, z and angle in degrees.
    pub rotate: Option<[f64; 4]>,
    pub translate: Option<[f64; 3]>,
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, tag = "kind", rename_all = "lowercase")]
pub enum Procedural {
    /// The paper's floor: divisions² quads in a y = const plane.
    Floor {
        #[serde(default = "default_floor_size")]
        size: f64,
        #[serde(default = "default_floor_divisions")]
        divisions: usize,
        /// Height of the floor; or `below` = an object's name: just under its lowest point.
        y: Option<f64>,
        below: Option<String>,
        /// Gap under `below`'s lowest point, as a fraction of that object's bounding-box diagonal.
        #[serde(default = "default_floor_gap")]
        gap: f64,
        #[serde(default)]
        center: [f64; 2],
    },
    Box {
        min: [f64; 3],
        max: [f64; 3],
        #[serde(default)]
        inward: bool,
    },
    Well {
        radius: f64,
        depth: f64,
        outer: f64,
        #[serde(default = "default_segments")]
        segments: usize,
    },
    /// The paper's bookshelf (Fig. 12): 7 boards, 78 triangles, with texture coordinates.
    Bookshelf {
        #[serde(default = "default_shelf_width")]
        width: f64,
        #[serde(default = "default_shelf_height")]
        height: f64,
        #[serde(default = "default_shelf_depth")]
        depth: f64,
        #[serde(default = "default_shelf_board")]
        board: f64,
    },
    /// A (p, q) torus knot tube about the y axis (the demo's self-shadowing object).
    TorusKnot {
        #[serde(default = "default_knot_p")]
        p: u32,
        #[serde(default = "default_knot_q")]
        q: u32,
        #[serde(default = "default_knot_big")]
        radius: f64,
        #[serde(default = "default_knot_small")]
        swing: f64,
        #[serde(default = "default_knot_tube")]
        tube: f64,
        #[serde(default = "default_knot_segments")]
        segments: usize,
        #[serde(default = "default_knot_sides")]
        sides: usize,
    },
    /// A UV sphere about the origin.
    Sphere {
        radius: f64,
        #[serde(default = "default_rings")]
        rings: usize,
        #[serde(default = "default_segments")]
        segments: usize,
    },
}

fn default_rings() -> usize {
    32
}
fn default_knot_p() -> u32 {
    2
}
fn default_knot_q() -> u32 {
    3
}
fn default_knot_big() -> f64 {
    0.5
}
fn default_knot_small() -> f64 {
    0.22
}
fn default_knot_tube() -> f64 {
    0.1
}
fn default_knot_segments() -> usize {
    256
}
fn default_knot_sides() -> usize {
    16
}
fn default_shelf_width() -> f64 {
    1.0
}
fn default_shelf_height() -> f64 {
    1.6
}
fn default_shelf_depth() -> f64 {
    0.35
}
fn default_shelf_board() -> f64 {
    0.04
}

/// Where a decal texture comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum TextureSource {
    /// An image file, decoded at load (so a broken file is said before any work) and kept.
    File { path: PathBuf, texels: std::sync::Arc<DecodedTexture> },
    /// `texture = "procedural:wood"`: generated at load (procedural::wood_texture, 256²).
    Wood,
}

/// A texture file's texels as one RGBA8 level, row 0 at t = 0 (`texture::read_rgba8_level`).
#[derive(Clone, PartialEq)]
pub struct DecodedTexture {
    pub width: usize,
    pub height: usize,
    pub texels: Vec<[u8; 4]>,
}

impl std::fmt::Debug for DecodedTexture {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "DecodedTexture({}×{})", self.width, self.height)
    }
}

fn default_floor_size() -> f64 {
    2.0
}
fn default_floor_divisions() -> usize {
    64
}
fn default_floor_gap() -> f64 {
    1e-3
}
fn default_segments() -> usize {
    64
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ObjectSpec {
    pub name: String,
    pub mesh: Option<String>,
    pub procedural: Option<Procedural>,
    #[serde(default)]
    pub transform: TransformSpec,
    #[serde(default)]
    pub transfer: TransferKind,
    #[serde(default)]
    pub material: MaterialSpec,
    /// Drawn into the shadow map (default true).
    #[serde(default = "yes")]
    pub casts_shadow: bool,
    /// Looks the shadow map up (default false: self-shadowing comes from SH).
    #[serde(default)]
    pub receives_shadow: bool,
}

fn yes() -> bool {
    true
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    #[serde(default)]
    pub precompute: PrecomputeSettings,
    #[serde(default)]
    pub image: ImageSpec,
    pub camera: Option<CameraSpec>,
    #[serde(default)]
    pub light: LightSpec,
    #[serde(default)]
    pub shadow: ShadowSpec,
    #[serde(default)]
    pub environment: Vec<view::EnvironmentSpec>,
    #[serde(rename = "object", default)]
    pub objects: Vec<ObjectSpec>,
}

/// An object placed in the world.
#[derive(Clone, Debug)]
pub struct Object {
    pub name: String,
    /// World-space mesh (the transform applied).
    pub mesh: Mesh,
    pub transform: DMat4,
    pub transfer: TransferKind,
    /// Where the geometry came from (a file path or "procedural floor").
    pub source: String,
    pub material: MaterialSpec,
    /// The decal texture: a file checked to exist, or generated.
    pub texture: Option<TextureSource>,
    pub casts_shadow: bool,
    pub receives_shadow: bool,
}

#[derive(Clone, Debug)]
pub struct Scene {
    pub path: PathBuf,
    pub settings: PrecomputeSettings,
    pub objects: Vec<Object>,
    pub image: ImageSpec,
    pub camera: Option<CameraSpec>,
    pub light: LightSpec,
    pub shadow: ShadowSpec,
    /// SH-only lights, as spherical functions (environment maps already loaded).
    pub environment: Vec<crate::sh::lights::Light>,
}

fn transform_of(spec: &TransformSpec, mesh: &Mesh, what: &str) -> Result<DMat4, String> {
    let mut m = DMat4::IDENTITY;
    if let Some(fit) = spec.fit {
        if !(fit > 0.0 && fit.is_finite()) {
            return Err(format!("{what}: transform.fit must be positive, got {fit}"));
        }
        let (lo, hi) = mesh.bounds();
        let (lo, hi) = (DVec3::from(lo), DVec3::from(hi));
        let ext = (hi - lo).max_element();
        let s = if ext > 0.0 { fit / ext } else { 1.0 };
        m = DMat4::from_scale(DVec3::splat(s)) * DMat4::from_translation(-(lo + hi) * 0.5);
    }
    if let Some(s) = spec.scale {
        if !(s != 0.0 && s.is_finite()) {
            return Err(format!("{what}: transform.scale must be finite and non-zero, got {s}"));
        }
        m = DMat4::from_scale(DVec3::splat(s)) * m;
    }
    if let Some([x, y, z, deg]) = spec.rotate {
        let axis = DVec3::new(x, y, z);
        if !(axis.length() > 0.0 && axis.is_finite() && deg.is_finite()) {
            return Err(format!("{what}: transform.rotate needs a non-zero axis and a finite angle"));
        }
        m = DMat4::from_quat(DQuat::from_axis_angle(axis.normalize(), deg.to_radians())) * m;
    }
    if let Some(t) = spec.translate {
        if !t.iter().all(|c| c.is_finite()) {
            return Err(format!("{what}: transform.translate must be finite"));
        }
        m = DMat4::from_translation(DVec3::from(t)) * m;
    }
    Ok(m)
}

impl Scene {
    /// Reads and loads a scene file: every error names the file, and the object or key.
    pub fn load(path: &Path) -> Result<Scene, String> {
        let text = crate::io::read_text(path, crate::io::MAX_TEXT_BYTES)?;
        let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Scene::from_toml(&text, path, &base)
    }

    /// A scene from its TOML text, as if read from `path`: the messages name `path`, and mesh
    /// and texture files resolve against `base` (then the model path, docs/scene.md).
    pub fn from_toml(text: &str, path: &Path, base: &Path) -> Result<Scene, String> {
        let file: SceneFile = toml::from_str(text).map_err(|e| format!("{}: {e}", path.display()))?;
        Scene::from_file(file, path, base)
    }

    /// Checks the whole scene before any work and builds it. Every problem found is reported
    /// at once, one per line (a broken object does not hide a bad [light]): every number finite
    /// in the type it is used in, every direction and axis non-zero with a finite length, every
    /// mesh and texture file read and decoded.
    pub fn from_file(file: SceneFile, path: &Path, base: &Path) -> Result<Scene, String> {
        let mut problems = vec![];
        let scene = Scene::build(&file, path, base, &mut problems);
        problems.extend(check_view(&file, path));
        match scene {
            Some(s) if problems.is_empty() => Ok(s),
            _ => Err(problems.join("\n")),
        }
    }

    fn build(file: &SceneFile, path: &Path, base: &Path, problems: &mut Vec<String>) -> Option<Scene> {
        let p = path.display();
        let mut knobs = file.precompute.options().problems();
        // Checked with ray-cast visibility too: `precompute --visibility hemicube` uses it.
        if file.precompute.visibility == Visibility::Raycast {
            knobs.extend(crate::prt::check_hemicube_res(file.precompute.hemicube_res).err());
        }
        for m in knobs {
            problems.push(format!("{p}: [precompute] {m}"));
        }
        if file.objects.is_empty() {
            problems.push(format!("{p}: the scene has no [[object]]"));
        }
        let mut objects: Vec<Object> = vec![];
        // Floors placed `below` another object are built once that object exists.
        let mut order: Vec<&ObjectSpec> = file
            .objects
            .iter()
            .filter(|o| !matches!(&o.procedural, Some(Procedural::Floor { below: Some(_), .. })))
            .collect();
        order.extend(
            file.objects.iter().filter(|o| matches!(&o.procedural, Some(Procedural::Floor { below: Some(_), .. }))),
        );
        for spec in order {
            let what = format!("{p}: object '{}'", spec.name);
            match Scene::object(file, spec, base, &objects, &what) {
                Ok(o) => objects.push(o),
                Err(e) => problems.push(e),
            }
        }
        // Keep the file's order.
        objects.sort_by_key(|o| file.objects.iter().position(|s| s.name == o.name));
        let l = &file.light;
        if l.projection == LightProjection::MonteCarlo && l.angle == 0.0 {
            problems.push(format!("{p}: [light] a Monte Carlo projection needs angle > 0 (a delta has none)"));
        }
        let mut environment = vec![];
        for (k, e) in file.environment.iter().enumerate() {
            let what = format!("{p}: environment {}", k + 1);
            match environment_light(e, base, &what) {
                Ok(l) => environment.push(l),
                Err(e) => problems.push(e),
            }
        }
        problems.is_empty().then(|| Scene {
            path: path.to_path_buf(),
            settings: file.precompute.clone(),
            objects,
            image: file.image.clone(),
            camera: file.camera.clone(),
            light: file.light.clone(),
            shadow: file.shadow.clone(),
            environment,
        })
    }

    /// One object, checked, loaded and placed (`placed`: the objects built before it).
    fn object(
        file: &SceneFile,
        spec: &ObjectSpec,
        base: &Path,
        objects: &[Object],
        what: &str,
    ) -> Result<Object, String> {
        if spec.name.is_empty() || !spec.name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-') {
            return Err(format!("{what}: names may use only letters, digits, '_' and '-'"));
        }
        if file.objects.iter().filter(|o| o.name == spec.name).count() > 1 {
            return Err(format!("{what}: the name is used twice"));
        }
        let (mesh, source) = match (&spec.mesh, &spec.procedural) {
            (Some(m), None) => {
                let f = mesh::find_mesh(m, base).map_err(|e| format!("{what}: {e}"))?;
                (Mesh::load_obj(&f).map_err(|e| format!("{what}: {e}"))?, f.display().to_string())
            }
            (None, Some(proc_)) => {
                (build_procedural(proc_, objects).map_err(|e| format!("{what}: {e}"))?, "procedural".to_string())
            }
            _ => return Err(format!("{what}: give exactly one of 'mesh' and 'procedural'")),
        };
        let transform = transform_of(&spec.transform, &mesh, what)?;
        let mesh = mesh.transformed(&transform);
        // Positions reach the rasterizer as f32 clip coordinates: beyond ±1e30 (room left for
        // the camera's matrices) they would become inf there and the object would vanish
        // without a word.
        let (lo, hi) = mesh.bounds();
        if !lo.iter().chain(&hi).all(|c| c.is_finite() && c.abs() <= MAX_COORDINATE) {
            return Err(format!(
                "{what}: transform: placed, the object spans {lo:?} … {hi:?}; coordinates must stay within ±{MAX_COORDINATE:e} (drawn in f32)"
            ));
        }
        let m = &spec.material;
        let colour = |c: &f32| (0.0..=MAX_RADIANCE).contains(&(*c as f64));
        if !(m.diffuse.iter().chain(&m.specular).all(colour) && m.shininess >= 0.0 && m.shininess.is_finite()) {
            return Err(format!(
                "{what}: material colours must be in [0, {MAX_RADIANCE:e}] and shininess finite and ≥ 0"
            ));
        }
        let texture = match m.texture.as_deref() {
            Some("procedural:wood") => Some(TextureSource::Wood),
            Some(t) => {
                let path = base.join(t);
                if !path.is_file() {
                    return Err(format!("{what}: material.texture '{}' not found", path.display()));
                }
                // Decoded now, so that a broken file is said before any precompute.
                let (width, height, texels) = crate::raster::texture::read_rgba8_level(&path)
                    .map_err(|e| format!("{what}: material.texture {e}"))?;
                let texels = std::sync::Arc::new(DecodedTexture { width, height, texels });
                Some(TextureSource::File { path, texels })
            }
            None => None,
        };
        Ok(Object {
            name: spec.name.clone(),
            mesh,
            transform,
            transfer: spec.transfer,
            source,
            material: spec.material.clone(),
            texture,
            casts_shadow: spec.casts_shadow,
            receives_shadow: spec.receives_shadow,
        })
    }

    /// The objects as the precompute takes them (`prt::Object`), in scene order.
    pub fn prt_objects(&self) -> Vec<crate::prt::Object<'_>> {
        self.objects
            .iter()
            .map(|o| crate::prt::Object {
                name: &o.name,
                positions: &o.mesh.positions,
                normals: &o.mesh.normals,
                indices: &o.mesh.indices,
                transform: &o.transform,
                transfer: o.transfer,
            })
            .collect()
    }

    /// The diagonal of the scene's bounding box: the precompute's (`prt::diagonal`), which
    /// ε and the far plane are fractions of.
    pub fn diagonal(&self) -> f64 {
        crate::prt::diagonal(&self.prt_objects())
    }

    pub fn triangle_count(&self) -> usize {
        self.objects.iter().map(|o| o.mesh.indices.len()).sum()
    }
}

/// The largest coordinate a placed object may have (its bounds, after the transform).
pub const MAX_COORDINATE: f64 = 1e30;

/// An environment light of the scene file, checked.
fn environment_light(e: &view::EnvironmentSpec, base: &Path, what: &str) -> Result<crate::sh::lights::Light, String> {
    let unit = |d: [f64; 3]| crate::sh::basis::normalize(d).map_err(|e| format!("{what}: {e}"));
    let radiance = |v: &[f64], name: &str| match check_radiance(v, &format!("{what}: {name}")) {
        Some(m) => Err(m),
        None => Ok(()),
    };
    Ok(match e {
        view::EnvironmentSpec::Sky { a, b, up } => {
            radiance(&[*a, *b], "a, b")?;
            crate::sh::lights::Light::Sky { up: unit(*up)?, a: *a, b: *b }
        }
        view::EnvironmentSpec::Area { direction, angle, solid_angle, radiance: radiance_value } => {
            let half = match (angle, solid_angle) {
                (Some(deg), None) if *deg > 0.0 && *deg <= 180.0 => deg.to_radians(),
                // Ω = 2π(1 − cos α)
                (None, Some(om)) if *om > 0.0 && *om <= 4.0 * std::f64::consts::PI => {
                    libm::acos(1.0 - om / (2.0 * std::f64::consts::PI))
                }
                _ => {
                    return Err(format!("{what}: an area light needs one of angle (0, 180] or solid_angle (0, 4π]"));
                }
            };
            radiance(&[*radiance_value], "radiance")?;
            crate::sh::lights::Light::Cone { axis: unit(*direction)?, half_angle: half, radiance: *radiance_value }
        }
        view::EnvironmentSpec::Envmap { path: ep, scale } => {
            radiance(&[*scale], "scale")?;
            let mut map = crate::sh::lights::EnvMap::load(&base.join(ep)).map_err(|e| format!("{what}: {e}"))?;
            let peak = map.rgb.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs() as f64));
            if peak * scale.abs() > MAX_RADIANCE {
                return Err(format!(
                    "{what}: the map's brightest value {peak:e} × scale {scale:e} is beyond {MAX_RADIANCE:e}"
                ));
            }
            map.rgb.iter_mut().for_each(|c| c.iter_mut().for_each(|v| *v *= *scale as f32));
            crate::sh::lights::Light::Environment(map)
        }
    })
}

/// A direction or axis: every component finite, its length finite (no overflow when squared)
/// and non-zero.
fn check_direction(v: [f64; 3], what: &str) -> Option<String> {
    if let Some(k) = v.iter().position(|c| !c.is_finite()) {
        return Some(format!("{what}: component {k} is {}", v[k]));
    }
    let len = DVec3::from(v).length();
    if !len.is_finite() {
        return Some(format!("{what}: its length overflows ({v:?}); give a direction of moderate size"));
    }
    (len == 0.0).then(|| format!("{what}: must not be zero"))
}

/// The largest side of an image prtref renders or decodes (`[image]`, `--size`, the decoder).
pub const MAX_IMAGE_SIDE: usize = 16384;

/// The largest magnitude of a colour or radiance: light colours, material colours,
/// environment radiance (after its scale). A pixel is a product of at most three of them
/// (light × environment-or-material × texture) and constants below 10³, so with 10¹⁰ each it
/// stays below 10³³, far inside f32 (3.4·10³⁸); the sun's luminance, 1.6·10⁹ cd/m², fits.
pub const MAX_RADIANCE: f64 = 1e10;

/// Values finite in their type and within ±[`MAX_RADIANCE`].
fn check_radiance<T: Into<f64> + Copy + std::fmt::LowerExp>(v: &[T], what: &str) -> Option<String> {
    check_finite(v, what).or_else(|| {
        v.iter().position(|c| (*c).into().abs() > MAX_RADIANCE).map(|k| {
            let at = if v.len() == 1 { String::new() } else { format!(" component {k}") };
            format!("{what}:{at} {:e} is beyond ±{MAX_RADIANCE:e}", v[k])
        })
    })
}

/// Finite values of the type a field is used in (f32 fields were converted from the TOML's
/// f64: 1e300 arrives as inf).
fn check_finite<T: Into<f64> + Copy>(v: &[T], what: &str) -> Option<String> {
    v.iter().position(|c| !(*c).into().is_finite()).map(|k| {
        let x: f64 = v[k].into();
        if v.len() == 1 { format!("{what}: is {x}") } else { format!("{what}: component {k} is {x}") }
    })
}

/// The checks of [image], [light], [shadow] and [camera], each problem a line.
fn check_view(file: &SceneFile, path: &Path) -> Vec<String> {
    let p = path.display();
    let mut out = vec![];
    let img = &file.image;
    let side = 1..=MAX_IMAGE_SIDE;
    if !(side.contains(&img.width) && side.contains(&img.height)) {
        out.push(format!(
            "{p}: [image] width and height must be in 1..={MAX_IMAGE_SIDE}, got {}×{}",
            img.width, img.height
        ));
    }
    out.extend(check_finite(&img.background, &format!("{p}: [image] background")));
    let l = &file.light;
    out.extend(check_direction(l.direction, &format!("{p}: [light] direction")));
    if !(0.0..=90.0).contains(&l.angle) {
        out.push(format!("{p}: [light] angle must be in [0, 90] degrees, got {}", l.angle));
    }
    out.extend(check_radiance(&l.color, &format!("{p}: [light] color (f32)")));
    out.extend(check_radiance(&l.specular, &format!("{p}: [light] specular (f32)")));
    out.extend(check_direction(l.animation.axis, &format!("{p}: [light] animation.axis")));
    // One turn per frame at most (more only aliases), so that the angle of any frame number
    // stays finite: 360° × usize::MAX is 6.6·10²¹.
    let dpf = l.animation.degrees_per_frame;
    if !(dpf.abs() <= 360.0) {
        out.push(format!("{p}: [light] animation.degrees_per_frame must be in [-360, 360], got {dpf:e}"));
    }
    let sh = &file.shadow;
    if sh.size < 16 || sh.size > 16384 {
        out.push(format!("{p}: [shadow] size must be in 16..=16384, got {}", sh.size));
    }
    out.extend(check_finite(
        &[sh.offset_factor, sh.offset_units],
        &format!("{p}: [shadow] offset_factor, offset_units"),
    ));
    if let Some(c) = &file.camera {
        let before = out.len();
        out.extend(check_finite(&c.eye, &format!("{p}: [camera] eye")));
        out.extend(check_finite(&c.target, &format!("{p}: [camera] target")));
        out.extend(check_direction(c.up, &format!("{p}: [camera] up")));
        out.extend(check_finite(&[c.fovy], &format!("{p}: [camera] fovy")));
        for (name, v) in [("near", c.near), ("far", c.far)] {
            if let Some(v) = v
                && !(v.is_finite() && v > 0.0)
            {
                out.push(format!("{p}: [camera] {name} must be finite and > 0, got {v}"));
            }
        }
        if let (Some(n), Some(f)) = (c.near, c.far)
            && !(n < f)
        {
            out.push(format!("{p}: [camera] near must be below far, got {n} and {f}"));
        }
        if out.len() == before {
            let (e, t) = (DVec3::from(c.eye), DVec3::from(c.target));
            let view = t - e;
            let ok = view.length() > 0.0 && view.length().is_finite() && c.fovy > 0.0 && c.fovy < 180.0;
            if !ok || view.normalize().cross(DVec3::from(c.up).normalize()).length() < 1e-9 {
                out.push(format!("{p}: [camera] needs eye ≠ target, fovy in (0, 180) and up not parallel to the view"));
            }
        }
    }
    out
}

/// A procedural shape's real-valued parameters by name.
fn procedural_numbers(p: &Procedural) -> Vec<(&'static str, Vec<f64>)> {
    match p {
        Procedural::Floor { size, y, gap, center, .. } => {
            vec![
                ("size", vec![*size]),
                ("y", y.iter().copied().collect()),
                ("gap", vec![*gap]),
                ("center", center.to_vec()),
            ]
        }
        Procedural::Box { min, max, .. } => vec![("min", min.to_vec()), ("max", max.to_vec())],
        Procedural::Well { radius, depth, outer, .. } => {
            vec![("radius", vec![*radius]), ("depth", vec![*depth]), ("outer", vec![*outer])]
        }
        Procedural::Bookshelf { width, height, depth, board } => {
            vec![("width", vec![*width]), ("height", vec![*height]), ("depth", vec![*depth]), ("board", vec![*board])]
        }
        Procedural::TorusKnot { radius, swing, tube, .. } => {
            vec![("radius", vec![*radius]), ("swing", vec![*swing]), ("tube", vec![*tube])]
        }
        Procedural::Sphere { radius, .. } => vec![("radius", vec![*radius])],
    }
}

fn build_procedural(p: &Procedural, placed: &[Object]) -> Result<Mesh, String> {
    for (name, v) in procedural_numbers(p) {
        // Within ±1e30 like a placed object's coordinates (MAX_COORDINATE).
        if let Some(k) = v.iter().position(|c| !(c.is_finite() && c.abs() <= MAX_COORDINATE)) {
            let at = if v.len() > 1 { format!(" component {k}") } else { String::new() };
            return Err(format!("procedural.{name}{at} is {}; it must be finite and within ±{MAX_COORDINATE:e}", v[k]));
        }
    }
    match p {
        Procedural::Floor { size, divisions, y, below, gap, center } => {
            let y = match (y, below) {
                (Some(y), None) => *y,
                (None, Some(name)) => {
                    let o = placed
                        .iter()
                        .find(|o| &o.name == name)
                        .ok_or_else(|| format!("floor below '{name}': no such object"))?;
                    let (lo, hi) = o.mesh.bounds();
                    let diag = (DVec3::from(hi) - DVec3::from(lo)).length();
                    lo[1] - gap * diag
                }
                (None, None) => 0.0,
                (Some(_), Some(_)) => return Err("floor: give 'y' or 'below', not both".into()),
            };
            procedural::floor(*size, *divisions, y, center[0], center[1]).map_err(|e| e.0)
        }
        Procedural::Box { min, max, inward } => procedural::boxed(*min, *max, *inward).map_err(|e| e.0),
        Procedural::Well { radius, depth, outer, segments } => {
            procedural::well(*radius, *depth, *outer, *segments).map_err(|e| e.0)
        }
        Procedural::Bookshelf { width, height, depth, board } => {
            let ok = [*width, *height, *depth, *board].iter().all(|v| *v > 0.0 && v.is_finite())
                && 2.0 * board < width.min(*height);
            if !ok {
                return Err("bookshelf: sizes must be positive and boards thinner than half the shelf".into());
            }
            procedural::bookshelf(*width, *height, *depth, *board).map_err(|e| e.0)
        }
        Procedural::TorusKnot { p, q, radius, swing, tube, segments, sides } => {
            if *segments > 65536
                || *sides > 1024
                || !(*radius > 0.0 && *swing >= 0.0 && radius.is_finite() && swing.is_finite())
            {
                return Err("torus knot: radius > 0, swing ≥ 0, segments ≤ 65536, sides ≤ 1024".into());
            }
            procedural::torus_knot(*p, *q, *radius, *swing, *tube, *segments, *sides).map_err(|e| e.0)
        }
        Procedural::Sphere { radius, rings, segments } => {
            if !(*radius > 0.0 && radius.is_finite()) || *rings > 4096 || *segments > 4096 {
                return Err(format!(
                    "sphere: radius must be positive and rings, segments ≤ 4096 (got {radius}, {rings}, {segments})"
                ));
            }
            procedural::sphere(*radius, *rings, *segments).map_err(|e| e.0)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene(text: &str) -> Result<Scene, String> {
        let file: SceneFile = toml::from_str(text).map_err(|e| e.to_string())?;
        Scene::from_file(file, Path::new("test.toml"), Path::new("."))
    }

    #[test]
    fn floor_below_an_object() {
        let s = scene(
            r#"
            [[object]]
            name = "floor"
            procedural = { kind = "floor", below = "cube", gap = 0.01 }
            [[object]]
            name = "cube"
            procedural = { kind = "box", min = [0, 1, 0], max = [1, 2, 1] }
            transfer = "shadowed"
            transform = { translate = [0, 0.5, 0] }
            "#,
        )
        .unwrap();
        assert_eq!(s.objects[0].name, "floor");
        let y = s.objects[0].mesh.positions[0][1];
        assert!((y - (1.5 - 0.01 * 3f64.sqrt())).abs() < 1e-12, "{y}");
        assert_eq!(s.objects[1].transfer, TransferKind::Shadowed);
        assert_eq!(s.objects[0].transfer, TransferKind::None);
    }

    #[test]
    fn errors_name_the_problem() {
        let e = scene("[[object]]\nname = \"a\"\nmesh = \"x.obj\"\ncolour = 1\n").unwrap_err();
        assert!(e.contains("colour"), "{e}");
        let e = scene("[[object]]\nname = \"a\"\nmesh = \"/nonexistent.obj\"\n").unwrap_err();
        assert!(e.contains("object 'a'") && e.contains("not found"), "{e}");
        let e = scene("[[object]]\nname = \"a\"\n").unwrap_err();
        assert!(e.contains("exactly one"), "{e}");
        let e = scene("[precompute]\nbands = 0\n[[object]]\nname = \"a\"\nprocedural = { kind = \"floor\" }\n")
            .unwrap_err();
        assert!(e.contains("bands"), "{e}");
        let e = scene("[[object]]\nname = \"a b\"\nprocedural = { kind = \"floor\" }\n").unwrap_err();
        assert!(e.contains("letters"), "{e}");
        let e = scene("[[object]]\nname = \"a\"\nprocedural = { kind = \"floor\", below = \"zz\" }\n").unwrap_err();
        assert!(e.contains("zz"), "{e}");
        let e =
            scene("[[object]]\nname = \"a\"\ntransfer = \"maybe\"\nprocedural = { kind = \"floor\" }\n").unwrap_err();
        assert!(e.contains("maybe"), "{e}");
    }

    /// The inputs that once rendered a wrong image with exit 0, each now refused with a message
    /// naming its field; and every problem of a scene said in one run.
    #[test]
    fn non_finite_and_degenerate_view_inputs_are_refused() {
        let floor = "[[object]]\nname = \"a\"\nprocedural = { kind = \"floor\" }\n";
        for (section, want) in [
            ("[light]\ndirection = [inf, 1, 0]\n", "[light] direction: component 0 is inf"),
            ("[light]\ndirection = [1e300, 1, 0]\n", "[light] direction: its length overflows"),
            ("[light]\ncolor = [1e300, 1, 1]\n", "[light] color (f32): component 0 is inf"),
            ("[camera]\neye = [inf, 1.9, 3.1]\ntarget = [0, 0, 0]\n", "[camera] eye: component 0 is inf"),
            (
                "[light]\nanimation = { axis = [0, 0, 0], degrees_per_frame = 3 }\n",
                "[light] animation.axis: must not be zero",
            ),
            (
                "[light]\nanimation = { axis = [0, 1, 0], degrees_per_frame = nan }\n",
                "animation.degrees_per_frame must be in [-360, 360], got NaN",
            ),
            (
                "[light]\nanimation = { axis = [0, 1, 0], degrees_per_frame = 1e300 }\n",
                "animation.degrees_per_frame must be in [-360, 360], got 1e300",
            ),
            ("[image]\nbackground = [0.1, nan, 0.1]\n", "[image] background: component 1 is NaN"),
            ("[camera]\neye = [1, 1, 1]\ntarget = [0, 0, 0]\nnear = 2\nfar = 1\n", "near must be below far"),
        ] {
            let e = scene(&format!("{section}{floor}")).unwrap_err();
            assert!(e.contains(want), "{section}: {e}");
        }
        let e = scene(
            "[light]\ndirection = [0, 0, 0]\n[shadow]\nsize = 3\n[[object]]\nname = \"a b\"\nprocedural = { kind = \"floor\" }\n",
        )
        .unwrap_err();
        assert_eq!(e.lines().count(), 3, "{e}");
        assert!(
            e.contains("letters") && e.contains("direction: must not be zero") && e.contains("[shadow] size"),
            "{e}"
        );
    }

    #[test]
    fn broken_textures_are_found_at_load() {
        let d = std::env::temp_dir().join(format!("prtref-scene-tex-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join("t.png"), b"\x89PNG\r\n\x1a\nnot a png").unwrap();
        let text =
            "[[object]]\nname = \"s\"\nprocedural = { kind = \"bookshelf\" }\nmaterial = { texture = \"t.png\" }\n";
        let file: SceneFile = toml::from_str(text).unwrap();
        let e = Scene::from_file(file, &d.join("s.toml"), &d).unwrap_err();
        assert!(e.contains("t.png") && e.contains("cannot read texture"), "{e}");
    }

    #[test]
    fn fit_scales_the_largest_side() {
        let s = scene("[[object]]\nname = \"a\"\nprocedural = { kind = \"box\", min = [0, 0, 0], max = [4, 2, 1] }\ntransform = { fit = 1.0 }\n").unwrap();
        let (lo, hi) = s.objects[0].mesh.bounds();
        assert!((hi[0] - lo[0] - 1.0).abs() < 1e-12 && (lo[0] + 0.5).abs() < 1e-12);
    }
}
