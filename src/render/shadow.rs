//! The shadow-map pass (docs/paper.md §2.2, §3.1 step 5): depth only, from the directional light,
//! into a square f32 depth texture, with polygon offset against acne.
//!
//! The orthographic frustum is fitted to the bounding sphere of the casters and receivers, so
//! every caster between the light and a receiver lands in the map whatever the light's
//! direction; the light looks at the sphere's centre from 2r away along its direction.

use glam::{DMat4, DVec3};

use super::hybrid::HybridVertex;
use crate::raster::texture::Texture;
use crate::raster::{
    self, Attachments, CompareFunc, Exec, Framebuffer, NoColor, PolygonOffset, RasterState, Topology, VsOut,
};
use crate::scene::{Scene, ShadowSpec};

pub struct ShadowMap {
    pub texture: Texture,
    /// World → light clip space.
    pub light_vp: DMat4,
    /// Light clip → texture coordinates: x, y, z ↦ 0.5·c + 0.5 (GL's bias matrix).
    pub bias: DMat4,
}

impl ShadowMap {
    /// The map's storage as a depth target for the next frame's pass.
    pub fn into_target(self) -> Option<Framebuffer> {
        self.texture.into_depth_attachment()
    }
}

/// Depth-only: the main pass's vertices, transformed by the light's view-projection.
pub struct LightVs {
    pub mvp: DMat4,
}

impl raster::VertexShader<0> for LightVs {
    type Vertex = HybridVertex;
    fn shade(&self, v: &HybridVertex) -> VsOut<0> {
        let c = self.mvp * v.position.extend(1.0);
        VsOut { position: [c.x as f32, c.y as f32, c.z as f32, c.w as f32], varyings: [] }
    }
}

/// The bounds the shadow frustum is fitted to: `objects`' bounding boxes together.
pub fn fit_bounds(scene: &Scene, objects: &[usize]) -> (DVec3, DVec3) {
    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    for &i in objects {
        let (a, b) = scene.objects[i].mesh.bounds();
        lo = lo.min(DVec3::from(a));
        hi = hi.max(DVec3::from(b));
    }
    (lo, hi)
}

/// The light's view and projection for `dir` (towards the light), fitted to the bounds.
pub fn light_matrices(bounds: (DVec3, DVec3), dir: DVec3) -> (DMat4, DMat4) {
    let (lo, hi) = bounds;
    let c = (lo + hi) * 0.5;
    let r = ((hi - lo).length() * 0.5).max(1e-9);
    let up = if dir.cross(DVec3::Y).length() > 1e-3 { DVec3::Y } else { DVec3::Z };
    let view = crate::math::look_at(c + dir * 2.0 * r, c, up);
    (view, crate::math::ortho(-r, r, -r, r, r * 0.5, r * 3.5))
}

/// The shadow pass: `casters` are the casting objects' vertices and indices; `light_vp` the
/// light's projection · view.
pub fn render(casters: &[(&[HybridVertex], &[u32])], light_vp: DMat4, spec: &ShadowSpec) -> ShadowMap {
    render_into(casters, light_vp, spec, None)
}

/// The same, rendering into `reuse` (a previous frame's map, from `ShadowMap::into_target`)
/// when it has the right size: the depth is cleared, so the result is the same as into a new
/// target, without a 16 MB allocation and its page faults every frame.
pub fn render_into(
    casters: &[(&[HybridVertex], &[u32])],
    light_vp: DMat4,
    spec: &ShadowSpec,
    reuse: Option<Framebuffer>,
) -> ShadowMap {
    let n = spec.size;
    let mut fb = match reuse {
        Some(mut fb) if fb.width == n && fb.height == n && fb.attachments == Attachments::DEPTH => {
            fb.clear_depth(1.0);
            fb
        }
        _ => Framebuffer::new(n, n, Attachments::DEPTH).expect("shadow size validated by the scene"),
    };
    let mut st = RasterState::new(n, n).with_depth(CompareFunc::Less, true);
    st.polygon_offset = Some(PolygonOffset { factor: spec.offset_factor, units: spec.offset_units });
    let vs = LightVs { mvp: light_vp };
    for (verts, idx) in casters {
        raster::draw(&mut fb, &st, &vs, &NoColor, verts, idx, Topology::Triangles, Exec::Parallel)
            .expect("mesh indices are validated");
    }
    // The depth attachment is sampled where it was rendered (no read-back).
    let texture = Texture::from_depth_attachment(fb).expect("a depth target");
    let bias = DMat4::from_translation(DVec3::splat(0.5)) * DMat4::from_scale(DVec3::splat(0.5));
    ShadowMap { texture, light_vp, bias }
}
