//! Rotation of SH coefficient vectors, for any band count: the light of frame k from frame 0's
//! coefficients (docs/paper.md §3.1 projects the light every frame; a rotation is the exact shortcut
//! when the light only turns).
//!
//! Method: Ivanic & Ruedenberg (1996, with the 1998 erratum) recurrences, which build the
//! (2l+1)×(2l+1) block of band l from band l−1 and the 3×3 matrix itself, exactly (no
//! quadrature). The recurrences are stated for real SH without the Condon–Shortley phase; our
//! basis is y_l^m(ours) = (−1)^m y_l^m(no phase), so each block is conjugated by
//! diag((−1)^m): entry (m, n) is multiplied by (−1)^{m+n}.
//!
//! Convention: for a rotation matrix R (acting on column vectors), `ShRotation::new(R)` maps the
//! coefficients of f to those of g(s) = f(Rᵀ s), the function turned by R: a light along a
//! goes to a light along R·a.

use super::basis;

/// The block-diagonal SH rotation for `bands` bands.
#[derive(Clone, Debug)]
pub struct ShRotation {
    pub bands: usize,
    /// blocks[l] is (2l+1)², row-major, indices m, n ∈ [−l, l] stored at m + l, n + l.
    blocks: Vec<Vec<f64>>,
}

/// One band's block in the no-phase basis, indexed by signed (m, n).
struct Block<'a> {
    l: i64,
    v: &'a [f64],
}

impl Block<'_> {
    #[inline]
    fn at(&self, m: i64, n: i64) -> f64 {
        let w = 2 * self.l + 1;
        self.v[((m + self.l) * w + (n + self.l)) as usize]
    }
}

impl ShRotation {
    /// Builds the rotation from a 3×3 matrix R (row-major, R·v for column vectors). R should be
    /// orthonormal with det 1; the blocks are exact rotations only then.
    pub fn new(bands: usize, r: [[f64; 3]; 3]) -> ShRotation {
        let mut blocks: Vec<Vec<f64>> = Vec::with_capacity(bands);
        if bands > 0 {
            blocks.push(vec![1.0]);
        }
        if bands > 1 {
            // Band 1 in the order (y, z, x) of m = −1, 0, 1.
            let ax = [1usize, 2, 0];
            let mut b1 = vec![0.0; 9];
            for i in 0..3 {
                for j in 0..3 {
                    b1[i * 3 + j] = r[ax[i]][ax[j]];
                }
            }
            blocks.push(b1);
        }
        for l in 2..bands as i64 {
            let w = (2 * l + 1) as usize;
            let mut b = vec![0.0; w * w];
            {
                let r1 = Block { l: 1, v: &blocks[1] };
                let prev = Block { l: l - 1, v: &blocks[(l - 1) as usize] };
                for m in -l..=l {
                    for n in -l..=l {
                        b[((m + l) as usize) * w + (n + l) as usize] = ir_entry(&r1, &prev, l, m, n);
                    }
                }
            }
            blocks.push(b);
        }
        // Conjugate by diag((−1)^m) into the Condon–Shortley basis of basis.rs.
        for (l, blk) in blocks.iter_mut().enumerate() {
            let w = 2 * l + 1;
            for i in 0..w {
                for j in 0..w {
                    if (i + j) % 2 == 1 {
                        blk[i * w + j] = -blk[i * w + j];
                    }
                }
            }
        }
        ShRotation { bands, blocks }
    }

    /// The rotation taking unit vector `from` to unit vector `to` about their common normal
    /// (Rodrigues); the identity when they coincide, a half-turn about an orthogonal axis when
    /// they are opposite.
    pub fn between(bands: usize, from: [f64; 3], to: [f64; 3]) -> ShRotation {
        ShRotation::new(bands, rotation_between(from, to))
    }

    /// c' = D c.
    pub fn apply(&self, c: &[f64]) -> Vec<f64> {
        assert_eq!(c.len(), self.bands * self.bands, "coefficient count does not match the rotation's bands");
        let mut out = vec![0.0; c.len()];
        for (l, blk) in self.blocks.iter().enumerate() {
            let w = 2 * l + 1;
            let base = basis::index(l, -(l as i64));
            for i in 0..w {
                let mut acc = 0.0;
                for j in 0..w {
                    acc += blk[i * w + j] * c[base + j];
                }
                out[base + i] = acc;
            }
        }
        out
    }

    /// The block of band l (row-major (2l+1)², m and n from −l).
    pub fn block(&self, l: usize) -> &[f64] {
        &self.blocks[l]
    }
}

fn delta(a: i64, b: i64) -> f64 {
    if a == b { 1.0 } else { 0.0 }
}

/// Ivanic–Ruedenberg's P function.
fn p(r1: &Block, prev: &Block, i: i64, l: i64, a: i64, b: i64) -> f64 {
    if b == l {
        r1.at(i, 1) * prev.at(a, l - 1) - r1.at(i, -1) * prev.at(a, -l + 1)
    } else if b == -l {
        r1.at(i, 1) * prev.at(a, -l + 1) + r1.at(i, -1) * prev.at(a, l - 1)
    } else {
        r1.at(i, 0) * prev.at(a, b)
    }
}

