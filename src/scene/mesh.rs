//! Triangle meshes from OBJ files (through tobj), welded and with smooth vertex normals: the
//! geometry whose vertices receive transfer (docs/paper.md §2.1.6, "per vertex").
//!
//! Rules (docs/scene.md §Meshes):
//! - Faces are triangulated (fans, by tobj). Positions are welded by exact equality of their
//!   coordinates, so a vertex split by UV or normal seams gets one transfer vector; vertices no
//!   face uses are dropped (the Stanford bunny has some).
//! - Degenerate faces (a repeated index or zero area) are dropped and counted: they cover no
//!   pixel and cast no shadow.
//! - Normals: the file's own when every face corner has one (the corners of a welded vertex are
//!   averaged), else angle-weighted (Thürmer & Wüthrich 1998): each face adds its unit normal
//!   times the corner angle. Angle weighting does not depend on how a surface is triangulated,
//!   which area weighting does, and that matters at folds, where ε and the normal decide
//!   whether neighbouring faces shadow the vertex. Where the weighted sum cancels (a vertex on a
//!   non-manifold fold, as decimated scans have: nefertiti-16k.obj has one), the vertex takes the
//!   normal of its largest incident face, and `fallback_normals` counts it.
//! - Bad input is an error naming the file and the line or element: unparsable or non-finite
//!   numbers, out-of-range indices, no triangles, zero-length normals.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use glam::{DMat3, DMat4, DVec3};

/// A welded, validated triangle mesh.
#[derive(Clone, Debug)]
pub struct Mesh {
    pub name: String,
    pub positions: Vec<[f64; 3]>,
    /// Unit normals, one per position.
    pub normals: Vec<[f64; 3]>,
    pub indices: Vec<[u32; 3]>,
    /// Texture coordinates per face corner (3 per triangle), when the source had them.
    pub corner_uvs: Option<Vec<[f32; 2]>>,
    /// Faces dropped as degenerate.
    pub dropped_faces: usize,
    /// Faces dropped as exact repeats of an earlier face (same vertices, same winding): they
    /// would count twice in the angle-weighted normals and change nothing else.
    pub duplicate_faces: usize,
    /// Vertices whose weighted normal cancelled and which took their largest face's normal.
    pub fallback_normals: usize,
}

#[derive(Clone, Debug, PartialEq)]
pub struct MeshError(pub String);

impl std::fmt::Display for MeshError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}
impl std::error::Error for MeshError {}

fn err(msg: String) -> MeshError {
    MeshError(msg)
}

/// Checks what tobj does not report with a line number: every number parses and is finite,
/// every face index is in range, no normal has zero length.
fn prescan(path: &Path, text: &str) -> Result<(), MeshError> {
    let p = path.display();
    let (mut nv, mut nvt, mut nvn) = (0i64, 0i64, 0i64);
    for line in text.lines() {
        let mut it = line.split_whitespace();
        match it.next() {
            Some("v") => nv += 1,
            Some("vt") => nvt += 1,
            Some("vn") => nvn += 1,
            _ => {}
        }
    }
    // A positive index counts from the file's first element; a negative one back from the last
    // element defined *before its line* (OBJ's relative indices), so -3 after two normals is
    // out of range even when more follow.
    let check_ref = |tok: &str, count: i64, so_far: i64, what: &str, ln: usize| -> Result<(), MeshError> {
        if tok.is_empty() {
            return Ok(());
        }
        let i: i64 = tok.parse().map_err(|_| err(format!("{p}:{ln}: '{tok}' is not a {what} index")))?;
        if i == 0 {
            return Err(err(format!("{p}:{ln}: face refers to {what} 0 (OBJ indices start at 1)")));
        }
        if i > count {
            return Err(err(format!("{p}:{ln}: face refers to {what} {i}, but the file has {count}")));
        }
        if i < 0 && -i > so_far {
            return Err(err(format!("{p}:{ln}: face refers to {what} {i}, but only {so_far} precede it")));
        }
        Ok(())
    };
    let (mut sv, mut svt, mut svn) = (0i64, 0i64, 0i64);
    for (k, line) in text.lines().enumerate() {
        let ln = k + 1;
        let mut it = line.split_whitespace();
        let Some(tag) = it.next() else { continue };
        match tag {
            "v" => sv += 1,
            "vt" => svt += 1,
            "vn" => svn += 1,
            _ => {}
        }
        match tag {
            "v" | "vn" | "vt" => {
                let want = if tag == "vt" { 2 } else { 3 };
                let vals: Vec<&str> = it.collect();
                if vals.len() < want {
                    return Err(err(format!("{p}:{ln}: '{tag}' needs {want} numbers, found {}", vals.len())));
                }
                let mut v = [0.0f64; 3];
                for (j, t) in vals.iter().take(3).enumerate() {
                    let x: f64 = t.parse().map_err(|_| err(format!("{p}:{ln}: '{t}' is not a number")))?;
                    // Finite in f32, the type the OBJ reader stores (1e94 is finite in f64 only).
                    if !(x as f32).is_finite() {
                        return Err(err(format!("{p}:{ln}: coordinate '{t}' is not finite in f32")));
                    }
                    v[j] = x;
                }
                if tag == "vn" && v == [0.0; 3] {
                    return Err(err(format!("{p}:{ln}: normal has zero length")));
                }
            }
            "f" => {
                let corners: Vec<&str> = it.collect();
                if corners.len() < 3 {
                    return Err(err(format!("{p}:{ln}: a face needs at least 3 corners, found {}", corners.len())));
                }
                for c in corners {
                    let mut parts = c.split('/');
                    check_ref(parts.next().unwrap_or(""), nv, sv, "vertex", ln)?;
                    if c.split('/').next().unwrap_or("").is_empty() {
                        return Err(err(format!("{p}:{ln}: face corner '{c}' has no vertex index")));
                    }
                    check_ref(parts.next().unwrap_or(""), nvt, svt, "texture coordinate", ln)?;
                    check_ref(parts.next().unwrap_or(""), nvn, svn, "normal", ln)?;
                }
            }
            _ => {}
        }
    }
    Ok(())
}

