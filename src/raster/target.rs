//! Render targets: an RGBA colour buffer (f32 while shading), a 32-bit float depth buffer with
//! GL_DEPTH_COMPONENT32F semantics, and an 8-bit stencil buffer (docs/raster.md §Targets).
//!
//! Storage is tile-major: the target is cut into TILE×TILE squares, each stored contiguously,
//! so that the binned rasterizer can hand every tile to one thread as a disjoint `&mut` slice
//! (llvmpipe's determinism by ownership). Read-back converts to GL's linear, bottom-left-origin
//! order (glReadPixels), and PNG output writes the top row first.

/// Tile edge in pixels.
pub const TILE: usize = 64;
pub const TILE_PIXELS: usize = TILE * TILE;

/// Which buffers a target has.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Attachments {
    pub color: bool,
    pub depth: bool,
    pub stencil: bool,
}

impl Attachments {
    pub const ALL: Attachments = Attachments { color: true, depth: true, stencil: true };
    pub const COLOR_DEPTH: Attachments = Attachments { color: true, depth: true, stencil: false };
    pub const DEPTH: Attachments = Attachments { color: false, depth: true, stencil: false };
    pub const STENCIL: Attachments = Attachments { color: false, depth: false, stencil: true };
}

/// The largest target edge accepted (GL_MAX_RENDERBUFFER_SIZE on current desktop GPUs).
pub const MAX_SIZE: usize = 16384;

/// A framebuffer. Pixel (x, y) has GL window coordinates: x to the right, y *up*, (0, 0) the
/// bottom-left pixel, its centre at (0.5, 0.5).
#[derive(Clone, Debug)]
pub struct Framebuffer {
    pub width: usize,
    pub height: usize,
    pub tiles_x: usize,
    pub tiles_y: usize,
    /// Tile-major storage. Code that writes these directly (tests) must first call
    /// `resolve_clears` (a tile may still await its clear) and afterwards `touch_all`, so that
    /// the next clear does not skip what it wrote.
    pub(crate) color: Vec<[f32; 4]>,
    pub(crate) depth: Vec<f32>,
    pub(crate) stencil: Vec<u8>,
    pub attachments: Attachments,
    /// What each attachment was last cleared to (colour, depth, stencil value bits), if its
    /// tiles not marked in `dirty` still hold that value.
    pub(crate) cleared: [Option<u128>; 3],
    /// Per tile: bit a set when attachment a (0 colour, 1 depth, 2 stencil) may have been
    /// written since its last clear. A clear to the value an attachment already holds fills
    /// only these tiles (the shadow map's untouched border, the image's background).
    pub(crate) dirty: Vec<u8>,
    /// Per tile: bit a set when attachment a holds its `cleared` value in every pixel but the
    /// storage has not been filled yet. Clears are deferred so that a tile is filled by the
    /// thread that rasterizes it, just before its first primitive (the fill then leaves the
    /// tile in that core's cache instead of streaming the whole target through memory once
    /// more), and tiles no primitive reaches are never filled; read-back gives such a tile's
    /// clear value, and a texture made of the target is filled first.
    pending: Vec<u8>,
}

/// Why a target cannot be made.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SizeError(pub String);

impl std::fmt::Display for SizeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}
impl std::error::Error for SizeError {}

impl Framebuffer {
    /// A target cleared to colour 0, depth 1, stencil 0 (GL's initial clear values).
    pub fn new(width: usize, height: usize, attachments: Attachments) -> Result<Framebuffer, SizeError> {
        if width == 0 || height == 0 || width > MAX_SIZE || height > MAX_SIZE {
            return Err(SizeError(format!("render target {width}×{height} is outside 1..={MAX_SIZE} on each side")));
        }
        let tiles_x = width.div_ceil(TILE);
        let tiles_y = height.div_ceil(TILE);
        let n = tiles_x * tiles_y * TILE_PIXELS;
        Ok(Framebuffer {
            width,
            height,
            tiles_x,
            tiles_y,
            // (In huge pages where the kernel gives them: `arena::zeroed_vec`, `filled_vec`.)
            color: if attachments.color { super::arena::zeroed_vec(n) } else { vec![] },
            depth: if attachments.depth { super::arena::filled_vec(n, 1.0) } else { vec![] },
            stencil: if attachments.stencil { super::arena::zeroed_vec(n) } else { vec![] },
            attachments,
            cleared: [Some(color_bits([0.0; 4])), Some(1f32.to_bits() as u128), Some(0)],
            dirty: vec![0; tiles_x * tiles_y],
            pending: vec![0; tiles_x * tiles_y],
        })
    }

