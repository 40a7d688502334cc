//! Lines in a tile (`raster::line`'s rule, for the tiles' walk).

use super::fragment::write_color;
use crate::raster::line::Line;
use crate::raster::shader::{Fragment, FragmentShader};
use crate::raster::state::RasterState;
use crate::raster::target::TileMut;

use super::scan::TileRect;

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
    line.for_each_pixel(m_lo, m_hi, |x, y, t| {
        if x < x0 || x >= x1 || y < y0 || y >= y1 {
            return;
        }
        let i = r.local(x, y);
        let (z, iw, var) = line.fragment(t, flat_mask);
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
