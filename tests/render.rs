//! The hybrid renderer: the frame plan leaves out what a scene does not need, frames are the
//! same bytes for 1 and 2 threads, a golden image, and the `render` command.

mod common;

use common::temp_dir;

use prtref::io::FramebufferImages;
use std::path::{Path, PathBuf};
use std::process::Command;

use prtref::render::{self, frame::Renderer, plan::FramePlan};
use prtref::scene::{Scene, SceneFile};

fn scene(text: &str) -> Scene {
    let file: SceneFile = toml::from_str(text).unwrap();
    Scene::from_file(file, Path::new("test.toml"), Path::new(".")).unwrap()
}

const BOX_SCENE: &str = r#"
[precompute]
samples = 400
hemicube_res = 16

[image]
width = 96
height = 64

[camera]
eye = [2.2, 1.6, 2.6]
target = [0.0, 0.3, 0.0]
fovy = 40

[light]
direction = [0.6, 1.0, 0.3]
angle = 12

[shadow]
size = 256

[[object]]
name = "cube"
procedural = { kind = "box", min = [-0.5, 0.0, -0.5], max = [0.5, 1.0, 0.5] }
transfer = "shadowed"
material = { diffuse = [0.8, 0.3, 0.2], specular = [0.5, 0.5, 0.5] }

[[object]]
name = "ball"
procedural = { kind = "box", min = [0.7, 0.0, 0.2], max = [1.0, 0.3, 0.5] }
transfer = "unshadowed"
material = { diffuse = [0.2, 0.5, 0.8], specular = [0.1, 0.9, 0.9] }

[[object]]
name = "floor"
procedural = { kind = "floor", size = 4.0, divisions = 8, y = 0.0 }
material = { diffuse = [0.7, 0.7, 0.7] }
receives_shadow = true
casts_shadow = false
"#;

#[test]
fn plan_leaves_out_what_is_not_needed() {
    let s = scene(BOX_SCENE);
    let p = FramePlan::new(&s);
    assert!(p.shadow_pass);
    assert_eq!(p.casters, vec![0, 1]);
    // SH only where there is transfer; precompute only for those.
    assert_eq!(p.objects.iter().map(|o| o.sh).collect::<Vec<_>>(), [true, true, false]);
    assert_eq!(p.transfer, vec![0, 1]);
    // Specular only for specular.r > 0.1 (0.1 exactly is not enough: the paper's test).
    assert_eq!(p.objects.iter().map(|o| o.specular).collect::<Vec<_>>(), [true, false, false]);
    // The shadow lookup only where receives_shadow, no texture fetch without a texture.
    assert_eq!(p.objects.iter().map(|o| o.shadow_lookup).collect::<Vec<_>>(), [false, false, true]);
    assert!(p.objects.iter().all(|o| !o.texture));
    let text = p.explain(&s);
    assert!(text.contains("shadow pass: yes") && text.contains("transfer precompute: cube, ball"), "{text}");

    // Nothing receives shadows: no shadow pass at all, and none runs.
    let no_recv = scene(&BOX_SCENE.replace("receives_shadow = true", "receives_shadow = false"));
    let p = FramePlan::new(&no_recv);
    assert!(!p.shadow_pass && p.casters.is_empty() && p.objects.iter().all(|o| !o.shadow_lookup));
    let transfer = vec![None; 3];
    let no_sh = scene(
        &BOX_SCENE
            .replace("receives_shadow = true", "")
            .replace("transfer = \"shadowed\"", "")
            .replace("transfer = \"unshadowed\"", ""),
    );
    let r = Renderer::new(&no_sh, &transfer, 32, 24).unwrap();
    assert!(r.plan.transfer.is_empty(), "no transfer precompute for objects without SH");
    let (_, t) = r.render(0);
    assert!(t.shadow_ms.is_none(), "a shadow pass ran without receivers");
    // Nothing casts: no shadow pass either.
    let no_cast = scene(
        &BOX_SCENE
            .replace("[[object]]\nname = \"cube\"", "[[object]]\nname = \"cube\"\ncasts_shadow = false")
            .replace("[[object]]\nname = \"ball\"", "[[object]]\nname = \"ball\"\ncasts_shadow = false"),
    );
    assert!(!FramePlan::new(&no_cast).shadow_pass);
}