    /// A depth-only target over existing storage and clear bookkeeping (a shadow-map texture's,
    /// handed back: `Texture::into_depth_attachment`), nothing pending.
    pub(crate) fn from_depth_storage(
        width: usize,
        height: usize,
        tiles_x: usize,
        depth: Vec<f32>,
        cleared: [Option<u128>; 3],
        dirty: Vec<u8>,
    ) -> Framebuffer {
        let tiles_y = height.div_ceil(TILE);
        let pending = vec![0; dirty.len()];
        Framebuffer {
            width,
            height,
            tiles_x,
            tiles_y,
            color: vec![],
            depth,
            stencil: vec![],
            attachments: Attachments::DEPTH,
            cleared,
            dirty,
            pending,
        }
    }

    /// The storage index of pixel (x, y).
    #[inline]
    pub fn index(&self, x: usize, y: usize) -> usize {
        let (tx, ty) = (x / TILE, y / TILE);
        (ty * self.tiles_x + tx) * TILE_PIXELS + (y % TILE) * TILE + (x % TILE)
    }

    pub fn clear_color(&mut self, c: [f32; 4]) {
        self.clear(0, color_bits(c));
    }

    /// glClearDepth: the value is clamped to [0, 1] as GL does.
    pub fn clear_depth(&mut self, d: f32) {
        let d = if d.is_nan() { 0.0 } else { d.clamp(0.0, 1.0) };
        self.clear(1, d.to_bits() as u128);
    }

    pub fn clear_stencil(&mut self, s: u8) {
        self.clear(2, s as u128);
    }

    /// A clear of attachment `a` to the value with `bits`: every tile that may differ from it
    /// is marked pending (filled when a draw first reaches it, or on `resolve_clears`); a clear
    /// to the value the attachment already holds leaves its untouched tiles alone.
    fn clear(&mut self, a: usize, bits: u128) {
        let bit = 1u8 << a;
        let same = self.cleared[a] == Some(bits);
        for (d, p) in self.dirty.iter_mut().zip(&mut self.pending) {
            if !same || *d & bit != 0 {
                *p |= bit;
            }
            *d &= !bit;
        }
        self.cleared[a] = Some(bits);
    }

    /// Fills every pending tile with its clear value (before the storage is used directly).
    pub(crate) fn resolve_clears(&mut self) {
        let values = self.clear_values();
        fill_pending(&mut self.color, &self.pending, 0, values.0);
        fill_pending(&mut self.depth, &self.pending, 1, values.1);
        fill_pending(&mut self.stencil, &self.pending, 2, values.2);
        self.pending.fill(0);
    }

    /// The values the attachments were last cleared to.
    fn clear_values(&self) -> ([f32; 4], f32, u8) {
        let c = self.cleared[0].unwrap_or(0);
        let color = [0, 1, 2, 3].map(|k| f32::from_bits((c >> (32 * k)) as u32));
        (color, f32::from_bits(self.cleared[1].unwrap_or(0) as u32), self.cleared[2].unwrap_or(0) as u8)
    }

    /// Marks every tile of every attachment as possibly written (after direct writes, which
    /// only the crate's tests make).
    #[cfg(test)]
    pub(crate) fn touch_all(&mut self) {
        debug_assert!(self.pending.iter().all(|&p| p == 0), "direct writes need resolve_clears first");
        self.dirty.fill(0b111);
    }

    /// Marks tile t of every attachment as possibly written (after direct writes).
    #[cfg(test)]
    pub(crate) fn touch(&mut self, t: usize) {
        debug_assert!(self.pending[t] == 0, "direct writes need resolve_clears first");
        self.dirty[t] = 0b111;
    }

    /// Whether pixel storage index i lies in a tile whose attachment a awaits its clear.
    #[inline]
    fn is_pending(&self, i: usize, a: usize) -> bool {
        self.pending[i / TILE_PIXELS] & (1 << a) != 0
    }

    pub fn color_at(&self, x: usize, y: usize) -> [f32; 4] {
        let i = self.index(x, y);
        if self.is_pending(i, 0) { self.clear_values().0 } else { self.color[i] }
    }

    pub fn depth_at(&self, x: usize, y: usize) -> f32 {
        let i = self.index(x, y);
        if self.is_pending(i, 1) { self.clear_values().1 } else { self.depth[i] }
    }

