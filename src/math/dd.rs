//! Double-double arithmetic (a value hi + lo with |lo| ≤ ulp(hi)/2, about 106 bits), used by
//! the general Legendre recurrence of basis.rs and by the clipper's intersections.
//!
//! Why: at the poles the three-term recurrence has a double characteristic root, so every
//! rounding error — in the coefficients √((4l²−1)/(l²−m²)) as much as in the arithmetic — is
//! amplified roughly linearly in l. In plain f64 the addition theorem then misses 1e-12 relative
//! by l ≈ 500; carried in double-double the recurrence stays near f64 rounding to l = 1000 and
//! beyond. Products use Dekker's splitting rather than a fused multiply-add, so the bits are
//! the same on every machine whether or not it has FMA.

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DoubleDouble {
    pub hi: f64,
    pub lo: f64,
}

#[inline]
fn two_sum(a: f64, b: f64) -> DoubleDouble {
    let s = a + b;
    let bb = s - a;
    let e = (a - (s - bb)) + (b - bb);
    DoubleDouble { hi: s, lo: e }
}

#[inline]
fn quick_two_sum(a: f64, b: f64) -> DoubleDouble {
    let s = a + b;
    DoubleDouble { hi: s, lo: b - (s - a) }
}

#[inline]
fn split(a: f64) -> (f64, f64) {
    const SPLITTER: f64 = 134_217_729.0; // 2^27 + 1
    let t = SPLITTER * a;
    let hi = t - (t - a);
    (hi, a - hi)
}

#[inline]
fn two_prod(a: f64, b: f64) -> DoubleDouble {
    let p = a * b;
    let (ah, al) = split(a);
    let (bh, bl) = split(b);
    let e = ((ah * bh - p) + ah * bl + al * bh) + al * bl;
    DoubleDouble { hi: p, lo: e }
}

impl DoubleDouble {
    pub const ZERO: DoubleDouble = DoubleDouble { hi: 0.0, lo: 0.0 };

    #[inline]
    pub fn from(a: f64) -> DoubleDouble {
        DoubleDouble { hi: a, lo: 0.0 }
    }

    /// The exact product a·b.
    #[inline]
    pub fn prod(a: f64, b: f64) -> DoubleDouble {
        two_prod(a, b)
    }

    #[inline]
    pub fn to_f64(self) -> f64 {
        self.hi + self.lo
    }

    #[inline]
    pub fn mul_f64(self, b: f64) -> DoubleDouble {
        let p = two_prod(self.hi, b);
        quick_two_sum(p.hi, p.lo + self.lo * b)
    }

    /// a / b for f64 operands, to double-double precision.
    #[inline]
    pub fn div_f64(a: f64, b: f64) -> DoubleDouble {
        let q1 = a / b;
        let p = two_prod(q1, b);
        let r = (a - p.hi) - p.lo;
        quick_two_sum(q1, r / b)
    }

    /// The exact sum a + b.
    #[inline]
    pub fn sum(a: f64, b: f64) -> DoubleDouble {
        two_sum(a, b)
    }

    /// √self for self ≥ 0 (one Newton step from the f64 root).
    #[inline]
    pub fn sqrt(self) -> DoubleDouble {
        if self.hi <= 0.0 {
            return DoubleDouble::ZERO;
        }
        let s = libm::sqrt(self.hi);
        let r = self - two_prod(s, s);
        quick_two_sum(s, r.hi / (2.0 * s))
    }
}

impl std::ops::Add for DoubleDouble {
    type Output = DoubleDouble;
    #[inline]
    fn add(self, b: DoubleDouble) -> DoubleDouble {
        let s = two_sum(self.hi, b.hi);
        let t = two_sum(self.lo, b.lo);
        let s = quick_two_sum(s.hi, s.lo + t.hi);
        quick_two_sum(s.hi, s.lo + t.lo)
    }
}

impl std::ops::Neg for DoubleDouble {
    type Output = DoubleDouble;
    #[inline]
    fn neg(self) -> DoubleDouble {
        DoubleDouble { hi: -self.hi, lo: -self.lo }
    }
}

impl std::ops::Sub for DoubleDouble {
    type Output = DoubleDouble;
    #[inline]
    fn sub(self, b: DoubleDouble) -> DoubleDouble {
        self + (-b)
    }
}

impl std::ops::Mul for DoubleDouble {
    type Output = DoubleDouble;
    #[inline]
    fn mul(self, b: DoubleDouble) -> DoubleDouble {
        let p = two_prod(self.hi, b.hi);
        quick_two_sum(p.hi, p.lo + (self.hi * b.lo + self.lo * b.hi))
    }
}

impl std::ops::Div for DoubleDouble {
    type Output = DoubleDouble;
    /// self / b, to double-double precision (three steps of long division).
    #[inline]
    fn div(self, b: DoubleDouble) -> DoubleDouble {
        let q1 = self.hi / b.hi;
        let r = self - b.mul_f64(q1);
        let q2 = r.hi / b.hi;
        let r = r - b.mul_f64(q2);
        let q3 = r.hi / b.hi;
        quick_two_sum(q1, q2) + DoubleDouble::from(q3)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sqrt_two_to_double_double() {
        let r = DoubleDouble::from(2.0).sqrt();
        // r² − 2 should vanish to ~1e-32.
        let e = r * r - DoubleDouble::from(2.0);
        assert!(e.to_f64().abs() < 1e-30, "{e:?}");
        let q = DoubleDouble::from(1.0) / DoubleDouble::from(3.0);
        let e = q.mul_f64(3.0) - DoubleDouble::from(1.0);
        assert!(e.to_f64().abs() < 1e-31, "{e:?}");
        let third = DoubleDouble::div_f64(1.0, 3.0);
        let back = third.mul_f64(3.0) - DoubleDouble::from(1.0);
        assert!(back.to_f64().abs() < 1e-31);
    }
}
