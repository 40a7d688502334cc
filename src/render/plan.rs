//! The frame plan: only the passes and shader variants a scene needs, as the paper's per-draw
//! flags do (docs/paper.md §3, Fig. 9): no shadow-map pass when nothing receives shadows (or nothing
//! casts), specular only where material.specular.r > 0.1 (the paper's test), the SH dot only for
//! objects with transfer, no texture fetch without a texture, and no precompute for objects
//! without SH.

use crate::scene::{Scene, TransferKind};

/// One object's draw flags.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ObjectPlan {
    pub index: usize,
    /// Per-vertex SH lighting (light SH · vertex SH); otherwise Lambert from the light.
    pub sh: bool,
    /// shadow2DProj in the fragment shader.
    pub shadow_lookup: bool,
    /// Per-pixel Phong specular.
    pub specular: bool,
    /// Decal texture fetch.
    pub texture: bool,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FramePlan {
    pub shadow_pass: bool,
    /// Objects drawn into the shadow map.
    pub casters: Vec<usize>,
    pub objects: Vec<ObjectPlan>,
    /// Objects whose transfer must be precomputed (or loaded).
    pub transfer: Vec<usize>,
}

impl FramePlan {
    pub fn new(scene: &Scene) -> FramePlan {
        let casters: Vec<usize> = (0..scene.objects.len()).filter(|&i| scene.objects[i].casts_shadow).collect();
        let receivers = scene.objects.iter().any(|o| o.receives_shadow);
        let shadow_pass = receivers && !casters.is_empty();
        let objects = scene
            .objects
            .iter()
            .enumerate()
            .map(|(i, o)| ObjectPlan {
                index: i,
                sh: o.transfer != TransferKind::None,
                shadow_lookup: shadow_pass && o.receives_shadow,
                specular: o.material.specular[0] > 0.1,
                texture: o.texture.is_some(),
            })
            .collect();
        let transfer = (0..scene.objects.len()).filter(|&i| scene.objects[i].transfer != TransferKind::None).collect();
        FramePlan { shadow_pass, casters: if shadow_pass { casters } else { vec![] }, objects, transfer }
    }

    /// The plan in words (`prtref render --explain`).
    pub fn explain(&self, scene: &Scene) -> String {
        let mut s = String::new();
        let on = |b: bool| if b { "yes" } else { "no" };
        s.push_str(&format!("frame plan for {}\n", scene.path.display()));
        s.push_str(&format!("  light SH: {:?} projection, {} bands\n", scene.light.projection, scene.settings.bands));
        if self.shadow_pass {
            let names: Vec<&str> = self.casters.iter().map(|&i| scene.objects[i].name.as_str()).collect();
            s.push_str(&format!(
                "  shadow pass: yes, {}² depth map, casters: {}\n",
                scene.shadow.size,
                names.join(", ")
            ));
        } else {
            s.push_str("  shadow pass: no (nothing receives shadows or nothing casts)\n");
        }
        s.push_str("  main pass:\n");
        for p in &self.objects {
            let o = &scene.objects[p.index];
            s.push_str(&format!(
                "    {:<12} {:>7} tris  SH {:<3}  shadow lookup {:<3}  specular {:<3}  texture {}\n",
                o.name,
                o.mesh.indices.len(),
                on(p.sh),
                on(p.shadow_lookup),
                on(p.specular),
                on(p.texture)
            ));
        }
        let names: Vec<&str> = self.transfer.iter().map(|&i| scene.objects[i].name.as_str()).collect();
        s.push_str(&format!(
            "  transfer precompute: {}\n",
            if names.is_empty() { "none".to_string() } else { names.join(", ") }
        ));
        s
    }
}
