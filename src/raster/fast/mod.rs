//! The fast engine: the specification engine's rules (`raster::spec`, docs/raster.md) drawn
//! by a binned, tiled, multi-threaded pipeline with SIMD inner loops (docs/engine.md), to the
//! same bytes (`tests/raster_equivalence.rs`).
//!
//! draw = vertex shading → primitive assembly → homogeneous clipping (clip.rs) → divide,
//! viewport, snap, cull, setup (setup.rs) → binning into TILE×TILE tiles → per tile, the
//! primitives in submission order: spans, 2×2 quads, interpolation (scan.rs, line.rs) →
//! per-fragment operations (fragment.rs). A small triangle of shared vertices is set up in
//! each tile that draws it instead of in assembly (the same function on the same vertices:
//! docs/engine.md).
//!
//! Determinism by ownership (llvmpipe's): each tile is one thread's disjoint slice of the
//! target and sees its primitives in API order, so every pixel is written by one thread in
//! submission order, and the bytes are the same for any thread count. The serial and parallel
//! executions run the same per-tile code.

pub mod fragment;
pub mod isa;
pub(crate) mod line;
pub mod scan;
pub mod setup;
mod setup_lanes;

use rayon::prelude::*;

use crate::raster::clip::{self, ClipVert, clip_line, clip_triangle, finite_position, outcode, outcode_f32, to_clip};
use crate::raster::line::Line;
use crate::raster::shader::{FragmentShader, VaryingMasks, VertexShader, VsOut};
use crate::raster::state::{self, CullFace, FrontFace, RasterState, Viewport};
use crate::raster::target::{self, Framebuffer, TILE};
use crate::raster::{DrawStats, Exec, Topology};
use scan::TileRect;
use setup::{Tri, TriRecord, WinVert, area2, floor_div_pow2, setup_geometry, setup_triangle, to_window};