fn render_box(threads: usize, cache: &Path) -> Vec<u8> {
    let s = scene(BOX_SCENE);
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap().install(|| {
        let (transfer, _) = render::load_or_precompute(&s, cache).unwrap();
        let r = Renderer::new(&s, &transfer, 96, 64).unwrap();
        let (fb, t) = r.render(3);
        assert!(t.shadow_ms.is_some());
        fb.read_rgba8().into_iter().flatten().collect()
    })
}

#[test]
fn frames_are_identical_for_1_and_2_threads_and_match_the_golden_image() {
    let cache = temp_dir("cache");
    let a = render_box(1, &cache);
    // The second run loads the cache written by the first.
    assert!(cache.join("cube.prt").exists() && cache.join("ball.prt").exists() && !cache.join("floor.prt").exists());
    let b = render_box(2, &cache);
    assert!(a == b, "1 and 2 threads differ");
    let c = render_box(2, &temp_dir("cache2"));
    assert!(a == c, "a fresh precompute differs from the cached one");

    let (w, h) = (96usize, 64usize);
    let mut img = image::RgbaImage::new(w as u32, h as u32);
    for y in 0..h {
        for x in 0..w {
            let i = 4 * (y * w + x);
            img.put_pixel(x as u32, (h - 1 - y) as u32, image::Rgba([a[i], a[i + 1], a[i + 2], a[i + 3]]));
        }
    }
    common::golden("render_box", &img);
}

#[test]
fn reused_targets_give_the_frames_of_fresh_ones() {
    // An animation loop keeps one shadow map and one image between frames; each frame must be
    // the bytes a fresh render of that frame gives (the light moves, so stale depth would show).
    let s = scene(BOX_SCENE);
    let (transfer, _) = render::load_or_precompute(&s, &temp_dir("reuse")).unwrap();
    let r = Renderer::new(&s, &transfer, 96, 64).unwrap();
    let mut targets = render::frame::FrameTargets::default();
    for f in [0, 5, 1, 9] {
        let t = r.render_mode_into(f, render::frame::Mode::Hybrid, &mut targets);
        assert!(t.shadow_ms.is_some());
        let reused = targets.image.as_ref().unwrap().read_rgba8();
        assert!(reused == r.render(f).0.read_rgba8(), "frame {f} differs when the targets are reused");
    }
}

/// A fresh folder holding the box scene as `box.toml`: (folder, scene file).
fn box_scene_file(name: &str) -> (PathBuf, PathBuf) {
    let d = temp_dir(name);
    let f = d.join("box.toml");
    std::fs::write(&f, BOX_SCENE).unwrap();
    (d, f)
}