fn ir_entry(r1: &Block, prev: &Block, l: i64, m: i64, n: i64) -> f64 {
    let d0 = delta(m, 0);
    let am = m.abs();
    let denom = if n.abs() == l { (2 * l * (2 * l - 1)) as f64 } else { ((l + n) * (l - n)) as f64 };
    let u = (((l + m) * (l - m)) as f64 / denom).sqrt();
    let v = 0.5 * ((1.0 + d0) * ((l + am - 1) * (l + am)) as f64 / denom).sqrt() * (1.0 - 2.0 * d0);
    let w = -0.5 * (((l - am - 1) * (l - am)) as f64 / denom).sqrt() * (1.0 - d0);
    let mut acc = 0.0;
    if u != 0.0 {
        acc += u * p(r1, prev, 0, l, m, n);
    }
    if v != 0.0 {
        let vv = if m == 0 {
            p(r1, prev, 1, l, 1, n) + p(r1, prev, -1, l, -1, n)
        } else if m > 0 {
            p(r1, prev, 1, l, m - 1, n) * (1.0 + delta(m, 1)).sqrt()
                - p(r1, prev, -1, l, -m + 1, n) * (1.0 - delta(m, 1))
        } else {
            p(r1, prev, 1, l, m + 1, n) * (1.0 - delta(m, -1))
                + p(r1, prev, -1, l, -m - 1, n) * (1.0 + delta(m, -1)).sqrt()
        };
        acc += v * vv;
    }
    if w != 0.0 {
        let ww = if m > 0 {
            p(r1, prev, 1, l, m + 1, n) + p(r1, prev, -1, l, -m - 1, n)
        } else {
            p(r1, prev, 1, l, m - 1, n) - p(r1, prev, -1, l, -m + 1, n)
        };
        acc += w * ww;
    }
    acc
}

/// Rodrigues' rotation taking unit `a` to unit `b`.
///
/// R = I + [v]× + [v]×²/(1 + c) (v = a × b, c = a·b) is used for c ≥ 0 only: as b nears −a,
/// 1 + c keeps the rounding error of c while its value vanishes (at 0.15° from opposite the
/// matrix was off by 3e-11). For c < 0 the rotation is a half-turn about an axis orthogonal to
/// a (taking a to −a exactly) followed by the well-conditioned rotation from −a to b.
pub fn rotation_between(a: [f64; 3], b: [f64; 3]) -> [[f64; 3]; 3] {
    let c = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let v = [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
    if c < 0.0 {
        let t = if a[0].abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
        let mut k = [a[1] * t[2] - a[2] * t[1], a[2] * t[0] - a[0] * t[2], a[0] * t[1] - a[1] * t[0]];
        let n = (k[0] * k[0] + k[1] * k[1] + k[2] * k[2]).sqrt();
        k.iter_mut().for_each(|x| *x /= n);
        let half = axis_angle(k, std::f64::consts::PI);
        return mat_mul(&rotation_between([-a[0], -a[1], -a[2]], b), &half);
    }
    let f = 1.0 / (1.0 + c);
    let vx = [[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]];
    let mut r = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            let mut vx2 = 0.0;
            for (k, row) in vx.iter().enumerate() {
                vx2 += vx[i][k] * row[j];
            }
            r[i][j] = delta(i as i64, j as i64) + vx[i][j] + vx2 * f;
        }
    }
    r
}

/// The rotation by `angle` (radians) about unit `axis`, right-handed.
pub fn axis_angle(axis: [f64; 3], angle: f64) -> [[f64; 3]; 3] {
    let (s, c) = (libm::sin(angle), libm::cos(angle));
    let t = 1.0 - c;
    let [x, y, z] = axis;
    [
        [t * x * x + c, t * x * y - s * z, t * x * z + s * y],
        [t * x * y + s * z, t * y * y + c, t * y * z - s * x],
        [t * x * z - s * y, t * y * z + s * x, t * z * z + c],
    ]
}

/// R·v.
pub fn mat_vec(r: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    [
        r[0][0] * v[0] + r[0][1] * v[1] + r[0][2] * v[2],
        r[1][0] * v[0] + r[1][1] * v[1] + r[1][2] * v[2],
        r[2][0] * v[0] + r[2][1] * v[1] + r[2][2] * v[2],
    ]
}

/// A·B.
pub fn mat_mul(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut r = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            r[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
        }
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sh::zonal;

    #[test]
    fn rotating_a_cone_points_it_elsewhere() {
        let bands = 8;
        let z = zonal::cone(bands, 0.4);
        let a = [0.0, 0.0, 1.0];
        let b = basis::normalize([0.3, -0.5, 0.8]).unwrap();
        let ca = zonal::to_axis(&z, a);
        let cb = zonal::to_axis(&z, b);
        let rot = ShRotation::between(bands, a, b);
        let got = rot.apply(&ca);
        for i in 0..bands * bands {
            assert!((got[i] - cb[i]).abs() < 1e-12, "i={i}: {} vs {}", got[i], cb[i]);
        }
    }
}