    pub fn stencil_at(&self, x: usize, y: usize) -> u8 {
        let i = self.index(x, y);
        if self.is_pending(i, 2) { self.clear_values().2 } else { self.stencil[i] }
    }

    /// glReadPixels of the colour buffer as floats: rows bottom to top.
    pub fn read_color(&self) -> Vec<[f32; 4]> {
        self.linear(&self.color, 0, self.clear_values().0)
    }

    /// glReadPixels(GL_RGBA, GL_UNSIGNED_BYTE): each channel by GL's unorm rule
    /// round(clamp(c, 0, 1)·255), ties to even; NaN reads as 0. Rows bottom to top.
    pub fn read_rgba8(&self) -> Vec<[u8; 4]> {
        self.read_color().iter().map(|p| p.map(unorm8)).collect()
    }

    /// glReadPixels(GL_DEPTH_COMPONENT, GL_FLOAT), rows bottom to top.
    pub fn read_depth(&self) -> Vec<f32> {
        self.linear(&self.depth, 1, self.clear_values().1)
    }

    /// glReadPixels(GL_STENCIL_INDEX, GL_UNSIGNED_BYTE), rows bottom to top.
    pub fn read_stencil(&self) -> Vec<u8> {
        self.linear(&self.stencil, 2, self.clear_values().2)
    }

    /// Tiled storage of attachment a to rows, bottom to top, one tile row's run of up to TILE
    /// pixels at a time (`cleared` for a tile still awaiting its clear).
    fn linear<T: Copy>(&self, buf: &[T], a: usize, cleared: T) -> Vec<T> {
        let mut out = Vec::with_capacity(self.width * self.height);
        for y in 0..self.height {
            for tx in 0..self.tiles_x {
                let start = self.index(tx * TILE, y);
                let run = TILE.min(self.width - tx * TILE);
                if self.is_pending(start, a) {
                    out.extend(std::iter::repeat_n(cleared, run));
                } else {
                    out.extend_from_slice(&buf[start..start + run]);
                }
            }
        }
        out
    }

    /// Disjoint per-tile views for a draw reaching the tiles t with `reached[t]`: those are
    /// marked written, and each takes its pending clears along, to fill before its first
    /// primitive (`TileMut::open`); the others keep theirs.
    pub(crate) fn tiles_for_draw(&mut self, reached: &[bool]) -> Vec<TileMut<'_>> {
        let ntiles = self.tiles_x * self.tiles_y;
        let values = self.clear_values();
        let mut fill = vec![0u8; ntiles];
        for t in 0..ntiles {
            if reached[t] {
                fill[t] = std::mem::take(&mut self.pending[t]);
                self.dirty[t] = 0b111;
            }
        }
        let mut color = split_chunks(&mut self.color, ntiles);
        let mut depth = split_chunks(&mut self.depth, ntiles);
        let mut stencil = split_chunks(&mut self.stencil, ntiles);
        let mut out = Vec::with_capacity(ntiles);
        for t in (0..ntiles).rev() {
            out.push(TileMut {
                tx: t % self.tiles_x,
                ty: t / self.tiles_x,
                color: color.pop().flatten(),
                depth: depth.pop().flatten(),
                stencil: stencil.pop().flatten(),
                fill: fill[t],
                values,
            });
        }
        out.reverse();
        out
    }
}

/// One pixel's attachments, as the specification engine writes them.
pub(crate) struct PixelMut<'a> {
    pub color: Option<&'a mut [f32; 4]>,
    pub depth: Option<&'a mut f32>,
    pub stencil: Option<&'a mut u8>,
}

impl Framebuffer {
    /// Pixel (x, y)'s attachments, its tile marked as written. The target's pending clears
    /// must have been resolved (`resolve_clears`).
    #[inline]
    pub(crate) fn pixel_mut(&mut self, x: usize, y: usize) -> PixelMut<'_> {
        let i = self.index(x, y);
        debug_assert!(self.pending[i / TILE_PIXELS] == 0, "a pixel written before its tile's clear");
        self.dirty[i / TILE_PIXELS] = 0b111;
        PixelMut { color: self.color.get_mut(i), depth: self.depth.get_mut(i), stencil: self.stencil.get_mut(i) }
    }
}

fn color_bits(c: [f32; 4]) -> u128 {
    c.iter().enumerate().fold(0, |acc, (k, v)| acc | (v.to_bits() as u128) << (32 * k))
}