#[test]
fn render_command() {
    let (d, f) = box_scene_file("cli");
    let bin = env!("CARGO_BIN_EXE_prtref");
    let out = Command::new(bin).args(["render", f.to_str().unwrap(), "--explain"]).output().unwrap();
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("shadow pass: yes"));
    let png = d.join("box.png");
    let exr = d.join("box.exr");
    let out = Command::new(bin)
        .args([
            "render",
            f.to_str().unwrap(),
            "--out",
            png.to_str().unwrap(),
            "--float",
            exr.to_str().unwrap(),
            "--frames",
            "3",
            "--json",
            "--cache",
            d.join("c").to_str().unwrap(),
            "--size",
            "48x32",
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json = String::from_utf8_lossy(&out.stdout);
    assert!(
        json.contains("\"frames\": 3") && json.contains("\"shadow\": {\"median_ms\"") && json.contains("\"fps\""),
        "{json}"
    );
    let img = image::open(&png).unwrap();
    assert_eq!((img.width(), img.height()), (48, 32));
    assert!(image::open(&exr).is_ok());
    for args in [&["--size", "0x5"][..], &["--frames", "0"]] {
        let out = Command::new(bin).args(["render", f.to_str().unwrap()]).args(args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
    }
}

/// `PRTREF_ISA` picks the inner loops' instruction set, `render --json` reports it, and a value
/// it cannot use is said on stderr (the frame is drawn all the same).
#[test]
fn isa_environment_variable() {
    let (d, f) = box_scene_file("isa-env");
    let bin = env!("CARGO_BIN_EXE_prtref");
    let run = |isa: &str| {
        let png = d.join(format!("box-{isa}.png"));
        let out = Command::new(bin)
            .env("PRTREF_ISA", isa)
            .args(["render", f.to_str().unwrap(), "--json", "--size", "24x16", "--out", png.to_str().unwrap()])
            .args(["--cache", d.join("c").to_str().unwrap()])
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        (String::from_utf8_lossy(&out.stdout).into_owned(), String::from_utf8_lossy(&out.stderr).into_owned(), png)
    };
    let (json, _, base_png) = run("baseline");
    assert!(json.contains("\"isa\": \"baseline\"") && json.contains("\"threads\": "), "{json}");
    let (json, err, png) = run("sse9");
    assert!(err.contains("PRTREF_ISA=\"sse9\" is not baseline, avx2 or avx512"), "{err}");
    let best = prtref::raster::isa::Isa::best().name();
    assert!(json.contains(&format!("\"isa\": \"{best}\"")), "{json}");
    assert_eq!(std::fs::read(&png).unwrap(), std::fs::read(&base_png).unwrap(), "the instruction sets' images differ");
    // Each set by name: the one asked for where the CPU has it, else the best, with a word.
    for (name, isa) in [("avx2", prtref::raster::isa::Isa::avx2()), ("avx512", prtref::raster::isa::Isa::avx512())] {
        let (json, err, png) = run(name);
        let used = isa.map_or(best, |i| i.name());
        assert!(json.contains(&format!("\"isa\": \"{used}\"")), "{name}: {json}");
        assert_eq!(isa.is_none(), err.contains(&format!("PRTREF_ISA={name}, but this CPU lacks it")), "{name}: {err}");
        assert_eq!(std::fs::read(&png).unwrap(), std::fs::read(&base_png).unwrap(), "{name}'s image differs");
    }
}

#[test]
fn comparison_modes_leave_out_their_stages() {
    use prtref::render::frame::Mode;
    let s = scene(BOX_SCENE);
    let (transfer, _) = render::load_or_precompute(&s, &temp_dir("modes")).unwrap();
    let r = Renderer::new(&s, &transfer, 96, 64).unwrap();
    let (hybrid, th) = r.render_mode(0, Mode::Hybrid);
    assert!(th.shadow_ms.is_some());
    for m in [Mode::ShlOnly, Mode::ShlSpecular, Mode::FixedFunction, Mode::FixedFunctionPhong, Mode::Wireframe] {
        let (fb, t) = r.render_mode(0, m);
        assert!(t.shadow_ms.is_none(), "{m:?} ran a shadow pass");
        assert_ne!(fb.read_rgba8(), hybrid.read_rgba8(), "{m:?} looks like the hybrid frame");
    }
    // SHL only never brightens a pixel above SHL + specular (specular only adds).
    let (a, _) = r.render_mode(0, Mode::ShlOnly);
    let (b, _) = r.render_mode(0, Mode::ShlSpecular);
    assert!(a.read_color().iter().zip(b.read_color()).all(|(p, q)| (0..3).all(|k| p[k] <= q[k])));
    // A wireframe leaves the faces' interiors at the background colour.
    let (wf, _) = r.render_mode(0, Mode::Wireframe);
    let bg = wf.read_rgba8()[0];
    let count = |fb: &prtref::raster::Framebuffer| fb.read_rgba8().iter().filter(|&&p| p == bg).count();
    assert!(count(&wf) > count(&hybrid) + 500, "{} vs {}", count(&wf), count(&hybrid));
    assert_eq!(Mode::parse("wireframe"), Some(Mode::Wireframe));
    assert_eq!(Mode::parse("nope"), None);
}

#[test]
fn demo_and_figures_commands() {
    let d = temp_dir("demo");
    let bin = env!("CARGO_BIN_EXE_prtref");
    let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("models");
    let out = Command::new(bin)
        .current_dir(&d)
        .args(["demo", "--frames", "2", "--out", d.join("o").to_str().unwrap(), "--models", models.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    for f in ["frame_000.png", "frame_001.png", "fig06_gouraud_vs_phong.png", "fig12_bookshelf.png"] {
        assert!(d.join("o").join(f).is_file(), "{f}: {text}");
    }
    // Frames differ: the light moves.
    assert_ne!(std::fs::read(d.join("o/frame_000.png")).unwrap(), std::fs::read(d.join("o/frame_001.png")).unwrap());
    // Figures that need external meshes are skipped with a message, not failed.
    assert!(text.contains("fig10_car.png: skipped"), "{text}");
}

/// Golden images of the shipped generated scenes at a small size (byte-exact;
/// PRTREF_BLESS=1 regenerates them).
#[test]
fn golden_bookshelf_demo_and_branches() {
    let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("models");
    for (name, w, h) in [("bookshelf", 64usize, 64usize), ("demo", 128, 72), ("branches", 128, 72)] {
        let s = Scene::load(&models.join(format!("{name}.toml"))).unwrap();
        let (transfer, _) = render::load_or_precompute(&s, &temp_dir(&format!("golden-{name}"))).unwrap();
        let fb = Renderer::new(&s, &transfer, w, h).unwrap().render(0).0;
        common::golden(&format!("render_{name}"), &fb.to_image());
    }
}

/// models/branches.toml draws every branch of Fig. 9 in one frame: each combination of its
/// flags on some object, vertex colours above 1 on a textured object, and specular both shown
/// where lit and suppressed where the shadow map shadows it.
#[test]
fn branches_scene_shows_every_branch_of_fig9() {
    use prtref::render::frame::Mode;
    let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("models");
    let s = Scene::load(&models.join("branches.toml")).unwrap();
    let (transfer, _) = render::load_or_precompute(&s, &temp_dir("branches")).unwrap();
    let r = Renderer::new(&s, &transfer, 320, 180).unwrap();
    let flags: Vec<(bool, bool, bool, bool)> =
        r.plan.objects.iter().map(|p| (p.sh, p.texture, p.shadow_lookup, p.specular)).collect();
    for want in [
        (true, true, true, true),     // textured, shadow-mapped, specular
        (true, false, true, true),    // untextured, shadow-mapped, specular
        (true, false, false, true),   // specular, not shadow-mapped
        (true, false, true, false),   // shadow-mapped, matte
        (false, false, false, false), // no SH (Lambert), matte, not shadow-mapped
    ] {
        assert!(flags.contains(&want), "no object with (sh, texture, shadow, specular) = {want:?}: {flags:?}");
    }
    // vertexColor = (light SH · vertex SH) × diffuse above 1 on the textured object.
    let inputs = r.frame_inputs(0, true);
    let shelf = r.plan.objects.iter().position(|p| p.texture).unwrap();
    let diffuse = s.objects[shelf].material.diffuse;
    let brightest = r.objects[shelf]
        .vertices
        .iter()
        .flat_map(|v| (0..3).map(move |c| (c, v)))
        .map(|(c, v)| inputs.light_sh[c].iter().zip(&v.sh).map(|(a, b)| a * b).sum::<f32>() * diffuse[c])
        .fold(0.0f32, f32::max);
    assert!(brightest > 1.0, "the shelf's brightest vertex colour is {brightest}");
    // Highlights: pixels the specular term brightens by over 24 levels (SHL + specular against
    // SHL only). Where the shadow map leaves them lit the hybrid frame has them exactly; where
    // it shadows them they are gone.
    let img = |m: Mode| r.render_mode(0, m).0.read_rgba8();
    let (shl, spec, hybrid) = (img(Mode::ShlOnly), img(Mode::ShlSpecular), img(Mode::Hybrid));
    let (mut lit, mut suppressed) = (0, 0);
    for i in 0..shl.len() {
        let gain = (0..3).map(|c| spec[i][c] as i32 - shl[i][c] as i32).max().unwrap();
        if gain > 24 {
            if hybrid[i] == spec[i] {
                lit += 1;
            } else if (0..3).all(|c| (hybrid[i][c] as i32) < spec[i][c] as i32 - 24) {
                suppressed += 1;
            }
        }
    }
    eprintln!(
        "branches at 320×180: highlight pixels lit {lit}, suppressed in shadow {suppressed}; brightest shelf vertex colour {brightest}"
    );
    assert!(lit > 20 && suppressed > 20, "highlight pixels lit {lit}, suppressed in shadow {suppressed}");
}

/// The edge mask holds every pixel that a shift of the whole frame by a sub-pixel step or two
/// (what another rasterizer's snapping and depth rounding amount to) changes by more than 8
/// levels.
#[test]
fn edge_masks_hold_what_a_sub_pixel_shift_changes() {
    use prtref::render::frame::{DrawObject, ObjectInputs, draw_hybrid};
    let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("models");
    for (name, w, h) in [("bookshelf", 240usize, 240usize), ("branches", 320, 180)] {
        let s = Scene::load(&models.join(format!("{name}.toml"))).unwrap();
        let (transfer, _) = render::load_or_precompute(&s, &temp_dir(&format!("edges-{name}"))).unwrap();
        let r = Renderer::new(&s, &transfer, w, h).unwrap();
        let inputs = r.frame_inputs(0, true);
        let pairs: Vec<(ObjectInputs, &DrawObject)> = r.object_inputs(true).into_iter().zip(&r.objects).collect();
        let reference = draw_hybrid(&inputs, &pairs).0.to_image();
        let mask = render::edges::edge_mask(&inputs, &pairs, &reference);
        let (mut edges, mut creases, mut changed) = (0, 0, 0);
        for p in mask.pixels() {
            edges += (p.0[0] != 0) as usize;
            creases += (p.0[0] == render::edges::CREASE) as usize;
        }
        // Shifts of 1/256 px (one sub-pixel step) and 3/512 px, right and up, left and up.
        for (dx, dy) in [(1.0 / 256.0, 1.0 / 256.0), (-3.0 / 512.0, 1.0 / 512.0)] {
            let mut shifted = inputs.clone();
            let t = glam::DMat4::from_translation(glam::DVec3::new(2.0 * dx / w as f64, 2.0 * dy / h as f64, 0.0));
            shifted.projection = (t * glam::DMat4::from_cols_array(&inputs.projection)).to_cols_array();
            let other = draw_hybrid(&shifted, &pairs).0.to_image();
            for (i, (a, b)) in reference.pixels().zip(other.pixels()).enumerate() {
                let e = (0..3).map(|c| a.0[c].abs_diff(b.0[c])).max().unwrap();
                if e > 8 {
                    changed += 1;
                    let (x, y) = (i % w, i / w);
                    assert_ne!(
                        mask.get_pixel(x as u32, y as u32).0[0],
                        0,
                        "{name}: pixel ({x}, {y}) changed by {e} levels outside the mask"
                    );
                }
            }
        }
        eprintln!(
            "{name} {w}×{h}: mask {edges} pixels ({creases} crease), {changed} pixel changes over 8 levels, all inside"
        );
        assert!(creases > 0 && changed > 0 && edges < w * h / 3, "{name}: {edges} {creases} {changed}");
    }
}

/// The demo scene (SH, PCF shadow map, specular, the bookshelf's texture) gives the same
/// frame, 8-bit and float, with the inner loops in each instruction set the CPU has: AVX-512,
/// AVX2 and the baseline (raster::isa).
#[test]
fn instruction_sets_give_identical_frames() {
    use prtref::raster::isa::Isa;
    let sets = Isa::available();
    if sets.len() < 2 {
        eprintln!("skipped: this CPU has no AVX2, so there is one instruction set only");
        return;
    }
    let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("models");
    let s = Scene::load(&models.join("demo.toml")).unwrap();
    let (transfer, _) = render::load_or_precompute(&s, &temp_dir("isa-demo")).unwrap();
    let r = Renderer::new(&s, &transfer, 320, 180).unwrap();
    let frame = |isa: Isa| {
        isa.with(|| {
            let fb = r.render(2).0;
            (fb.read_rgba8(), fb.read_color().iter().flatten().map(|c| c.to_bits()).collect::<Vec<_>>())
        })
    };
    let base = frame(Isa::BASELINE);
    for isa in &sets[1..] {
        assert!(frame(*isa) == base, "the demo frame differs between {} and the baseline", isa.name());
    }
}

#[test]
fn environment_lights_add_to_the_light_sh() {
    let d = temp_dir("env");
    image::RgbImage::from_pixel(8, 4, image::Rgb([128, 128, 128])).save(d.join("grey.png")).unwrap();
    let with_env = format!(
        "{BOX_SCENE}\n[[environment]]\nkind = \"sky\"\na = 0.1\nb = 0.3\n\n[[environment]]\nkind = \"area\"\ndirection = [-1, 0.5, 0]\nsolid_angle = 0.2\nradiance = 2.0\n\n[[environment]]\nkind = \"envmap\"\npath = \"grey.png\"\nscale = 0.5\n"
    );
    let file: SceneFile = toml::from_str(&with_env).unwrap();
    let s = Scene::from_file(file, &d.join("s.toml"), &d).unwrap();
    assert_eq!(s.environment.len(), 3);
    let plain = scene(BOX_SCENE);
    let cache = temp_dir("env-cache");
    let mean = |sc: &Scene| {
        let (t, _) = render::load_or_precompute(sc, &cache).unwrap();
        let fb = Renderer::new(sc, &t, 48, 32).unwrap().render(0).0;
        fb.read_color().iter().map(|p| (p[0] + p[1] + p[2]) as f64).sum::<f64>()
    };
    assert!(mean(&s) > mean(&plain) * 1.05, "the environment adds light");
    // An area light needs exactly one of angle and solid_angle.
    let bad = format!("{BOX_SCENE}\n[[environment]]\nkind = \"area\"\ndirection = [0, 1, 0]\nradiance = 1.0\n");
    let file: SceneFile = toml::from_str(&bad).unwrap();
    assert!(Scene::from_file(file, Path::new("s.toml"), Path::new(".")).unwrap_err().contains("area light"));
    let missing = format!("{BOX_SCENE}\n[[environment]]\nkind = \"envmap\"\npath = \"nope.hdr\"\n");
    let file: SceneFile = toml::from_str(&missing).unwrap();
    assert!(Scene::from_file(file, Path::new("s.toml"), Path::new(".")).unwrap_err().contains("nope.hdr"));
}

/// An exported bundle re-renders, from its files alone, to the bytes of its reference images;
/// bundle.json's hashes match the files.
#[test]
fn exported_bundle_re_renders_to_the_same_bytes() {
    use sha2::Digest;
    let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("models");
    let d = temp_dir("bundle");
    let out = d.join("b");
    let bin = env!("CARGO_BIN_EXE_prtref");
    let o = Command::new(bin)
        .args([
            "export",
            models.join("demo.toml").to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--frames",
            "2",
            "--size",
            "96x54",
            "--cache",
            d.join("c").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let frames = render::bundle::render_bundle(&out).unwrap();
    assert_eq!(frames.len(), 2);
    for (k, fb) in frames.iter().enumerate() {
        let want = image::open(out.join(format!("frames/frame_{k:03}.png"))).unwrap().to_rgba8();
        assert!(fb.to_image() == want, "frame {k} differs from its reference image");
    }
    let bundle: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("bundle.json")).unwrap()).unwrap();
    let files = bundle["files"].as_object().unwrap();
    assert!(
        files.contains_key("frames.json")
            && files.contains_key("objects/knot.ply")
            && files.contains_key("objects/shelf.texture.png")
            && files.contains_key("frames/frame_001.edges.png")
    );
    let mask = image::open(out.join("frames/frame_000.edges.png")).unwrap();
    assert_eq!((mask.color(), mask.width(), mask.height()), (image::ColorType::L8, 96, 54));
    for (f, h) in files {
        let got: String =
            sha2::Sha256::digest(std::fs::read(out.join(f)).unwrap()).iter().map(|b| format!("{b:02x}")).collect();
        assert_eq!(&got, h.as_str().unwrap(), "{f}");
    }
    let fj: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("frames.json")).unwrap()).unwrap();
    assert_eq!(fj[0]["view"].as_array().unwrap().len(), 16);
    assert!(fj[0]["shadow"]["light_projection"].is_array());
    // Every mip level ships, down to 1×1, each the rounded mean of the four texels above it
    // (docs/formats.md: the rule recomputed here from the files alone).
    let oj: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("objects.json")).unwrap()).unwrap();
    let shelf = oj.as_array().unwrap().iter().find(|o| o["name"] == "shelf").unwrap();
    assert!(shelf.get("shininess").is_none(), "Fig. 9 does not read a shininess");
    let levels = shelf["texture_levels"].as_u64().unwrap() as usize;
    let level = |k: usize| {
        let f = if k == 0 { "shelf.texture.png".to_string() } else { format!("shelf.texture.mip{k}.png") };
        assert!(files.contains_key(&format!("objects/{f}")), "{f} is not in the bundle");
        image::open(out.join("objects").join(f)).unwrap().to_rgba8()
    };
    let mut prev = level(0);
    assert!(levels > 1 && levels == 1 + prev.width().max(prev.height()).ilog2() as usize);
    for k in 1..levels {
        let l = level(k);
        assert_eq!(l.dimensions(), ((prev.width() / 2).max(1), (prev.height() / 2).max(1)));
        for (i, j, p) in l.enumerate_pixels() {
            for c in 0..4 {
                // Rows are top first in the file; the 2×2 block is the same one either way
                // for even sizes.
                let at = |x: u32, y: u32| prev.get_pixel(x.min(prev.width() - 1), y.min(prev.height() - 1)).0[c] as u32;
                let sum = at(2 * i, 2 * j) + at(2 * i + 1, 2 * j) + at(2 * i, 2 * j + 1) + at(2 * i + 1, 2 * j + 1);
                let want = (sum as f64 / 4.0).round_ties_even() as u8;
                assert_eq!(p.0[c], want, "level {k} texel ({i}, {j}) channel {c}");
            }
        }
        prev = l;
    }
}

