//! Fixed-function state, in GL's vocabulary (docs/raster.md §State): viewport, scissor, depth
//! test and write mask, stencil test and operations, face culling, polygon offset, polygon mode
//! and the colour write mask. Defaults are GL's initial values except where a field says.

use super::lanes::F32x4;

/// glDepthFunc / glStencilFunc comparisons. For depth, `incoming OP stored` passes; for
/// stencil, `(ref & mask) OP (stored & mask)` passes (GL's order of operands).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "SCREAMING_SNAKE_CASE")]
pub enum CompareFunc {
    Never,
    Less,
    Equal,
    LessEqual,
    Greater,
    NotEqual,
    GreaterEqual,
    Always,
}

impl CompareFunc {
    #[inline]
    pub fn test<T: PartialOrd>(self, a: T, b: T) -> bool {
        match self {
            CompareFunc::Never => false,
            CompareFunc::Less => a < b,
            CompareFunc::Equal => a == b,
            CompareFunc::LessEqual => a <= b,
            CompareFunc::Greater => a > b,
            CompareFunc::NotEqual => a != b,
            CompareFunc::GreaterEqual => a >= b,
            CompareFunc::Always => true,
        }
    }

    /// `test` for four lanes of f32 at once, as a lane mask (bit l is lane l's result; the
    /// same answers, NaN and signed zeros included: a > b is b < a and a ≠ b is ¬(a = b)
    /// for every pair of floats).
    #[inline(always)]
    pub fn test4(self, a: F32x4, b: F32x4) -> u32 {
        match self {
            CompareFunc::Never => 0,
            CompareFunc::Less => a.lt(b).bits(),
            CompareFunc::Equal => a.eq(b).bits(),
            CompareFunc::LessEqual => a.le(b).bits(),
            CompareFunc::Greater => b.lt(a).bits(),
            CompareFunc::NotEqual => !a.eq(b).bits() & 0xf,
            CompareFunc::GreaterEqual => b.le(a).bits(),
            CompareFunc::Always => 0xf,
        }
    }
}

/// glStencilOp operations.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "SCREAMING_SNAKE_CASE")]
pub enum StencilOp {
    Keep,
    Zero,
    Replace,
    /// Increment, clamped at 255.
    Incr,
    IncrWrap,
    /// Decrement, clamped at 0.
    Decr,
    DecrWrap,
    Invert,
}

impl StencilOp {
    #[inline]
    pub fn apply(self, s: u8, reference: u8) -> u8 {
        match self {
            StencilOp::Keep => s,
            StencilOp::Zero => 0,
            StencilOp::Replace => reference,
            StencilOp::Incr => s.saturating_add(1),
            StencilOp::IncrWrap => s.wrapping_add(1),
            StencilOp::Decr => s.saturating_sub(1),
            StencilOp::DecrWrap => s.wrapping_sub(1),
            StencilOp::Invert => !s,
        }
    }
}

/// One face's stencil state (glStencilFuncSeparate + glStencilOpSeparate + glStencilMaskSeparate).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct StencilFace {
    pub func: CompareFunc,
    pub reference: u8,
    /// The value mask ANDed into both operands of the test.
    pub mask: u8,
    /// Bits the operations may write.
    pub write_mask: u8,
    pub sfail: StencilOp,
    pub dpfail: StencilOp,
    pub dppass: StencilOp,
}

impl Default for StencilFace {
    fn default() -> Self {
        StencilFace {
            func: CompareFunc::Always,
            reference: 0,
            mask: 0xff,
            write_mask: 0xff,
            sfail: StencilOp::Keep,
            dpfail: StencilOp::Keep,
            dppass: StencilOp::Keep,
        }
    }
}

impl StencilFace {
    /// The stencil update (GL 4.6 §17.3.3): `op`'s result written through the write mask,
    /// (stored & ¬wmask) | (op(stored) & wmask).
    #[inline]
    pub fn update(&self, s: u8, op: StencilOp) -> u8 {
        let v = op.apply(s, self.reference);
        (s & !self.write_mask) | (v & self.write_mask)
    }

    /// The stencil test (GL 4.6 §17.3.3): (reference & mask) FUNC (stored & mask).
    #[inline]
    pub fn passes(&self, s: u8) -> bool {
        self.func.test(self.reference & self.mask, s & self.mask)
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "SCREAMING_SNAKE_CASE")]
pub enum CullFace {
    None,
    Front,
    Back,
    FrontAndBack,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "SCREAMING_SNAKE_CASE")]
pub enum FrontFace {
    Ccw,
    Cw,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "SCREAMING_SNAKE_CASE")]
pub enum PolygonMode {
    Fill,
    Line,
}

/// glPolygonOffset: o = m·factor + r·units, m the primitive's maximum depth slope
/// max(|∂z/∂x|, |∂z/∂y|) in window space, r = 2^(e − 23) for the float depth buffer, e the
/// exponent of the largest |z| of the primitive (GL 4.6 §14.6.5 for floating-point depth).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PolygonOffset {
    pub factor: f32,
    pub units: f32,
}