/// Fills the tiles of `buf` whose `pending` entry has bit a with `v` (a run of tiles per task
/// for large buffers: every element gets the same constant, so threads cannot change it).
fn fill_pending<T: Copy + Send + Sync>(buf: &mut [T], pending: &[u8], a: usize, v: T) {
    use rayon::prelude::*;
    let owed = |p: &u8| *p & (1 << a) != 0;
    if buf.len() >= 1 << 18 && rayon::current_num_threads() > 1 {
        buf.par_chunks_mut(TILE_PIXELS).zip(pending.par_iter()).filter(|(_, p)| owed(p)).for_each(|(c, _)| c.fill(v));
    } else {
        buf.chunks_mut(TILE_PIXELS).zip(pending).filter(|(_, p)| owed(p)).for_each(|(c, _)| c.fill(v));
    }
}

fn split_chunks<T>(buf: &mut [T], ntiles: usize) -> Vec<Option<&mut [T]>> {
    if buf.is_empty() { (0..ntiles).map(|_| None).collect() } else { buf.chunks_mut(TILE_PIXELS).map(Some).collect() }
}

/// One tile's buffers, owned by one thread while a draw runs.
pub(crate) struct TileMut<'a> {
    pub tx: usize,
    pub ty: usize,
    pub color: Option<&'a mut [[f32; 4]]>,
    pub depth: Option<&'a mut [f32]>,
    pub stencil: Option<&'a mut [u8]>,
    /// Attachments (bit a) still to be filled with their clear value before the first write.
    fill: u8,
    values: ([f32; 4], f32, u8),
}

impl TileMut<'_> {
    /// Fills the attachments whose clear this tile still owes (before its first primitive).
    #[inline]
    pub fn open(&mut self) {
        if self.fill == 0 {
            return;
        }
        if self.fill & 1 != 0
            && let Some(c) = self.color.as_deref_mut()
        {
            c.fill(self.values.0);
        }
        if self.fill & 2 != 0
            && let Some(d) = self.depth.as_deref_mut()
        {
            d.fill(self.values.1);
        }
        if self.fill & 4 != 0
            && let Some(s) = self.stencil.as_deref_mut()
        {
            s.fill(self.values.2);
        }
        self.fill = 0;
    }

    /// The per-fragment depth and stencil operations on pixel `i` of this tile.
    #[inline(always)]
    pub fn depth_stencil(&mut self, i: usize, state: &super::state::RasterState, front: bool, z: f32) -> bool {
        let d = self.depth.as_deref_mut().map(|d| &mut d[i]);
        let s = self.stencil.as_deref_mut().map(|s| &mut s[i]);
        super::fast::fragment::depth_stencil(state, front, z, d, s)
    }
}

