//! The tests' shared helpers: a fresh temporary folder, the `prtref` binary, bless-or-compare
//! of golden images, one test RNG, and the rasterizer tests' shaders (window coordinates in,
//! attributes out) and engine loop.
#![allow(dead_code)]

pub mod prt;

use std::path::{Path, PathBuf};
use std::process::Command;

use prtref::raster::*;

/// A fresh, empty folder for one test: named by the test binary's process and `name`, so that
/// test binaries running at once never share one.
pub fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("prtref-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs the `prtref` binary with `args`: (exit code, stdout, stderr).
pub fn prtref(args: &[&str]) -> (i32, String, String) {
    prtref_with(args, &[])
}

/// `prtref` with environment variables set.
pub fn prtref_with(args: &[&str], env: &[(&str, &Path)]) -> (i32, String, String) {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_prtref"));
    cmd.args(args);
    for (k, v) in env {
        cmd.env(k, v);
    }
    let o = cmd.output().expect("run prtref");
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into(),
        String::from_utf8_lossy(&o.stderr).into(),
    )
}

/// Compares `img` with tests/golden/NAME.png byte for byte; with PRTREF_BLESS set, writes it
/// there instead (review the new image before committing it).
pub fn golden(name: &str, img: &image::RgbaImage) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden").join(format!("{name}.png"));
    if std::env::var_os("PRTREF_BLESS").is_some() {
        prtref::io::write_png_atomic(img, &path).unwrap();
        return;
    }
    let want = image::open(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (PRTREF_BLESS=1 cargo test --release creates it)", path.display()))
        .to_rgba8();
    assert_eq!((img.width(), img.height()), (want.width(), want.height()), "{name}: size");
    let bad = img.pixels().zip(want.pixels()).filter(|(a, b)| a != b).count();
    assert_eq!(bad, 0, "{name}: {bad} pixels differ from {}", path.display());
}

/// Vertex = (window x, window y, window z in [0, 1], attribute); clip = NDC with w = 1.
pub struct WinVs {
    pub w: f32,
    pub h: f32,
}

impl VertexShader<1> for WinVs {
    type Vertex = [f32; 4];
    fn shade(&self, v: &[f32; 4]) -> VsOut<1> {
        VsOut {
            position: [2.0 * v[0] / self.w - 1.0, 2.0 * v[1] / self.h - 1.0, 2.0 * v[2] - 1.0, 1.0],
            varyings: [v[3]],
        }
    }
}

/// Writes (attribute, 0, 0, 1).
pub struct AttrFs;

impl FragmentShader<1> for AttrFs {
    fn shade(&self, f: &Fragment<1>) -> Option<[f32; 4]> {
        Some([f.varyings[0], 0.0, 0.0, 1.0])
    }
}

/// The same, declared as possibly discarding (it never does): forces late depth/stencil.
pub struct AttrFsLate;

impl FragmentShader<1> for AttrFsLate {
    const DISCARDS: bool = true;
    fn shade(&self, f: &Fragment<1>) -> Option<[f32; 4]> {
        Some([f.varyings[0], 0.0, 0.0, 1.0])
    }
}

/// Vertex = clip position + attribute, passed through.
pub struct ClipVs;

impl VertexShader<1> for ClipVs {
    type Vertex = ([f32; 4], f32);
    fn shade(&self, v: &([f32; 4], f32)) -> VsOut<1> {
        VsOut { position: v.0, varyings: [v.1] }
    }
}

pub fn incr_state(w: usize, h: usize) -> RasterState {
    RasterState::new(w, h).with_stencil(StencilFace { dppass: StencilOp::Incr, ..Default::default() })
}

/// Draws window-space triangles with stencil INCR and returns the stencil image.
pub fn stencil_count(w: usize, h: usize, verts: &[[f32; 4]], idx: &[u32]) -> Vec<u8> {
    let mut fb = Framebuffer::new(w, h, Attachments::STENCIL).unwrap();
    draw(
        &mut fb,
        &incr_state(w, h),
        &WinVs { w: w as f32, h: h as f32 },
        &NoColor,
        verts,
        idx,
        Topology::Triangles,
        Exec::Parallel,
    )
    .unwrap();
    fb.read_stencil()
}

/// A small deterministic PRNG for test geometry (SplitMix64).
pub struct TestRng(pub u64);

impl TestRng {
    pub fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    pub fn f(&mut self) -> f32 {
        (self.next() >> 40) as f32 / (1u64 << 24) as f32
    }
}

pub fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap().install(f)
}

/// A target's colour and depth as bits, for byte-exact comparisons of two renderings.
pub fn color_depth_bits(fb: &Framebuffer) -> (Vec<[u32; 4]>, Vec<u32>) {
    let color = fb.read_color().iter().map(|c| c.map(f32::to_bits)).collect();
    (color, fb.read_depth().iter().map(|d| d.to_bits()).collect())
}

/// The engines that the rule tests run under, specification first.
pub const ENGINES: [Engine; 2] = [Engine::Spec, Engine::Fast];

/// Runs `f` once with each engine drawing this thread's draws (`Engine::with`): the rules a
/// test checks are the specification engine's, and hold for the fast engine too (which
/// `tests/raster_equivalence.rs` also holds to the same bytes). A failure names its engine.
pub fn each_engine(f: impl Fn()) {
    for e in ENGINES {
        eprintln!("drawing with the {} engine", e.name());
        e.with(&f);
    }
}

/// `each_engine` for a proptest body.
pub fn each_engine_prop(
    f: impl Fn() -> Result<(), proptest::test_runner::TestCaseError>,
) -> Result<(), proptest::test_runner::TestCaseError> {
    for e in ENGINES {
        e.with(&f).map_err(|err| proptest::test_runner::TestCaseError::fail(format!("{} engine: {err}", e.name())))?;
    }
    Ok(())
}
