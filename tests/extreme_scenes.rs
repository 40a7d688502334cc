//! Scenes at the edges of what the validator accepts: every number finite in its type but as
//! large, small or stiff as it may be (colours near f32::MAX, coordinates near ±1e30, a field
//! of view of 1e-30 degrees, near/far 1e-30/1e30, shadow offsets of 1e30, …). Each one is
//! either refused with a message naming the field, or renders — through both engines — a
//! float image whose every value is finite (docs/robustness.md, "Extreme inputs").

mod common;

use prtref::render::{
    self,
    frame::{FrameTargets, Mode, Renderer},
};
use prtref::scene::Scene;

/// A box on a floor, a sphere beside it, a camera, specular and a shadow-receiving floor: the
/// shadow pass, the paper's specular test and SH lighting all run.
const BASE: &str = r#"
[precompute]
samples = 16
hemicube_res = 4

[image]
width = 24
height = 16
background = [0.1, 0.1, 0.1]

[camera]
eye = [2.6, 1.9, 3.2]
target = [0.0, 0.45, 0.0]
fovy = 38

[light]
direction = [0.6, 1.0, 0.35]
color = [1.0, 1.0, 1.0]
specular = [1.0, 1.0, 1.0]
angle = 12
animation = { axis = [0, 1, 0], degrees_per_frame = 3 }

[shadow]
size = 64
offset_factor = 1.1
offset_units = 4.0

[[object]]
name = "block"
procedural = { kind = "box", min = [-0.6, 0.0, -0.5], max = [0.4, 1.0, 0.5] }
transform = { scale = 1.0, translate = [0, 0, 0] }
transfer = "shadowed"
material = { diffuse = [0.8, 0.32, 0.22], specular = [0.5, 0.5, 0.5], shininess = 64 }

[[object]]
name = "ball"
procedural = { kind = "sphere", radius = 0.35, rings = 6, segments = 8 }
transform = { translate = [0.85, 0.35, 0.55] }
transfer = "unshadowed"
material = { diffuse = [0.25, 0.5, 0.85], specular = [0.8, 0.8, 0.8] }
receives_shadow = true

[[object]]
name = "floor"
procedural = { kind = "floor", size = 5.0, divisions = 2, y = 0.0 }
transfer = "shadowed"
receives_shadow = true
casts_shadow = false
"#;

/// (TOML table path, key, the value's TOML text) for every extreme tried.
const EXTREMES: &[(&str, &str, &str)] = &[
    ("light", "color", "[3.0e38, 3.0e38, 3.0e38]"),
    ("light", "color", "[-3.0e38, 1.0, 1.0]"),
    ("light", "color", "[1e-45, 0.0, 0.0]"),
    ("light", "specular", "[3.0e38, 3.0e38, 3.0e38]"),
    ("light", "direction", "[1e-150, 1e-150, 0.0]"),
    ("light", "direction", "[1e150, 1.0, 0.0]"),
    ("light", "direction", "[0.0, -1.0, 0.0]"),
    ("light", "angle", "0.0"),
    ("light", "angle", "90.0"),
    ("light", "animation", "{ axis = [1e-150, 1.0, 0.0], degrees_per_frame = 1e300 }"),
    ("light", "animation", "{ axis = [1e150, 1.0, 0.0], degrees_per_frame = -360.0 }"),
    ("light", "animation", "{ axis = [0.0, 1.0, 0.0], degrees_per_frame = -1e-300 }"),
    ("image", "background", "[3.0e38, -3.0e38, 0.0]"),
    ("shadow", "offset_factor", "1e30"),
    ("shadow", "offset_factor", "-1e30"),
    ("shadow", "offset_units", "3.0e38"),
    ("shadow", "offset_units", "-3.0e38"),
    ("camera", "eye", "[1e29, 1e29, 1e29]"),
    ("camera", "eye", "[0.0, 0.45, 1e-30]"),
    ("camera", "target", "[-1e30, 0.45, 0.0]"),
    ("camera", "up", "[1e-150, 1.0, 1e150]"),
    ("camera", "fovy", "1e-30"),
    ("camera", "fovy", "179.99999"),
    ("camera", "near", "1e-30"),
    ("camera", "far", "1e30"),
    ("object.0", "material", "{ diffuse = [3.0e38, 3.0e38, 3.0e38], specular = [3.0e38, 3.0e38, 3.0e38] }"),
    ("object.0", "material", "{ shininess = 3.0e38 }"),
    ("object.0", "material", "{ shininess = 0.0 }"),
    ("object.0", "material", "{ shininess = 1e-45 }"),
    ("object.0", "transform", "{ scale = 1e30 }"),
    ("object.0", "transform", "{ scale = 1e-30 }"),
    ("object.0", "transform", "{ scale = 1e-300 }"),
    ("object.0", "transform", "{ translate = [1e29, 0.0, 0.0] }"),
    ("object.0", "transform", "{ fit = 1e30 }"),
    ("object.0", "transform", "{ fit = 1e-30 }"),
    ("object.0", "transform", "{ rotate = [1e-150, 0.0, 1.0, 1e300] }"),
    ("object.1", "procedural", "{ kind = \"sphere\", radius = 1e30, rings = 6, segments = 8 }"),
    ("object.1", "procedural", "{ kind = \"sphere\", radius = 1e-30, rings = 6, segments = 8 }"),
    ("object.2", "procedural", "{ kind = \"floor\", size = 1e30, divisions = 2, y = 0.0 }"),
    ("object.2", "procedural", "{ kind = \"floor\", size = 1e-30, divisions = 2, y = 0.0 }"),
    ("object.2", "procedural", "{ kind = \"floor\", size = 5.0, divisions = 2, y = -1e30 }"),
    ("light", "color", "[1e10, 1e10, 1e10]"),
    ("light", "color", "[1.1e10, 1.0, 1.0]"),
    ("object.0", "material", "{ diffuse = [1e10, 1e10, 1e10], specular = [1e10, 1e10, 1e10] }"),
    ("object.0", "material", "{ shininess = inf }"),
    ("environment", "sky", "{ kind = \"sky\", a = 1e10, b = -1e10 }"),
    ("environment", "sky", "{ kind = \"sky\", a = 1e11, b = 0.0 }"),
    ("environment", "sky", "{ kind = \"sky\", a = nan, b = 0.0 }"),
    ("environment", "area", "{ kind = \"area\", direction = [0, 1, 0], angle = 1e-30, radiance = 1e10 }"),
    ("environment", "area", "{ kind = \"area\", direction = [0, 1, 0], angle = 5, radiance = inf }"),
];

