//! Line rasterization, for line lists and polygon mode LINE (docs/raster.md §Lines).
//!
//! prtref's documented rule, GL's diamond-exit rule made exact and simple: a line is x-major
//! when |Δx| ≥ |Δy| (else y-major, symmetrically). An x-major line produces one fragment for
//! each column whose centre lies in the half-open range [start, end) along x (the last pixel
//! is left for the next segment of a strip, as diamond-exit does); its row is the one whose
//! span [y, y+1) contains the line at that column's centre, computed exactly from the snapped
//! endpoints (a tie at an integer y goes to the upper row). Width 1, no stipple, no smoothing.
//! Varyings are perspective-correct along the line; depth is linear; derivatives are 0.

use super::spec::depth_clamp;
use super::window::{HALF, SUB, SUBPIXEL_BITS, WinVert, floor_div_pow2};

#[derive(Clone, Copy, Debug)]
pub struct Line<const V: usize> {
    pub a: WinVert<V>,
    pub b: WinVert<V>,
    pub x_major: bool,
    /// Pixel box [x0, y0, x1, y1), clamped to the target and scissor.
    pub bbox: [i64; 4],
    /// Polygon offset (polygon mode LINE only), added to window depth.
    pub z_offset: f64,
    pub flat: [f32; V],
    pub front: bool,
}

impl<const V: usize> Line<V> {
    pub fn new(
        a: WinVert<V>,
        b: WinVert<V>,
        flat: [f32; V],
        front: bool,
        z_offset: f64,
        clamp: [i64; 4],
    ) -> Option<Line<V>> {
        if a.x == b.x && a.y == b.y {
            return None;
        }
        let x_major = (b.x - a.x).abs() >= (b.y - a.y).abs();
        let lo = |p: i64, q: i64| floor_div_pow2(p.min(q), SUBPIXEL_BITS) - 1;
        let hi = |p: i64, q: i64| floor_div_pow2(p.max(q), SUBPIXEL_BITS) + 2;
        let bbox = [
            lo(a.x, b.x).max(clamp[0]),
            lo(a.y, b.y).max(clamp[1]),
            hi(a.x, b.x).min(clamp[2]),
            hi(a.y, b.y).min(clamp[3]),
        ];
        if bbox[0] >= bbox[2] || bbox[1] >= bbox[3] {
            return None;
        }
        Some(Line { a, b, x_major, bbox, z_offset, flat, front })
    }

    /// The fragments (x, y, t) of the line along its major axis within [m_lo, m_hi).
    pub fn for_each_pixel(&self, m_lo: i64, m_hi: i64, mut f: impl FnMut(i64, i64, f64)) {
        let (p, q, u, v) = if self.x_major {
            (self.a.x, self.b.x, self.a.y, self.b.y)
        } else {
            (self.a.y, self.b.y, self.a.x, self.b.x)
        };
        // Centres c = SUB·m + HALF with c in [p, q) (p < q) or (q, p] (p > q).
        let (first, end) = if p < q {
            (floor_div_pow2(p - HALF + SUB - 1, SUBPIXEL_BITS), floor_div_pow2(q - HALF + SUB - 1, SUBPIXEL_BITS))
        } else {
            (floor_div_pow2(q - HALF, SUBPIXEL_BITS) + 1, floor_div_pow2(p - HALF, SUBPIXEL_BITS) + 1)
        };
        let sign: i128 = if q > p { 1 } else { -1 };
        let den = (q - p) as i128 * sign * SUB as i128;
        for m in first.max(m_lo)..end.min(m_hi) {
            let c = m * SUB + HALF;
            // minor(c) = u + (c − p)(v − u)/(q − p), in sub-pixel units; its pixel is ⌊·/SUB⌋,
            // computed exactly as one integer division with a positive divisor.
            let num = (u as i128 * (q - p) as i128 + (c - p) as i128 * (v - u) as i128) * sign;
            let minor = num.div_euclid(den) as i64;
            let t = (c - p) as f64 / (q - p) as f64;
            if self.x_major { f(m, minor, t) } else { f(minor, m, t) }
        }
    }

    /// The window depth, 1/w and varyings of the fragment at `t` along the line (the
    /// parameter `for_each_pixel` gives): depth linear in window space plus the polygon's
    /// offset, clamped to [0, 1]; varyings perspective-correct, (f/w)(t) / (1/w)(t); those with
    /// bit k of `flat_mask` the provoking vertex's.
    #[inline]
    pub fn fragment(&self, t: f64, flat_mask: u64) -> (f32, f64, [f32; V]) {
        let (a, b) = (&self.a, &self.b);
        let z = depth_clamp(a.z + t * (b.z - a.z) + self.z_offset);
        let inv_w = a.inv_w + t * (b.inv_w - a.inv_w);
        let var = std::array::from_fn(|k| {
            if flat_mask & (1 << k) != 0 {
                self.flat[k]
            } else {
                ((a.var_w[k] + t * (b.var_w[k] - a.var_w[k])) / inv_w) as f32
            }
        });
        (z, inv_w, var)
    }
}
