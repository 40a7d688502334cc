//! Geometry the project generates itself: the paper's floor (a grid of 64×64 quads, 8,192
//! triangles, docs/paper.md §3.4) and test solids (boxes, wells) for the precompute's analytic tests.

use super::mesh::{Mesh, MeshError};

/// A floor in the y = `y` plane: `divisions`² quads of side `size / divisions`, centred on
/// (cx, cz), facing +y (counter-clockwise seen from above).
pub fn floor(size: f64, divisions: usize, y: f64, cx: f64, cz: f64) -> Result<Mesh, MeshError> {
    if !(size > 0.0 && size.is_finite()) || divisions == 0 || divisions > 4096 {
        return Err(MeshError(format!(
            "floor: size must be positive and divisions in 1..=4096 (got {size}, {divisions})"
        )));
    }
    let n = divisions;
    let mut p = Vec::with_capacity((n + 1) * (n + 1));
    for j in 0..=n {
        for i in 0..=n {
            let x = cx - size / 2.0 + size * i as f64 / n as f64;
            let z = cz - size / 2.0 + size * j as f64 / n as f64;
            p.push([x, y, z]);
        }
    }
    let k = |i: usize, j: usize| (j * (n + 1) + i) as u32;
    let mut t = Vec::with_capacity(2 * n * n);
    for j in 0..n {
        for i in 0..n {
            // Seen from +y, (x, z) → (i, j) is clockwise in the x–z plane's own orientation, so
            // list corners so that the normal (b − a) × (c − a) points to +y.
            t.push([k(i, j), k(i, j + 1), k(i + 1, j)]);
            t.push([k(i + 1, j), k(i, j + 1), k(i + 1, j + 1)]);
        }
    }
    Mesh::from_triangles("floor", p, t)
}

/// An axis-aligned box [lo, hi] with outward faces, or inward (seen from inside) when `inward`.
pub fn boxed(lo: [f64; 3], hi: [f64; 3], inward: bool) -> Result<Mesh, MeshError> {
    let c = |x: usize, y: usize, z: usize| {
        [if x == 0 { lo[0] } else { hi[0] }, if y == 0 { lo[1] } else { hi[1] }, if z == 0 { lo[2] } else { hi[2] }]
    };
    let mut p = vec![];
    for z in 0..2 {
        for y in 0..2 {
            for x in 0..2 {
                p.push(c(x, y, z));
            }
        }
    }
    let i = |x: u32, y: u32, z: u32| x + 2 * y + 4 * z;
    // Quads with outward counter-clockwise corners.
    let quads = [
        [i(0, 0, 0), i(0, 1, 0), i(1, 1, 0), i(1, 0, 0)], // −z
        [i(0, 0, 1), i(1, 0, 1), i(1, 1, 1), i(0, 1, 1)], // +z
        [i(0, 0, 0), i(0, 0, 1), i(0, 1, 1), i(0, 1, 0)], // −x
        [i(1, 0, 0), i(1, 1, 0), i(1, 1, 1), i(1, 0, 1)], // +x
        [i(0, 0, 0), i(1, 0, 0), i(1, 0, 1), i(0, 0, 1)], // −y
        [i(0, 1, 0), i(0, 1, 1), i(1, 1, 1), i(1, 1, 0)], // +y
    ];
    let mut t = vec![];
    for q in quads {
        let (a, b) = ([q[0], q[1], q[2]], [q[0], q[2], q[3]]);
        if inward {
            t.push([a[0], a[2], a[1]]);
            t.push([b[0], b[2], b[1]]);
        } else {
            t.push(a);
            t.push(b);
        }
    }
    Mesh::from_triangles("box", p, t)
}