/// Prefetch hints for the cache lines at p, p + 64, … below p + len (a hint only: it never
/// faults and changes no value).
#[inline(always)]
fn prefetch_bytes(p: *const u8, len: usize) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: prefetching is a hint; it never faults and reads nothing into the program.
    unsafe {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        for off in (0..len).step_by(64) {
            _mm_prefetch::<_MM_HINT_T0>(p.wrapping_add(off) as *const i8);
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (p, len);
}

/// The lines at a value's start, one per 64 of its bytes.
#[inline(always)]
fn prefetch<T>(p: &T) {
    prefetch_bytes(p as *const T as *const u8, std::mem::size_of::<T>());
}

/// Every line a value touches, from that of its first byte to that of its last (triangle
/// records are aligned to lines, `TriRecord`, so for them these are just their own lines;
/// line records and the rare full `Tri` are not, and may touch one line more). (For the small
/// prepared vertices the extra line a misaligned one touches cost more than it saved.)
#[inline(always)]
fn prefetch_whole<T>(p: &T) {
    let base = p as *const T as *const u8;
    let skew = base as usize % 64;
    prefetch_bytes(base.wrapping_sub(skew), skew + std::mem::size_of::<T>());
}

/// Prefetches (into L2) the lines of the buffer that follows one of a tile's attachments —
/// the next tile's, in the framebuffer's tile-major layout of equal tile buffers — a few
/// lines a step (`step`). (Addresses past this tile's slice are only ever prefetched, never
/// read.)
#[derive(Clone, Copy)]
struct NextTile {
    at: *const u8,
    end: *const u8,
}

impl NextTile {
    fn after<T>(buf: Option<&[T]>, has_next: bool) -> NextTile {
        match buf {
            Some(c) if has_next => {
                let at = c.as_ptr_range().end as *const u8;
                NextTile { at, end: at.wrapping_add(std::mem::size_of_val(c)) }
            }
            _ => NextTile { at: std::ptr::null(), end: std::ptr::null() },
        }
    }

    /// The next `LINES` lines (four a list entry for the colour, one for the depth, a
    /// quarter of its size).
    #[inline(always)]
    fn step<const LINES: usize>(&mut self) {
        if self.at >= self.end {
            return;
        }
        #[cfg(target_arch = "x86_64")]
        // SAFETY: prefetching is a hint; it never faults and reads nothing into the program
        // (the addresses are the framebuffer's, past this tile's slice).
        unsafe {
            use std::arch::x86_64::{_MM_HINT_T1, _mm_prefetch};
            for k in 0..LINES {
                _mm_prefetch::<_MM_HINT_T1>(self.at.wrapping_add(64 * k) as *const i8);
            }
        }
        self.at = self.at.wrapping_add(64 * LINES);
    }
}

/// One tile's walk over the records of every chunk (a draw without prepared vertices), and
/// what it needs.
struct RecordsTile<'a, 'b, const V: usize> {
    tile: &'a mut target::TileMut<'b>,
    r: &'a TileRect,
    t: usize,
    /// Small records may be drawn straight to their quads (`scan::block_quads_apply`).
    small: bool,
    batches: &'a [Batch<'a, V>],
    record_bytes: usize,
    /// The next tile's colour and depth.
    ahead: [&'a mut NextTile; 2],
    state: &'a RasterState,
    masks: VaryingMasks,
}

/// The tile's entries in submission order (chunk after chunk), the record four entries
/// ahead prefetched across chunk boundaries (a tile holds only a few triangles of each
/// 1,024-triangle chunk, so a look-ahead within one chunk's list missed most of them and the
/// loop waited on each record's first load): a small record drawn straight to its quads
/// (`scan::small_record_body`, inlined here), any other entry by `other`.
#[inline(always)]
fn records_tile_body<const V: usize, FS: FragmentShader<V>, const AVX2: bool>(
    tl: &mut RecordsTile<'_, '_, V>,
    fs: &FS,
    other: &impl Fn(&mut target::TileMut, &Batch<V>, u32),
) {
    let t = tl.t;
    // The entries gathered first, each with its chunk: a walk over the chunks' lists as they
    // are, with a second walk four entries ahead for the prefetch, keeps both walks' state on
    // the stack. (A kept buffer from `pool` would need chunk numbers rather than references,
    // and indexing by them costs more than the allocation.)
    let mut list: Vec<(&Batch<V>, u32)> = Vec::with_capacity(tl.batches.iter().map(|b| b.tile_list(t).len()).sum());
    for b in tl.batches {
        list.extend(b.tile_list(t).iter().map(|&e| (b, e)));
    }
    // The tile's buffers for small records, taken out of the tile for the walk (checked once,
    // `scan::QuadBuffers`) and put back around any other entry.
    let mut bufs = if tl.small { scan::QuadBuffers::take(tl.tile) } else { None };
    // The tile's rectangle as a value (read through the reference, it was loaded again at
    // every entry).
    let r = *tl.r;
    // The next tile's prefetch state as values too (the tile's caller does not read it
    // after).
    let mut ahead = [*tl.ahead[0], *tl.ahead[1]];
    for (k, &(b, e)) in list.iter().enumerate() {
        if let Some(&(nb, next)) = list.get(k + 4) {
            nb.records.prefetch(next, tl.record_bytes);
        }
        ahead[0].step::<4>();
        ahead[1].step::<1>();
        if let Some(q) = &mut bufs
            && e & KIND == RECORD
            && let Record::Tri(rec) = b.records.get(e)
            && scan::small_record_body::<V, FS, AVX2>(q, &r, rec, tl.state, fs, tl.masks)
        {
            continue;
        }
        if let Some(q) = bufs.take() {
            q.put_back(tl.tile);
            other(tl.tile, b, e);
            bufs = scan::QuadBuffers::take(tl.tile);
        } else {
            other(tl.tile, b, e);
        }
    }
    if let Some(q) = bufs {
        q.put_back(tl.tile);
    }
}

/// The compilations of `records_tile_body`, one per instruction set (raster::isa).
macro_rules! records_tile_for {
    ($avx2:literal, $(#[$attr:meta])* $name:ident) => {
        $(#[$attr])*
        fn $name<const V: usize, FS: FragmentShader<V>>(
            tl: &mut RecordsTile<'_, '_, V>,
            fs: &FS,
            other: &impl Fn(&mut target::TileMut, &Batch<V>, u32),
        ) {
            records_tile_body::<V, FS, $avx2>(tl, fs, other)
        }
    };
}

records_tile_for!(
    false,
    #[inline(never)]
    records_tile_baseline
);
records_tile_for!(
    true,
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,bmi1,bmi2,lzcnt,popcnt")]
    #[inline(never)]
    records_tile_avx2
);
records_tile_for!(
    true,
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,bmi1,bmi2,lzcnt,popcnt,avx512f,avx512vl,avx512bw,avx512dq,avx512cd")]
    #[inline(never)]
    records_tile_avx512
);

/// Buffers of finished draws, kept for the next draw: a draw's vertex outputs and
/// primitive records are megabytes, and a fresh allocation that size is fresh pages from the
/// OS — page faults and zeroing that cost more than the assembly filling them (and serialise
/// the threads on the kernel's locks). Only capacity is reused, never contents (but for the
/// record arena's, which are written over and never read: `Records`), so nothing here can
/// change an image. At most `POOL_MAX` buffers are kept: enough for those a chunk of 1,024
/// primitives keeps until the tiles are done (tile offsets, tile lists, and records past its
/// window or of other kinds) in draws of a million triangles: a pool too small drops the
/// last chunks' records, and the next draw grows them again from nothing.
mod pool {
    use std::any::{Any, TypeId};
    use std::sync::Mutex;

    const POOL_MAX: usize = 4096;
    /// The kept buffers, one stack per vector type (a draw uses about ten types), and how many
    /// there are in all. (One list of every buffer, searched for the type at each `take`, had
    /// `take` walk hundreds of them, at a mispredicted branch where the type first matched.)
    struct Pool {
        stacks: Vec<(TypeId, Vec<Box<dyn Any + Send>>)>,
        len: usize,
    }
    static POOL: Mutex<Pool> = Mutex::new(Pool { stacks: Vec::new(), len: 0 });

    /// A vector returned earlier, empty, with its capacity, or a new one.
    pub fn take<T: Send + 'static>() -> Vec<T> {
        take_any::<Vec<T>>().unwrap_or_default()
    }

    /// Returns a vector's storage for a later `take` (its elements are dropped now).
    pub fn give<T: Send + 'static>(mut v: Vec<T>) {
        v.clear();
        if v.capacity() != 0 {
            keep(v);
        }
    }

    /// A draw's record arena of at least `len` slots: a kept one (its slots hold an
    /// earlier draw's records, or zeros), else a new zeroed one of exactly `len` (a kept one
    /// too small is released: it is one contiguous array). None kept is taken for `len` 0.
    pub fn take_arena<T: crate::raster::arena::Zeroable + Send + 'static>(
        len: usize,
    ) -> crate::raster::arena::HugeArray<T> {
        if len == 0 {
            return crate::raster::arena::HugeArray::zeroed(0);
        }
        match take_any::<crate::raster::arena::HugeArray<T>>() {
            Some(a) if a.len() >= len => a,
            _ => crate::raster::arena::HugeArray::zeroed(len),
        }
    }

    /// Returns an arena with its contents for a later `take_arena`.
    pub fn give_arena<T: crate::raster::arena::Zeroable + Send + 'static>(a: crate::raster::arena::HugeArray<T>) {
        if !a.is_empty() {
            keep(a);
        }
    }

    /// The last buffer of type `B` kept, if any.
    fn take_any<B: Send + 'static>() -> Option<B> {
        let mut pool = POOL.lock().unwrap_or_else(|e| e.into_inner());
        let id = TypeId::of::<B>();
        let b = pool.stacks.iter_mut().find(|(t, _)| *t == id).and_then(|(_, s)| s.pop())?;
        pool.len -= 1;
        Some(*b.downcast::<B>().expect("kept under its own type"))
    }

    fn keep<B: Send + 'static>(b: B) {
        let mut pool = POOL.lock().unwrap_or_else(|e| e.into_inner());
        if pool.len >= POOL_MAX {
            return;
        }
        pool.len += 1;
        let id = TypeId::of::<B>();
        match pool.stacks.iter_mut().find(|(t, _)| *t == id) {
            Some((_, s)) => s.push(Box::new(b)),
            None => pool.stacks.push((id, vec![Box::new(b)])),
        }
    }
}

/// A chunk of primitives with its per-tile lists in CSR form. A list entry is either a set-up
/// record (`RECORD` | its kind | its index in `records`) or a triangle of the draw set up in
/// the tile itself (its number in the index list: see `SETUP_IN_TILE_MAX_TILES`).
struct Batch<'r, const V: usize> {
    records: Records<'r, V>,
    non_finite: usize,
    /// Primitives binned (records and triangles set up in the tile).
    binned: usize,
    /// offsets[t]..offsets[t + 1] index `list` for tile t.
    offsets: Vec<u32>,
    list: Vec<u32>,
}

/// log2 of the tile size (tile columns and rows by shifts).
const TILE_BITS: u32 = TILE.trailing_zeros();
const _: () = assert!(1 << TILE_BITS == TILE);

