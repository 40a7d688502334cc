//! The reference bundle for other renderers (`prtref export SCENE --out DIR`): everything needed
//! to draw the same frames with nothing left to guess, and prtref's own images of them.
//!
//! Layout: `objects.json` (each object's flags and material), `objects/NAME.{positions,normals,
//! uvs,indices,transfer}.npy` and `objects/NAME.ply` (the renderer's vertices: split at UV seams,
//! f32, world space, 16 SH transfer coefficients each), `objects/NAME.texture.png` and
//! `NAME.texture.mipK.png` (every mip level, as the sampler reads them),
//! `frames.json` (per frame every uniform of Fig. 8/9 and the shadow pass: column-major GL
//! matrices, the light's SH, its directions), `frames/frame_NNN.png` and `.exr` (our reference
//! images), `frames/frame_NNN.edges.png` (their silhouette and crease pixels, `edges`), and `bundle.json` (prtref's version, the scene file, the SHA-256 of every file).
//! `render_bundle` draws a bundle from those files alone through the same `draw_hybrid` as the
//! renderer, so its bytes equal the reference images (tested).

use crate::io::FramebufferImages;
use std::path::Path;

use glam::DVec3;
use sha2::{Digest, Sha256};

use super::frame::{DrawObject, FrameInputs, ObjectInputs, Renderer, draw_hybrid};
use super::hybrid::HybridVertex;
use crate::prt::npy;
use crate::raster::Framebuffer;
use crate::raster::texture::Texture;

fn write_json<T: serde::Serialize>(path: &Path, v: &T) -> Result<(), String> {
    let text = serde_json::to_string_pretty(v).map_err(|e| format!("{}: {e}", path.display()))?;
    crate::io::write_atomic(path, text.as_bytes())
}

fn ply(d: &DrawObject) -> Vec<u8> {
    let mut h = String::from(
        "ply\nformat binary_little_endian 1.0\ncomment prtref render vertices: world space, SH transfer sh0..sh15\n",
    );
    h.push_str(&format!("element vertex {}\n", d.vertices.len()));
    for p in ["x", "y", "z", "nx", "ny", "nz", "u", "v"] {
        h.push_str(&format!("property float {p}\n"));
    }
    for i in 0..16 {
        h.push_str(&format!("property float sh{i}\n"));
    }
    h.push_str(&format!("element face {}\nproperty list uchar uint vertex_indices\nend_header\n", d.indices.len() / 3));
    let mut b = h.into_bytes();
    for v in &d.vertices {
        for c in [v.position.x, v.position.y, v.position.z, v.normal.x, v.normal.y, v.normal.z] {
            b.extend_from_slice(&(c as f32).to_le_bytes());
        }
        for c in v.uv.iter().chain(&v.sh) {
            b.extend_from_slice(&c.to_le_bytes());
        }
    }
    for t in d.indices.chunks_exact(3) {
        b.push(3);
        for i in t {
            b.extend_from_slice(&i.to_le_bytes());
        }
    }
    b
}

/// Writes the bundle of `frames` hybrid frames of `r` into `dir`.
pub fn export(r: &Renderer, frames: usize, dir: &Path) -> Result<Vec<String>, String> {
    let mut files: Vec<String> = vec![];
    let objs = r.object_inputs(true);
    for (o, d) in objs.iter().zip(&r.objects) {
        let base = dir.join("objects");
        let v = d.vertices.len();
        let f3 = |f: &dyn Fn(&HybridVertex) -> DVec3| {
            d.vertices.iter().flat_map(|x| f(x).to_array().map(|c| c as f32)).collect::<Vec<f32>>()
        };
        npy::write_f32(&base.join(format!("{}.positions.npy", o.name)), &[v, 3], &f3(&|x| x.position))?;
        npy::write_f32(&base.join(format!("{}.normals.npy", o.name)), &[v, 3], &f3(&|x| x.normal))?;
        let uv: Vec<f32> = d.vertices.iter().flat_map(|x| x.uv).collect();
        npy::write_f32(&base.join(format!("{}.uvs.npy", o.name)), &[v, 2], &uv)?;
        let sh: Vec<f32> = d.vertices.iter().flat_map(|x| x.sh).collect();
        npy::write_f32(&base.join(format!("{}.transfer.npy", o.name)), &[v, 16], &sh)?;
        npy::write_u32(&base.join(format!("{}.indices.npy", o.name)), &[d.indices.len() / 3, 3], &d.indices)?;
        crate::io::write_atomic(&base.join(format!("{}.ply", o.name)), &ply(d))?;
        for ext in ["positions.npy", "normals.npy", "uvs.npy", "transfer.npy", "indices.npy", "ply"] {
            files.push(format!("objects/{}.{ext}", o.name));
        }
        if let Some(t) = &d.texture {
            for k in 0..t.levels.len() {
                let file = texture_file(&o.name, k);
                crate::io::write_png_atomic(&level_image(t, k), &base.join(&file))?;
                files.push(format!("objects/{file}"));
            }
        }
    }
    write_json(&dir.join("objects.json"), &objs)?;
    files.push("objects.json".into());
    let pairs: Vec<(ObjectInputs, &DrawObject)> = objs.iter().cloned().zip(&r.objects).collect();
    let mut all = vec![];
    for f in 0..frames {
        let inputs = r.frame_inputs(f, true);
        let (fb, _, _) = draw_hybrid(&inputs, &pairs);
        let png = format!("frames/frame_{f:03}.png");
        fb.save_png(&dir.join(&png))?;
        fb.save_exr(&dir.join(format!("frames/frame_{f:03}.exr")))?;
        let edges = format!("frames/frame_{f:03}.edges.png");
        crate::io::write_png_atomic(&super::edges::edge_mask(&inputs, &pairs, &fb.to_image()), &dir.join(&edges))?;
        files.push(png);
        files.push(format!("frames/frame_{f:03}.exr"));
        files.push(edges);
        all.push(inputs);
    }
    write_json(&dir.join("frames.json"), &all)?;
    files.push("frames.json".into());
    let mut hashes = serde_json::Map::new();
    for f in &files {
        let bytes = std::fs::read(dir.join(f)).map_err(|e| format!("{f}: {e}"))?;
        let h: [u8; 32] = Sha256::digest(&bytes).into();
        hashes.insert(f.clone(), serde_json::Value::String(h.iter().map(|b| format!("{b:02x}")).collect()));
    }
    let bundle = serde_json::json!({
        "prtref_version": env!("CARGO_PKG_VERSION"),
        "scene": r.scene.path.display().to_string(),
        "frames": frames,
        "files": hashes,
    });
    write_json(&dir.join("bundle.json"), &bundle)?;
    files.push("bundle.json".into());
    Ok(files)
}