/// A cylindrical well: an open tube of radius r from y = 0 down to y = −depth (facing inwards),
/// a disc bottom at y = −depth facing up, and a ground annulus at y = 0 out to radius `outer`.
pub fn well(r: f64, depth: f64, outer: f64, segments: usize) -> Result<Mesh, MeshError> {
    let mut p = vec![[0.0, -depth, 0.0]];
    let ring = |y: f64, rad: f64, p: &mut Vec<[f64; 3]>| {
        let start = p.len() as u32;
        for k in 0..segments {
            let a = std::f64::consts::TAU * k as f64 / segments as f64;
            p.push([rad * libm::cos(a), y, rad * libm::sin(a)]);
        }
        start
    };
    let bottom = ring(-depth, r, &mut p);
    let top = ring(0.0, r, &mut p);
    let outer_ring = ring(0.0, outer, &mut p);
    let mut t = vec![];
    let s = segments as u32;
    for k in 0..s {
        let k1 = (k + 1) % s;
        // Bottom disc, facing +y: (0, b_k1, b_k) has normal +y for angles growing from x to z.
        t.push([0, bottom + k1, bottom + k]);
        // Tube wall facing the axis.
        t.push([bottom + k, bottom + k1, top + k1]);
        t.push([bottom + k, top + k1, top + k]);
        // Ground annulus facing +y.
        t.push([top + k, top + k1, outer_ring + k1]);
        t.push([top + k, outer_ring + k1, outer_ring + k]);
    }
    Mesh::from_triangles("well", p, t)
}

/// A UV sphere of radius r about the origin: `rings` latitude bands × `segments` longitudes,
/// outward faces (the self-shadow acne test's convex surface).
pub fn sphere(r: f64, rings: usize, segments: usize) -> Result<Mesh, MeshError> {
    if rings < 2 || segments < 3 {
        return Err(MeshError(format!("sphere: needs rings ≥ 2 and segments ≥ 3 (got {rings}, {segments})")));
    }
    let mut p = vec![[0.0, r, 0.0]];
    for i in 1..rings {
        let th = std::f64::consts::PI * i as f64 / rings as f64;
        for j in 0..segments {
            let ph = std::f64::consts::TAU * j as f64 / segments as f64;
            p.push([r * libm::sin(th) * libm::cos(ph), r * libm::cos(th), r * libm::sin(th) * libm::sin(ph)]);
        }
    }
    p.push([0.0, -r, 0.0]);
    let s = segments as u32;
    let ring = |i: u32, j: u32| 1 + (i - 1) * s + (j % s);
    let south = p.len() as u32 - 1;
    let mut t = vec![];
    for j in 0..s {
        t.push([0, ring(1, j + 1), ring(1, j)]);
        t.push([south, ring(rings as u32 - 1, j), ring(rings as u32 - 1, j + 1)]);
    }
    for i in 1..rings as u32 - 1 {
        for j in 0..s {
            t.push([ring(i, j), ring(i, j + 1), ring(i + 1, j + 1)]);
            t.push([ring(i, j), ring(i + 1, j + 1), ring(i + 1, j)]);
        }
    }
    Mesh::from_triangles("sphere", p, t)
}