/// glViewport (x, y, width, height) in window pixels; the depth range is GL's default [0, 1].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Viewport {
    pub x: f64,
    pub y: f64,
    pub width: f64,
    pub height: f64,
}

/// A pixel rectangle (glScissor): x, y from the bottom-left, inclusive-exclusive.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rect {
    pub x: i64,
    pub y: i64,
    pub width: i64,
    pub height: i64,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RasterState {
    pub viewport: Viewport,
    pub scissor: Option<Rect>,
    pub depth_test: bool,
    pub depth_func: CompareFunc,
    pub depth_write: bool,
    pub stencil_test: bool,
    pub stencil_front: StencilFace,
    pub stencil_back: StencilFace,
    pub cull: CullFace,
    pub front_face: FrontFace,
    /// glEnable(GL_POLYGON_OFFSET_FILL / _LINE) with these values; None = disabled.
    pub polygon_offset: Option<PolygonOffset>,
    pub polygon_mode: PolygonMode,
    /// glColorMask (r, g, b, a).
    pub color_mask: [bool; 4],
}

impl RasterState {
    /// GL's initial state for a `width`×`height` target: viewport covering it, no scissor,
    /// depth test off (LESS, writes on), stencil test off, no culling, CCW front faces, FILL.
    pub fn new(width: usize, height: usize) -> RasterState {
        RasterState {
            viewport: Viewport { x: 0.0, y: 0.0, width: width as f64, height: height as f64 },
            scissor: None,
            depth_test: false,
            depth_func: CompareFunc::Less,
            depth_write: true,
            stencil_test: false,
            stencil_front: StencilFace::default(),
            stencil_back: StencilFace::default(),
            cull: CullFace::None,
            front_face: FrontFace::Ccw,
            polygon_offset: None,
            polygon_mode: PolygonMode::Fill,
            color_mask: [true; 4],
        }
    }

    /// Sets both faces' stencil state (glStencilFunc + glStencilOp + glStencilMask).
    pub fn with_stencil(mut self, face: StencilFace) -> RasterState {
        self.stencil_test = true;
        self.stencil_front = face;
        self.stencil_back = face;
        self
    }

    pub fn with_depth(mut self, func: CompareFunc, write: bool) -> RasterState {
        self.depth_test = true;
        self.depth_func = func;
        self.depth_write = write;
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compare_truth_table() {
        use CompareFunc::*;
        // (func, 1 vs 2, 2 vs 2, 3 vs 2)
        let table = [
            (Never, [false, false, false]),
            (Less, [true, false, false]),
            (Equal, [false, true, false]),
            (LessEqual, [true, true, false]),
            (Greater, [false, false, true]),
            (NotEqual, [true, false, true]),
            (GreaterEqual, [false, true, true]),
            (Always, [true, true, true]),
        ];
        for (f, want) in table {
            for (a, w) in [1.0f32, 2.0, 3.0].iter().zip(want) {
                assert_eq!(f.test(*a, 2.0), w, "{f:?} {a} vs 2");
            }
        }
    }

    #[test]
    fn four_lane_compares_are_the_one_lane_compares() {
        use CompareFunc::*;
        let values = [0.0f32, -0.0, 1.0, 0.5, f32::NAN, f32::INFINITY, -1.0, 1e-45];
        for f in [Never, Less, Equal, LessEqual, Greater, NotEqual, GreaterEqual, Always] {
            for i in 0..values.len() {
                for chunk in values.chunks(4) {
                    let a: [f32; 4] = chunk.try_into().unwrap();
                    // Lane l compares a[l] with b, b rotated through the lanes.
                    let bs = [0, 1, 2, 3].map(|l| values[(i + l) % values.len()]);
                    let bits = f.test4(F32x4::new(a), F32x4::new(bs));
                    for l in 0..4 {
                        assert_eq!(bits >> l & 1 == 1, f.test(a[l], bs[l]), "{f:?} {} vs {}", a[l], bs[l]);
                    }
                }
            }
        }
    }

    #[test]
    fn stencil_op_truth_table() {
        use StencilOp::*;
        // (op, from 0, from 7, from 255) with reference 42
        let table = [
            (Keep, [0, 7, 255]),
            (Zero, [0, 0, 0]),
            (Replace, [42, 42, 42]),
            (Incr, [1, 8, 255]),
            (IncrWrap, [1, 8, 0]),
            (Decr, [0, 6, 254]),
            (DecrWrap, [255, 6, 254]),
            (Invert, [255, 248, 0]),
        ];
        for (op, want) in table {
            for (s, w) in [0u8, 7, 255].iter().zip(want) {
                assert_eq!(op.apply(*s, 42), w, "{op:?} on {s}");
            }
        }
    }

    #[test]
    fn stencil_masks() {
        let f = StencilFace {
            func: CompareFunc::Equal,
            reference: 0b1010_0001,
            mask: 0x0f,
            write_mask: 0xf0,
            dppass: StencilOp::Replace,
            ..Default::default()
        };
        assert!(f.passes(0b0101_0001));
        assert!(!f.passes(0b1010_0011));
        // Only the high nibble is written.
        assert_eq!(f.update(0b0000_0110, StencilOp::Replace), 0b1010_0110);
    }
}
