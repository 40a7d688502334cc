//! The renderer's part of a scene file: image, camera, light, shadow map and materials
//! (docs/scene.md §Rendering). Defaults make a file with only objects render sensibly.

use serde::Deserialize;

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ImageSpec {
    pub width: usize,
    pub height: usize,
    /// Clear colour (linear RGB).
    pub background: [f32; 3],
}

impl Default for ImageSpec {
    fn default() -> Self {
        ImageSpec { width: 640, height: 360, background: [0.08, 0.08, 0.1] }
    }
}

/// GL's camera: gluLookAt(eye, target, up) and gluPerspective(fovy, aspect, near, far).
/// Without a [camera], one is placed from the scene's bounds.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CameraSpec {
    pub eye: [f64; 3],
    pub target: [f64; 3],
    #[serde(default = "default_up")]
    pub up: [f64; 3],
    /// Vertical field of view, degrees.
    #[serde(default = "default_fovy")]
    pub fovy: f64,
    pub near: Option<f64>,
    pub far: Option<f64>,
}

fn default_up() -> [f64; 3] {
    [0.0, 1.0, 0.0]
}
fn default_fovy() -> f64 {
    40.0
}

/// How the light is projected to SH each frame.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum LightProjection {
    /// The cone's exact zonal coefficients turned to the light's direction.
    #[default]
    ClosedForm,
    /// Monte Carlo over the paper's 10,000 samples (docs/paper.md eq 9).
    MonteCarlo,
    /// Frame 0 projected in closed form, later frames by SH rotation of it.
    Rotation,
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct LightAnimation {
    pub axis: [f64; 3],
    pub degrees_per_frame: f64,
}

impl Default for LightAnimation {
    fn default() -> Self {
        LightAnimation { axis: [0.0, 1.0, 0.0], degrees_per_frame: 3.0 }
    }
}

/// The directional light of docs/paper.md §3: a direction towards the light, a colour for the SH
/// (diffuse) term, a specular colour, and the angular radius of the cone that represents it in
/// SH (a delta has no soft shadows).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct LightSpec {
    pub direction: [f64; 3],
    pub color: [f32; 3],
    pub specular: [f32; 3],
    /// Angular radius of the SH cone, degrees.
    pub angle: f64,
    pub projection: LightProjection,
    pub animation: LightAnimation,
}

impl Default for LightSpec {
    fn default() -> Self {
        LightSpec {
            direction: [0.4, 1.0, 0.5],
            color: [1.0, 1.0, 1.0],
            specular: [1.0, 1.0, 1.0],
            angle: 10.0,
            projection: LightProjection::ClosedForm,
            animation: LightAnimation::default(),
        }
    }
}

/// The shadow-map pass (docs/paper.md §2.2).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ShadowSpec {
    /// Side of the square f32 depth texture.
    pub size: usize,
    /// glPolygonOffset(factor, units) during the shadow pass, against acne.
    pub offset_factor: f32,
    pub offset_units: f32,
    /// LINEAR (2×2 PCF) or NEAREST depth compares.
    pub pcf: bool,
}

impl Default for ShadowSpec {
    fn default() -> Self {
        ShadowSpec { size: 2048, offset_factor: 2.0, offset_units: 4.0, pcf: true }
    }
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct MaterialSpec {
    pub diffuse: [f32; 3],
    pub specular: [f32; 3],
    /// The paper's shader fixes 64; kept for the fixed-function comparison.
    pub shininess: f32,
    /// A decal texture (PNG), relative to the scene file.
    pub texture: Option<String>,
}

impl Default for MaterialSpec {
    fn default() -> Self {
        MaterialSpec { diffuse: [0.8, 0.8, 0.8], specular: [0.0, 0.0, 0.0], shininess: 64.0, texture: None }
    }
}

/// Light besides the directional one, in SH only (diffuse, through the transfer; no specular and
/// no shadow map): `[[environment]]` entries, each added to the frame's light SH.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, tag = "kind", rename_all = "lowercase")]
pub enum EnvironmentSpec {
    /// A + B·max(up·s, 0).
    Sky {
        a: f64,
        b: f64,
        #[serde(default = "default_up")]
        up: [f64; 3],
    },
    /// An area light: uniform radiance in a cone about `direction` of half-angle `angle`
    /// (degrees) or of solid angle `solid_angle` (steradians): a disc light seen from afar.
    Area { direction: [f64; 3], angle: Option<f64>, solid_angle: Option<f64>, radiance: f64 },
    /// A lat-long image (PNG, HDR, EXR), relative to the scene file; `scale` multiplies it.
    Envmap {
        path: String,
        #[serde(default = "one")]
        scale: f64,
    },
}

fn one() -> f64 {
    1.0
}
