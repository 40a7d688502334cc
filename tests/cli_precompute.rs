//! `prtref precompute` end to end: files written, loadable, fingerprinted; thread counts give
//! identical files; the npy export; errors for bad scenes and meshes.

mod common;

use common::{prtref, temp_dir};

use std::path::{Path, PathBuf};
use std::process::Command;

use prtref::prt::coeffs::{self, CoeffFile};
use prtref::scene::Scene;

const SCENE: &str = r#"
[precompute]
samples = 400
bands = 3
hemicube_res = 16

[[object]]
name = "cube"
procedural = { kind = "box", min = [-0.5, 0.0, -0.5], max = [0.5, 1.0, 0.5] }
transfer = "shadowed"

[[object]]
name = "floor"
procedural = { kind = "floor", size = 3.0, divisions = 6, below = "cube", gap = 0.0 }
transfer = "unshadowed"

[[object]]
name = "lid"
procedural = { kind = "box", min = [-0.2, 1.5, -0.2], max = [0.2, 1.6, 0.2] }
"#;

#[test]
fn precompute_writes_verified_files() {
    let d = temp_dir("ok");
    let scene = d.join("s.toml");
    std::fs::write(&scene, SCENE).unwrap();
    let s = scene.to_str().unwrap();
    let (o1, o2) = (d.join("t1"), d.join("t2"));
    let npy = d.join("npy");
    let (code, _, err) =
        prtref(&["precompute", s, "--out", o1.to_str().unwrap(), "--threads", "1", "--npy", npy.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("vertices/s") && err.contains("peak memory"), "summary: {err}");
    let (code, _, err) = prtref(&["precompute", s, "--out", o2.to_str().unwrap(), "--threads", "2", "--quiet"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.is_empty(), "--quiet: {err}");
    for name in ["cube", "floor"] {
        let a = std::fs::read(o1.join(format!("{name}.prt"))).unwrap();
        let b = std::fs::read(o2.join(format!("{name}.prt"))).unwrap();
        assert_eq!(a, b, "{name}: 1 and 2 threads differ");
    }
    assert!(!o1.join("lid.prt").exists(), "no transfer for objects without SH");
    // The file belongs to the mesh it was made for.
    let loaded = Scene::load(&scene).unwrap();
    let cube = &loaded.objects[0];
    let fp = coeffs::fingerprint(&cube.mesh.positions, &cube.mesh.normals, &cube.transform);
    let f = CoeffFile::load(&o1.join("cube.prt"), Some(&fp)).unwrap();
    assert_eq!(f.header.vertices as usize, cube.mesh.positions.len());
    assert_eq!(f.header.bands, 3);
    assert_eq!((f.header.visibility, f.header.hemicube_res), (0, 16));
    assert_eq!(f.coeffs.len(), cube.mesh.positions.len() * 9);
    let floor = CoeffFile::load(&o1.join("floor.prt"), None).unwrap();
    assert_eq!(floor.header.visibility, 2);
    // npy: positions for every object, coeffs only where there is transfer.
    for f in ["cube.positions.npy", "cube.normals.npy", "cube.indices.npy", "cube.coeffs.npy", "lid.positions.npy"] {
        let b = std::fs::read(npy.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert_eq!(&b[..6], b"\x93NUMPY");
    }
    assert!(!npy.join("lid.coeffs.npy").exists());
    let c = std::fs::read(npy.join("cube.coeffs.npy")).unwrap();
    let header_len = 10 + u16::from_le_bytes([c[8], c[9]]) as usize;
    let first = f32::from_le_bytes(c[header_len..header_len + 4].try_into().unwrap());
    assert_eq!(first, f.coeffs[0]);
    // Moving the object changes the fingerprint: the old file is refused.
    std::fs::write(
        &scene,
        SCENE.replace(
            "max = [0.5, 1.0, 0.5] }",
            "max = [0.5, 1.0, 0.5] }\ntransform = { translate = [0.0, 0.01, 0.0] }",
        ),
    )
    .unwrap();
    let moved = Scene::load(&scene).unwrap();
    let c2 = &moved.objects[0];
    let fp2 = coeffs::fingerprint(&c2.mesh.positions, &c2.mesh.normals, &c2.transform);
    assert!(CoeffFile::load(&o1.join("cube.prt"), Some(&fp2)).unwrap_err().contains("fingerprint"));
}

#[test]
fn raycast_and_unshadowed_flags() {
    let d = temp_dir("flags");
    let scene = d.join("s.toml");
    std::fs::write(&scene, SCENE).unwrap();
    let s = scene.to_str().unwrap();
    let out = d.join("o");
    let (code, _, err) =
        prtref(&["precompute", s, "--out", out.to_str().unwrap(), "--visibility", "raycast", "--quiet"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(CoeffFile::load(&out.join("cube.prt"), None).unwrap().header.visibility, 1);
    let (code, _, err) = prtref(&["precompute", s, "--out", out.to_str().unwrap(), "--unshadowed", "--quiet"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(CoeffFile::load(&out.join("cube.prt"), None).unwrap().header.visibility, 2);
}

#[test]
fn bad_inputs_fail_with_messages() {
    let d = temp_dir("bad");
    let (code, _, err) = prtref(&["precompute", "/nonexistent/scene.toml"]);
    assert_eq!(code, 1);
    assert!(err.contains("/nonexistent/scene.toml"), "{err}");
    let scene = d.join("s.toml");
    std::fs::write(&scene, "[[object]]\nname = \"m\"\nmesh = \"bad.obj\"\ntransfer = \"shadowed\"\n").unwrap();
    std::fs::write(d.join("bad.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n").unwrap();
    let (code, _, err) = prtref(&["precompute", scene.to_str().unwrap()]);
    assert_eq!(code, 1);
    assert!(err.contains("bad.obj:4") && err.contains("object 'm'"), "{err}");
    std::fs::write(&scene, SCENE).unwrap();
    for args in [["--hemicube-res", "7"], ["--bands", "0"], ["--samples", "0"], ["--threads", "0"], ["--epsilon", "2"]]
    {
        let (code, _, err) = prtref(&["precompute", scene.to_str().unwrap(), args[0], args[1]]);
        assert_eq!(code, 2, "{args:?}: {err}");
    }
}

/// The real car, if the shared models are present (skips otherwise): the scene loads with the
/// paper's triangle counts (through the binary, so the model path goes in its environment).
#[test]
fn car_scene_loads_when_models_are_present() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let models =
        std::env::var("PRTREF_MODEL_PATH").map(PathBuf::from).unwrap_or_else(|_| root.join("../shared/models"));
    if !models.join("beetle-alt.obj").is_file() {
        eprintln!("skipping: beetle-alt.obj not found under {} (set PRTREF_MODEL_PATH)", models.display());
        return;
    }
    let out = Command::new(env!("CARGO_BIN_EXE_prtref"))
        .args(["render", root.join("models/car.toml").to_str().unwrap(), "--explain"])
        .env("PRTREF_MODEL_PATH", &models)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let plan = String::from_utf8_lossy(&out.stdout);
    assert!(plan.contains("38656 tris") && plan.contains("8192 tris"), "{plan}");
    assert!(plan.contains("shadow pass: yes") && plan.contains("transfer precompute: car"), "{plan}");
}