/// A tile-list entry with this bit set is a record in `Batch::records`; of a line (`LINE`),
/// of a triangle too wide for a `TriRecord` (`WIDE`), a `TriRecord` past the chunk's window
/// (both, `EXTRA`), else a `TriRecord` in the window; the bits below `KIND` are its index in
/// that kind's array.
const RECORD: u32 = 1 << 31;
const LINE: u32 = 1 << 30;
const WIDE: u32 = 1 << 29;
const EXTRA: u32 = LINE | WIDE;
const KIND: u32 = RECORD | LINE | WIDE;

/// Triangles whose pixel box reaches at most this many tiles are binned by their box alone
/// and set up by each tile that draws them, from the prepared vertices: the same function on
/// the same vertices gives the same record, which then lives in that core's cache instead of
/// being written out by assembly (hundreds of bytes with the varyings' planes) and read back
/// by the tile. Larger triangles, which a record would serve many times, keep one.
const SETUP_IN_TILE_MAX_TILES: i64 = 4;

/// A chunk's list entries as assembly makes them, in submission order, each counted in its
/// tiles' lists as it is pushed (its box is then in registers; a counting pass over the boxes
/// afterwards would read them back), then filed by `bin`.
struct Bins {
    /// Each entry with its tile when it reaches only one (most of a mesh's), else `MANY`: its
    /// box is then the next of `boxes`.
    entries: Vec<(u32, u32)>,
    boxes: Vec<[i32; 4]>,
    /// counts[t + 1]: how many entries reach tile t (`bin` turns them into the offsets).
    counts: Vec<u32>,
    tx: usize,
    ty: usize,
}

/// A `Bins` entry that reaches more than one tile.
const MANY: u32 = u32::MAX;

impl Bins {
    fn take(tx: usize, ty: usize, n: usize) -> Bins {
        let mut counts = pool::take::<u32>();
        counts.resize(tx * ty + 1, 0);
        let mut entries = pool::take();
        entries.reserve(n);
        Bins { entries, boxes: pool::take(), counts, tx, ty }
    }

    #[inline(always)]
    fn tiles_of(b: [i32; 4], tx: usize, ty: usize) -> (std::ops::RangeInclusive<i64>, std::ops::RangeInclusive<i64>) {
        let tile = |c: i64| floor_div_pow2(c, TILE_BITS);
        let (bx0, by0) = (tile(b[0] as i64).max(0), tile(b[1] as i64).max(0));
        let (bx1, by1) = (tile(b[2] as i64 - 1).min(tx as i64 - 1), tile(b[3] as i64 - 1).min(ty as i64 - 1));
        (bx0..=bx1, by0..=by1)
    }

    /// Appends list entry `e`, whose pixel box is `b`.
    #[inline(always)]
    fn push(&mut self, e: u32, b: [i32; 4]) {
        let (tx, ty) = (self.tx, self.ty);
        let (xs, ys) = Self::tiles_of(b, tx, ty);
        let one = xs.start() == xs.end() && ys.start() == ys.end();
        self.push_in(e, if one { (*ys.start() as usize * tx + *xs.start() as usize) as u32 } else { MANY }, || b);
    }

    /// `push` of an entry whose tile, or `MANY`, is known (`tiles4`); its box is asked for
    /// only in the second case (read from the lanes for every entry, it cost ~12 instructions
    /// an entry).
    #[inline(always)]
    fn push_in(&mut self, e: u32, t: u32, b: impl FnOnce() -> [i32; 4]) {
        if t != MANY {
            self.counts[t as usize + 1] += 1;
            self.entries.push((e, t));
            return;
        }
        let b = b();
        self.entries.push((e, MANY));
        self.boxes.push(b);
        let (xs, ys) = Self::tiles_of(b, self.tx, self.ty);
        for y in ys {
            for x in xs.clone() {
                self.counts[y as usize * self.tx + x as usize + 1] += 1;
            }
        }
    }

    /// The tile of each of four boxes (columns x0, y0, x1, y1 of lanes, as `Fours` holds
    /// them) that reaches one, else `MANY`: `push`'s, in lanes, in i32. Every lane's box (a
    /// dropped lane's too) is either the clamp rectangle's, within 0..=`target::MAX_SIZE`,
    /// or a snapped coordinate shifted down to pixels, below 2^17 in magnitude, so c − 1 is
    /// exact; a tile's number is computed only for a box of one tile, and is below tx·ty.
    #[inline(always)]
    fn tiles4(&self, b: &[[i32; 4]; 4]) -> [u32; 4] {
        let (tx, ty) = (self.tx as i32, self.ty as i32);
        std::array::from_fn(|l| {
            debug_assert!(b.iter().all(|c| c[l].unsigned_abs() < 1 << 18));
            let (x0, y0) = ((b[0][l] >> TILE_BITS).max(0), (b[1][l] >> TILE_BITS).max(0));
            let x1 = ((b[2][l] - 1) >> TILE_BITS).min(tx - 1);
            let y1 = ((b[3][l] - 1) >> TILE_BITS).min(ty - 1);
            if x0 == x1 && y0 == y1 { (y0 * tx + x0) as u32 } else { MANY }
        })
    }

    /// The chunk's per-tile lists (a counting sort: each list in submission order).
    fn bin<const V: usize>(self, records: Records<'_, V>, non_finite: usize) -> Batch<'_, V> {
        let Bins { entries, boxes, counts: mut offsets, tx, ty } = self;
        for t in 0..tx * ty {
            offsets[t + 1] += offsets[t];
        }
        let mut fill = pool::take::<u32>();
        fill.extend_from_slice(&offsets);
        let mut list = pool::take::<u32>();
        list.resize(offsets[tx * ty] as usize, 0);
        let mut boxes_in_order = boxes.iter();
        for &(e, one) in &entries {
            if one != MANY {
                let t = one as usize;
                list[fill[t] as usize] = e;
                fill[t] += 1;
                continue;
            }
            let b = *boxes_in_order.next().expect("a box for each entry of many tiles");
            let (xs, ys) = Self::tiles_of(b, tx, ty);
            for y in ys {
                for x in xs.clone() {
                    let t = y as usize * tx + x as usize;
                    list[fill[t] as usize] = e;
                    fill[t] += 1;
                }
            }
        }
        let binned = entries.len();
        pool::give(fill);
        pool::give(entries);
        pool::give(boxes);
        Batch { records, non_finite, binned, offsets, list }
    }
}

impl<const V: usize> Batch<'_, V> {
    #[inline]
    fn tile_list(&self, t: usize) -> &[u32] {
        &self.list[self.offsets[t] as usize..self.offsets[t + 1] as usize]
    }
}

