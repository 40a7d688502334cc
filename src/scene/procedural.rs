//! Geometry the project generates itself: the paper's floor (a grid of 64×64 quads, 8,192
//! triangles, PAPER.md §3.4) and test solids (boxes, wells) for the precompute's analytic tests.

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
    fn well_bottom_faces_up() {
        let w = well(0.5, 2.0, 3.0, 64).unwrap();
        assert!((w.normals[0][1] - 1.0).abs() < 1e-12, "{:?}", w.normals[0]);
    }
}