impl Mesh {
    /// Loads an OBJ file (all its objects and groups as one mesh).
    pub fn load_obj(path: &Path) -> Result<Mesh, MeshError> {
        let text = crate::io::read_text(path, crate::io::MAX_MESH_BYTES).map_err(err)?;
        Mesh::from_obj_text(&text, path)
    }

    /// An OBJ file's text as a mesh, as if read from `path` (the messages name it).
    pub fn from_obj_text(text: &str, path: &Path) -> Result<Mesh, MeshError> {
        prescan(path, text)?;
        let opts =
            tobj::LoadOptions { triangulate: true, single_index: false, ignore_points: true, ignore_lines: true };
        let (models, _) = tobj::load_obj_buf(&mut text.as_bytes(), &opts, |_| Err(tobj::LoadError::OpenFileFailed))
            .map_err(|e| err(format!("{}: {e}", path.display())))?;
        let mut positions: Vec<[f64; 3]> = vec![];
        let mut tris: Vec<[u32; 3]> = vec![];
        let mut corner_normals: Vec<[f64; 3]> = vec![];
        let mut corner_uvs: Vec<[f32; 2]> = vec![];
        let (mut all_normals, mut all_uvs) = (true, true);
        for m in &models {
            let mesh = &m.mesh;
            let base = positions.len() as u32;
            positions.extend(mesh.positions.chunks_exact(3).map(|p| [p[0] as f64, p[1] as f64, p[2] as f64]));
            let has_n = !mesh.normals.is_empty() && mesh.normal_indices.len() == mesh.indices.len();
            let has_t = !mesh.texcoords.is_empty() && mesh.texcoord_indices.len() == mesh.indices.len();
            all_normals &= has_n;
            all_uvs &= has_t;
            for (f, tri) in mesh.indices.chunks_exact(3).enumerate() {
                tris.push([base + tri[0], base + tri[1], base + tri[2]]);
                for c in 0..3 {
                    if has_n {
                        let n = mesh.normal_indices[3 * f + c] as usize;
                        corner_normals.push([
                            mesh.normals[3 * n] as f64,
                            mesh.normals[3 * n + 1] as f64,
                            mesh.normals[3 * n + 2] as f64,
                        ]);
                    }
                    if has_t {
                        let t = mesh.texcoord_indices[3 * f + c] as usize;
                        corner_uvs.push([mesh.texcoords[2 * t], mesh.texcoords[2 * t + 1]]);
                    }
                }
            }
        }
        let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        let normals = if all_normals && !tris.is_empty() { Some(corner_normals) } else { None };
        let uvs = if all_uvs && !tris.is_empty() { Some(corner_uvs) } else { None };
        Mesh::build_with(&name, &path.display().to_string(), positions, tris, normals, uvs, true)
    }

    /// A mesh from raw positions and triangles (procedural geometry, tests).
    pub fn from_triangles(name: &str, positions: Vec<[f64; 3]>, tris: Vec<[u32; 3]>) -> Result<Mesh, MeshError> {
        Mesh::build_with(name, name, positions, tris, None, None, true)
    }