fn with(table: &str, key: &str, value: &str) -> String {
    let mut doc: toml::Value = toml::from_str(BASE).unwrap();
    let v: toml::Value = toml::from_str(&format!("x = {value}")).unwrap();
    let v = v["x"].clone();
    if table == "environment" {
        // An [[environment]] entry added (`key` only labels it).
        doc.as_table_mut().unwrap().insert("environment".into(), toml::Value::Array(vec![v]));
        return toml::to_string(&doc).unwrap();
    }
    let t = match table.split_once('.') {
        Some((name, k)) => &mut doc[name][k.parse::<usize>().unwrap()],
        None => &mut doc[table],
    };
    t.as_table_mut().unwrap().insert(key.into(), v);
    toml::to_string(&doc).unwrap()
}

/// The float frames of `scene` (frames 0 and 1: the light moves; the paper's shaders and the
/// fixed-function Phong look) through both engines.
fn non_finite_values(scene: &Scene, cache: &std::path::Path) -> Result<usize, String> {
    let (transfer, _) = render::load_or_precompute(scene, cache)?;
    let r = Renderer::new(scene, &transfer, scene.image.width, scene.image.height)?;
    let mut bad = 0;
    for engine in [prtref::raster::Engine::Fast, prtref::raster::Engine::Spec] {
        for (frame, mode) in [(0, Mode::Hybrid), (1, Mode::Hybrid), (1, Mode::FixedFunctionPhong)] {
            let mut targets = FrameTargets::default();
            engine.with(|| r.render_mode_into(frame, mode, &mut targets));
            let fb = targets.image.expect("a frame");
            bad += fb.read_color().iter().flatten().filter(|c| !c.is_finite()).count();
        }
    }
    Ok(bad)
}

#[test]
fn extreme_but_valid_scenes_render_finite_or_are_refused_by_name() {
    let dir = common::temp_dir("extremes");
    let path = dir.join("extreme.toml");
    let (mut report, mut wrong) = (vec![], vec![]);
    for (table, key, value) in EXTREMES {
        let case = format!("[{table}] {key} = {value}");
        let text = with(table, key, value);
        let result = Scene::from_toml(&text, &path, &dir).and_then(|s| non_finite_values(&s, &dir.join("cache")));
        match result {
            Err(e) => {
                let field = table.split('.').next().unwrap();
                if !(e.contains(key) || e.contains(field)) {
                    wrong.push(format!("{case}: refused without naming it: {e}"));
                }
                report.push(format!("{case}: refused: {}", e.lines().next().unwrap()));
            }
            Ok(bad) => {
                if bad > 0 {
                    wrong.push(format!("{case}: accepted, but {bad} colour values of its frames are not finite"));
                } else {
                    report.push(format!("{case}: renders finite"));
                }
            }
        }
    }
    eprintln!("{}", report.join("\n"));
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}
