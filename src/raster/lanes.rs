//! Four f32 lanes, one per fragment of a 2×2 quad: the arithmetic a quad shader
//! (`FragmentShader::shade_quad`) computes in, as GPUs shade a quad in one SIMD instruction
//! stream. On x86-64 the lanes live in an SSE2 register (part of every x86-64 CPU, so no
//! run-time detection); elsewhere in an array.
//!
//! Same bits on every path and as scalar code: +, −, ×, ÷ and √ are IEEE operations, correctly
//! rounded per lane whatever the register width; `min` and `max` are defined as selects —
//! min(x, y) = x < y ? x : y, max(x, y) = x > y ? x : y, what SSE's minps/maxps compute and what
//! GLSL's min/max say for ordered values — and `math::min_sel` / `math::max_sel` are their
//! scalar forms, for the per-fragment shader a quad form must match. (Rust's f32::min/max are
//! not used here: they pick the other operand of a NaN, and may return either zero for ±0.)
//!
//! The portable form is built and tested on x86-64 too (`.ci/run` does):
//! `cargo test --release --lib --features portable-lanes -- lanes hybrid`.

use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Sub};

#[cfg(all(target_arch = "x86_64", not(feature = "portable-lanes")))]
use std::arch::x86_64::*;

/// Four f32 lanes.
#[derive(Clone, Copy)]
pub struct F32x4(
    #[cfg(all(target_arch = "x86_64", not(feature = "portable-lanes")))] __m128,
    #[cfg(any(not(target_arch = "x86_64"), feature = "portable-lanes"))] [f32; 4],
);

/// Four lane conditions (the result of a comparison).
#[derive(Clone, Copy)]
pub struct Mask4(
    #[cfg(all(target_arch = "x86_64", not(feature = "portable-lanes")))] __m128,
    #[cfg(any(not(target_arch = "x86_64"), feature = "portable-lanes"))] [bool; 4],
);

impl std::fmt::Debug for F32x4 {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.to_array().fmt(f)
    }
}

impl std::fmt::Debug for Mask4 {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let b = self.bits();
        [b & 1 != 0, b & 2 != 0, b & 4 != 0, b & 8 != 0].fmt(f)
    }
}

// SAFETY (every `unsafe` block below): SSE and SSE2 are in the x86-64 baseline, and the
// intrinsics used work on registers, or load/store exactly the four f32 of a [f32; 4].
#[cfg(all(target_arch = "x86_64", not(feature = "portable-lanes")))]
mod imp {
    use super::*;

    #[inline(always)]
    pub fn new(a: [f32; 4]) -> F32x4 {
        unsafe { F32x4(_mm_loadu_ps(a.as_ptr())) }
    }
    #[inline(always)]
    pub fn splat(x: f32) -> F32x4 {
        unsafe { F32x4(_mm_set1_ps(x)) }
    }
    #[inline(always)]
    pub fn to_array(v: F32x4) -> [f32; 4] {
        let mut a = [0f32; 4];
        unsafe { _mm_storeu_ps(a.as_mut_ptr(), v.0) };
        a
    }
    macro_rules! bin {
        ($name:ident, $intr:ident) => {
            #[inline(always)]
            pub fn $name(a: F32x4, b: F32x4) -> F32x4 {
                unsafe { F32x4($intr(a.0, b.0)) }
            }
        };
    }
    bin!(add, _mm_add_ps);
    bin!(sub, _mm_sub_ps);
    bin!(mul, _mm_mul_ps);
    bin!(div, _mm_div_ps);
    bin!(min, _mm_min_ps);
    bin!(max, _mm_max_ps);
    #[inline(always)]
    pub fn sqrt(a: F32x4) -> F32x4 {
        unsafe { F32x4(_mm_sqrt_ps(a.0)) }
    }
    /// The sign bit flipped, as scalar negation does.
    #[inline(always)]
    pub fn neg(a: F32x4) -> F32x4 {
        unsafe { F32x4(_mm_xor_ps(a.0, _mm_set1_ps(-0.0))) }
    }
    macro_rules! cmp {
        ($name:ident, $intr:ident) => {
            #[inline(always)]
            pub fn $name(a: F32x4, b: F32x4) -> Mask4 {
                unsafe { Mask4($intr(a.0, b.0)) }
            }
        };
    }
    cmp!(lt, _mm_cmplt_ps);
    cmp!(le, _mm_cmple_ps);
    cmp!(gt, _mm_cmpgt_ps);
    cmp!(eq, _mm_cmpeq_ps);
    #[inline(always)]
    pub fn and(a: Mask4, b: Mask4) -> Mask4 {
        unsafe { Mask4(_mm_and_ps(a.0, b.0)) }
    }
    #[inline(always)]
    pub fn or(a: Mask4, b: Mask4) -> Mask4 {
        unsafe { Mask4(_mm_or_ps(a.0, b.0)) }
    }
    #[inline(always)]
    pub fn from_bits(bits: u32) -> Mask4 {
        // Lane l: all ones where bit l is set (bits & (1 << l) == 1 << l), without branches.
        unsafe {
            let lane_bit = _mm_setr_epi32(1, 2, 4, 8);
            let m = _mm_cmpeq_epi32(_mm_and_si128(_mm_set1_epi32(bits as i32), lane_bit), lane_bit);
            Mask4(_mm_castsi128_ps(m))
        }
    }
    #[inline(always)]
    pub fn bits(m: Mask4) -> u32 {
        unsafe { _mm_movemask_ps(m.0) as u32 }
    }
    #[inline(always)]
    pub fn select(m: Mask4, a: F32x4, b: F32x4) -> F32x4 {
        unsafe { F32x4(_mm_or_ps(_mm_and_ps(m.0, a.0), _mm_andnot_ps(m.0, b.0))) }
    }
    /// The register as it is, through an empty `asm!` (no instruction).
    #[inline(always)]
    pub fn opaque(a: F32x4) -> F32x4 {
        let mut v = a.0;
        unsafe { std::arch::asm!("/* {0} */", inout(xmm_reg) v, options(pure, nomem, nostack, preserves_flags)) };
        F32x4(v)
    }
}