    /// The same with texture coordinates per face corner (3 per triangle).
    pub fn from_triangles_uv(
        name: &str,
        positions: Vec<[f64; 3]>,
        tris: Vec<[u32; 3]>,
        corner_uvs: Vec<[f32; 2]>,
    ) -> Result<Mesh, MeshError> {
        if corner_uvs.len() != 3 * tris.len() {
            return Err(err(format!("{name}: {} corner uvs for {} triangles", corner_uvs.len(), tris.len())));
        }
        Mesh::build_with(name, name, positions, tris, None, Some(corner_uvs), true)
    }

    /// With per-face corners kept apart (no welding): for hard-edged procedural solids whose faces
    /// must keep their own normals, like the bookshelf's boards.
    pub fn from_triangles_uv_unwelded(
        name: &str,
        positions: Vec<[f64; 3]>,
        tris: Vec<[u32; 3]>,
        corner_uvs: Vec<[f32; 2]>,
    ) -> Result<Mesh, MeshError> {
        Mesh::build_with(name, name, positions, tris, None, Some(corner_uvs), false)
    }

    /// Welds (when `weld_positions`), drops degenerate faces and unused vertices, and computes
    /// normals.
    fn build_with(
        name: &str,
        source: &str,
        positions: Vec<[f64; 3]>,
        tris: Vec<[u32; 3]>,
        corner_normals: Option<Vec<[f64; 3]>>,
        corner_uvs: Option<Vec<[f32; 2]>>,
        weld_positions: bool,
    ) -> Result<Mesh, MeshError> {
        if let Some(i) = positions.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
            return Err(err(format!("{source}: vertex {} has a non-finite coordinate", i + 1)));
        }
        if let Some((f, t)) = tris.iter().enumerate().find(|(_, t)| t.iter().any(|&i| i as usize >= positions.len())) {
            return Err(err(format!(
                "{source}: face {} refers to vertex {} of {}",
                f + 1,
                t.iter().max().unwrap_or(&0) + 1,
                positions.len()
            )));
        }
        // Weld by exact coordinates (−0 and +0 are the same point).
        let mut weld: HashMap<[u64; 3], u32> = HashMap::new();
        let mut remap = vec![0u32; positions.len()];
        let mut welded: Vec<[f64; 3]> = vec![];
        for (i, p) in positions.iter().enumerate() {
            if !weld_positions {
                welded.push(*p);
                remap[i] = i as u32;
                continue;
            }
            let key = p.map(|c| (c + 0.0).to_bits());
            let id = *weld.entry(key).or_insert_with(|| {
                welded.push(*p);
                (welded.len() - 1) as u32
            });
            remap[i] = id;
        }
        // Drop degenerate faces and repeats (a face and its reverse are both kept: two-sided).
        let mut seen: std::collections::HashSet<[u32; 3]> = std::collections::HashSet::new();
        let mut duplicate_faces = 0;
        let mut kept: Vec<[u32; 3]> = vec![];
        let mut kept_corners: Vec<usize> = vec![];
        for (f, t) in tris.iter().enumerate() {
            let w = t.map(|i| remap[i as usize]);
            let (a, b, c) = (
                DVec3::from(welded[w[0] as usize]),
                DVec3::from(welded[w[1] as usize]),
                DVec3::from(welded[w[2] as usize]),
            );
            if w[0] == w[1] || w[1] == w[2] || w[0] == w[2] || (b - a).cross(c - a).length_squared() == 0.0 {
                continue;
            }
            // The rotation starting at the smallest index: the same face whichever corner comes first.
            let r = (0..3).min_by_key(|&k| w[k]).unwrap_or(0);
            if !seen.insert([w[r], w[(r + 1) % 3], w[(r + 2) % 3]]) {
                duplicate_faces += 1;
                continue;
            }
            kept.push(w);
            kept_corners.push(f);
        }
        let dropped_faces = tris.len() - kept.len() - duplicate_faces;
        if kept.is_empty() {
            return Err(err(format!("{source}: no triangles (after dropping {dropped_faces} degenerate faces)")));
        }
        // Drop unused vertices, keeping first-use order stable by index.
        let mut used = vec![u32::MAX; welded.len()];
        let mut order: Vec<u32> = vec![];
        for t in &kept {
            for &i in t {
                if used[i as usize] == u32::MAX {
                    used[i as usize] = 0;
                    order.push(i);
                }
            }
        }
        order.sort_unstable();
        for (new, &old) in order.iter().enumerate() {
            used[old as usize] = new as u32;
        }
        let positions: Vec<[f64; 3]> = order.iter().map(|&i| welded[i as usize]).collect();
        let indices: Vec<[u32; 3]> = kept.iter().map(|t| t.map(|i| used[i as usize])).collect();