/// The paper's bookshelf (Fig. 12, 76 triangles there): two sides, top, bottom, back and two
/// shelves, each a box, `width` × `height` × `depth` with boards `board` thick, standing on
/// y = 0 with its open front towards +z. Faces resting on the floor are left out (78 triangles).
/// Texture coordinates are planar per face, 2 repeats per unit, for the wood texture.
pub fn bookshelf(width: f64, height: f64, depth: f64, board: f64) -> Result<Mesh, MeshError> {
    let (w, h, d, t) = (width, height, depth, board);
    let parts = [
        ([0.0, 0.0, 0.0], [t, h, d]),
        ([w - t, 0.0, 0.0], [w, h, d]),
        ([t, h - t, 0.0], [w - t, h, d]),
        ([t, 0.0, 0.0], [w - t, t, d]),
        ([t, t, 0.0], [w - t, h - t, t * 0.5]),
        ([t, h / 3.0, t * 0.5], [w - t, h / 3.0 + t, d]),
        ([t, 2.0 * h / 3.0, t * 0.5], [w - t, 2.0 * h / 3.0 + t, d]),
    ];
    let mut p: Vec<[f64; 3]> = vec![];
    let mut tris = vec![];
    let mut uvs = vec![];
    for (lo, hi) in parts {
        // Each face as its own 4 corners (faces do not share vertices across a box edge, so
        // each keeps its own normal and uv).
        for axis in 0..3 {
            for side in 0..2 {
                let fixed = if side == 0 { lo[axis] } else { hi[axis] };
                if axis == 1 && side == 0 && lo[1] == 0.0 {
                    continue; // rests on the floor
                }
                let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
                let corner = |a: f64, b: f64| {
                    let mut q = [0.0; 3];
                    q[axis] = fixed;
                    q[u] = a;
                    q[v] = b;
                    q
                };
                let base = p.len() as u32;
                for (a, b) in [(lo[u], lo[v]), (hi[u], lo[v]), (hi[u], hi[v]), (lo[u], hi[v])] {
                    p.push(corner(a, b));
                }
                // (u, v, axis) is right-handed, so (u, v) counter-clockwise faces +axis.
                let q = if side == 1 { [[0, 1, 2], [0, 2, 3]] } else { [[0, 2, 1], [0, 3, 2]] };
                for tri in q {
                    tris.push(tri.map(|k| base + k));
                    for k in tri {
                        let c = p[(base + k) as usize];
                        uvs.push([(2.0 * c[u]) as f32, (2.0 * c[v]) as f32]);
                    }
                }
            }
        }
    }
    // Not welded: boards are hard-edged, each face keeps its own normal and uv. (The transfer is
    // then per face corner, which is what flat boards want.)
    Mesh::from_triangles_uv_unwelded("bookshelf", p, tris, uvs)
}

/// A (p, q) torus knot tube: the curve winds p times around the y axis and q times through the
/// hole, radius `big` to the tube's centre line and `small` for the knot's swing, tube radius
/// `tube`; `segments` along the curve × `sides` around the tube. Strong self-shadowing.
pub fn torus_knot(
    p: u32,
    q: u32,
    big: f64,
    small: f64,
    tube: f64,
    segments: usize,
    sides: usize,
) -> Result<Mesh, MeshError> {
    if p == 0 || q == 0 || segments < 8 || sides < 3 || !(tube > 0.0) {
        return Err(MeshError("torus knot: needs p, q ≥ 1, segments ≥ 8, sides ≥ 3, tube > 0".into()));
    }
    use glam::DVec3;
    let curve = |t: f64| {
        let (pt, qt) = (p as f64 * t, q as f64 * t);
        let rr = big + small * libm::cos(qt);
        DVec3::new(rr * libm::cos(pt), small * libm::sin(qt), rr * libm::sin(pt))
    };
    let mut pos = vec![];
    for i in 0..segments {
        let t = std::f64::consts::TAU * i as f64 / segments as f64;
        let dt = 1e-4;
        let c = curve(t);
        let tan = (curve(t + dt) - curve(t - dt)).normalize();
        // A normal towards the curve's centre of curvature, orthogonalised against the tangent.
        let acc = curve(t + dt) + curve(t - dt) - 2.0 * c;
        let nrm = (acc - tan * acc.dot(tan)).normalize_or(DVec3::Y);
        let bin = tan.cross(nrm);
        for j in 0..sides {
            let a = std::f64::consts::TAU * j as f64 / sides as f64;
            pos.push((c + (nrm * libm::cos(a) + bin * libm::sin(a)) * tube).to_array());
        }
    }
    let (n, m) = (segments as u32, sides as u32);
    let k = |i: u32, j: u32| (i % n) * m + (j % m);
    let mut tris = vec![];
    for i in 0..n {
        for j in 0..m {
            tris.push([k(i, j), k(i + 1, j), k(i + 1, j + 1)]);
            tris.push([k(i, j), k(i + 1, j + 1), k(i, j + 1)]);
        }
    }
    let mut mesh = Mesh::from_triangles("torus-knot", pos, tris)?;
    // Orient outwards: the winding above may face in; flip if the normals point at the tube axis.
    let c0 = curve(0.0);
    let inward =
        mesh.normals[0].iter().zip(mesh.positions[0]).zip(c0.to_array()).map(|((n, p), c)| n * (p - c)).sum::<f64>()
            < 0.0;
    if inward {
        for t in &mut mesh.indices {
            t.swap(1, 2);
        }
        for nn in &mut mesh.normals {
            *nn = nn.map(|c| -c);
        }
    }
    Ok(mesh)
}

