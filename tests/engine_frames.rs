//! Whole frames: `prtref render --raster spec` writes the same PNG and EXR bytes as the fast
//! engine for the shipped demo, bookshelf and branches scenes, and for the car and the heads where the
//! shared meshes are found (PRTREF_MODEL_PATH, else ../shared/models; skipped otherwise);
//! `prtref precompute --raster spec` writes the same `.prt` bytes as the fast engine.

mod common;

use common::{prtref_with, temp_dir};

use std::path::{Path, PathBuf};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// Runs `prtref ARGS` (with PRTREF_MODEL_PATH = `models`), which must succeed; its stdout.
fn run(args: &[&str], models: Option<&Path>) -> String {
    let env: Vec<(&str, &Path)> = models.map(|m| ("PRTREF_MODEL_PATH", m)).into_iter().collect();
    let (code, out, err) = prtref_with(args, &env);
    assert_eq!(code, 0, "prtref {args:?}: {err}");
    out
}

/// Renders `scene` at `size` with each engine (the transfer precomputed once, by the first)
/// and asserts that the PNG and EXR files are the same bytes.
fn same_frames(scene: &Path, size: &str, dir: &Path, models: Option<&Path>) {
    let cache = dir.join("cache");
    let files: Vec<(Vec<u8>, Vec<u8>)> = ["fast", "spec"]
        .iter()
        .map(|engine| {
            let (png, exr) = (dir.join(format!("{engine}.png")), dir.join(format!("{engine}.exr")));
            let json = run(
                &[
                    "render",
                    scene.to_str().unwrap(),
                    "--raster",
                    engine,
                    "--size",
                    size,
                    "--json",
                    "--out",
                    png.to_str().unwrap(),
                    "--float",
                    exr.to_str().unwrap(),
                    "--cache",
                    cache.to_str().unwrap(),
                ],
                models,
            );
            assert!(json.contains(&format!("\"raster\": \"{engine}\"")), "{json}");
            (std::fs::read(&png).unwrap(), std::fs::read(&exr).unwrap())
        })
        .collect();
    let name = scene.file_stem().unwrap().to_string_lossy();
    assert!(files[0].0 == files[1].0, "{name}: the engines' PNG files differ");
    assert!(files[0].1 == files[1].1, "{name}: the engines' EXR files differ");
}

#[test]
fn shipped_scene_frames_are_the_same_bytes_from_both_engines() {
    for (name, size) in [("demo", "320x180"), ("bookshelf", "160x160"), ("branches", "320x180")] {
        same_frames(&root().join(format!("models/{name}.toml")), size, &temp_dir(name), None);
    }
}

/// The car and the two heads, their transfer made cheap (unshadowed, few samples: the frame
/// is what is compared, and these scenes' shadowed precompute takes minutes).
#[test]
fn scanned_mesh_frames_are_the_same_bytes_from_both_engines() {
    let models =
        std::env::var("PRTREF_MODEL_PATH").map(PathBuf::from).unwrap_or_else(|_| root().join("../shared/models"));
    for (name, mesh) in [("car", "beetle-alt.obj"), ("head", "nefertiti-16k.obj"), ("head-hires", "igea.obj")] {
        if !models.join(mesh).is_file() {
            eprintln!("skipping {name}: {mesh} not found under {} (set PRTREF_MODEL_PATH)", models.display());
            continue;
        }
        let text = std::fs::read_to_string(root().join(format!("models/{name}.toml"))).unwrap();
        let text = text.replace("transfer = \"shadowed\"", "transfer = \"unshadowed\"");
        let text = match text.find("[precompute]") {
            Some(_) => text.replace("samples = 10000", "samples = 256"),
            None => format!("[precompute]\nsamples = 256\n\n{text}"),
        };
        assert!(text.contains("samples = 256") && !text.contains("\"shadowed\""), "{name}: scene not derived");
        let dir = temp_dir(name);
        let scene = dir.join(format!("{name}.toml"));
        std::fs::write(&scene, text).unwrap();
        same_frames(&scene, "320x180", &dir, Some(&models));
    }
}

/// The hemi-cube visibility pass drawn by each engine gives the same transfer files.
#[test]
fn precompute_through_the_spec_engine_gives_the_same_transfer_bytes() {
    let scene = root().join("models/boxes.toml");
    let dir = temp_dir("precompute");
    let read = |engine: &str| {
        let out = dir.join(engine);
        run(
            &["precompute", scene.to_str().unwrap(), "--raster", engine, "--quiet", "--out", out.to_str().unwrap()],
            None,
        );
        let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(&out)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "prt"))
            .map(|p| (p.file_name().unwrap().to_string_lossy().into_owned(), std::fs::read(&p).unwrap()))
            .collect();
        files.sort();
        files
    };
    let fast = read("fast");
    assert!(fast.len() >= 2, "boxes.toml should give a .prt file per object with transfer: {:?}", fast.len());
    let spec = read("spec");
    assert_eq!(fast.len(), spec.len());
    for ((name, a), (_, b)) in fast.iter().zip(&spec) {
        assert!(a == b, "{name}: the engines' transfer files differ");
    }
}
