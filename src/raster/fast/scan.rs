//! Scan conversion of one triangle inside one tile (docs/engine.md): rows in pairs,
//! each row's covered span from the edge functions (never a per-pixel test over the bounding
//! box), fragments grouped into 2×2 quads aligned to even window coordinates, perspective-
//! correct varyings for every lane (helpers included), and the per-fragment operations.
//!
//! Three paths give the same bytes and differ only in work skipped: no colour to write and no
//! discard → no shading at all (depth/stencil spans); no discard → early depth/stencil, then
//! shading of the survivors; discard → shading first, tests after.

use super::fragment::write_color;
use super::isa::Isa;
use super::setup::{MASK_COLUMNS, MASK_ROWS, Plane, PlaneSource, Tri, TriGeom, TriRecord, origin_of, set_flat_planes};
use crate::raster::lanes::{F32x4, Mask4};
use crate::raster::shader::{FragmentShader, Interpolant, Quad, VaryingMasks};
use crate::raster::state::RasterState;
use crate::raster::target::{TILE, TILE_PIXELS, TileMut};

/// Window depth at a pixel centre offset (rx, ry) from the triangle's origin, clamped to the
/// depth range [0, 1] (only polygon offset or rounding can leave it) and stored as f32.
#[inline]
pub fn depth_at(z: &Plane, rx: f64, ry: f64) -> f32 {
    clamp_depth(z.at(rx, ry))
}

/// A depth clamped to [0, 1] as f32, NaN (and −0) to +0: written as two selects, the form
/// maxpd/minpd compute, so every path — one fragment, a quad, a vectorised depth-only row —
/// gives the same bits on every machine (f64::max/min may return either zero for ±0).
#[inline(always)]
pub fn clamp_depth(v: f64) -> f32 {
    let v = if v > 0.0 { v } else { 0.0 };
    (if v < 1.0 { v } else { 1.0 }) as f32
}

#[derive(Clone, Copy)]
pub(crate) struct TileRect {
    pub x0: i64,
    pub y0: i64,
    pub x1: i64,
    pub y1: i64,
}

impl TileRect {
    pub fn of(tile: &TileMut, width: usize, height: usize) -> TileRect {
        let x0 = (tile.tx * TILE) as i64;
        let y0 = (tile.ty * TILE) as i64;
        TileRect { x0, y0, x1: (x0 + TILE as i64).min(width as i64), y1: (y0 + TILE as i64).min(height as i64) }
    }

    /// A primitive's pixel box [x0, y0, x1, y1) within this tile, or None when they miss.
    #[inline]
    pub fn clip(&self, bbox: [i64; 4]) -> Option<(i64, i64, i64, i64)> {
        let (x0, y0, x1, y1) = (bbox[0].max(self.x0), bbox[1].max(self.y0), bbox[2].min(self.x1), bbox[3].min(self.y1));
        (x0 < x1 && y0 < y1).then_some((x0, y0, x1, y1))
    }

    #[inline]
    pub fn local(&self, x: i64, y: i64) -> usize {
        ((y - self.y0) as usize) * TILE + (x - self.x0) as usize
    }
}

/// The spans of rows y0..y1 of a triangle in one tile, taken in order: walked (`SpanWalker`:
/// two divisions per edge, then integer steps) when the triangle has many rows here, each
/// row's `Tri::span` (exact end tests, rarely a division) when it has few — the walker's set-up
/// costs more than a few rows of `span`. Both give the same spans (tested).
enum Rows {
    Walk(super::setup::SpanWalker),
    Each(super::setup::RowSpans),
    Mask(super::setup::MaskRows),
}

/// Rows from which walking pays for its set-up.
const WALK_MIN_ROWS: i64 = 8;

impl Rows {
    #[inline(always)]
    fn new<const AVX2: bool>(tri: &TriGeom, y0: i64, y1: i64, x0: i64, x1: i64) -> Rows {
        if y1 - y0 >= WALK_MIN_ROWS {
            Rows::Walk(tri.spans_from(y0, x0, x1))
        } else if let Some(m) = tri.mask_rows_for::<AVX2>(y0, y1 - y0, x0, x1) {
            Rows::Mask(m)
        } else {
            Rows::Each(tri.row_spans(y0, x0, x1))
        }
    }

    /// The next row's span (rows y0, y0 + 1, … in turn).
    #[inline(always)]
    fn next(&mut self, tri: &TriGeom) -> (i64, i64) {
        match self {
            Rows::Walk(w) => w.next_row(),
            Rows::Each(e) => e.next_row(tri),
            Rows::Mask(m) => m.next_row(),
        }
    }

    /// The next row's covered pixels as bits of the 64 columns from `tile_x0` (bit c: column
    /// tile_x0 + c), the row's span inside the tile: a small triangle's mask as it is, shifted
    /// into place; a span as its run of ones.
    #[inline(always)]
    fn next_bits(&mut self, tri: &TriGeom, tile_x0: i64) -> u64 {
        const _: () = assert!(TILE == 64);
        if let Rows::Mask(m) = self {
            let (row, xlo) = m.next_bits_at();
            return (row as u64) << (xlo - tile_x0);
        }
        let (lo, hi) = self.next(tri);
        // (n = 0 gives no bits whatever the shift; n = 64 is a whole tile row.)
        let n = (hi - lo).clamp(0, 64) as u32;
        let ones = if n == 64 { !0 } else { (1u64 << n) - 1 };
        ones.wrapping_shl((lo - tile_x0) as u32)
    }
}

/// A triangle's varying planes as the quad loop asks for them: a record's own (`&[Plane; V]`),
/// or computed at the first quad that survives the early tests (`LazyPlanes`).
pub(crate) trait VaryingPlanes<const V: usize> {
    fn get(&mut self) -> &[Plane; V];
}

impl<const V: usize> VaryingPlanes<V> for &[Plane; V] {
    #[inline(always)]
    fn get(&mut self) -> &[Plane; V] {
        self
    }
}

