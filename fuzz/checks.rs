//! The loaders' contract on arbitrary bytes, one function per loader of outside data: each
//! feeds the bytes to its loader and panics if the loader breaks the contract. A loader either
//! refuses its input with a message that names the input, or returns a value every later stage
//! can use as it is (finite numbers, indices in range, sizes within the limits docs/scene.md
//! and docs/robustness.md state). It never panics, never hangs, never allocates without a bound.
//!
//! The fuzz targets (`fuzz/fuzz_targets/`, cargo-fuzz, libFuzzer) include this file and call
//! these; `tests/fuzz_corpus.rs` includes it too and replays every file of their corpora
//! through them on the stable toolchain. A file included by both rather than a module of the
//! library, so that a change here rebuilds the small harnesses, not the instrumented library.
#![allow(dead_code)]

use std::path::Path;

use prtref::scene::mesh::Mesh;

/// The name the inputs are given, which every refusal must mention.
pub const NAME: &str = "fuzz-input";

fn refused(what: &str, msg: &str) {
    assert!(msg.contains(NAME), "{what}: a refusal that does not name its input: {msg:?}");
}

fn mesh_is_usable(m: &Mesh, what: &str) {
    let n = m.positions.len();
    assert_eq!(m.normals.len(), n, "{what}: one normal per position");
    for p in &m.positions {
        assert!(p.iter().all(|c| c.is_finite()), "{what}: position {p:?}");
    }
    for v in &m.normals {
        let len = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        assert!((len - 1.0).abs() < 1e-6, "{what}: normal {v:?} is not unit");
    }
    for t in &m.indices {
        assert!(t.iter().all(|&i| (i as usize) < n), "{what}: triangle {t:?} of {n} positions");
    }
    if let Some(uv) = &m.corner_uvs {
        assert_eq!(uv.len(), 3 * m.indices.len(), "{what}: three texture coordinates per triangle");
        assert!(uv.iter().flatten().all(|c| c.is_finite()), "{what}: a texture coordinate is not finite");
    }
}

/// A scene's TOML text, as if it were the file `base/fuzz-input.toml`: refused with messages
/// that each name it, or a scene whose every object is a usable mesh inside ±MAX_COORDINATE,
/// whose image and shadow sizes are within their bounds and whose frame plan can be drawn up.
pub fn scene_toml(data: &[u8], base: &Path) {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let path = base.join(format!("{NAME}.toml"));
    match prtref::scene::Scene::from_toml(text, &path, base) {
        Err(e) => {
            // A TOML error is one problem quoted over several lines (the line and a caret);
            // the validator's problems are one line each.
            if e.lines().next().is_some_and(|l| l.contains("TOML parse error")) {
                refused("scene", e.lines().next().unwrap_or_default());
            } else {
                e.lines().for_each(|line| refused("scene", line));
            }
        }
        Ok(s) => {
            assert!(!s.objects.is_empty(), "a scene without objects was accepted");
            for o in &s.objects {
                mesh_is_usable(&o.mesh, &o.name);
                let (lo, hi) = o.mesh.bounds();
                let max = prtref::scene::MAX_COORDINATE;
                assert!(lo.iter().chain(&hi).all(|c| c.abs() <= max), "{}: spans {lo:?} … {hi:?}", o.name);
            }
            let (w, h) = (s.image.width, s.image.height);
            assert!((1..=prtref::flags::MAX_SIDE).contains(&w) && (1..=prtref::flags::MAX_SIDE).contains(&h));
            assert!(s.settings.options().problems().is_empty(), "the [precompute] section was accepted broken");
            let plan = prtref::render::plan::FramePlan::new(&s);
            assert!(!plan.explain(&s).is_empty());
        }
    }
}

/// An OBJ file's text: refused naming the file, or a usable mesh.
pub fn obj(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else { return };
    match Mesh::from_obj_text(text, Path::new(&format!("{NAME}.obj"))) {
        Err(e) => refused("obj", &e.0),
        Ok(m) => mesh_is_usable(&m, "obj"),
    }
}

/// A coefficient file. When the first byte is odd the rest is given its SHA-256 trailer, so
/// that the fuzzer reaches the checks behind the checksum (what a sound checksum over unsound
/// contents must still meet). Accepted files hold bands² finite coefficients per vertex and
/// write back to the same bytes.
pub fn prt(data: &[u8]) {
    use sha2::Digest;
    let Some((&flag, rest)) = data.split_first() else { return };
    let mut bytes = rest.to_vec();
    if flag & 1 == 1 {
        let sum: [u8; 32] = sha2::Sha256::digest(&bytes).into();
        bytes.extend_from_slice(&sum);
    }
    match prtref::prt::coeffs::CoeffFile::from_bytes(&bytes, NAME) {
        Err(e) => refused("prt", &e),
        Ok(f) => {
            let n2 = (f.header.bands as usize).pow(2);
            assert!(prtref::prt::BANDS.contains(&(f.header.bands as usize)));
            assert_eq!(f.coeffs.len() as u64, f.header.vertices * n2 as u64);
            assert!(f.coeffs.iter().all(|c| c.is_finite()));
            assert_eq!(f.to_bytes(), bytes, "an accepted file writes back to other bytes");
        }
    }
}