#[cfg(any(not(target_arch = "x86_64"), feature = "portable-lanes"))]
mod imp {
    use super::*;

    #[inline(always)]
    fn map(a: F32x4, b: F32x4, f: impl Fn(f32, f32) -> f32) -> F32x4 {
        F32x4([f(a.0[0], b.0[0]), f(a.0[1], b.0[1]), f(a.0[2], b.0[2]), f(a.0[3], b.0[3])])
    }
    #[inline(always)]
    fn test(a: F32x4, b: F32x4, f: impl Fn(f32, f32) -> bool) -> Mask4 {
        Mask4([f(a.0[0], b.0[0]), f(a.0[1], b.0[1]), f(a.0[2], b.0[2]), f(a.0[3], b.0[3])])
    }
    #[inline(always)]
    pub fn new(a: [f32; 4]) -> F32x4 {
        F32x4(a)
    }
    #[inline(always)]
    pub fn splat(x: f32) -> F32x4 {
        F32x4([x; 4])
    }
    #[inline(always)]
    pub fn to_array(v: F32x4) -> [f32; 4] {
        v.0
    }
    // The same operation table as the SSE2 form's, each the scalar operation per lane.
    macro_rules! per_lane {
        ($name:ident, $via:ident, $f:expr, $out:ty) => {
            #[inline(always)]
            pub fn $name(a: F32x4, b: F32x4) -> $out {
                $via(a, b, $f)
            }
        };
    }
    per_lane!(add, map, |x, y| x + y, F32x4);
    per_lane!(sub, map, |x, y| x - y, F32x4);
    per_lane!(mul, map, |x, y| x * y, F32x4);
    per_lane!(div, map, |x, y| x / y, F32x4);
    per_lane!(min, map, crate::math::min_sel, F32x4);
    per_lane!(max, map, crate::math::max_sel, F32x4);
    per_lane!(lt, test, |x, y| x < y, Mask4);
    per_lane!(le, test, |x, y| x <= y, Mask4);
    per_lane!(gt, test, |x, y| x > y, Mask4);
    per_lane!(eq, test, |x, y| x == y, Mask4);
    #[inline(always)]
    pub fn sqrt(a: F32x4) -> F32x4 {
        F32x4([a.0[0].sqrt(), a.0[1].sqrt(), a.0[2].sqrt(), a.0[3].sqrt()])
    }
    #[inline(always)]
    pub fn neg(a: F32x4) -> F32x4 {
        F32x4([-a.0[0], -a.0[1], -a.0[2], -a.0[3]])
    }
    #[inline(always)]
    pub fn and(a: Mask4, b: Mask4) -> Mask4 {
        Mask4([a.0[0] && b.0[0], a.0[1] && b.0[1], a.0[2] && b.0[2], a.0[3] && b.0[3]])
    }
    #[inline(always)]
    pub fn or(a: Mask4, b: Mask4) -> Mask4 {
        Mask4([a.0[0] || b.0[0], a.0[1] || b.0[1], a.0[2] || b.0[2], a.0[3] || b.0[3]])
    }
    #[inline(always)]
    pub fn from_bits(bits: u32) -> Mask4 {
        Mask4([bits & 1 != 0, bits & 2 != 0, bits & 4 != 0, bits & 8 != 0])
    }
    #[inline(always)]
    pub fn bits(m: Mask4) -> u32 {
        (m.0[0] as u32) | (m.0[1] as u32) << 1 | (m.0[2] as u32) << 2 | (m.0[3] as u32) << 3
    }
    #[inline(always)]
    pub fn select(m: Mask4, a: F32x4, b: F32x4) -> F32x4 {
        let p = |l: usize| if m.0[l] { a.0[l] } else { b.0[l] };
        F32x4([p(0), p(1), p(2), p(3)])
    }
    #[inline(always)]
    pub fn opaque(a: F32x4) -> F32x4 {
        a
    }
}