/// Planes computed when first needed, flat varyings then set from the provoking vertex — the
/// planes `setup_triangle` and `Tri::set_flat` give, so the same bits; a triangle wholly hidden
/// by the early depth test (a third of the car's) never computes them.
pub(crate) struct LazyPlanes<'a, const V: usize> {
    pub src: PlaneSource<'a, V>,
    pub flat_mask: u64,
    pub flat: &'a [f32; V],
    pub planes: Option<[Plane; V]>,
}

impl<const V: usize, P: VaryingPlanes<V>> VaryingPlanes<V> for &mut P {
    #[inline(always)]
    fn get(&mut self) -> &[Plane; V] {
        (**self).get()
    }
}

impl<const V: usize> VaryingPlanes<V> for LazyPlanes<'_, V> {
    #[inline(always)]
    fn get(&mut self) -> &[Plane; V] {
        if self.planes.is_none() {
            self.compute();
        }
        self.planes.as_ref().expect("just computed")
    }
}

impl<const V: usize> LazyPlanes<'_, V> {
    #[inline(never)]
    fn compute(&mut self) {
        let mut p = [Plane::default(); V];
        self.src.fill(&mut p);
        set_flat_planes(&mut p, self.flat_mask, self.flat);
        self.planes = Some(p);
    }
}

pub(crate) fn raster_triangle<const V: usize, FS: FragmentShader<V>>(
    isa: Isa,
    tile: &mut TileMut,
    r: &TileRect,
    tri: &Tri<V>,
    state: &RasterState,
    fs: &FS,
    masks: VaryingMasks,
) {
    raster_triangle_with(isa, tile, r, &tri.geom, &tri.var_w, state, fs, masks)
}

/// `raster_triangle` with the varying planes from `planes` (`tri.var_w` is not read), in the
/// instruction set `isa` proves available (the same bits either way: raster::isa).
#[inline(always)]
pub(crate) fn raster_triangle_with<const V: usize, FS: FragmentShader<V>>(
    isa: Isa,
    tile: &mut TileMut,
    r: &TileRect,
    tri: &TriGeom,
    planes: impl VaryingPlanes<V>,
    state: &RasterState,
    fs: &FS,
    masks: VaryingMasks,
) {
    #[cfg(target_arch = "x86_64")]
    if isa.is_avx512() {
        // SAFETY: an `Isa` says AVX-512 only where the CPU has it.
        unsafe { raster_triangle_avx512(tile, r, tri, planes, state, fs, masks) };
        return;
    }
    #[cfg(target_arch = "x86_64")]
    if isa.is_avx2() {
        // SAFETY: an `Isa` says AVX2 only where the CPU has it.
        unsafe { raster_triangle_avx2(tile, r, tri, planes, state, fs, masks) };
        return;
    }
    let _ = isa;
    raster_triangle_baseline(tile, r, tri, planes, state, fs, masks)
}