/// A chunk's set-up primitive records, one array per kind (`RECORD`'s bits say which). A
/// triangle's record is aligned to cache lines (`TriRecord`): it is read by a tile that did
/// not write it, from memory, and an unaligned record would touch one line more; a
/// `TriRecord` of four varyings is three lines.
struct Records<'a, const V: usize> {
    /// The chunk's window of the draw's record arena (`arena.rs`, in huge pages where the
    /// kernel gives them): its records are `tris[..ntris]`; the slots past them hold an
    /// earlier draw's records or zeros, kept so that a record can be written over one
    /// without writing the lines a draw's tiles do not read (`push_record`).
    tris: &'a mut [TriRecord<V>],
    ntris: usize,
    /// Triangle records past the window's end (a chunk whose clipped triangles made more
    /// than its room, or a draw that gave its chunks none), entries `LINE | WIDE`.
    extra: Vec<TriRecord<V>>,
    wide: Vec<Tri<V>>,
    lines: Vec<Line<V>>,
}

/// One record, as a tile draws it.
enum Record<'a, const V: usize> {
    Tri(&'a TriRecord<V>),
    Wide(&'a Tri<V>),
    Line(&'a Line<V>),
}

impl<'a, const V: usize> Records<'a, V> {
    /// A chunk's records, first in its window of the draw's arena.
    fn take(window: &'a mut [TriRecord<V>]) -> Records<'a, V> {
        Records { tris: window, ntris: 0, extra: pool::take(), wide: pool::take(), lines: pool::take() }
    }

    fn give(self) {
        pool::give(self.extra);
        pool::give(self.wide);
        pool::give(self.lines);
    }

    /// Appends a triangle's record and its list entry.
    #[inline(always)]
    fn push_tri(&mut self, t: Tri<V>, bins: &mut Bins) {
        if let Some(r) = TriRecord::of(&t) {
            self.push_record(r, V, None, bins);
        } else {
            bins.push(RECORD | WIDE | self.wide.len() as u32, t.geom.bbox);
            self.wide.push(t);
        }
    }

    /// Appends a triangle record and its list entry: over a kept slot of the window, its
    /// header and its first `planes` varyings' planes only (what the tiles read), or past the
    /// window's end (`extra`). `tile` is its tile or `MANY` when known (`Bins::tiles4`), else
    /// None.
    #[inline(always)]
    fn push_record(&mut self, r: TriRecord<V>, planes: usize, tile: Option<u32>, bins: &mut Bins) {
        let i = self.ntris;
        let e = match self.tris.get_mut(i) {
            Some(slot) => {
                slot.set_from(&r, planes);
                self.ntris = i + 1;
                RECORD | i as u32
            }
            None => {
                self.extra.push(r);
                RECORD | EXTRA | (self.extra.len() - 1) as u32
            }
        };
        match tile {
            Some(t) => bins.push_in(e, t, || r.bbox()),
            None => bins.push(e, r.bbox()),
        }
    }

    /// The drawn triangles of a four set up in lanes, and their list entries, written over
    /// kept slots by `setup_lanes::write_kept` (what `push_record` of each gives the tiles).
    /// False, having written nothing, when the window has too few slots left.
    ///
    /// # Safety
    /// The CPU has AVX2.
    #[cfg(all(target_arch = "x86_64", not(feature = "portable-lanes")))]
    #[inline(always)]
    unsafe fn write_kept_fours(&mut self, f: &setup_lanes::Fours<V>, planes: usize, bins: &mut Bins) -> bool {
        let n = f.live.iter().filter(|&&l| l).count();
        if self.ntris + n > self.tris.len() {
            return false;
        }
        let mut i = self.ntris;
        let tiles = bins.tiles4(&f.bbox);
        for l in 0..4 {
            if f.live[l] {
                bins.push_in(RECORD | i as u32, tiles[l], || f.bbox_of(l));
                i += 1;
            }
        }
        // SAFETY: the caller's CPU has AVX2; one slot for each live lane.
        unsafe { setup_lanes::write_kept(f, &mut self.tris[self.ntris..i], planes) };
        self.ntris = i;
        true
    }

    /// Appends a line's record and its list entry.
    fn push_line(&mut self, l: Line<V>, bins: &mut Bins) {
        let small = |b: i64| b.clamp(i32::MIN as i64, i32::MAX as i64) as i32;
        bins.push(RECORD | LINE | self.lines.len() as u32, l.bbox.map(small));
        self.lines.push(l);
    }

    /// The record of list entry `e` (`RECORD` set). The triangle record is tested for first:
    /// nearly every entry is one.
    #[inline(always)]
    fn get(&self, e: u32) -> Record<'_, V> {
        let i = (e & !KIND) as usize;
        if e & (LINE | WIDE) == 0 {
            Record::Tri(&self.tris[i])
        } else if e & WIDE == 0 {
            Record::Line(&self.lines[i])
        } else if e & LINE == 0 {
            Record::Wide(&self.wide[i])
        } else {
            Record::Tri(&self.extra[i])
        }
    }

    /// Asks for the cache lines of entry `e`'s record that its tile reads (a hint only): a
    /// triangle record's first `tri_bytes` (`TriRecord::bytes_read`), any other record whole.
    #[inline(always)]
    fn prefetch(&self, e: u32, tri_bytes: usize) {
        match self.get(e) {
            Record::Tri(r) => {
                // (Records are line-aligned; a loop over the record's few lines, each asked
                // for if the tile reads it: unrolled, no loop of a length known only at run time.
                // Every tile reads the header and the depth and 1/w planes, which end in the
                // second line: those lines are asked for without a test.)
                let base = r as *const TriRecord<V> as *const u8;
                for line in 0..std::mem::size_of::<TriRecord<V>>() / 64 {
                    if 64 * line < TriRecord::<V>::PLANES_AT || 64 * line < tri_bytes {
                        prefetch_bytes(base.wrapping_add(64 * line), 1);
                    }
                }
            }
            Record::Wide(t) => prefetch_whole(t),
            Record::Line(l) => prefetch_whole(l),
        }
    }
}

/// How many tiles a pixel box reaches.
#[inline(always)]
fn tiles_reached(b: [i32; 4]) -> i64 {
    let tile = |c: i64| floor_div_pow2(c, TILE_BITS);
    let span = |lo: i32, hi: i32| tile(hi as i64 - 1) - tile(lo as i64) + 1;
    span(b[0], b[2]) * span(b[1], b[3])
}

/// Window vertices of a (possibly clipped) triangle, as a fan, in a fixed array with its
/// length; None if any vertex is degenerate.
fn window_poly<const V: usize>(
    tri: [ClipVert<V>; 3],
    mask: u8,
    vp: &Viewport,
) -> Option<([WinVert<V>; clip::MAX_POLY], usize)> {
    let poly = if mask == 0 {
        let mut p = clip::Poly { v: [tri[0]; clip::MAX_POLY], n: 3 };
        p.v[1] = tri[1];
        p.v[2] = tri[2];
        p
    } else {
        clip_triangle(tri, mask)
    };
    if poly.n < 3 {
        return None;
    }
    let first = to_window(&poly.v[0], vp)?;
    let mut out = [first; clip::MAX_POLY];
    for k in 1..poly.n {
        out[k] = to_window(&poly.v[k], vp)?;
    }
    Some((out, poly.n))
}

/// A shaded vertex prepared once for every triangle that shares it: whether its position is
/// finite, its outcode, and — inside every plane — its window vertex. The same values the
/// per-triangle path computes, so triangles assembled from either are identical.
#[derive(Clone, Copy)]
struct PreVertex<const V: usize> {
    finite: bool,
    code: u8,
    win: Option<WinVert<V>>,
}

fn prepare<const V: usize>(o: &VsOut<V>, vp: &Viewport) -> PreVertex<V> {
    if !finite_position(o) {
        return PreVertex { finite: false, code: 0, win: None };
    }
    let cv = to_clip(o);
    let code = outcode_f32(&o.position);
    PreVertex { finite: true, code, win: if code == 0 { to_window(&cv, vp) } else { None } }
}

/// Where assembly puts what it makes: records, and the list entries in submission order.
struct Assembled<'a, 'r, const V: usize> {
    records: &'a mut Records<'r, V>,
    bins: &'a mut Bins,
    /// How many of a record's varyings' planes the tiles read (`TriRecord::planes_read`).
    planes: usize,
}

impl<const V: usize> Assembled<'_, '_, V> {
    #[inline(always)]
    fn push_tri(&mut self, t: Tri<V>) {
        self.records.push_tri(t, self.bins);
    }

    fn push_line(&mut self, l: Line<V>) {
        self.records.push_line(l, self.bins);
    }

    /// Appends the drawn triangles of a four set up in lanes (`setup_lanes::setup4`), in
    /// order, with their list entries. Over kept slots, in code compiled for AVX2
    /// (`avx2`), the lanes are written by transposing them (`setup_lanes::write_kept`);
    /// otherwise each record is made and pushed on its own (`push_record`): the same bytes of
    /// what the tiles read.
    #[inline(always)]
    fn push_fours(&mut self, f: &setup_lanes::Fours<V>, avx2: bool) {
        let rec = &mut *self.records;
        #[cfg(all(target_arch = "x86_64", not(feature = "portable-lanes")))]
        // SAFETY: `avx2` is true only in code compiled for AVX2, which runs only where the CPU
        // has it (raster::isa).
        if avx2 && unsafe { rec.write_kept_fours(f, self.planes, self.bins) } {
            return;
        }
        // The entries' tiles from the lanes in the baseline's copy; the AVX2 copy comes here
        // only for a draw's first records (no kept slots yet), and bins their boxes one by
        // one.
        let tiles = (!avx2).then(|| self.bins.tiles4(&f.bbox));
        for l in 0..4 {
            if f.live[l] {
                rec.push_record(f.record(l), self.planes, tiles.map(|t| t[l]), self.bins);
            }
        }
    }
}

/// The triangle numbered `tri_no` in the draw; `pre` are its prepared vertices when the draw
/// has them (and then an unclipped filled triangle of few tiles is only binned: its tiles set
/// it up from the same vertices).
fn assemble_triangle<const V: usize>(
    tri: [&VsOut<V>; 3],
    pre: Option<[&PreVertex<V>; 3]>,
    tri_no: u32,
    state: &RasterState,
    clamp: [i64; 4],
    flat_mask: u64,
    out: &mut Assembled<V>,
) -> bool {
    let flat = tri[2].varyings;
    if let Some(p) = pre {
        // The prepared vertices decide the common cases exactly as the code below would.
        if !(p[0].finite && p[1].finite && p[2].finite) {
            return false;
        }
        if p[0].code & p[1].code & p[2].code != 0 {
            return true;
        }
        if p[0].code | p[1].code | p[2].code == 0 && state.polygon_mode == state::PolygonMode::Fill {
            let (Some(a), Some(b), Some(c)) = (&p[0].win, &p[1].win, &p[2].win) else { return true };
            let Some(cov) = setup::coverage([a, b, c], state.cull, state.front_face, clamp) else { return true };
            if tri_no < RECORD && tiles_reached(cov.bbox) <= SETUP_IN_TILE_MAX_TILES {
                out.bins.push(tri_no, cov.bbox);
            } else if let Some(mut t) =
                setup_triangle([a, b, c], state.cull, state.front_face, state.polygon_offset, clamp)
            {
                t.set_flat(flat_mask, &flat);
                out.push_tri(t);
            }
            return true;
        }
    }
    if !(finite_position(tri[0]) & finite_position(tri[1]) & finite_position(tri[2])) {
        return false;
    }
    let cv = [to_clip(tri[0]), to_clip(tri[1]), to_clip(tri[2])];
    let codes = [outcode_f32(&tri[0].position), outcode_f32(&tri[1].position), outcode_f32(&tri[2].position)];
    if codes[0] & codes[1] & codes[2] != 0 {
        return true;
    }
    let mask = codes[0] | codes[1] | codes[2];
    if mask == 0 && state.polygon_mode == state::PolygonMode::Fill {
        // The common case, without the polygon arrays: inside every plane, one triangle.
        let (Some(a), Some(b), Some(c)) = (
            to_window(&cv[0], &state.viewport),
            to_window(&cv[1], &state.viewport),
            to_window(&cv[2], &state.viewport),
        ) else {
            return true;
        };
        if let Some(mut t) = setup_triangle([&a, &b, &c], state.cull, state.front_face, state.polygon_offset, clamp) {
            t.set_flat(flat_mask, &flat);
            out.push_tri(t);
        }
        return true;
    }
    let Some((poly, n)) = window_poly(cv, mask, &state.viewport) else { return true };
    let poly = &poly[..n];
    // Facing is decided once for the whole clipped polygon (its doubled area is the sum of its
    // fan's), so snapping cannot flip one sliver of it.
    let poly_area: i64 = (1..poly.len() - 1).map(|k| area2(&poly[0], &poly[k], &poly[k + 1])).sum();
    let Some(front) = crate::raster::spec::setup::cull(poly_area as i128, state.cull, state.front_face) else {
        return true;
    };
    match state.polygon_mode {
        state::PolygonMode::Fill => {
            for k in 1..poly.len() - 1 {
                let fan = [&poly[0], &poly[k], &poly[k + 1]];
                // Each fan triangle is set up with the polygon's facing; its own zero-area
                // slivers are skipped.
                let a = area2(fan[0], fan[1], fan[2]);
                if a == 0 || (a > 0) != (poly_area > 0) {
                    continue;
                }
                if let Some(mut t) = setup_triangle(fan, CullFace::None, FrontFace::Ccw, state.polygon_offset, clamp) {
                    t.geom.front = front;
                    t.set_flat(flat_mask, &flat);
                    out.push_tri(t);
                }
            }
        }
        state::PolygonMode::Line => {
            // The offset of the polygon: its slope from a setup of the whole (unclipped-facing)
            // triangle, its r from its depths.
            let z_offset = state.polygon_offset.map_or(0.0, |o| {
                let m = setup::depth_slope([&poly[0], &poly[1], &poly[2]]);
                let zmax = poly.iter().map(|p| p.z.abs()).fold(0.0, f64::max);
                m * o.factor as f64 + setup::offset_unit_r(zmax) * o.units as f64
            });
            for e in 0..3 {
                let (a, b) = (cv[e], cv[(e + 1) % 3]);
                let m = outcode(&a.pos) | outcode(&b.pos);
                if let Some((a, b)) = clip_line(a, b, m)
                    && let (Some(wa), Some(wb)) = (to_window(&a, &state.viewport), to_window(&b, &state.viewport))
                    && let Some(l) = Line::new(wa, wb, flat, front, z_offset, clamp)
                {
                    out.push_line(l);
                }
            }
        }
    }
    true
}

fn assemble_line<const V: usize>(
    seg: [&VsOut<V>; 2],
    state: &RasterState,
    clamp: [i64; 4],
    out: &mut Assembled<V>,
) -> bool {
    if !(finite_position(seg[0]) & finite_position(seg[1])) {
        return false;
    }
    let (a, b) = (to_clip(seg[0]), to_clip(seg[1]));
    let m = outcode(&a.pos) | outcode(&b.pos);
    if let Some((a, b)) = clip_line(a, b, m)
        && let (Some(wa), Some(wb)) = (to_window(&a, &state.viewport), to_window(&b, &state.viewport))
        && let Some(l) = Line::new(wa, wb, seg[1].varyings, true, 0.0, clamp)
    {
        out.push_line(l);
    }
    true
}

/// `raster::draw` for `Engine::Fast` (the caller has checked the indices and the viewport).
pub(crate) fn draw<const V: usize, VS: VertexShader<V>, FS: FragmentShader<V>>(
    fb: &mut Framebuffer,
    state: &RasterState,
    vs: &VS,
    fs: &FS,
    vertices: &[VS::Vertex],
    indices: &[u32],
    topology: Topology,
    exec: Exec,
) -> DrawStats {
    let per = topology.indices_per_primitive();
    let parallel = exec == Exec::Parallel && rayon::current_num_threads() > 1;
    // The varyings the fragment shader reads, asked once: only their planes are set up in
    // the lanes, a record's later lines, holding only planes of others, are neither written
    // over a kept slot nor asked for by the tiles, and the others read as 0.
    let read = fs.varyings_read() & crate::raster::shader::all_varyings(V);
    let masks = VaryingMasks { flat: VS::FLAT, unread: !read };

    // 1. Vertex shading. When there are no more indices than vertices (each vertex used about
    // once, as in a triangle soup, or a draw of part of a buffer), each index's vertex is
    // shaded in assembly, where it is used: shading the buffer first would only write the
    // outputs out and read them back (the shader is a pure function, so the outputs are the
    // same either way).
    let in_assembly = indices.len() <= vertices.len();
    // Shared vertices (a mesh uses each about six times) are also divided and snapped once,
    // in the same pass as their shading (`PreVertex`).
    let prepared = topology == Topology::Triangles && indices.len() >= 2 * vertices.len();
    let vp = &state.viewport;
    let mut outs: Vec<VsOut<V>> = pool::take();
    let mut pre: Option<Vec<PreVertex<V>>> = prepared.then(pool::take);
    if in_assembly {
        // (Nothing to do before assembly.)
    } else if let Some(pre) = pre.as_mut() {
        let shade_and_prepare = |v: &VS::Vertex| {
            let o = vs.shade(v);
            let p = prepare(&o, vp);
            (o, p)
        };
        if parallel && vertices.len() >= 4096 {
            vertices.par_iter().map(shade_and_prepare).unzip_into_vecs(&mut outs, pre);
        } else {
            outs.reserve(vertices.len());
            pre.reserve(vertices.len());
            for v in vertices {
                let (o, p) = shade_and_prepare(v);
                outs.push(o);
                pre.push(p);
            }
        }
    } else if parallel && vertices.len() >= 4096 {
        vertices.par_iter().map(|v| vs.shade(v)).collect_into_vec(&mut outs);
    } else {
        outs.extend(vertices.iter().map(|v| vs.shade(v)));
    }

    // 2–4. Assembly, clipping, setup and binning, in chunks of consecutive primitives. Each
    // chunk keeps its primitives together with per-tile index lists (counting sort, so each
    // list stays in submission order); a tile later walks the chunks in order. Keeping a
    // tile's primitives inside one chunk-sized array keeps the scan's reads in cache. Chunks
    // of 1,024 to 4,096 primitives, at least four a thread where the draw has that many:
    // a tile walks each chunk's list of it, and the end of each short list is a branch the
    // predictor misses; fewer, longer chunks would leave a thread idle at the end of assembly. (Only
    // the work's division depends on the thread count, never an image.)
    let clamp = crate::raster::spec::scissor_box(fb, state);
    let (tx, ty) = (fb.tiles_x, fb.tiles_y);
    let ntiles = tx * ty;
    let threads = if parallel { rayon::current_num_threads() } else { 1 };
    let chunk = (indices.len() / per / (4 * threads)).clamp(1024, 4096) * per;
    // Triangles shaded where used, filled, without offset: the lanes' cases (setup_lanes.rs).
    let lanes = in_assembly
        && topology == Topology::Triangles
        && state.polygon_mode == state::PolygonMode::Fill
        && state.polygon_offset.is_none();
    let isa = isa::Isa::current();
    let record_bytes = TriRecord::<V>::bytes_read(read);
    debug_assert!(record_bytes <= std::mem::size_of::<TriRecord<V>>());
    // The draw's triangle records in one array (`arena.rs`: in huge pages, where the tiles'
    // reads of records scattered through it do not each miss the TLB), a window of it for
    // each chunk. Without prepared vertices every filled triangle drawn is a record, and a
    // clipped one can make several: room for an eighth more (a chunk of (a)'s 4,096 made
    // up to 4,100); a chunk that fills its window goes on in `Records::extra`. With them,
    // few triangles are records, and those go there from the start.
    let room = if pre.is_none() && topology == Topology::Triangles && state.polygon_mode == state::PolygonMode::Fill {
        let n = chunk / per;
        n + n / 8
    } else {
        0
    };
    let nchunks = indices.len().div_ceil(chunk);
    let mut arena = pool::take_arena::<TriRecord<V>>(nchunks * room);
    let windows: Vec<&mut [TriRecord<V>]> = if room == 0 {
        (0..nchunks).map(|_| Default::default()).collect()
    } else {
        arena[..nchunks * room].chunks_mut(room).collect()
    };
    let process = |(c, (idx, window)): (usize, (&[u32], _))| {
        let mut records = Records::take(window);
        let mut bins = Bins::take(tx, ty, idx.len() / per);
        let mut out = Assembled { records: &mut records, bins: &mut bins, planes: TriRecord::<V>::planes_read(read) };
        let mut bad = 0;
        // Four at a time in lanes where they are the common case (setup_lanes.rs); a four
        // the lanes refuse, and the chunk's last few, go one by one below.
        let mut first = 0;
        if lanes {
            let n = idx.len() / 12 * 12;
            let first_no = c * (chunk / per);
            bad += setup_lanes::assemble_fours(isa, vs, vertices, &idx[..n], first_no, state, clamp, read, &mut out);
            first = idx.len() / 12 * 4;
        }
        for (k, p) in idx.chunks_exact(per).enumerate().skip(first) {
            // Numbers at or above RECORD are never set up in a tile (see assemble_triangle).
            let tri_no = u32::try_from(c * (chunk / per) + k).unwrap_or(RECORD);
            // The corners' vertex outputs: shaded here (`in_assembly`), or step 1's.
            let shade = |k: usize| vs.shade(&vertices[p[k] as usize]);
            let ok = match topology {
                Topology::Triangles => {
                    let here: [VsOut<V>; 3];
                    let o = if in_assembly {
                        here = [shade(0), shade(1), shade(2)];
                        [&here[0], &here[1], &here[2]]
                    } else {
                        [&outs[p[0] as usize], &outs[p[1] as usize], &outs[p[2] as usize]]
                    };
                    let pre = pre.as_ref().map(|v| [&v[p[0] as usize], &v[p[1] as usize], &v[p[2] as usize]]);
                    assemble_triangle(o, pre, tri_no, state, clamp, VS::FLAT, &mut out)
                }
                Topology::Lines => {
                    let here: [VsOut<V>; 2];
                    let o = if in_assembly {
                        here = [shade(0), shade(1)];
                        [&here[0], &here[1]]
                    } else {
                        [&outs[p[0] as usize], &outs[p[1] as usize]]
                    };
                    assemble_line(o, state, clamp, &mut out)
                }
            };
            if !ok {
                bad += 1;
            }
        }
        bins.bin(records, bad)
    };
    let batches: Vec<Batch<V>> = if parallel && indices.len() > chunk {
        indices.par_chunks(chunk).zip(windows).enumerate().map(process).collect()
    } else {
        indices.chunks(chunk).zip(windows).enumerate().map(process).collect()
    };
    let stats = DrawStats {
        primitives: indices.len() / per,
        non_finite: batches.iter().map(|b| b.non_finite).sum(),
        rasterized: batches.iter().map(|b| b.binned).sum(),
    };
    let recycle = |batches: Vec<Batch<V>>, outs, pre| {
        for b in batches {
            b.records.give();
            pool::give(b.offsets);
            pool::give(b.list);
        }
        pool::give::<VsOut<V>>(outs);
        if let Some(p) = pre {
            pool::give::<PreVertex<V>>(p);
        }
    };
    if stats.rasterized == 0 {
        recycle(batches, outs, pre);
        pool::give_arena(arena);
        return stats;
    }

    // 5. Scan conversion, one tile per task, primitives in submission order.
    let (w, h) = (fb.width, fb.height);
    let corners = |n: u32| {
        let i = &indices[3 * n as usize..3 * n as usize + 3];
        [i[0] as usize, i[1] as usize, i[2] as usize]
    };
    // One list entry drawn into its tile: a record, or a triangle set up here.
    // (`small`: the tile's records may be drawn by `raster_small_record`, found once a tile.)
    let draw_entry = |tile: &mut target::TileMut, r: &TileRect, small: bool, b: &Batch<V>, e: u32| {
        if e & RECORD != 0 {
            match b.records.get(e) {
                Record::Tri(rec) => {
                    // A small triangle in the common state goes from its record to its quads;
                    // any other is expanded to its setup first (the same pixels either way).
                    if small && scan::raster_small_record(isa, tile, r, rec, state, fs, masks) {
                        return;
                    }
                    let geom = rec.geom();
                    scan::raster_triangle_with(isa, tile, r, &geom, &rec.var_w, state, fs, masks);
                }
                Record::Wide(tri) => scan::raster_triangle(isa, tile, r, tri, state, fs, masks),
                Record::Line(l) => line::raster_line(tile, r, l, state, fs, masks.flat),
            }
            return;
        }
        // A triangle binned by its box: set up here, as assembly would have (the same
        // `setup_triangle` on the same prepared vertices).
        let (Some(pre), v) = (&pre, corners(e)) else { unreachable!("only prepared triangles are binned") };
        let (Some(a), Some(bv), Some(c)) = (&pre[v[0]].win, &pre[v[1]].win, &pre[v[2]].win) else {
            unreachable!("binned triangles are inside every plane")
        };
        let st = state;
        // (Borrowed, not moved out of the Option: a move copies the record.)
        let set_up = setup_geometry([a, bv, c], st.cull, st.front_face, st.polygon_offset, clamp);
        if let Some((tri, src)) = &set_up {
            let mut planes =
                scan::LazyPlanes { src: *src, flat_mask: masks.flat, flat: &outs[v[2]].varyings, planes: None };
            scan::raster_triangle_with(isa, tile, r, tri, &mut planes, state, fs, masks);
        }
    };
    let run_tile = |(t, mut tile): (usize, target::TileMut)| {
        let r = TileRect::of(&tile, w, h);
        tile.open();
        let small = scan::block_quads_apply::<V, FS>(&tile, state);
        // The next tile's colour and depth (usually this thread's next: rayon hands each thread
        // a run of consecutive tiles), asked for into L2 a few lines an entry while this tile
        // is drawn.
        // Triangles touch a tile's colour at random lines, which no hardware prefetcher
        // follows, and a colour buffer not cleared this frame is not in any cache: (a) spent a
        // third of its tile time waiting on those lines. A hint only.
        let mut ahead_color = NextTile::after(tile.color.as_deref(), t + 1 < ntiles);
        let mut ahead_depth = NextTile::after(tile.depth.as_deref(), t + 1 < ntiles);
        // The primitives of one tile are scattered through the draw: ask for the one a few
        // entries ahead while this one is scanned (a hint only: no effect on output).
        if let Some(pre) = &pre {
            // Mostly triangles set up here, whose vertices are mostly cached already: the
            // look-ahead stays within a chunk's list (across chunks, as below, was slower for
            // the scenes' meshes).
            for b in &batches {
                let list = b.tile_list(t);
                for (k, &e) in list.iter().enumerate() {
                    if let Some(&next) = list.get(k + 4) {
                        if next & RECORD != 0 {
                            b.records.prefetch(next, record_bytes);
                        } else {
                            for v in corners(next) {
                                prefetch(&pre[v]);
                            }
                        }
                    }
                    ahead_color.step::<4>();
                    ahead_depth.step::<1>();
                    draw_entry(&mut tile, &r, small, b, e);
                }
            }
        } else {
            // Records only (`records_tile_body`), in a loop compiled per instruction set so
            // that a small record's drawing is inlined into it rather than called for every
            // entry.
            let other = |tile: &mut target::TileMut, b: &Batch<V>, e: u32| draw_entry(tile, &r, false, b, e);
            let mut tl = RecordsTile {
                tile: &mut tile,
                r: &r,
                t,
                small,
                batches: &batches,
                record_bytes,
                ahead: [&mut ahead_color, &mut ahead_depth],
                state,
                masks,
            };
            #[cfg(target_arch = "x86_64")]
            if isa.is_avx512() {
                // SAFETY: an `Isa` says AVX-512 only where the CPU has it.
                unsafe { records_tile_avx512(&mut tl, fs, &other) };
                return;
            }
            #[cfg(target_arch = "x86_64")]
            if isa.is_avx2() {
                // SAFETY: an `Isa` says AVX2 only where the CPU has it.
                unsafe { records_tile_avx2(&mut tl, fs, &other) };
                return;
            }
            records_tile_baseline(&mut tl, fs, &other);
        }
    };
    // Tiles some primitive reaches may change (the next clear must refill them) and are
    // filled first where a clear is still pending.
    let reached: Vec<bool> = (0..ntiles).map(|t| batches.iter().any(|b| b.offsets[t] != b.offsets[t + 1])).collect();
    let tiles = fb.tiles_for_draw(&reached);
    debug_assert_eq!(tiles.len(), ntiles);
    if parallel && tiles.len() > 1 {
        // One tile per task: otherwise rayon cuts the tiles into a few runs per thread and
        // cuts a run again only when another thread steals it before it starts, so the run
        // holding a mesh's tiles (a tenth of the tiles, half the work) keeps one core busy
        // while the others wait.
        tiles.into_par_iter().enumerate().with_max_len(1).for_each(run_tile);
    } else {
        tiles.into_iter().enumerate().for_each(run_tile);
    }
    recycle(batches, outs, pre);
    pool::give_arena(arena);
    stats
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_rng::XorShift;

    /// Each tile's list holds exactly the entries whose box reaches it, in the order they
    /// were pushed, whether pushed with their box (`Bins::push`) or with their tiles found
    /// four at a time (`Bins::tiles4`, then `push_in`), with boxes of one tile and of many,
    /// partly or wholly outside the target.
    #[test]
    fn bins_file_each_entry_in_its_tiles_in_order() {
        let (tx, ty) = (5usize, 3usize);
        let t = TILE as i32;
        let mut rng = XorShift::new(0x9e37_79b9_7f4a_7c15);
        let mut many = 0;
        for round in 0..300 {
            let n = rng.below(41) as usize;
            let boxes: Vec<[i32; 4]> = (0..n)
                .map(|_| {
                    let (x0, y0) = (rng.below(7 * 64) as i32 - 64, rng.below(5 * 64) as i32 - 64);
                    let size = |rng: &mut XorShift| {
                        [1 + rng.below(8), 1 + rng.below(70), 1 + rng.below(200)][rng.below(3) as usize] as i32
                    };
                    let (w, h) = (size(&mut rng), size(&mut rng));
                    [x0, y0, x0 + w, y0 + h]
                })
                .collect();
            let mut bins = Bins::take(tx, ty, n);
            let in_lanes = round % 2 == 1;
            for (k, four) in boxes.chunks(4).enumerate() {
                if in_lanes {
                    // Lanes past the end are dropped ones: their boxes are computed and unused.
                    let col = |c: usize| std::array::from_fn(|l| four.get(l).map_or(0, |b| b[c]));
                    let tiles = bins.tiles4(&[col(0), col(1), col(2), col(3)]);
                    for (l, b) in four.iter().enumerate() {
                        bins.push_in((4 * k + l) as u32, tiles[l], || *b);
                    }
                } else {
                    for (l, b) in four.iter().enumerate() {
                        bins.push((4 * k + l) as u32, *b);
                    }
                }
            }
            many += bins.boxes.len();
            let batch = bins.bin(Records::<1>::take(&mut []), 0);
            assert_eq!(batch.binned, n);
            for y in 0..ty as i32 {
                for x in 0..tx as i32 {
                    let reaches =
                        |b: &[i32; 4]| b[0] < t * (x + 1) && b[2] > t * x && b[1] < t * (y + 1) && b[3] > t * y;
                    let want: Vec<u32> = (0..n as u32).filter(|&e| reaches(&boxes[e as usize])).collect();
                    let tile = y as usize * tx + x as usize;
                    assert_eq!(batch.tile_list(tile), &want[..], "round {round}, tile ({x}, {y}), lanes {in_lanes}");
                }
            }
            batch.records.give();
        }
        assert!(many > 1000, "boxes of many tiles were tested ({many})");
    }
}