impl F32x4 {
    #[inline(always)]
    pub fn new(lanes: [f32; 4]) -> F32x4 {
        imp::new(lanes)
    }
    #[inline(always)]
    pub fn splat(x: f32) -> F32x4 {
        imp::splat(x)
    }
    #[inline(always)]
    pub fn to_array(self) -> [f32; 4] {
        imp::to_array(self)
    }
    /// The same lanes, their origin hidden from the optimiser. Lanes loaded from memory,
    /// blended with new values and stored back to the same place are a masked store to
    /// LLVM's x86 back end (store(select(m, new, load(p)), p) → vmaskmovps), and on AMD's
    /// Zen 2 and Zen 3 a 256-bit vmaskmovps store is microcoded and slow (docs/engine.md
    /// §Instruction sets). Loaded
    /// lanes passed through `opaque` before the blend are not a load to the back end, and the
    /// blend is stored whole. (On x86-64 an empty `asm!` on the register; no instruction.)
    #[inline(always)]
    pub fn opaque(self) -> F32x4 {
        imp::opaque(self)
    }
    /// Per lane √x (IEEE, correctly rounded).
    #[inline(always)]
    pub fn sqrt(self) -> F32x4 {
        imp::sqrt(self)
    }
    /// Per lane self < other ? self : other (`math::min_sel`).
    #[inline(always)]
    pub fn min(self, other: F32x4) -> F32x4 {
        imp::min(self, other)
    }
    /// Per lane self > other ? self : other (`math::max_sel`).
    #[inline(always)]
    pub fn max(self, other: F32x4) -> F32x4 {
        imp::max(self, other)
    }
    #[inline(always)]
    pub fn lt(self, other: F32x4) -> Mask4 {
        imp::lt(self, other)
    }
    #[inline(always)]
    pub fn le(self, other: F32x4) -> Mask4 {
        imp::le(self, other)
    }
    #[inline(always)]
    pub fn gt(self, other: F32x4) -> Mask4 {
        imp::gt(self, other)
    }
    #[inline(always)]
    pub fn eq(self, other: F32x4) -> Mask4 {
        imp::eq(self, other)
    }
    /// Per lane x^n by repeated squaring: `math::powi_f32`'s products in its order.
    #[inline(always)]
    pub fn powi(self, n: u32) -> F32x4 {
        let (mut base, mut e, mut acc) = (self, n, F32x4::splat(1.0));
        while e > 0 {
            if e & 1 == 1 {
                acc = acc * base;
            }
            base = base * base;
            e >>= 1;
        }
        acc
    }
}

impl Mask4 {
    /// Lane l is bit l.
    #[inline(always)]
    pub fn from_bits(bits: u32) -> Mask4 {
        imp::from_bits(bits)
    }
    #[inline(always)]
    pub fn bits(self) -> u32 {
        imp::bits(self)
    }
    #[inline(always)]
    pub fn any(self) -> bool {
        self.bits() != 0
    }
    /// Per lane: `a` where the condition holds, else `b`.
    #[inline(always)]
    pub fn select(self, a: F32x4, b: F32x4) -> F32x4 {
        imp::select(self, a, b)
    }
}