/// The compilations of `raster_triangle_body` that `raster_triangle_with` chooses from: one
/// per instruction set, the same source (raster::isa).
macro_rules! raster_triangle_for {
    ($avx2:literal, $(#[$attr:meta])* $name:ident) => {
        $(#[$attr])*
        fn $name<const V: usize, FS: FragmentShader<V>>(
            tile: &mut TileMut,
            r: &TileRect,
            tri: &TriGeom,
            planes: impl VaryingPlanes<V>,
            state: &RasterState,
            fs: &FS,
            masks: VaryingMasks,
        ) {
            raster_triangle_body::<V, FS, $avx2>(tile, r, tri, planes, state, fs, masks)
        }
    };
}

// Out of line: inlined into the tile loop, LLVM no longer vectorised the quads' plane
// evaluations (twice their instructions).
raster_triangle_for!(
    false,
    #[inline(never)]
    raster_triangle_baseline
);
raster_triangle_for!(
    true,
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,bmi1,bmi2,lzcnt,popcnt")]
    #[inline(never)]
    raster_triangle_avx2
);
raster_triangle_for!(
    true,
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,bmi1,bmi2,lzcnt,popcnt,avx512f,avx512vl,avx512bw,avx512dq,avx512cd")]
    #[inline(never)]
    raster_triangle_avx512
);

/// A lane-setup record (`TriRecord`) drawn straight into its tile when it is the common small
/// case — its box in the tile inside one block of 4×4 quads, the triangle at most
/// `BLOCK_EXTENT` across, and `block_quads`'s configuration: its coverage from the record's
/// vertices (`TriRecord::block_mask`), its quads by `block_quads`, as `raster_triangle_with`
/// draws them after expanding the record (`TriRecord::geom`), without the edge functions in
/// i64, their bounds and the state's other cases. False, having drawn nothing, when it is
/// not such a record: the caller then takes `raster_triangle_with`. The caller has found
/// that the configuration is `block_quads`'s (`block_quads_apply`, once a tile). Compiled
/// per instruction set, as `raster_triangle_with`.
#[inline(always)]
pub(crate) fn raster_small_record<const V: usize, FS: FragmentShader<V>>(
    isa: Isa,
    tile: &mut TileMut,
    r: &TileRect,
    rec: &TriRecord<V>,
    state: &RasterState,
    fs: &FS,
    masks: VaryingMasks,
) -> bool {
    #[cfg(target_arch = "x86_64")]
    if isa.is_avx512() {
        // SAFETY: an `Isa` says AVX-512 only where the CPU has it.
        return unsafe { small_record_avx512(tile, r, rec, state, fs, masks) };
    }
    #[cfg(target_arch = "x86_64")]
    if isa.is_avx2() {
        // SAFETY: an `Isa` says AVX2 only where the CPU has it.
        return unsafe { small_record_avx2(tile, r, rec, state, fs, masks) };
    }
    let _ = isa;
    small_record_baseline(tile, r, rec, state, fs, masks)
}

macro_rules! small_record_for {
    ($avx2:literal, $(#[$attr:meta])* $name:ident) => {
        $(#[$attr])*
        fn $name<const V: usize, FS: FragmentShader<V>>(
            tile: &mut TileMut,
            r: &TileRect,
            rec: &TriRecord<V>,
            state: &RasterState,
            fs: &FS,
            masks: VaryingMasks,
        ) -> bool {
            let Some(mut bufs) = QuadBuffers::borrow(tile) else { unreachable!("the caller checks the configuration") };
            small_record_body::<V, FS, $avx2>(&mut bufs, r, rec, state, fs, masks)
        }
    };
}

small_record_for!(
    false,
    #[inline(never)]
    small_record_baseline
);
small_record_for!(
    true,
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,bmi1,bmi2,lzcnt,popcnt")]
    #[inline(never)]
    small_record_avx2
);
small_record_for!(
    true,
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,bmi1,bmi2,lzcnt,popcnt,avx512f,avx512vl,avx512bw,avx512dq,avx512cd")]
    #[inline(never)]
    small_record_avx512
);

#[inline(always)]
pub(crate) fn small_record_body<const V: usize, FS: FragmentShader<V>, const AVX2: bool>(
    bufs: &mut QuadBuffers,
    r: &TileRect,
    rec: &TriRecord<V>,
    state: &RasterState,
    fs: &FS,
    masks: VaryingMasks,
) -> bool {
    // The box in this tile, and its block, as `raster_triangle_body` finds them.
    let bb = rec.bbox();
    let Some((x0, y0, x1, y1)) = r.clip([bb[0] as i64, bb[1] as i64, bb[2] as i64, bb[3] as i64]) else { return true };
    // (Rounded down to even in u32: the box's corners are pixels of the target, below 2^15.
    // In i64 the mask does not fit an instruction's immediate, and LLVM keeps it in a
    // register it has to free for it.)
    let even = |v: i64| (v as u32 & !1) as i64;
    let (xb, yb) = (even(x0), even(y0));
    if x1 - xb > MASK_COLUMNS || y1 - yb > MASK_ROWS {
        return false;
    }
    let Some(block) = rec.block_mask::<AVX2>(xb, yb, [x0, y0, x1, y1]) else { return false };
    let v = rec.xy[0];
    let tri =
        QuadSetup { origin: origin_of([v[0] as i64, v[1] as i64]), z: &rec.z, inv_w: &rec.inv_w, front: rec.front() };
    block_quads_for::<V, FS, AVX2>(bufs, r, tri, &mut &rec.var_w, fs, masks, &Block::of(xb, yb, block), state);
    true
}

#[inline(always)]
fn raster_triangle_body<const V: usize, FS: FragmentShader<V>, const AVX2: bool>(
    tile: &mut TileMut,
    r: &TileRect,
    tri: &TriGeom,
    mut planes: impl VaryingPlanes<V>,
    state: &RasterState,
    fs: &FS,
    masks: VaryingMasks,
) {
    let b = tri.bbox;
    let Some((x0, y0, x1, y1)) = r.clip([b[0] as i64, b[1] as i64, b[2] as i64, b[3] as i64]) else { return };
    let color_needed = tile.color.is_some() && state.color_mask.iter().any(|&m| m);
    let (ox, oy) = (tri.origin[0], tri.origin[1]);

    if !color_needed && !FS::DISCARDS {
        // Depth/stencil only: no shader runs, so quads are not needed.
        let depth_only = tile.depth.is_some() && state.depth_test && !(state.stencil_test && tile.stencil.is_some());
        if depth_only {
            let depth = tile.depth.as_deref_mut().expect("checked above");
            // A small triangle whose eight columns from x0 lie in the tile: its rows' masks
            // and a depth row of eight in lanes.
            if state.depth_write
                && y1 - y0 <= MASK_ROWS
                && x0 - r.x0 + MASK_COLUMNS <= TILE as i64
                && let Some(m) = tri.mask_rows_for::<AVX2>(y0, y1 - y0, x0, x1)
            {
                depth_block(depth, r, tri, m, x0, y0, y1, state.depth_func);
                return;
            }
            macro_rules! rows {
                ($test4:expr) => {
                    depth_rows::<AVX2>(depth, r, tri, x0, x1, y0, y1, state.depth_write, $test4)
                };
            }
            use crate::raster::state::CompareFunc as F;
            match state.depth_func {
                F::Never => {}
                F::Less => rows!(|z: F32x4, d: F32x4| z.lt(d)),
                F::Equal => rows!(|z: F32x4, d: F32x4| z.eq(d)),
                F::LessEqual => rows!(|z: F32x4, d: F32x4| z.le(d)),
                F::Greater => rows!(|z: F32x4, d: F32x4| d.lt(z)),
                F::NotEqual => rows!(|z: F32x4, d: F32x4| Mask4::from_bits(!z.eq(d).bits() & 0xf)),
                F::GreaterEqual => rows!(|z: F32x4, d: F32x4| d.le(z)),
                F::Always => rows!(|_: F32x4, _: F32x4| Mask4::from_bits(0xf)),
            }
            return;
        }
        let mut rows = Rows::new::<AVX2>(tri, y0, y1, x0, x1);
        for y in y0..y1 {
            let (lo, hi) = rows.next(tri);
            let ry = y as f64 + 0.5 - oy;
            for x in lo..hi {
                let i = r.local(x, y);
                let z = depth_at(&tri.z, x as f64 + 0.5 - ox, ry);
                tile.depth_stencil(i, state, tri.front, z);
            }
        }
        return;
    }

    // A triangle whose quads here lie in one block of 4×4 quads: its coverage as one mask
    // and one loop over its covered quads (a loop per row pair mispredicted its exit on
    // every pair of a small triangle).
    let (xb, yb) = (x0 & !1, y0 & !1);
    if let Some(cov) = tri.block_quads_for::<AVX2>([x0, y0, x1, y1]) {
        let blk = Block::of(xb, yb, cov);
        // The common configuration — early depth test alone, every colour channel written —
        // in a loop of its own, with the state's decisions made once (`block_quads`).
        if block_quads_apply::<V, FS>(tile, state) {
            let Some(mut bufs) = QuadBuffers::borrow(tile) else { unreachable!("the configuration has both buffers") };
            block_quads_for::<V, FS, AVX2>(&mut bufs, r, QuadSetup::of(tri), &mut planes, fs, masks, &blk, state);
            return;
        }
        let mut quads = blk.quads;
        while quads != 0 {
            let b = quads.trailing_zeros();
            quads &= quads - 1;
            let (covered, j, k) = blk.quad(b);
            let (xq, yq) = (xb + 2 * j as i64, yb + 2 * k as i64);
            shade_quad(tile, r, tri, &mut planes, state, fs, masks, xq, yq, covered);
        }
        return;
    }
    let mut walk = Rows::new::<AVX2>(tri, y0, y1, x0, x1);
    let mut yq = y0 & !1;
    while yq < y1 {
        // The pair's rows as bits of the tile's 64 columns (rows y0, y0 + 1, … in order, as
        // `Rows` takes them; a row outside the box has none): a quad's lane mask is then two
        // bits of each row, without a comparison per lane.
        let rows = [yq, yq + 1];
        let mut rows_bits = [0u64; 2];
        for (j, &y) in rows.iter().enumerate() {
            if y >= y0 && y < y1 {
                rows_bits[j] = walk.next_bits(tri, r.x0);
            }
        }
        // The pair's columns from the lowest covered (rounded down to a quad) to past the
        // highest; a quad in between without a covered lane returns at once.
        let cols = rows_bits[0] | rows_bits[1];
        if cols != 0 {
            let (lo, hi) = ((cols.trailing_zeros() & !1) as i64, 64 - cols.leading_zeros() as i64);
            let mut c = lo;
            while c < hi {
                // The quad's columns are bits c and c + 1 of its rows' masks.
                let covered = ((rows_bits[0] >> c) & 3) as u32 | (((rows_bits[1] >> c) & 3) as u32) << 2;
                shade_quad(tile, r, tri, &mut planes, state, fs, masks, r.x0 + c, yq, covered);
                c += 2;
            }
        }
        yq += 2;
    }
}

/// The depth-only inner loop: the same values as `depth_at` and `depth_stencil` (the plane is
/// evaluated as c + dx·rx + dy·ry in that order), four pixels at a time in `F32x4` lanes.
#[inline(always)]
fn depth_rows<const AVX2: bool>(
    depth: &mut [f32],
    r: &TileRect,
    tri: &TriGeom,
    x0: i64,
    x1: i64,
    y0: i64,
    y1: i64,
    write: bool,
    test4: impl Fn(F32x4, F32x4) -> Mask4,
) {
    // Without depth writes (and no stencil, which takes the other path) a depth-only
    // fragment changes nothing.
    if !write {
        return;
    }
    let (ox, oy) = (tri.origin[0], tri.origin[1]);
    let z = &tri.z;
    let mut rows = Rows::new::<AVX2>(tri, y0, y1, x0, x1);
    for y in y0..y1 {
        let (lo, hi) = rows.next(tri);
        if lo >= hi {
            continue;
        }
        // x + 0.5 − ox is exact in f64 (a multiple of 1/256 below 2^21), and so is adding a
        // whole k (|k| < 2^31) to it: rx below is the value `depth_at` computes for pixel
        // lo + k. Four pixels at a time in `F32x4` lanes, each group's depths read, selected and
        // written whole; the old depths pass through `F32x4::opaque`, or the select and its
        // store are a masked store (a loop of plain Rust, vectorised by LLVM, came out as
        // one, microcoded on AMD's Zen 2 and 3: benchmark (b) ran at 0.97 G pixels/s on two
        // threads there, and its tail of up to three pixels was one too).
        let dyry = z.dy * (y as f64 + 0.5 - oy);
        let (start, n) = (r.local(lo, y), (hi - lo) as usize);
        let rx0 = lo as f64 + 0.5 - ox;
        let zf = |k: i64| clamp_depth(z.c + z.dx * (rx0 + (k as i32) as f64) + dyry);
        let four = |depth: &mut [f32], at: usize, lanes: Mask4| {
            let k = at as i64 - start as i64;
            let zs = F32x4::new([zf(k), zf(k + 1), zf(k + 2), zf(k + 3)]);
            let q: &mut [f32; 4] = (&mut depth[at..at + 4]).try_into().expect("four depths");
            let d = F32x4::new(*q).opaque();
            *q = (test4(zs, d) & lanes).select(zs, d).to_array();
        };
        for g in 0..n / 4 {
            four(depth, start + 4 * g, Mask4::from_bits(0xf));
        }
        // The last one to three pixels: the four depths that end the tile's buffer there, or
        // begin there, with the lanes outside the row masked off (they get their own depth
        // back, a no-op: this thread owns the tile).
        if n % 4 != 0 {
            let (from, end) = (start + (n & !3), start + n);
            let at = from.min(depth.len() - 4);
            four(depth, at, Mask4::from_bits(((1u32 << (end - at)) - 1) & !((1u32 << (from - at)) - 1)));
        }
    }
}

/// `depth_rows` for a triangle of at most `MASK_ROWS` rows whose window of `MASK_COLUMNS`
/// columns from x0 lies in the tile: per row, the depth of all eight columns (the same
/// c + dx·rx + dy·ry, rx exact, as `depth_at`), the test in `F32x4` lanes (`CompareFunc::test4`)
/// and the row mask select what is written; a column outside the triangle gets its own depth
/// back (a no-op: this thread owns the tile).
#[inline(always)]
fn depth_block(
    depth: &mut [f32],
    r: &TileRect,
    tri: &TriGeom,
    mut m: super::setup::MaskRows,
    x0: i64,
    y0: i64,
    y1: i64,
    func: crate::raster::state::CompareFunc,
) {
    const N: usize = MASK_COLUMNS as usize;
    let (ox, oy) = (tri.origin[0], tri.origin[1]);
    let z = &tri.z;
    // x + 0.5 − ox and adding a whole j to it are exact (see `depth_rows`).
    let rx0 = x0 as f64 + 0.5 - ox;
    let rx: [f64; N] = std::array::from_fn(|j| rx0 + j as f64);
    for y in y0..y1 {
        let bits = m.next_bits();
        let dyry = z.dy * (y as f64 + 0.5 - oy);
        let mut zf = [0f32; N];
        for j in 0..N {
            zf[j] = clamp_depth(z.c + z.dx * rx[j] + dyry);
        }
        let start = r.local(x0, y);
        let row = &mut depth[start..start + N];
        for h in 0..N / 4 {
            let q = &mut row[4 * h..4 * h + 4];
            let d = F32x4::new([q[0], q[1], q[2], q[3]]);
            let zq = F32x4::new([zf[4 * h], zf[4 * h + 1], zf[4 * h + 2], zf[4 * h + 3]]);
            let pass = func.test4(zq, d) & (bits >> (4 * h)) & 0xf;
            q.copy_from_slice(&Mask4::from_bits(pass).select(zq, d).to_array());
        }
    }
}

/// What `block_quads` reads of a triangle's setup besides its varyings: its origin, its
/// depth and 1/w planes, its facing (a `TriGeom`'s, or a record's own).
#[derive(Clone, Copy)]
struct QuadSetup<'a> {
    origin: [f64; 2],
    z: &'a Plane,
    inv_w: &'a Plane,
    front: bool,
}

impl<'a> QuadSetup<'a> {
    #[inline(always)]
    fn of(t: &'a TriGeom) -> QuadSetup<'a> {
        QuadSetup { origin: t.origin, z: &t.z, inv_w: &t.inv_w, front: t.front }
    }
}

/// A tile's depth and colour buffers as arrays of `TILE_PIXELS`, for `block_quads` (whose
/// configuration has both): taken out of the tile for a tile's walk over its records
/// (`take`), so that their presence and lengths are checked once, not at every triangle, or borrowed
/// for one triangle (`borrow`). While taken, the tile has neither; `put_back` returns them.
pub(crate) struct QuadBuffers<'t> {
    depth: &'t mut [f32; TILE_PIXELS],
    color: &'t mut [[f32; 4]; TILE_PIXELS],
}

impl<'t> QuadBuffers<'t> {
    /// The tile's buffers, or None (the tile unchanged) when it lacks one.
    #[inline(always)]
    pub fn take(tile: &mut TileMut<'t>) -> Option<QuadBuffers<'t>> {
        if tile.depth.is_none() || tile.color.is_none() {
            return None;
        }
        let (Some(depth), Some(color)) = (tile.depth.take(), tile.color.take()) else { unreachable!("both checked") };
        Some(QuadBuffers::of(depth, color))
    }

    /// The tile's buffers borrowed, or None when it lacks one. (For one triangle: taking them
    /// out of the tile, and putting them back, in the scan loop's function made LLVM test the
    /// buffers again at every quad of its other paths.)
    #[inline(always)]
    pub fn borrow<'a>(tile: &'a mut TileMut<'_>) -> Option<QuadBuffers<'a>> {
        let (Some(depth), Some(color)) = (tile.depth.as_deref_mut(), tile.color.as_deref_mut()) else { return None };
        Some(QuadBuffers::of(depth, color))
    }

    /// A tile's two buffers as arrays.
    #[inline(always)]
    fn of<'a>(depth: &'a mut [f32], color: &'a mut [[f32; 4]]) -> QuadBuffers<'a> {
        let (Ok(depth), Ok(color)) =
            (<&mut [f32; TILE_PIXELS]>::try_from(depth), <&mut [[f32; 4]; TILE_PIXELS]>::try_from(color))
        else {
            unreachable!("a tile's buffers hold TILE_PIXELS pixels")
        };
        QuadBuffers { depth, color }
    }

    /// Returns the buffers to their tile.
    #[inline(always)]
    pub fn put_back(self, tile: &mut TileMut<'t>) {
        tile.depth = Some(self.depth);
        tile.color = Some(self.color);
    }
}

impl Block {
    /// The block of 4×4 quads from (xb, yb) (even) with coverage `cov` in quad order
    /// (`setup::quads_of_rows`: bits 4q … 4q + 3, the lanes of quad q = 4k + j).
    #[inline(always)]
    fn of(xb: i64, yb: i64, cov: u64) -> Block {
        // Bit 4q: quad q has a covered lane. Visited in increasing bit order: row pairs
        // upwards, each left to right, as the row loop visits them.
        let any = cov | cov >> 1;
        let quads = (any | any >> 2) & 0x1111_1111_1111_1111;
        Block { xb, yb, cov, quads }
    }

    /// Quad q's lanes (bit l: lane l) and its column and row in the block, from its bit
    /// b = 4q in `quads`.
    #[inline(always)]
    fn quad(&self, b: u32) -> (u32, usize, usize) {
        (((self.cov >> b) & 0xf) as u32, (b as usize >> 2) & 3, b as usize >> 4)
    }
}

/// Whether `block_quads` draws a block in this configuration: early depth test alone (no
/// stencil, no discard), a depth and a colour buffer, every colour channel written. (For
/// `raster_small_record` the tile decides it once: the state and the tile's buffers do not
/// change within a draw.)
#[inline(always)]
pub(crate) fn block_quads_apply<const V: usize, FS: FragmentShader<V>>(tile: &TileMut, state: &RasterState) -> bool {
    let stencil = state.stencil_test && tile.stencil.is_some();
    !FS::DISCARDS
        && state.depth_test
        && !stencil
        && tile.depth.is_some()
        && tile.color.is_some()
        && state.color_mask == [true; 4]
}

/// `block_quads` with the state's depth function and write mask (`block_quads_apply` holds).
#[inline(always)]
fn block_quads_for<const V: usize, FS: FragmentShader<V>, const AVX2: bool>(
    bufs: &mut QuadBuffers,
    r: &TileRect,
    tri: QuadSetup<'_>,
    planes: &mut impl VaryingPlanes<V>,
    fs: &FS,
    masks: VaryingMasks,
    blk: &Block,
    state: &RasterState,
) {
    let write = state.depth_write;
    // A triangle whose 1/w plane is the constant 1 (its vertices' w all 1: an orthographic
    // projection, or none) has w = 1 at every centre, exactly (`Plane::at`'s 1 + ±0 + ±0),
    // so each varying is its plane's value times 1: the same bits without the 1/w plane,
    // the division and the products (`block_quads`' `AFFINE`; `Plane::is_one`).
    let affine = tri.inv_w.is_one();
    macro_rules! quads {
        ($test:expr) => {
            if affine {
                block_quads::<V, FS, AVX2, true>(bufs, r, tri, planes, fs, masks, blk, write, $test)
            } else {
                block_quads::<V, FS, AVX2, false>(bufs, r, tri, planes, fs, masks, blk, write, $test)
            }
        };
    }
    use crate::raster::state::CompareFunc as F;
    match state.depth_func {
        // No fragment passes: nothing is written.
        F::Never => {}
        F::Less => quads!(|z: F32x4, d: F32x4| z.lt(d).bits()),
        F::Equal => quads!(|z: F32x4, d: F32x4| z.eq(d).bits()),
        F::LessEqual => quads!(|z: F32x4, d: F32x4| z.le(d).bits()),
        F::Greater => quads!(|z: F32x4, d: F32x4| d.lt(z).bits()),
        F::NotEqual => quads!(|z: F32x4, d: F32x4| !z.eq(d).bits() & 0xf),
        F::GreaterEqual => quads!(|z: F32x4, d: F32x4| d.le(z).bits()),
        F::Always => quads!(|_: F32x4, _: F32x4| 0xf),
    }
}

/// Masks over a quad's two rows of two pixels' eight channels, by its lanes (bit l: lane
/// l): the lower row's (lanes 0 and 1), then the upper's (2 and 3), each all ones over a
/// lane's channels where its bit is set. (Both rows' in one entry: one index for the two.)
const QUAD_MASKS: [[[u32; 8]; 2]; 16] = {
    let mut m = [[[0u32; 8]; 2]; 16];
    let mut lanes = 0;
    while lanes < 16 {
        let mut ch = 0;
        while ch < 16 {
            let (row, pixel) = (ch / 8, ch % 8 / 4);
            if lanes >> (2 * row + pixel) & 1 != 0 {
                m[lanes][row][ch % 8] = !0;
            }
            ch += 1;
        }
        lanes += 1;
    }
    m
};

/// Eight f32 as their bits.
trait MapBits {
    fn map_bits(&self) -> [u32; 8];
}

impl MapBits for [f32] {
    #[inline(always)]
    fn map_bits(&self) -> [u32; 8] {
        std::array::from_fn(|i| self[i].to_bits())
    }
}

/// Quad q = 4k + j of a block (`Block::quads`' bit 4q) as `block_quads` steps to it: its
/// columns and rows from the block's first quad as f64 (2j, 2k: exact) and its first pixel's
/// offset in the tile from the block's (2k·TILE + 2j). (32 bytes an entry: quad q's is at
/// 8 times its bit, an address the quad's bit makes without a multiply.)
#[derive(Clone, Copy)]
#[repr(C, align(32))]
struct QuadStep {
    dx: f64,
    dy: f64,
    at: u64,
}

static QUAD_STEPS: [QuadStep; 16] = {
    let mut t = [QuadStep { dx: 0.0, dy: 0.0, at: 0 }; 16];
    let mut q = 0;
    while q < 16 {
        let (j, k) = (q % 4, q / 4);
        t[q] = QuadStep { dx: (2 * j) as f64, dy: (2 * k) as f64, at: (2 * k * TILE + 2 * j) as u64 };
        q += 1;
    }
    t
};

/// A small triangle's quads in one block of 4×4 quads: bit 4q of `quads` (q = 4k + j) is
/// quad (j, k) from the block's lower-left pixel (xb, yb), bits 4q … 4q + 3 of `cov` its
/// lanes (`raster_triangle_body` and `small_record_body` make them). (In this order a quad's
/// lanes are one shift of one word; with the rows' masks as they come, two of two.)
struct Block {
    xb: i64,
    yb: i64,
    cov: u64,
    quads: u64,
}

/// `shade_quad` for every quad of `blk`, in the configuration where the depth test alone
/// decides (no stencil, no discard, a depth and a colour buffer, every channel written), with
/// the depth function as `test` (`CompareFunc::test4`'s for that function): what `shade_quad`
/// does, quad for quad, without deciding the state again at each one. `AFFINE`: the
/// triangle's 1/w plane is exactly the constant 1 (`block_quads_for`), so w = 1 at every
/// lane and the 1/w plane is not evaluated.
#[inline(always)]
fn block_quads<const V: usize, FS: FragmentShader<V>, const AVX2: bool, const AFFINE: bool>(
    bufs: &mut QuadBuffers,
    r: &TileRect,
    tri: QuadSetup<'_>,
    planes: &mut impl VaryingPlanes<V>,
    fs: &FS,
    masks: VaryingMasks,
    blk: &Block,
    write: bool,
    test: impl Fn(F32x4, F32x4) -> u32,
) {
    // The tile's buffers as arrays (`QuadBuffers`), and every quad's first pixel kept to the
    // places a quad's first pixel can have, an even row and an even column of the tile, by
    // masking the offset's bits (a no-op: a covered quad lies in the tile, at even
    // coordinates), so that the compiler sees each access in bounds and checks none (two
    // compare-and-branch pairs a quad, one more a shaded quad). (One `and`, cheaper than
    // bounding the offset by the last quad's with a `min`.)
    let QuadBuffers { depth, color } = bufs;
    // Even rows and even columns: the highest is the quad at (TILE − 2, TILE − 2), the last
    // one's first pixel, and its pixels end at TILE_PIXELS (so every masked offset's quad is in
    // bounds: what the compiler needs).
    const QUAD_PLACES: usize = (TILE - 2) * TILE + (TILE - 2);
    const _: () = assert!(TILE.is_power_of_two() && QUAD_PLACES + TILE + 2 == TILE_PIXELS);
    let (ox, oy) = (tri.origin[0], tri.origin[1]);
    const LANE_X: [f64; 4] = [0.5, 1.5, 0.5, 1.5];
    const LANE_Y: [f64; 4] = [0.5, 0.5, 1.5, 1.5];
    // The block's first quad's offsets and place; a quad's are 2j columns and 2k rows on.
    // ((x + 0.5) − ox and adding a whole 2j to it are exact, as in `depth_rows`: the same
    // values as the quad's own (x + 0.5) − ox.) The lanes' offsets are read from a static:
    // with the constants inline LLVM evaluates the planes in two-lane halves with shuffles
    // between, having seen that lanes 0 and 2, and 1 and 3, share a column.
    static LANES: [[f64; 4]; 2] = [LANE_X, LANE_Y];
    let [lane_x, lane_y] = &LANES;
    let rx0: [f64; 4] = std::array::from_fn(|l| blk.xb as f64 + lane_x[l] - ox);
    let ry0: [f64; 4] = std::array::from_fn(|l| blk.yb as f64 + lane_y[l] - oy);
    let block_at = r.local(blk.xb, blk.yb);
    // The planes as values: read through the record's references, each was loaded again at
    // every quad (the compiler could not tell that the tile's stores leave them unchanged).
    let (z_plane, w_plane) = (*tri.z, *tri.inv_w);
    let mut quads = blk.quads;
    while quads != 0 {
        let b = quads.trailing_zeros();
        quads &= quads - 1;
        let (covered, j, k) = blk.quad(b);
        let (xq, yq) = (blk.xb + 2 * j as i64, blk.yb + 2 * k as i64);
        // Each lane's centre offset from the origin, (x + 0.5) − ox, as `shade_quad` makes it,
        // from the block's: 2j and 2k, and the quad's place in the block, read by the quad's
        // bit from a static (`QUAD_STEPS`) rather than made from it. (Per quad, not from a
        // table made per triangle: read from the table, the planes' evaluations for a
        // shader reading many varyings were not vectorised.)
        let step = &QUAD_STEPS[(b >> 2) as usize & 15];
        let (fj, fk) = (step.dx, step.dy);
        let rx: &[f64; 4] = &std::array::from_fn(|l| rx0[l] + fj);
        let ry: &[f64; 4] = &std::array::from_fn(|l| ry0[l] + fk);
        let zp = z_plane.at4(rx, ry);
        let z = [clamp_depth(zp[0]), clamp_depth(zp[1]), clamp_depth(zp[2]), clamp_depth(zp[3])];
        let at = block_at + step.at as usize;
        debug_assert!(at == r.local(xq, yq) && at & !QUAD_PLACES == 0, "a covered quad lies in its tile");
        let base = at & QUAD_PLACES;
        let q = &mut depth[base..base + TILE + 2];
        let (zf, d) = (F32x4::new(z), F32x4::new([q[0], q[1], q[TILE], q[TILE + 1]]));
        let alive = test(zf, d) & covered;
        if alive == 0 {
            continue;
        }
        if write {
            let p = Mask4::from_bits(alive).select(zf, d).to_array();
            q[0] = p[0];
            q[1] = p[1];
            q[TILE] = p[2];
            q[TILE + 1] = p[3];
        }
        let (inv_w, w) = if AFFINE {
            ([1.0; 4], [1.0; 4])
        } else {
            let inv_w = w_plane.at4(rx, ry);
            (inv_w, [1.0 / inv_w[0], 1.0 / inv_w[1], 1.0 / inv_w[2], 1.0 / inv_w[3]])
        };
        let ip = Interpolant::new(planes.get(), *rx, *ry, w, masks);
        let quad = Quad::interpolated((xq, yq), &z, &inv_w, tri.front, ip);
        let lanes_alive = [alive & 1 != 0, alive & 2 != 0, alive & 4 != 0, alive & 8 != 0];
        let colors = fs.shade_quad(&quad, lanes_alive);
        let dst = &mut color[base..base + TILE + 2];
        const AT: [usize; 4] = [0, 1, TILE, TILE + 1];
        if let [Some(c0), Some(c1), Some(c2), Some(c3)] = colors {
            // `shade_quad`'s opaque writes: a lane that is not alive gets its own colour back.
            // Each row's two pixels at once, by bits: (new & m) | (old & !m), m all ones over
            // an alive pixel's channels (a select: every bit of either value is kept, NaNs too).
            let lane_masks = &QUAD_MASKS[alive as usize & 15];
            for (row, at, a, b) in [(0, 0, c0, c1), (1, TILE, c2, c3)] {
                let m = &lane_masks[row];
                #[cfg(all(target_arch = "x86_64", not(feature = "portable-lanes")))]
                if AVX2 {
                    let row: &mut [[f32; 4]; 2] = (&mut dst[at..at + 2]).try_into().expect("two pixels");
                    // SAFETY: `AVX2` is true only in code compiled for AVX2, which runs only
                    // where the CPU has it (raster::isa).
                    unsafe { blend_row_avx2(row, a, b, m) };
                    continue;
                }
                let new = [a, b].as_flattened().map_bits();
                let old = dst[at..at + 2].as_flattened().map_bits();
                let mut out = [0u32; 8];
                for i in 0..8 {
                    out[i] = (new[i] & m[i]) | (old[i] & !m[i]);
                }
                for i in 0..8 {
                    dst[at + i / 4][i % 4] = f32::from_bits(out[i]);
                }
            }
        } else {
            for l in 0..4 {
                if alive & (1 << l) != 0
                    && let Some(c) = colors[l]
                {
                    dst[AT[l]] = c;
                }
            }
        }
    }
}

/// `block_quads`' write of a row's two pixels, `a` and `b`, over `row`: each channel of the
/// new colour where its mask (`QUAD_MASKS`) is all ones, else the old, as one blend on the
/// mask's sign bit (the same bits as the bitwise select, and, and-not and or: a mask is all
/// ones or zero).
#[cfg(all(target_arch = "x86_64", not(feature = "portable-lanes")))]
#[target_feature(enable = "avx2,bmi1,bmi2,lzcnt,popcnt")]
#[inline]
unsafe fn blend_row_avx2(row: &mut [[f32; 4]; 2], a: [f32; 4], b: [f32; 4], m: &[u32; 8]) {
    use std::arch::x86_64::*;
    let p = row.as_mut_ptr() as *mut f32;
    // SAFETY: `a` and `b` are four f32 each, `row` eight and `m` eight u32, read and written
    // unaligned.
    unsafe {
        let new = _mm256_set_m128(_mm_loadu_ps(b.as_ptr()), _mm_loadu_ps(a.as_ptr()));
        let (mut old, mask) = (_mm256_loadu_ps(p), _mm256_loadu_ps(m.as_ptr() as *const f32));
        // The loaded row through an empty `asm!` (`F32x4::opaque`'s reason): without it LLVM
        // makes the blend and its store one masked store, microcoded on AMD's Zen 2 and 3
        // (docs/engine.md §Instruction sets).
        std::arch::asm!("/* {0} */", inout(ymm_reg) old, options(pure, nomem, nostack, preserves_flags));
        _mm256_storeu_ps(p, _mm256_blendv_ps(old, new, mask));
    }
}

#[inline(always)]
fn shade_quad<const V: usize, FS: FragmentShader<V>>(
    tile: &mut TileMut,
    r: &TileRect,
    tri: &TriGeom,
    planes: &mut impl VaryingPlanes<V>,
    state: &RasterState,
    fs: &FS,
    masks: VaryingMasks,
    xq: i64,
    yq: i64,
    covered: u32,
) {
    // Lane masks are bits of one integer (`covered`: bit l, lane l), not [bool; 4]: four
    // byte stores read back as one word stall store forwarding, which cost half of this
    // function on small triangles.
    if covered == 0 {
        return;
    }
    let (ox, oy) = (tri.origin[0], tri.origin[1]);
    // Each lane's centre offset from the origin: (x + 0.5) − ox with x the lane's column, as
    // `depth_at`'s callers compute it (x + 0.5 and x + 1.5 are exact in f64).
    let (fx, fy) = (xq as f64, yq as f64);
    const LANE_X: [f64; 4] = [0.5, 1.5, 0.5, 1.5];
    const LANE_Y: [f64; 4] = [0.5, 0.5, 1.5, 1.5];
    let rx: [f64; 4] = std::array::from_fn(|l| fx + LANE_X[l] - ox);
    let ry: [f64; 4] = std::array::from_fn(|l| fy + LANE_Y[l] - oy);
    // `depth_at` for every lane (helpers' values are never used).
    let zp = tri.z.at4(&rx, &ry);
    let z = [clamp_depth(zp[0]), clamp_depth(zp[1]), clamp_depth(zp[2]), clamp_depth(zp[3])];
    let mut alive = covered;
    // The lanes' places in the tile (a quad never straddles a tile: both are aligned to even
    // coordinates).
    let base = r.local(xq, yq);
    // (Lane l is at base + AT[l]: an array of the four places, built for every quad, was
    // stored to the stack on every quad though only the stencil and discard paths read it.)
    const AT: [usize; 4] = [0, 1, TILE, TILE + 1];
    if !FS::DISCARDS {
        let stencil = state.stencil_test && tile.stencil.is_some();
        match tile.depth.as_deref_mut() {
            // The depth test alone (`depth_stencil` without a stencil to test or update), for
            // the four lanes at once and without branches: every lane is tested, a lane that
            // fails or is not covered gets its own depth written back (a no-op: this thread
            // owns the tile).
            Some(depth) if state.depth_test && !stencil => {
                let q = &mut depth[base..base + TILE + 2];
                let d = F32x4::new([q[0], q[1], q[TILE], q[TILE + 1]]);
                alive &= state.depth_func.test4(F32x4::new(z), d);
                if state.depth_write && alive != 0 {
                    let p = Mask4::from_bits(alive).select(F32x4::new(z), d).to_array();
                    q[0] = p[0];
                    q[1] = p[1];
                    q[TILE] = p[2];
                    q[TILE + 1] = p[3];
                }
            }
            _ => {
                for l in 0..4 {
                    if alive & (1 << l) != 0 && !tile.depth_stencil(base + AT[l], state, tri.front, z[l]) {
                        alive &= !(1 << l);
                    }
                }
            }
        }
        if alive == 0 {
            return;
        }
    }
    // The varyings are interpolated when the shader reads them (`Quad::varying`), from w
    // at every lane (helpers too: they feed the derivatives).
    // (A 1/w plane that is exactly the constant 1 — every vertex's w 1 — has w = 1 at every
    // lane, exactly: `block_quads_for`'s `affine`, without the plane and the divisions.)
    let (inv_w, w) = if tri.inv_w.is_one() {
        ([1.0; 4], [1.0; 4])
    } else {
        let inv_w = tri.inv_w.at4(&rx, &ry);
        (inv_w, [1.0 / inv_w[0], 1.0 / inv_w[1], 1.0 / inv_w[2], 1.0 / inv_w[3]])
    };
    let q = Quad::interpolated((xq, yq), &z, &inv_w, tri.front, Interpolant::new(planes.get(), rx, ry, w, masks));
    // Shading is pure, so shading the quad before the (discarding) path's per-lane tests gives
    // what shading each lane just before its own test gives.
    let lanes_alive = [alive & 1 != 0, alive & 2 != 0, alive & 4 != 0, alive & 8 != 0];
    let colors = fs.shade_quad(&q, lanes_alive);
    if !FS::DISCARDS {
        // The tests are done: write the survivors into the quad's two rows of the tile (one
        // bounds check for the four lanes).
        if let Some(col) = tile.color.as_deref_mut() {
            let quad = &mut col[base..base + TILE + 2];
            let offsets = AT;
            let opaque = state.color_mask == [true; 4] && colors.iter().all(Option::is_some);
            if opaque && alive == 0xf {
                // A whole quad (most of a large triangle's): plain stores.
                for l in 0..4 {
                    quad[offsets[l]] = colors[l].unwrap_or([0.0; 4]);
                }
            } else if opaque {
                // Every lane is written, a dead one with the colour it holds (a no-op: this
                // thread owns the tile): a branch per lane on coverage mispredicted on every
                // partly covered quad.
                for l in 0..4 {
                    let keep = Mask4::from_bits((!alive >> l & 1) * 0xf);
                    let dst = &mut quad[offsets[l]];
                    let c = colors[l].unwrap_or(*dst);
                    *dst = keep.select(F32x4::new(*dst).opaque(), F32x4::new(c)).to_array();
                }
            } else {
                for l in 0..4 {
                    if alive & (1 << l) != 0
                        && let Some(c) = colors[l]
                    {
                        write_color(&mut quad[offsets[l]], c, state.color_mask);
                    }
                }
            }
        }
        return;
    }
    for l in 0..4 {
        if alive & (1 << l) == 0 {
            continue;
        }
        let Some(c) = colors[l] else { continue };
        let i = base + AT[l];
        if !tile.depth_stencil(i, state, tri.front, z[l]) {
            continue;
        }
        if let Some(col) = tile.color.as_deref_mut() {
            write_color(&mut col[i], c, state.color_mask);
        }
    }
}