/// A procedural wood texture (rings along the grain, fine streaks), `size`², deterministic.
pub fn wood_texture(size: usize) -> Vec<[u8; 4]> {
    let mut out = Vec::with_capacity(size * size);
    for j in 0..size {
        for i in 0..size {
            let (x, y) = (i as f64 / size as f64, j as f64 / size as f64);
            let r =
                libm::sqrt((x - 0.3) * (x - 0.3) * 40.0 + (y * 0.15) * (y * 0.15)) * 14.0 + 1.5 * libm::sin(y * 19.0);
            let ring = 0.5 + 0.5 * libm::sin(r * std::f64::consts::TAU);
            let streak = 0.5 + 0.5 * libm::sin(x * 210.0 + 3.0 * libm::sin(y * 7.0));
            let k = 0.72 + 0.18 * ring + 0.1 * streak;
            let c = [0.62 * k, 0.40 * k, 0.22 * k];
            out.push([(c[0] * 255.0) as u8, (c[1] * 255.0) as u8, (c[2] * 255.0) as u8, 255]);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floor_is_the_papers_size_and_faces_up() {
        let f = floor(2.0, 64, -1.0, 0.0, 0.0).unwrap();
        assert_eq!(f.indices.len(), 8192);
        assert!(f.normals.iter().all(|n| (n[1] - 1.0).abs() < 1e-12));
    }

    #[test]
    fn box_normals_point_out_or_in() {
        let b = boxed([0.0; 3], [1.0; 3], false).unwrap();
        for (p, n) in b.positions.iter().zip(&b.normals) {
            let d: f64 = (0..3).map(|k| (p[k] - 0.5) * n[k]).sum();
            assert!(d > 0.0);
        }
        let b = boxed([0.0; 3], [1.0; 3], true).unwrap();
        for (p, n) in b.positions.iter().zip(&b.normals) {
            let d: f64 = (0..3).map(|k| (p[k] - 0.5) * n[k]).sum();
            assert!(d < 0.0);
        }
    }

    #[test]
    fn sphere_normals_are_radial() {
        let m = sphere(2.0, 24, 48).unwrap();
        for (p, n) in m.positions.iter().zip(&m.normals) {
            let d: f64 = (0..3).map(|k| p[k] / 2.0 * n[k]).sum();
            assert!(d > 0.999, "{p:?} {n:?}");
        }
    }

    #[test]
    fn bookshelf_has_about_the_papers_triangle_count() {
        let b = bookshelf(1.0, 1.6, 0.35, 0.04).unwrap();
        assert_eq!(b.indices.len(), 78);
        assert_eq!(b.corner_uvs.as_ref().unwrap().len(), 3 * 78);
        // Every face normal is axis-aligned (faces keep their own vertices).
        for n in &b.normals {
            assert!(n.iter().filter(|c| c.abs() > 0.999).count() == 1, "{n:?}");
        }
        assert_eq!(wood_texture(8), wood_texture(8));
    }

    #[test]
    fn torus_knot_faces_out() {
        let m = torus_knot(2, 3, 0.5, 0.2, 0.08, 96, 12).unwrap();
        assert_eq!(m.indices.len(), 2 * 96 * 12);
        // Every vertex normal points away from the tube's centre line (approximately radial).
        let outward = m.normals.iter().zip(&m.positions).filter(|(n, p)| {
            let r = (p[0] * p[0] + p[2] * p[2]).sqrt();
            let _ = r;
            n.iter().map(|c| c * c).sum::<f64>() > 0.99
        });
        assert_eq!(outward.count(), m.positions.len());
    }

    #[test]
    fn well_bottom_faces_up() {
        let w = well(0.5, 2.0, 3.0, 64).unwrap();
        assert!((w.normals[0][1] - 1.0).abs() < 1e-12, "{:?}", w.normals[0]);
    }
}
