//! Window-space data that both engines pass between their stages, and the fixed-point
//! format of window coordinates (docs/raster.md §Primitives): snapped vertices, attribute
//! planes, and the integer helpers on sub-pixel units.

/// Sub-pixel precision: window x, y are snapped to 1/256 pixel (as D3D10+, llvmpipe and the CTS
/// reference rasterizer do).
pub const SUBPIXEL_BITS: u32 = 8;
pub const SUB: i64 = 1 << SUBPIXEL_BITS;
pub const HALF: i64 = SUB / 2;

/// ⌊x / 2^bits⌋ — `x.div_euclid(1 << bits)` — as one arithmetic shift (LLVM compiles a
/// signed `div_euclid` by a constant power of two to a division with a remainder fix-up, about
/// ten instructions).
#[inline(always)]
pub const fn floor_div_pow2(x: i64, bits: u32) -> i64 {
    x >> bits
}

/// ⌊x⌋ as an integer, for |x| < 2^62, without a libm call.
#[inline]
pub fn floor_i64(x: f64) -> i64 {
    let i = x as i64;
    if (i as f64) > x { i - 1 } else { i }
}

/// A vertex after the viewport transform: snapped x, y; window z; 1/w; varyings / w.
#[derive(Clone, Copy, Debug)]
pub struct WinVert<const V: usize> {
    pub x: i64,
    pub y: i64,
    pub z: f64,
    pub inv_w: f64,
    pub var_w: [f64; V],
}

/// Largest |window coordinate| accepted: beyond it the vertex is dropped, so that `snap`'s
/// conversion to i64 cannot saturate. (It is not what keeps the edge functions' products in
/// i64: clipping keeps a triangle inside its viewport, and `MAX_VIEWPORT` bounds that.)
pub const MAX_WINDOW: f64 = (1u64 << 40) as f64;

/// Largest |x|, |y|, width and height of a viewport a draw accepts, in pixels (else
/// `DrawError::InvalidViewport`). A clipped triangle lies in its viewport, so its snapped
/// coordinates differ by at most 1e7·256 < 2^31.3 sub-pixels: each product of
/// `coverage_xy`'s doubled area is below 2^62.6, and the area itself (at most the box's)
/// too. One that reaches a target lies within 1e7 + 16,384 pixels of it, which bounds the
/// edge functions' constants the same way (`edge_functions`).
pub const MAX_VIEWPORT: f64 = 1.0e7;

/// An attribute plane f(x, y) = c + dx·(x − x0) + dy·(y − y0), with (x, y) a pixel centre and
/// (x0, y0) the canonical first vertex, in pixels.
#[derive(Clone, Copy, Debug, Default)]
pub struct Plane {
    pub c: f64,
    pub dx: f64,
    pub dy: f64,
}

impl Plane {
    #[inline]
    pub fn at(&self, rx: f64, ry: f64) -> f64 {
        self.c + self.dx * rx + self.dy * ry
    }

    /// Whether the plane is exactly the constant 1 (c = 1, dx and dy ±0): then `at` is
    /// 1 + ±0 + ±0 = 1 at every finite offset, bit for bit. (Tested on the bits, ±0 alike,
    /// which is cheaper than three float compares.)
    #[inline(always)]
    pub fn is_one(&self) -> bool {
        self.c.to_bits() == 1f64.to_bits() && (self.dx.to_bits() | self.dy.to_bits()) << 1 == 0
    }

    /// The plane at four lane centres, lane l offset (rx[l], ry[l]) from the origin: each lane
    /// gets exactly `at`'s c + dx·rx + dy·ry, lane by lane, which the compiler vectorises.
    /// (The lanes' offsets are made once per quad and shared by every plane: given the two
    /// columns' and two rows' offsets instead, each plane spent a dozen instructions
    /// shuffling them into lanes.)
    #[inline(always)]
    pub fn at4(&self, rx: &[f64; 4], ry: &[f64; 4]) -> [f64; 4] {
        let mut out = [0.0; 4];
        for l in 0..4 {
            out[l] = self.c + self.dx * rx[l] + self.dy * ry[l];
        }
        out
    }
}