/// An image file (PNG, OpenEXR, HDR), as `compare` and the texture loader read it: refused, or
/// an image within the side limit that compares equal to itself and makes a complete mip
/// chain whose samples are finite.
pub fn image(data: &[u8]) {
    let img = match prtref::io::decode_image(data) {
        Err(e) => {
            assert!(!e.is_empty());
            return;
        }
        Ok(img) => img,
    };
    let (w, h) = (img.width(), img.height());
    assert!(w <= prtref::io::MAX_IMAGE_SIDE && h <= prtref::io::MAX_IMAGE_SIDE);
    let f = img.to_rgba32f();
    let im = prtref::compare::Images::from_float(f.clone(), f);
    let r = prtref::compare::compare(&im, 0.0, None);
    assert_eq!(r.over_tolerance, 0, "an image differs from itself");
    let (tw, th, texels) = prtref::raster::texture::rgba8_level(&img);
    match prtref::raster::texture::Texture::rgba8(tw, th, &texels, true) {
        Err(e) => assert!(tw == 0 || th == 0, "a decoded {tw}×{th} image is no texture: {e}"),
        Ok(t) => {
            let s = prtref::raster::texture::Sampler::LINEAR_REPEAT;
            for lod in [0.0, 0.5, 3.0, 40.0] {
                let c = t.sample_lod(&s, [0.3, 0.7], lod);
                assert!(c.iter().all(|v| v.is_finite() && (0.0..=1.0).contains(v)), "{c:?}");
            }
        }
    }
}

/// The command line's value parsers: the first byte picks one, the rest is its text. A parser
/// refuses with a message naming its flag, or returns a value inside the flag's range.
pub fn flags(data: &[u8]) {
    use prtref::flags as f;
    let Some((&which, rest)) = data.split_first() else { return };
    let Ok(s) = std::str::from_utf8(rest) else { return };
    let named = |flag: &str, e: String| assert!(e.contains(flag), "{flag}: {e:?}");
    match which % 14 {
        0 => match f::size(s) {
            Ok((w, h)) => assert!((1..=f::MAX_SIDE).contains(&w) && (1..=f::MAX_SIDE).contains(&h)),
            Err(e) => named("--size", e),
        },
        1 => match f::threads(s) {
            Ok(n) => assert!(f::THREADS.contains(&n)),
            Err(e) => named("--threads", e),
        },
        2 => match f::frames(s) {
            Ok(n) => assert!(f::FRAMES.contains(&n)),
            Err(e) => named("--frames", e),
        },
        3 => match f::samples(s) {
            Ok(n) => assert!(prtref::prt::check_samples(n).is_ok() && n >= 1),
            Err(e) => named("--samples", e),
        },
        4 => match f::bands(s) {
            Ok(n) => assert!(prtref::prt::BANDS.contains(&n)),
            Err(e) => named("--bands", e),
        },
        5 => match f::hemicube_res(s) {
            Ok(r) => assert!(r % 2 == 0 && (2..=4096).contains(&r)),
            Err(e) => named("--hemicube-res", e),
        },
        6 => match f::epsilon(s) {
            Ok(e) => assert!(e >= prtref::prt::EPSILON_RANGE.0 && e <= prtref::prt::EPSILON_RANGE.1),
            Err(e) => named("--epsilon", e),
        },
        7 => match f::at_least("tolerance", 0.0)(s) {
            Ok(v) => assert!(v.is_finite() && v >= 0.0),
            Err(e) => named("--tolerance", e),
        },
        8 => match f::positive("gain")(s) {
            Ok(v) => assert!(v.is_finite() && v > 0.0),
            Err(e) => named("--gain", e),
        },
        9 => match f::direction(s) {
            Ok(d) => {
                let u = prtref::sh::basis::normalize(d).expect("an accepted direction normalises");
                assert!(u.iter().all(|c| c.is_finite()));
            }
            Err(e) => named("--dir", e),
        },
        10 => match f::background(s) {
            Ok(_) => {}
            Err(e) => named("--background", e),
        },
        11 => match f::sh_bands(s) {
            Ok(n) => assert!(f::SH_BANDS.contains(&n)),
            Err(e) => named("--bands", e),
        },
        12 => {
            // Lights that name a file are left to the image target: a fuzzer's path is noise.
            if s.contains("env:") {
                return;
            }
            if let Ok(light) = f::light(s) {
                // A directional light is a unit of power spread over its cone: a delta at angle
                // 0 (and where the cone's solid angle underflows), whose density is infinite on
                // its axis by definition; its projection is what must be finite.
                let density = !matches!(light, prtref::sh::Light::Directional { .. });
                for d in [[0.0, 0.0, 1.0], [0.6, 0.0, -0.8], [0.0, 1.0, 0.0]] {
                    assert!(!density || light.eval(d).is_finite(), "{s}: L({d:?}) = {}", light.eval(d));
                }
                if let Some(c) = light.closed_form(4) {
                    assert!(c.iter().all(|v| v.is_finite()), "{s}: closed form {c:?}");
                }
            }
        }
        _ => match f::vec3(s) {
            Ok(v) => assert!(v.iter().all(|c| c.is_finite())),
            Err(e) => assert!(e.contains(s) || s.is_empty(), "{e:?}"),
        },
    }
}