/// GL's unorm conversion to 8 bits.
#[inline]
pub fn unorm8(c: f32) -> u8 {
    if c.is_nan() {
        return 0;
    }
    // x + 2^23 − 2^23 is x rounded half to even for 0 ≤ x ≤ 255 (the sum's ulp is 1): the
    // same value as `round_ties_even`, without its libm call on x86-64 lacking SSE4.1.
    const M: f32 = 8_388_608.0;
    ((c.clamp(0.0, 1.0) * 255.0 + M) - M) as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unorm_rule() {
        assert_eq!(unorm8(0.0), 0);
        assert_eq!(unorm8(1.0), 255);
        assert_eq!(unorm8(2.0), 255);
        assert_eq!(unorm8(-1.0), 0);
        assert_eq!(unorm8(f32::NAN), 0);
        assert_eq!(unorm8(0.5), 128); // 127.5 ties to even
        // Every f32 in [0, 1] near a tie or a boundary, against the library's rounding.
        let mut x = 0.0f32;
        while x <= 1.0 {
            assert_eq!(unorm8(x), (x * 255.0).round_ties_even() as u8, "{x}");
            x = f32::from_bits(x.to_bits() + if x < 1e-3 { 1 << 16 } else { 97 });
        }
        assert_eq!(unorm8(1.5 / 255.0), 2);
        assert_eq!(unorm8(0.5 / 255.0), 0);
    }

    #[test]
    fn clears_refill_what_was_written_and_only_skip_what_holds_the_value() {
        let mut fb = Framebuffer::new(200, 130, Attachments::ALL).unwrap();
        let t = fb.index(150, 100) / TILE_PIXELS;
        fb.depth[t * TILE_PIXELS + 5] = 0.25;
        fb.color[t * TILE_PIXELS + 5] = [1.0; 4];
        fb.touch(t);
        fb.clear_depth(1.0); // same value: only the written tile is refilled
        assert_eq!(fb.pending.iter().filter(|&&p| p != 0).count(), 1);
        assert!(fb.read_depth().iter().all(|&d| d == 1.0));
        assert_eq!(fb.dirty[t], 0b101);
        fb.resolve_clears();
        assert!(fb.depth.iter().all(|&d| d == 1.0));
        fb.clear_depth(0.5); // another value: everything
        assert!(fb.pending.iter().all(|&p| p == 0b010));
        assert!(fb.read_depth().iter().all(|&d| d == 0.5) && fb.depth_at(3, 4) == 0.5);
        fb.clear_color([0.0; 4]);
        assert!(fb.read_color().iter().all(|&c| c == [0.0; 4]));
        fb.clear_color([0.2, 0.3, 0.4, 1.0]);
        assert!(fb.read_color().iter().all(|&c| c == [0.2, 0.3, 0.4, 1.0]));
        assert_eq!(fb.color_at(199, 129), [0.2, 0.3, 0.4, 1.0]);
        // -0.0 and 0.0 are different clear values (the bits are compared, not the numbers).
        fb.clear_depth(0.0);
        fb.clear_depth(-0.0);
        assert!(fb.read_depth().iter().all(|&d| d.to_bits() == (-0.0f32).to_bits()));
        fb.resolve_clears();
        assert!(fb.depth.iter().all(|&d| d.to_bits() == (-0.0f32).to_bits()));
        assert!(fb.color.iter().all(|&c| c == [0.2, 0.3, 0.4, 1.0]));
        fb.stencil[3] = 9;
        fb.touch_all();
        fb.clear_stencil(0);
        assert_eq!(fb.stencil_at(3, 0), 0);
        fb.resolve_clears();
        assert!(fb.stencil.iter().all(|&s| s == 0));
    }

    /// A deferred clear is owed by the tiles a draw reaches (filled before their first
    /// primitive) and kept by the others: a draw into part of a cleared target reads back as
    /// the clear everywhere it did not write, the reached tiles filled and the rest untouched
    /// in storage.
    #[test]
    fn deferred_clears_fill_the_tiles_a_draw_reaches() {
        use crate::raster::{CompareFunc, Exec, NoColor, RasterState, Topology, VertexShader, VsOut};
        struct Pass;
        impl VertexShader<0> for Pass {
            type Vertex = [f32; 4];
            fn shade(&self, v: &[f32; 4]) -> VsOut<0> {
                VsOut { position: *v, varyings: [] }
            }
        }
        let (w, h) = (300, 200);
        let mut fb = Framebuffer::new(w, h, Attachments::DEPTH).unwrap();
        fb.resolve_clears();
        fb.depth.fill(7.0); // storage garbage a clear must hide
        fb.touch_all();
        fb.clear_depth(0.75);
        // A small triangle in the lower-left tile only, in front (z = 0.5 → depth 0.75·…).
        let v = [[-0.95f32, -0.95, 0.0, 1.0], [-0.7, -0.95, 0.0, 1.0], [-0.95, -0.7, 0.0, 1.0]];
        let st = RasterState::new(w, h).with_depth(CompareFunc::Less, true);
        crate::raster::draw(&mut fb, &st, &Pass, &NoColor, &v, &[0, 1, 2], Topology::Triangles, Exec::Serial).unwrap();
        assert_eq!(fb.pending[0], 0, "the reached tile was filled");
        assert!(fb.pending[1..].iter().all(|&p| p == 0b010), "the others still owe the clear");
        assert!(fb.depth[TILE_PIXELS..].iter().all(|&d| d == 7.0));
        let read = fb.read_depth();
        assert_eq!(read.iter().filter(|&&d| d == 0.5).count(), read.iter().filter(|&&d| d != 0.75).count());
        assert!(read.contains(&0.5) && read.iter().all(|&d| d == 0.5 || d == 0.75));
        assert!(fb.depth[..TILE_PIXELS].iter().all(|&d| d == 0.5 || d == 0.75));
    }

    #[test]
    fn absurd_sizes_are_errors() {
        assert!(Framebuffer::new(0, 10, Attachments::ALL).is_err());
        assert!(Framebuffer::new(100_000, 10, Attachments::ALL).is_err());
        assert!(Framebuffer::new(1, 1, Attachments::ALL).is_ok());
    }
}