/// Mip level k's file in `objects/`: level 0 is `NAME.texture.png`, level k `NAME.texture.mipK.png`.
fn texture_file(name: &str, k: usize) -> String {
    if k == 0 { format!("{name}.texture.png") } else { format!("{name}.texture.mip{k}.png") }
}

/// Level k as an 8-bit image, top row first (the file's top row is t = 1).
fn level_image(t: &Texture, k: usize) -> image::RgbaImage {
    let (w, h) = (t.levels[k].width, t.levels[k].height);
    let texels = t.level_rgba8(k);
    image::RgbaImage::from_fn(w as u32, h as u32, |i, j| image::Rgba(texels[(h - 1 - j as usize) * w + i as usize]))
}

/// Every shipped level of an object's texture; a bundle that shipped level 0 alone gets the
/// box-filtered chain of docs/raster.md §Textures.
fn load_texture(base: &Path, o: &ObjectInputs) -> Result<Texture, String> {
    if o.texture_levels <= 1 {
        return Texture::load_rgba8(&base.join(texture_file(&o.name, 0)), true);
    }
    let levels = (0..o.texture_levels)
        .map(|k| crate::raster::texture::read_rgba8_level(&base.join(texture_file(&o.name, k))))
        .collect::<Result<Vec<_>, _>>()?;
    Texture::rgba8_levels(&levels).map_err(|e| format!("{}: object '{}': texture: {e}", base.display(), o.name))
}

fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, String> {
    let text = crate::io::read_text(path, crate::io::MAX_TEXT_BYTES)?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
}

/// Draws every frame of a bundle from its files alone.
pub fn render_bundle(dir: &Path) -> Result<Vec<Framebuffer>, String> {
    let objs: Vec<ObjectInputs> = read_json(&dir.join("objects.json"))?;
    let mut draws = vec![];
    for o in &objs {
        let base = dir.join("objects");
        let (_, p) = npy::read_f32(&base.join(format!("{}.positions.npy", o.name)))?;
        let (_, n) = npy::read_f32(&base.join(format!("{}.normals.npy", o.name)))?;
        let (_, uv) = npy::read_f32(&base.join(format!("{}.uvs.npy", o.name)))?;
        let (_, sh) = npy::read_f32(&base.join(format!("{}.transfer.npy", o.name)))?;
        let (_, indices) = npy::read_u32(&base.join(format!("{}.indices.npy", o.name)))?;
        let v = p.len() / 3;
        if n.len() != 3 * v || uv.len() != 2 * v || sh.len() != 16 * v || indices.iter().any(|&i| i as usize >= v) {
            return Err(format!("{}: object '{}': arrays disagree in length", dir.display(), o.name));
        }
        let vertices = (0..v)
            .map(|k| {
                let mut s = [0f32; 16];
                s.copy_from_slice(&sh[16 * k..16 * k + 16]);
                HybridVertex {
                    position: DVec3::new(p[3 * k] as f64, p[3 * k + 1] as f64, p[3 * k + 2] as f64),
                    normal: DVec3::new(n[3 * k] as f64, n[3 * k + 1] as f64, n[3 * k + 2] as f64),
                    uv: [uv[2 * k], uv[2 * k + 1]],
                    sh: s,
                }
            })
            .collect();
        let texture = if o.texture { Some(load_texture(&base, o)?) } else { None };
        draws.push(DrawObject { vertices, indices, texture });
    }
    let frames: Vec<FrameInputs> = read_json(&dir.join("frames.json"))?;
    let pairs: Vec<(ObjectInputs, &DrawObject)> = objs.into_iter().zip(&draws).collect();
    Ok(frames.iter().map(|f| draw_hybrid(f, &pairs).0).collect())
}
