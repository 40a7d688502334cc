//! Every file of the fuzz targets' corpora (fuzz/corpus/TARGET/, minimised by cargo-fuzz and
//! kept in the repository, the inputs of any crash found among them) replayed through the same
//! checks the fuzzers run (fuzz/checks.rs), on the stable toolchain: a loader that starts
//! to panic, or to accept what breaks a later stage, fails here without nightly or libFuzzer.

use std::path::{Path, PathBuf};

#[path = "../fuzz/checks.rs"]
mod checks;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf()
}

fn corpus(target: &str) -> Vec<(PathBuf, Vec<u8>)> {
    let dir = root().join("fuzz/corpus").join(target);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    assert!(!files.is_empty(), "{}: an empty corpus", dir.display());
    files.into_iter().map(|p| (p.clone(), std::fs::read(&p).unwrap())).collect()
}

fn replay(target: &str, check: impl Fn(&[u8])) {
    let files = corpus(target);
    for (path, bytes) in &files {
        if let Err(e) = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| check(bytes))) {
            let msg = e.downcast_ref::<String>().cloned().or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()));
            panic!("{}: {}", path.display(), msg.unwrap_or_default());
        }
    }
    eprintln!("{target}: {} corpus files replayed", files.len());
}

#[test]
fn scene_corpus() {
    let models = root().join("models");
    replay("scene", |b| checks::scene_toml(b, &models));
    // The shipped scenes are seeds too; without the shared meshes some are refused by name.
    for e in std::fs::read_dir(&models).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "toml") {
            checks::scene_toml(&std::fs::read(&p).unwrap(), &models);
        }
    }
}

#[test]
fn obj_corpus() {
    replay("obj", checks::obj);
}

#[test]
fn prt_corpus() {
    replay("prt", checks::prt);
}

#[test]
fn image_corpus() {
    replay("image", checks::image);
}

#[test]
fn flags_corpus() {
    replay("flags", checks::flags);
}
