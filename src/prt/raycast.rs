//! The exact visibility oracle: each sample direction cast as a ray from the offset vertex
//! (the same eye point the hemi-cube uses), V(s) = 0 when it hits any triangle. Used by tests,
//! by the error reports and as `--visibility raycast`.
//!
//! The ray–triangle test is Woop, Benthin & Wald's watertight algorithm (JCGT 2013) in f64: the
//! ray is sheared so it runs along +z, and the triangle's edge functions are evaluated in the
//! ray's 2D plane, so a ray through a shared edge or vertex hits at least one of the triangles
//! around it (no leaks between triangles).

use glam::DVec3;

use super::bvh::Bvh;

/// A ray prepared for the watertight test (the shear of Woop et al.).
pub struct Ray {
    pub origin: DVec3,
    pub dir: DVec3,
    inv: DVec3,
    kx: usize,
    ky: usize,
    kz: usize,
    sx: f64,
    sy: f64,
    sz: f64,
}

impl Ray {
    pub fn new(origin: DVec3, dir: DVec3) -> Ray {
        let a = dir.abs();
        let kz = if a.x >= a.y && a.x >= a.z {
            0
        } else if a.y >= a.z {
            1
        } else {
            2
        };
        let (mut kx, mut ky) = ((kz + 1) % 3, (kz + 2) % 3);
        if dir[kz] < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        let (sx, sy, sz) = (dir[kx] / dir[kz], dir[ky] / dir[kz], 1.0 / dir[kz]);
        Ray { origin, dir, inv: DVec3::ONE / dir, kx, ky, kz, sx, sy, sz }
    }

    /// The hit distance t > 0 along `dir` with triangle (a, b, c), if any.
    #[inline]
    pub fn hit_triangle(&self, tri: &[DVec3; 3]) -> Option<f64> {
        let a = tri[0] - self.origin;
        let b = tri[1] - self.origin;
        let c = tri[2] - self.origin;
        let (kx, ky, kz) = (self.kx, self.ky, self.kz);
        let ax = a[kx] - self.sx * a[kz];
        let ay = a[ky] - self.sy * a[kz];
        let bx = b[kx] - self.sx * b[kz];
        let by = b[ky] - self.sy * b[kz];
        let cx = c[kx] - self.sx * c[kz];
        let cy = c[ky] - self.sy * c[kz];
        let u = cx * by - cy * bx;
        let v = ax * cy - ay * cx;
        let w = bx * ay - by * ax;
        if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
            return None;
        }
        let det = u + v + w;
        if det == 0.0 {
            return None;
        }
        let (az, bz, cz) = (self.sz * a[kz], self.sz * b[kz], self.sz * c[kz]);
        let t = u * az + v * bz + w * cz;
        // t/det > 0 with the sign of det.
        if (det > 0.0 && t <= 0.0) || (det < 0.0 && t >= 0.0) {
            return None;
        }
        Some(t / det)
    }

    /// Slab test: does the ray (t > 0) meet the box?
    #[inline]
    fn hits_box(&self, lo: DVec3, hi: DVec3) -> bool {
        let t0 = (lo - self.origin) * self.inv;
        let t1 = (hi - self.origin) * self.inv;
        let tmin = t0.min(t1);
        let tmax = t0.max(t1);
        let enter = tmin.x.max(tmin.y).max(tmin.z).max(0.0);
        let exit = tmax.x.min(tmax.y).min(tmax.z);
        // NaN (0·∞ for a ray in a slab's plane) compares false: treat as a hit to stay
        // conservative.
        !(enter > exit)
    }
}

/// Whether the ray hits anything farther than `tmin` (any-hit query, for visibility). `tmin`
/// plays the part of the hemi-cube's near plane: a surface the offset eye lies on (the ray
/// starts in its plane) reports t ≈ 0 from rounding and must not count.
pub fn occluded(bvh: &Bvh, ray: &Ray, tmin: f64, stack: &mut Vec<u32>) -> bool {
    if bvh.is_empty() {
        return false;
    }
    stack.clear();
    stack.push(0);
    while let Some(ni) = stack.pop() {
        let n = &bvh.nodes[ni as usize];
        if !ray.hits_box(n.lo, n.hi) {
            continue;
        }
        if n.count > 0 {
            for tri in &bvh.tris[n.first as usize..(n.first + n.count) as usize] {
                if ray.hit_triangle(tri).is_some_and(|t| t > tmin) {
                    return true;
                }
            }
        } else {
            stack.push(n.first + 1);
            stack.push(n.first);
        }
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hits_and_misses() {
        let tri = [DVec3::new(-1.0, -1.0, 5.0), DVec3::new(1.0, -1.0, 5.0), DVec3::new(0.0, 1.0, 5.0)];
        let r = Ray::new(DVec3::ZERO, DVec3::Z);
        assert!((r.hit_triangle(&tri).unwrap() - 5.0).abs() < 1e-12);
        let back = Ray::new(DVec3::ZERO, -DVec3::Z);
        assert!(back.hit_triangle(&tri).is_none());
        let miss = Ray::new(DVec3::new(3.0, 0.0, 0.0), DVec3::Z);
        assert!(miss.hit_triangle(&tri).is_none());
    }

    #[test]
    fn watertight_on_a_shared_edge() {
        // Two triangles sharing the edge x = 0; rays exactly through it hit one or both.
        let a = [DVec3::new(0.0, -1.0, 2.0), DVec3::new(0.0, 1.0, 2.0), DVec3::new(-1.0, 0.0, 2.0)];
        let b = [DVec3::new(0.0, 1.0, 2.0), DVec3::new(0.0, -1.0, 2.0), DVec3::new(1.0, 0.0, 2.0)];
        for k in 0..100 {
            let y = -0.99 + 0.0198 * k as f64;
            let d = DVec3::new(0.0, y, 2.0).normalize();
            let r = Ray::new(DVec3::ZERO, d);
            assert!(r.hit_triangle(&a).is_some() || r.hit_triangle(&b).is_some(), "leak at y = {y}");
        }
    }
}