macro_rules! op {
    ($tr:ident, $f:ident, $imp:path) => {
        impl $tr for F32x4 {
            type Output = F32x4;
            #[inline(always)]
            fn $f(self, b: F32x4) -> F32x4 {
                $imp(self, b)
            }
        }
        impl $tr<f32> for F32x4 {
            type Output = F32x4;
            #[inline(always)]
            fn $f(self, b: f32) -> F32x4 {
                $imp(self, F32x4::splat(b))
            }
        }
        impl $tr<F32x4> for f32 {
            type Output = F32x4;
            #[inline(always)]
            fn $f(self, b: F32x4) -> F32x4 {
                $imp(F32x4::splat(self), b)
            }
        }
    };
}
op!(Add, add, imp::add);
op!(Sub, sub, imp::sub);
op!(Mul, mul, imp::mul);
op!(Div, div, imp::div);

impl Neg for F32x4 {
    type Output = F32x4;
    /// −x per lane (the sign flipped, as scalar negation; 0 − x differs at x = +0).
    #[inline(always)]
    fn neg(self) -> F32x4 {
        imp::neg(self)
    }
}

impl BitAnd for Mask4 {
    type Output = Mask4;
    #[inline(always)]
    fn bitand(self, b: Mask4) -> Mask4 {
        imp::and(self, b)
    }
}

impl BitOr for Mask4 {
    type Output = Mask4;
    #[inline(always)]
    fn bitor(self, b: Mask4) -> Mask4 {
        imp::or(self, b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{max_sel, min_sel, powi_f32};

    /// Every operation, lane by lane, against the scalar operation — on values that include
    /// NaN, ±∞, ±0, denormals and ties — to the bit.
    #[test]
    fn lanes_are_the_scalar_operations() {
        let specials = [0.0f32, -0.0, 1.0, -1.0, 0.4, 1e-40, -1e-40, 3e38, f32::INFINITY, -f32::INFINITY, f32::NAN];
        let mut rng = crate::test_rng::XorShift::new(0x9e37_79b9_7f4a_7c15);
        let mut rnd = move || {
            let seed = rng.next_u64();
            if seed % 4 == 0 {
                specials[(seed >> 8) as usize % specials.len()]
            } else {
                (seed >> 40) as f32 / 1e6 - 8.0
            }
        };
        let same = |got: F32x4, want: [f32; 4], what: &str| {
            let g = got.to_array();
            for l in 0..4 {
                assert!(g[l].to_bits() == want[l].to_bits(), "{what} lane {l}: {} vs {}", g[l], want[l]);
            }
        };
        for _ in 0..20_000 {
            let a = [rnd(), rnd(), rnd(), rnd()];
            let b = [rnd(), rnd(), rnd(), rnd()];
            let (x, y) = (F32x4::new(a), F32x4::new(b));
            let per = |f: &dyn Fn(f32, f32) -> f32| [f(a[0], b[0]), f(a[1], b[1]), f(a[2], b[2]), f(a[3], b[3])];
            same(x + y, per(&|p, q| p + q), "add");
            same(x - y, per(&|p, q| p - q), "sub");
            same(x * y, per(&|p, q| p * q), "mul");
            same(x / y, per(&|p, q| p / q), "div");
            same(x.min(y), per(&min_sel), "min");
            same(x.max(y), per(&max_sel), "max");
            same(x.sqrt(), per(&|p, _| p.sqrt()), "sqrt");
            same(-x, per(&|p, _| -p), "neg");
            same(x.powi(64), per(&|p, _| powi_f32(p, 64)), "powi");
            same(2.0 * x - 1.0, per(&|p, _| 2.0 * p - 1.0), "scalar operands");
            let bits = |f: &dyn Fn(f32, f32) -> bool| (0..4).map(|l| (f(a[l], b[l]) as u32) << l).sum::<u32>();
            assert_eq!(x.lt(y).bits(), bits(&|p, q| p < q));
            assert_eq!(x.le(y).bits(), bits(&|p, q| p <= q));
            assert_eq!(x.gt(y).bits(), bits(&|p, q| p > q));
            assert_eq!(x.eq(y).bits(), bits(&|p, q| p == q));
            let m = x.lt(y);
            same(m.select(x, y), per(&|p, q| if p < q { p } else { q }), "select");
            assert_eq!((m & x.eq(x)).bits(), m.bits() & x.eq(x).bits());
            assert_eq!((m | y.gt(x)).bits(), m.bits() | y.gt(x).bits());
        }
        for bits in 0..16 {
            assert_eq!(Mask4::from_bits(bits).bits(), bits);
            assert_eq!(Mask4::from_bits(bits).any(), bits != 0);
        }
    }
}