        let mut acc = vec![DVec3::ZERO; positions.len()];
        // The unit normal of each vertex's largest incident face: the fallback where the
        // weighted sum cancels (non-manifold folds, as decimated scans have).
        let mut largest = vec![(0.0f64, DVec3::ZERO); positions.len()];
        for t in &indices {
            let p = t.map(|i| DVec3::from(positions[i as usize]));
            let c = (p[1] - p[0]).cross(p[2] - p[0]);
            let a = c.length();
            for &i in t {
                if a > largest[i as usize].0 {
                    largest[i as usize] = (a, c / a);
                }
            }
        }
        match &corner_normals {
            Some(cn) => {
                for (t, &f) in indices.iter().zip(&kept_corners) {
                    for c in 0..3 {
                        acc[t[c] as usize] += DVec3::from(cn[3 * f + c]).normalize_or_zero();
                    }
                }
            }
            None => {
                for t in &indices {
                    let p = t.map(|i| DVec3::from(positions[i as usize]));
                    let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize();
                    for c in 0..3 {
                        let (e1, e2) = (p[(c + 1) % 3] - p[c], p[(c + 2) % 3] - p[c]);
                        let angle = libm::atan2(e1.cross(e2).length(), e1.dot(e2));
                        acc[t[c] as usize] += n * angle;
                    }
                }
            }
        }
        let mut normals = Vec::with_capacity(acc.len());
        let mut fallback_normals = 0;
        for (i, n) in acc.iter().enumerate() {
            let len = n.length();
            // A sum this short against weights of order π has cancelled.
            if len > 1e-9 {
                normals.push((*n / len).to_array());
            } else {
                fallback_normals += 1;
                normals.push(largest[i].1.to_array());
            }
        }
        let corner_uvs =
            corner_uvs.map(|uv| kept_corners.iter().flat_map(|&f| [uv[3 * f], uv[3 * f + 1], uv[3 * f + 2]]).collect());
        Ok(Mesh {
            name: name.to_string(),
            positions,
            normals,
            indices,
            corner_uvs,
            dropped_faces,
            duplicate_faces,
            fallback_normals,
        })
    }

    /// The mesh under an affine transform: positions by M, normals by the inverse transpose of
    /// its 3×3 part, renormalised.
    pub fn transformed(&self, m: &DMat4) -> Mesh {
        let nm = DMat3::from_mat4(*m).inverse().transpose();
        let mut out = self.clone();
        for p in &mut out.positions {
            *p = m.transform_point3(DVec3::from(*p)).to_array();
        }
        for n in &mut out.normals {
            *n = (nm * DVec3::from(*n)).normalize().to_array();
        }
        if m.determinant() < 0.0 {
            // A mirroring transform flips the winding; keep faces counter-clockwise outside.
            for t in &mut out.indices {
                t.swap(1, 2);
            }
            if let Some(uv) = &mut out.corner_uvs {
                for c in uv.chunks_exact_mut(3) {
                    c.swap(1, 2);
                }
            }
        }
        out
    }

    /// Axis-aligned bounds (min, max).
    pub fn bounds(&self) -> ([f64; 3], [f64; 3]) {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in &self.positions {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        (lo, hi)
    }
}

