//! GL's matrices, written out (gluPerspective, glOrtho, gluLookAt), in f64 on glam's DMat4
//! (column-major, column vectors, as GL). glam's f64 types are scalar code on every target, and
//! Rust never fuses a·b + c, so these give the same bits everywhere; tan comes from `libm`.

pub mod dd;

use glam::{DMat4, DVec3, DVec4};

/// gluPerspective: fovy in radians, depth mapped to NDC [−1, 1] (near → −1).
pub fn perspective(fovy: f64, aspect: f64, near: f64, far: f64) -> DMat4 {
    let f = 1.0 / libm::tan(fovy / 2.0);
    DMat4::from_cols(
        DVec4::new(f / aspect, 0.0, 0.0, 0.0),
        DVec4::new(0.0, f, 0.0, 0.0),
        DVec4::new(0.0, 0.0, (far + near) / (near - far), -1.0),
        DVec4::new(0.0, 0.0, 2.0 * far * near / (near - far), 0.0),
    )
}

/// glOrtho.
pub fn ortho(left: f64, right: f64, bottom: f64, top: f64, near: f64, far: f64) -> DMat4 {
    DMat4::from_cols(
        DVec4::new(2.0 / (right - left), 0.0, 0.0, 0.0),
        DVec4::new(0.0, 2.0 / (top - bottom), 0.0, 0.0),
        DVec4::new(0.0, 0.0, -2.0 / (far - near), 0.0),
        DVec4::new(
            -(right + left) / (right - left),
            -(top + bottom) / (top - bottom),
            -(far + near) / (far - near),
            1.0,
        ),
    )
}

/// gluLookAt. `up` need not be unit or orthogonal to the view direction, but not parallel to it.
pub fn look_at(eye: DVec3, target: DVec3, up: DVec3) -> DMat4 {
    let f = (target - eye).normalize();
    let s = f.cross(up).normalize();
    let u = s.cross(f);
    DMat4::from_cols(
        DVec4::new(s.x, u.x, -f.x, 0.0),
        DVec4::new(s.y, u.y, -f.y, 0.0),
        DVec4::new(s.z, u.z, -f.z, 0.0),
        DVec4::new(-s.dot(eye), -u.dot(eye), f.dot(eye), 1.0),
    )
}

/// GLSL's min(x, y) as a select: x < y ? x : y (`raster::lanes::F32x4::min` per lane; for a NaN
/// operand it gives y, and for ±0 the second, on every machine — f32::min does neither).
#[inline(always)]
pub fn min_sel(x: f32, y: f32) -> f32 {
    if x < y { x } else { y }
}

/// GLSL's max(x, y) as a select: x > y ? x : y (`raster::lanes::F32x4::max` per lane).
#[inline(always)]
pub fn max_sel(x: f32, y: f32) -> f32 {
    if x > y { x } else { y }
}

/// x^n for a non-negative integer n by repeated squaring, in f32: the shaders' `pow` with an
/// integer exponent (the paper's shininess 64 is six squarings). Deterministic everywhere, and
/// within a few ulps of exp2(n·log2 x), which is all GLSL promises for pow.
#[inline]
pub fn powi_f32(x: f32, n: u32) -> f32 {
    let (mut base, mut e, mut acc) = (x, n, 1.0f32);
    while e > 0 {
        if e & 1 == 1 {
            acc *= base;
        }
        base *= base;
        e >>= 1;
    }
    acc
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn powi_matches_powf() {
        for &x in &[0.0f32, 1e-3, 0.5, 0.9, 0.999, 1.0] {
            let (a, b) = (powi_f32(x, 64), libm::powf(x, 64.0));
            assert!((a - b).abs() <= 8.0 * f32::EPSILON * b.max(f32::MIN_POSITIVE), "{x}: {a} vs {b}");
        }
        assert_eq!(powi_f32(0.0, 0), 1.0);
    }

    #[test]
    fn perspective_maps_near_and_far() {
        let p = perspective(1.0, 1.5, 0.5, 20.0);
        let near = p * DVec4::new(0.0, 0.0, -0.5, 1.0);
        let far = p * DVec4::new(0.0, 0.0, -20.0, 1.0);
        assert!((near.z / near.w + 1.0).abs() < 1e-12);
        assert!((far.z / far.w - 1.0).abs() < 1e-12);
    }

    #[test]
    fn look_at_puts_target_on_minus_z() {
        let v = look_at(DVec3::new(1.0, 2.0, 3.0), DVec3::new(-1.0, 0.5, 0.0), DVec3::Y);
        let t = v * DVec4::new(-1.0, 0.5, 0.0, 1.0);
        assert!(t.x.abs() < 1e-12 && t.y.abs() < 1e-12 && t.z < 0.0);
        let o = ortho(-1.0, 3.0, -2.0, 2.0, 0.0, 10.0) * DVec4::new(3.0, 2.0, -10.0, 1.0);
        assert!((o - DVec4::new(1.0, 1.0, 1.0, 1.0)).length() < 1e-12);
    }
}
