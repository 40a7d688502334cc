//! Line rasterization, for line lists and polygon mode LINE (docs/raster.md §Lines).
//!
//! prtref's documented rule, GL's diamond-exit rule made exact and simple: a line is x-major
//! when |Δx| ≥ |Δy| (else y-major, symmetrically). An x-major line produces one fragment for
//! each column whose centre lies in the half-open range [start, end) along x (the last pixel
//! is left for the next segment of a strip, as diamond-exit does); its row is the one whose
//! span [y, y+1) contains the line at that column's centre, computed exactly from the snapped
//! endpoints (a tie at an integer y goes to the upper row). Width 1, no stipple, no smoothing.
//! Varyings are perspective-correct along the line; depth is linear; derivatives are 0.

use super::fragment::write_color;
use super::scan::TileRect;
use super::setup::{SUB, SUBPIXEL_BITS, WinVert, floor_div_pow2};
use super::shader::{Fragment, FragmentShader};
use super::state::RasterState;
use super::target::TileMut;

const HALF: i64 = SUB / 2;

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
}

pub(crate) fn raster_line<const V: usize, FS: FragmentShader<V>>(
    tile: &mut TileMut,
    r: &TileRect,
    line: &Line<V>,
    state: &RasterState,
    fs: &FS,
    flat_mask: u64,
) {
    let Some((x0, y0, x1, y1)) = r.clip(line.bbox) else { return };
    let (m_lo, m_hi) = if line.x_major { (x0, x1) } else { (y0, y1) };
    let color_needed = tile.color.is_some() && state.color_mask.iter().any(|&m| m);
    let (a, b) = (&line.a, &line.b);
    line.for_each_pixel(m_lo, m_hi, |x, y, t| {
        if x < x0 || x >= x1 || y < y0 || y >= y1 {
            return;
        }
        let zf = a.z + t * (b.z - a.z) + line.z_offset;
        let z = super::scan::clamp_depth(zf);
        let i = r.local(x, y);
        let iw = a.inv_w + t * (b.inv_w - a.inv_w);
        let mut var = [0f32; V];
        for k in 0..V {
            var[k] = if flat_mask & (1 << k) != 0 {
                line.flat[k]
            } else {
                ((a.var_w[k] + t * (b.var_w[k] - a.var_w[k])) / iw) as f32
            };
        }
        let early = !FS::DISCARDS;
        if early && (!tile.depth_stencil(i, state, line.front, z) || !color_needed) {
            return;
        }
        let quad = [var; 4];
        let frag = Fragment {
            frag_coord: [x as f32 + 0.5, y as f32 + 0.5, z, iw as f32],
            front_facing: line.front,
            varyings: var,
            quad: &quad,
            lane: 0,
        };
        let Some(c) = fs.shade(&frag) else { return };
        if !early && !tile.depth_stencil(i, state, line.front, z) {
            return;
        }
        if let Some(col) = tile.color.as_deref_mut() {
            write_color(&mut col[i], c, state.color_mask);
        }
    });
}