/// A first run says the cache is empty in words, not as an OS error; the next run loads it.
#[test]
fn a_cache_miss_is_not_reported_as_an_error() {
    let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("models");
    let s = Scene::load(&models.join("bookshelf.toml")).unwrap();
    let cache = temp_dir("cache-miss");
    let (_, first) = render::load_or_precompute(&s, &cache).unwrap();
    assert!(first.contains("no cached transfer yet for shelf") && !first.contains("os error"), "{first}");
    let (_, second) = render::load_or_precompute(&s, &cache).unwrap();
    assert!(second.starts_with("transfer loaded from"), "{second}");
}

/// Two renders of one scene started together on one empty cache folder both succeed and leave
/// a valid cache (each writes through its own temporary file and an atomic rename), which a
/// third run then loads.
#[test]
fn concurrent_renders_share_one_cache() {
    let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("models");
    let d = temp_dir("concurrent-cache");
    let cache = d.join("cache");
    let spawn = |k: usize| {
        Command::new(env!("CARGO_BIN_EXE_prtref"))
            .args(["render", models.join("branches.toml").to_str().unwrap(), "--size", "96x54", "--cache"])
            .arg(&cache)
            .arg("--out")
            .arg(d.join(format!("f{k}.png")))
            .output()
            .unwrap()
    };
    let (a, b) = std::thread::scope(|s| {
        let a = s.spawn(|| spawn(0));
        let b = s.spawn(|| spawn(1));
        (a.join().unwrap(), b.join().unwrap())
    });
    for o in [&a, &b] {
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    assert_eq!(std::fs::read(d.join("f0.png")).unwrap(), std::fs::read(d.join("f1.png")).unwrap());
    let left: Vec<String> = std::fs::read_dir(&cache)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect();
    assert!(left.is_empty(), "temporary files left: {left:?}");
    let s = Scene::load(&models.join("branches.toml")).unwrap();
    let (_, note) = render::load_or_precompute(&s, &cache).unwrap();
    assert!(note.starts_with("transfer loaded from"), "{note}");
}