/// Finds a mesh file: `name` relative to `base` (the scene file's folder), else in each folder
/// of PRTREF_MODEL_PATH (colon-separated). Returns every place tried on failure.
pub fn find_mesh(name: &str, base: &Path) -> Result<PathBuf, String> {
    let direct = base.join(name);
    if direct.is_file() {
        return Ok(direct);
    }
    let mut tried = vec![direct.display().to_string()];
    if let Ok(paths) = std::env::var("PRTREF_MODEL_PATH") {
        for dir in paths.split(':').filter(|d| !d.is_empty()) {
            let p = Path::new(dir).join(name);
            if p.is_file() {
                return Ok(p);
            }
            tried.push(p.display().to_string());
        }
    }
    Err(format!(
        "mesh '{name}' not found (tried {}; set PRTREF_MODEL_PATH to the folder that has it)",
        tried.join(", ")
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(name: &str, text: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("prtref-mesh-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let p = d.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    const CUBE_CORNER: &str = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\n";

    #[test]
    fn loads_welds_and_computes_normals() {
        // A quad split along its diagonal, its second triangle with duplicated corner vertices.
        let p = write("quad.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 0\nv 1 1 0\nv 9 9 9\nf 1 2 3\nf 5 6 4\n");
        let m = Mesh::load_obj(&p).unwrap();
        assert_eq!(m.positions.len(), 4, "welded, unused vertex dropped");
        assert_eq!(m.indices.len(), 2);
        for n in &m.normals {
            assert!((n[2] - 1.0).abs() < 1e-15);
        }
        // Angle weighting at the corner of three faces gives the symmetric diagonal.
        let m = Mesh::load_obj(&write("corner.obj", CUBE_CORNER)).unwrap();
        let n = m.normals[m.positions.iter().position(|p| *p == [0.0; 3]).unwrap()];
        let s = 1.0 / 3f64.sqrt();
        assert!((n[0] + s).abs() < 1e-12 && (n[1] + s).abs() < 1e-12 && (n[2] + s).abs() < 1e-12, "{n:?}");
    }

    #[test]
    fn degenerate_faces_are_dropped() {
        let p = write("degen.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 1 0\nf 1 2 3\nf 1 1 4\nf 1 2 4\n");
        let m = Mesh::load_obj(&p).unwrap();
        assert_eq!(m.indices.len(), 1);
        assert_eq!(m.dropped_faces, 2);
        assert_eq!(m.positions.len(), 3);
    }

    #[test]
    fn bad_files_name_the_line() {
        let cases = [
            ("nan.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n", "nan.obj:2"),
            ("inf.obj", "v 0 0 0\nv 1 0 0\nv 0 inf 0\nf 1 2 3\n", "nan.obj:3"),
            ("range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n", "range.obj:4"),
            ("word.obj", "v 0 0 0\nv 1 zero 0\n", "word.obj:2"),
            ("short.obj", "v 0 0\n", "short.obj:1"),
            // Finite in f64, inf in the f32 the reader stores (found by the obj fuzz target).
            (
                "f32.obj",
                "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 1e94 1\nf 1/1 2/1 3/1\n",
                "f32.obj:4: coordinate '1e94' is not finite in f32",
            ),
            ("f32v.obj", "v 0 0 0\nv 1 0 0\nv 0 -4e38 0\nf 1 2 3\n", "f32v.obj:3"),
            // Relative indices count back from their own line (found by the obj fuzz target:
            // the reader's index arithmetic overflowed).
            (
                "relative.obj",
                "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//-3 2//-1 3//-1\nvn 0 0 1\nvn 0 0 1\n",
                "relative.obj:5: face refers to normal -3, but only 1 precede it",
            ),
            ("vn.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 0\nf 1//1 2//1 3//1\n", "vn.obj:4"),
            ("none.obj", "v 0 0 0\nv 1 0 0\n", "no triangles"),
            ("flat.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n", "no triangles"),
        ];
        for (name, text, want) in cases {
            let want = want.replace("nan.obj:3", "inf.obj:3");
            let e = Mesh::load_obj(&write(name, text)).unwrap_err().0;
            assert!(e.contains(&want), "{name}: {e}");
        }
        let e = Mesh::load_obj(Path::new("/nonexistent/m.obj")).unwrap_err().0;
        assert!(e.contains("/nonexistent/m.obj"), "{e}");
    }

    #[test]
    fn cancelling_normals_fall_back_to_the_largest_face() {
        // Two triangles back to back (a fold): angle weights cancel exactly.
        let m = Mesh::load_obj(&write("fold.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 2 0\nf 1 2 3\nf 1 4 2\n")).unwrap();
        assert!(m.fallback_normals > 0);
        assert!(m.normals.iter().all(|n| (DVec3::from(*n).length() - 1.0).abs() < 1e-12));
    }

    #[test]
    fn transform_moves_normals_correctly() {
        let m = Mesh::load_obj(&write("corner2.obj", CUBE_CORNER)).unwrap();
        let t = DMat4::from_scale(DVec3::new(2.0, 1.0, 1.0));
        let w = m.transformed(&t);
        let c = m.positions.iter().position(|p| *p == [0.0, 0.0, 0.0]).unwrap();
        let n = DVec3::from(w.normals[c]);
        // Inverse transpose: x component halves before renormalising.
        let want = DVec3::new(-0.5, -1.0, -1.0).normalize();
        assert!((n - want).length() < 1e-12);
        // (tobj renumbers vertices in order of first use; find the one that was (1, 0, 0).)
        let i = m.positions.iter().position(|p| *p == [1.0, 0.0, 0.0]).unwrap();
        assert_eq!(w.positions[i], [2.0, 0.0, 0.0]);
    }
}
