//! Every command's flags are checked before any work: a bad value exits 2 with a message
//! naming the flag, and the scene it was given is never read (here it does not exist, so a
//! command that read it first would exit 1 naming the file instead).

mod common;

use common::{prtref, temp_dir};

const GONE: &str = "/nonexistent/scene.toml";

#[test]
fn bad_flags_exit_2_before_the_scene_is_read() {
    let cases: &[(&[&str], &str)] = &[
        (&["render", GONE, "--size", "0x5"], "--size"),
        (&["render", GONE, "--size", "16385x2"], "--size"),
        (&["render", GONE, "--size", "12"], "--size"),
        (&["render", GONE, "--frames", "0"], "--frames"),
        (&["render", GONE, "--frames", "10001"], "--frames"),
        (&["render", GONE, "--threads", "0"], "--threads"),
        (&["render", GONE, "--mode", "phong"], "--mode"),
        (&["export", GONE, "--out", "/tmp/x", "--frames", "0"], "--frames"),
        (&["export", GONE, "--out", "/tmp/x", "--size", "axb"], "--size"),
        (&["export", GONE, "--out", "/tmp/x", "--threads", "1025"], "--threads"),
        (&["precompute", GONE, "--samples", "0"], "--samples"),
        (&["precompute", GONE, "--samples", "300000000"], "--samples"),
        (&["precompute", GONE, "--bands", "33"], "--bands"),
        (&["precompute", GONE, "--hemicube-res", "7"], "--hemicube-res"),
        (&["precompute", GONE, "--hemicube-res", "8192"], "--hemicube-res"),
        (&["precompute", GONE, "--epsilon", "nan"], "--epsilon"),
        (&["precompute", GONE, "--epsilon", "1e-12"], "--epsilon"),
        (&["precompute", GONE, "--threads=-1"], "--threads"),
        (&["report", GONE, "--vertices", "0"], "--vertices"),
        (&["report", GONE, "--ref-samples", "5"], "--ref-samples"),
        (&["report", GONE, "--size", "1x0"], "--size"),
        (&["figures", "--threads", "0"], "--threads"),
        (&["demo", "--frames", "0"], "--frames"),
        (&["sh", "basis", "--bands", "0", "--dir", "0,0,1"], "--bands"),
        (&["sh", "basis", "--bands", "4", "--dir", "nan,0,1"], "--dir"),
        (&["sh", "basis", "--bands", "4", "--dir", "1e400,0,0"], "--dir"),
        (&["sh", "basis", "--bands", "4", "--dir", "0,0,0"], "--dir"),
        (&["sh", "project", "--light", "green", "--bands", "4", "--samples", "0"], "--samples"),
        (&["sh", "project", "--light", "sun:0,0,1", "--bands", "4"], "--light"),
        (&["compare", "/nonexistent/a.png", "/nonexistent/b.png", "--tolerance", "nan"], "--tolerance"),
        (&["compare", "/nonexistent/a.png", "/nonexistent/b.png", "--tolerance=-1"], "--tolerance"),
        (&["compare", "/nonexistent/a.png", "/nonexistent/b.png", "--gain", "0"], "--gain"),
        (&["compare", "/nonexistent/a.png", "/nonexistent/b.png", "--background", "1,2"], "--background"),
        (&["compare", "/nonexistent/a.png", "/nonexistent/b.png", "--max-bad-pixels=-3"], "--max-bad-pixels"),
    ];
    for (args, flag) in cases {
        let (code, _, err) = prtref(args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(flag), "{args:?} should name {flag}: {err}");
        assert!(!err.contains("nonexistent"), "{args:?} read a file before checking its flags: {err}");
    }
}

/// What only the scene and the flags together decide is checked after the scene is read and
/// before the precompute starts: a table of samples × bands² values that would not fit.
#[test]
fn a_combination_of_flags_too_large_is_refused_before_the_precompute() {
    let d = temp_dir("flags-combination");
    let scene = d.join("s.toml");
    std::fs::write(
        &scene,
        "[[object]]\nname = \"b\"\nprocedural = { kind = \"box\", min = [0, 0, 0], max = [1, 1, 1] }\ntransfer = \"shadowed\"\n",
    )
    .unwrap();
    let out = d.join("prt");
    let s = scene.to_str().unwrap();
    let (code, _, err) =
        prtref(&["precompute", s, "--samples", "100000000", "--bands", "32", "--out", out.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("samples × bands²"), "{err}");
    assert!(!out.exists(), "nothing is written when the options are refused");
}
