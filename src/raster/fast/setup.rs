//! Triangle setup (docs/raster.md §Primitives, §Coverage, §Attributes; docs/engine.md): perspective divide, viewport transform, snapping to
//! 8 sub-pixel bits, culling by the signed area of the snapped vertices, the canonical vertex
//! rotation, the exact i64 edge functions with the top-left tie rule, and the attribute planes
//! (depth linear in window space, varyings perspective-correct, GL/Vulkan's formula).
//!
//! One source of truth: coverage, culling and the attribute planes all come from the same
//! snapped integer vertices.

use crate::raster::clip::ClipVert;
use crate::raster::state::{CullFace, FrontFace, PolygonOffset, Viewport};
use crate::raster::target::MAX_SIZE;
pub use crate::raster::window::{
    HALF, MAX_VIEWPORT, MAX_WINDOW, Plane, SUB, SUBPIXEL_BITS, WinVert, floor_div_pow2, floor_i64,
};

/// Round half to even, for |x| < 2^51 (all snapped coordinates are below 2^49): adding and
/// removing 1.5·2^52 leaves the integer IEEE round-to-nearest-even chose. Equal to
/// `f64::round_ties_even` in value (−0 may come back as +0), without its libm call on
/// x86-64 targets lacking SSE4.1.
#[inline]
pub fn round_ties_even(x: f64) -> f64 {
    const M: f64 = 6_755_399_441_055_744.0;
    if x.abs() < 2_251_799_813_685_248.0 { (x + M) - M } else { x.round_ties_even() }
}

/// `snap`'s rounding constant, 1.5·2^52: adding and removing it rounds a value below 2^51 in
/// magnitude to an integer, half to even (the lane setup rounds with it too).
pub(crate) const SNAP_M: f64 = 6_755_399_441_055_744.0;

/// A window coordinate (|xw| < MAX_WINDOW, checked by the caller) snapped to sub-pixels:
/// round-half-even of xw·SUB, at most 2^48 in magnitude, so `round_ties_even`'s first branch
/// is the one taken and the integer conversion cannot saturate (one instruction, not the
/// saturating conversion's compare-and-select sequence).
#[inline(always)]
pub(crate) fn snap(xw: f64) -> i64 {
    let r = (xw * SUB as f64 + SNAP_M) - SNAP_M;
    // (The largest xw below 2^40 times SUB rounds up to 2^48 itself.)
    debug_assert!(r.abs() <= (1u64 << 48) as f64, "snap of {xw} outside the window limit");
    // SAFETY: |xw| < 2^40, so r is an integer of magnitude at most 2^48: finite, inside i64.
    unsafe { r.to_int_unchecked::<i64>() }
}

/// Perspective divide and viewport transform (GL 4.6 §13.8.1); depth range [0, 1]:
/// z_w = 0.5·z_ndc + 0.5. Returns None for w ≤ 0 or non-finite results (degenerate after
/// clipping: only a polygon through the eye can reach w = 0).
#[inline(always)]
pub fn to_window<const V: usize>(c: &ClipVert<V>, vp: &Viewport) -> Option<WinVert<V>> {
    let w = c.pos[3];
    if !(w > 0.0) {
        return None;
    }
    let inv_w = 1.0 / w;
    let xw = (c.pos[0] * inv_w + 1.0) * 0.5 * vp.width + vp.x;
    let yw = (c.pos[1] * inv_w + 1.0) * 0.5 * vp.height + vp.y;
    let zw = 0.5 * (c.pos[2] * inv_w) + 0.5;
    if !(xw.abs() < MAX_WINDOW && yw.abs() < MAX_WINDOW && zw.is_finite() && inv_w.is_finite()) {
        return None;
    }
    let mut var_w = [0.0; V];
    for k in 0..V {
        var_w[k] = c.var[k] * inv_w;
    }
    Some(WinVert { x: snap(xw), y: snap(yw), z: zw, inv_w, var_w })
}

/// A triangle ready for scan conversion: its coverage and depth (`TriGeom`) and its varyings'
/// planes.
#[derive(Clone, Copy, Debug)]
pub struct Tri<const V: usize> {
    pub geom: TriGeom,
    /// The varyings' planes (of f/w); a flat varying's plane is {c: its value, dx = dy = 0}
    /// (`set_flat`), its value read from c.
    pub var_w: [Plane; V],
}

/// A set-up triangle but for its varyings' planes: what coverage, depth and the early tests
/// read (the rasterizer computes the planes only once a fragment survives those tests).
#[derive(Clone, Copy, Debug)]
pub struct TriGeom {
    /// Edge i runs from vertex i to vertex i+1 of the canonical CCW order;
    /// E_i(p) = a·p_x + b·p_y + c in sub-pixel units, covered iff E_i + bias_i ≥ 0 for all i.
    /// `ec` holds c + bias (the tie rule's 0 or −1 folded in: the record is read for every
    /// tile a triangle touches, and smaller records stream faster).
    pub ea: [i64; 3],
    pub eb: [i64; 3],
    pub ec: [i64; 3],
    /// Pixel bounding box, inclusive-exclusive: [x0, x1) × [y0, y1), already clamped to the
    /// target and scissor (so within 0..=MAX_SIZE).
    pub bbox: [i32; 4],
    /// The canonical first vertex, in pixels.
    pub origin: [f64; 2],
    pub z: Plane,
    pub inv_w: Plane,
    pub front: bool,
}

/// The doubled signed area of the window triangle a, b, c (sub-pixel units², y up).
#[inline]
pub fn area2<const V: usize>(a: &WinVert<V>, b: &WinVert<V>, c: &WinVert<V>) -> i64 {
    (b.x - a.x) * (c.y - a.y) - (c.x - a.x) * (b.y - a.y)
}

/// GL's r for a 32-bit float depth buffer: 2^(e − 23), e the exponent of the largest |z| of
/// the primitive (z = m·2^e, 1 ≤ m < 2); z = 0 or denormal uses e = −126.
pub fn offset_unit_r(max_abs_z: f64) -> f64 {
    let z = max_abs_z as f32;
    let bits = z.to_bits();
    let biased = ((bits >> 23) & 0xff) as i32;
    let e = if biased == 0 { -126 } else { biased - 127 };
    // 2^(e − 23) exactly, from its bits (e − 23 lies in −149 … 105, normal in f64): `powi`
    // was a library call per triangle.
    f64::from_bits(((e - 23 + 1023) as u64) << 52)
}

/// What a triangle covers, decided from its snapped vertices alone: culled or not, its facing
/// and its pixel box inside `clamp` ([x0, y0, x1, y1) pixels). None when culled or empty.
/// `setup_triangle` decides by this same function, so a triangle binned by its box here is the
/// triangle set up later (the rasterizer bins first and sets up in the tile).
#[inline(always)]
pub fn coverage<const V: usize>(
    v: [&WinVert<V>; 3],
    cull: CullFace,
    front_face: FrontFace,
    clamp: [i64; 4],
) -> Option<Coverage> {
    coverage_xy([[v[0].x, v[0].y], [v[1].x, v[1].y], [v[2].x, v[2].y]], cull, front_face, clamp)
}

/// `coverage` from the snapped coordinates alone (what it reads of the vertices;
/// `setup_geometry` has them at hand). The lane setup, setup_lanes.rs, makes the same
/// decisions in lanes. The coordinates' differences must be at most 1e7·256 sub-pixels, as a
/// draw's are (`MAX_VIEWPORT`): the doubled area is exact i64 arithmetic, and far past that
/// its products overflow (a panic in a build with overflow checks).
#[inline(always)]
pub fn coverage_xy(v: [[i64; 2]; 3], cull: CullFace, front_face: FrontFace, clamp: [i64; 4]) -> Option<Coverage> {
    let a2 = (v[1][0] - v[0][0]) * (v[2][1] - v[0][1]) - (v[2][0] - v[0][0]) * (v[1][1] - v[0][1]);
    let front = crate::raster::spec::setup::cull(a2 as i128, cull, front_face)?;
    let xmin = v[0][0].min(v[1][0]).min(v[2][0]);
    let xmax = v[0][0].max(v[1][0]).max(v[2][0]);
    let ymin = v[0][1].min(v[1][1]).min(v[2][1]);
    let ymax = v[0][1].max(v[1][1]).max(v[2][1]);
    // Pixel x is a candidate iff its centre SUB·x + HALF lies in [xmin, xmax].
    let bbox = [
        floor_div_pow2(xmin - HALF + SUB - 1, SUBPIXEL_BITS).max(clamp[0]),
        floor_div_pow2(ymin - HALF + SUB - 1, SUBPIXEL_BITS).max(clamp[1]),
        (floor_div_pow2(xmax - HALF, SUBPIXEL_BITS) + 1).min(clamp[2]),
        (floor_div_pow2(ymax - HALF, SUBPIXEL_BITS) + 1).min(clamp[3]),
    ];
    if bbox[0] >= bbox[2] || bbox[1] >= bbox[3] {
        return None;
    }
    let small = |b: i64| b.clamp(i32::MIN as i64, i32::MAX as i64) as i32;
    Some(Coverage { area2: a2, front, bbox: [small(bbox[0]), small(bbox[1]), small(bbox[2]), small(bbox[3])] })
}

/// `coverage`'s answer for a triangle that is drawn.
#[derive(Clone, Copy, Debug)]
pub struct Coverage {
    /// The doubled signed area in submission order.
    pub area2: i64,
    pub front: bool,
    /// [x0, y0, x1, y1) pixels, inside the clamp rectangle.
    pub bbox: [i32; 4],
}

/// Builds a triangle from three window vertices in submission order. Returns None when culled
/// or empty inside `clamp` ([x0, y0, x1, y1] pixels). Flat varyings are set afterwards
/// (`Tri::set_flat`) from the provoking vertex.
#[inline(always)]
pub fn setup_triangle<const V: usize>(
    v: [&WinVert<V>; 3],
    cull: CullFace,
    front_face: FrontFace,
    offset: Option<PolygonOffset>,
    clamp: [i64; 4],
) -> Option<Tri<V>> {
    let (geom, planes) = setup_geometry(v, cull, front_face, offset, clamp)?;
    let mut var_w = [Plane::default(); V];
    planes.fill(&mut var_w);
    Some(Tri { geom, var_w })
}

/// The varyings' planes of a triangle, still to be computed: its vertices in canonical order
/// and the factors every plane shares (`setup_geometry`).
#[derive(Clone, Copy)]
pub struct PlaneSource<'a, const V: usize> {
    v: [&'a WinVert<V>; 3],
    d: [f64; 4],
    inv_d: f64,
}

impl<const V: usize> PlaneSource<'_, V> {
    /// The plane of each varying's f/w (the planes `setup_triangle` returns). (Inlined where
    /// it is called: `setup_triangle` builds its record in place with it; the tile's lazy
    /// planes call it from a function of their own, `LazyPlanes::compute`, where LLVM
    /// vectorises it — inlined into the tile loop, it was left scalar.)
    #[inline(always)]
    pub fn fill(&self, out: &mut [Plane; V]) {
        let v = &self.v;
        for k in 0..V {
            out[k] = plane_of(v[0].var_w[k], v[1].var_w[k], v[2].var_w[k], self.d, self.inv_d);
        }
    }
}

/// The plane through (0, 0, f0), (x1, y1, f1), (x2, y2, f2), d = [x1, y1, x2, y2], inv_d = 1 /
/// the doubled area in pixels².
#[inline(always)]
fn plane_of(f0: f64, f1: f64, f2: f64, d: [f64; 4], inv_d: f64) -> Plane {
    let [x1, y1, x2, y2] = d;
    let (d1, d2) = (f1 - f0, f2 - f0);
    Plane { c: f0, dx: (d1 * y2 - d2 * y1) * inv_d, dy: (d2 * x1 - d1 * x2) * inv_d }
}

/// The edge functions (a, b, c + bias) of a counter-clockwise triangle of snapped vertices in
/// canonical order (`TriGeom`'s), shared by setup and `TriRecord::geom`, so that a record
/// gives back the setup's integers.
#[inline(always)]
fn edge_functions(v: [[i64; 2]; 3]) -> ([i64; 3], [i64; 3], [i64; 3]) {
    let mut ea = [0i64; 3];
    let mut eb = [0i64; 3];
    let mut ec = [0i64; 3];
    for i in 0..3 {
        let (p, q) = (v[i], v[(i + 1) % 3]);
        let (dx, dy) = (q[0] - p[0], q[1] - p[1]);
        ea[i] = -dy;
        eb[i] = dx;
        // Wrapping: for a triangle that is rasterised every value here fits i64 (it reaches
        // the framebuffer, so its box and the window origin lie within the viewport's width
        // plus the target's, under 2^31.3 sub-pixels a side, and each product is below
        // 2^62.6), and the wrapping forms are then the exact ones. A setup made only for its
        // depth slope (polygon mode LINE's offset, over the whole clipped polygon, wherever
        // the viewport lies) may reach further, and its edge functions are never used: with
        // overflow checks on (a debug build) the plain forms panicked there.
        ec[i] = dy.wrapping_mul(p[0]).wrapping_sub(dx.wrapping_mul(p[1]));
        // Top-left rule in GL's y-up window: for a CCW triangle the interior lies left of each
        // edge; left edges run downwards (dy < 0), top edges run right-to-left (dy = 0, dx < 0).
        // That is (dy, dx) < (0, 0) in lexicographic order, i.e. for integers
        // dy + (dx < 0 ? −1 : 0) < 0, computed with shifts: an exclusive edge's c is lowered
        // by one. (Without branches or flags: the direction of a mesh's edges is anyone's guess.)
        let key = dy + (dx >> 63);
        ec[i] = ec[i].wrapping_sub(1 + (key >> 63));
    }
    (ea, eb, ec)
}

/// A snapped vertex in pixels (exact: a multiple of 1/SUB far below 2^53).
#[inline(always)]
pub(crate) fn origin_of(v: [i64; 2]) -> [f64; 2] {
    let s = SUB as f64;
    [v[0] as f64 / s, v[1] as f64 / s]
}

/// A set-up triangle as assembly stores it for the tiles: `Tri` with its canonical vertices'
/// snapped coordinates (i32) in place of the edge functions and the origin, which `geom`
/// makes again from them by setup's own functions. 64 bytes fewer than `Tri`: a record of
/// four varyings is three cache lines instead of four, and records are what a draw of
/// unshared triangles writes out and its tiles read back (for a triangle of (a), four lines
/// of records to a dozen pixels). A triangle whose coordinates do not fit i32 (a viewport
/// millions of pixels wide) keeps its `Tri`.
///
/// The layout is fixed (`repr(C)`) and packed so that the varyings' planes come last, in
/// order, from byte 80: a draw whose fragment shader reads only its first varyings has its
/// tiles read only the record's first lines (two for (a)'s two of four; `bytes_read`).
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
pub struct TriRecord<const V: usize> {
    pub xy: [[i32; 2]; 3],
    /// The pixel box [x0, x1) × [y0, y1) as x0, y0, x1, y1, each in 0..=`MAX_SIZE` (the box is
    /// clipped to the target), with the facing in bit 15 of x0.
    boxf: [u16; 4],
    pub z: Plane,
    pub inv_w: Plane,
    pub var_w: [Plane; V],
}

// SAFETY: i32s, u16s and f64s (`Plane`), for which zero bits are valid values (0 and 0.0),
// in a `repr(C)` struct without padding that matters (padding may hold anything).
unsafe impl<const V: usize> crate::raster::arena::Zeroable for TriRecord<V> {}

// Three lines with four varyings (a `Tri` is four), two with two; the planes from byte 80.
const _: () = assert!(std::mem::size_of::<TriRecord<4>>() == 192);
const _: () = assert!(std::mem::size_of::<TriRecord<2>>() == 128);
const _: () = assert!(std::mem::offset_of!(TriRecord<4>, var_w) == TriRecord::<4>::PLANES_AT);
const _: () = assert!(MAX_SIZE < 1 << 15);

impl<const V: usize> TriRecord<V> {
    /// Where the varyings' planes begin.
    pub const PLANES_AT: usize = 80;

    /// How many planes, from the first, hold those of the varyings `read` (bit k: varying k):
    /// up to the last one's.
    pub fn planes_read(read: u64) -> usize {
        (64 - read.leading_zeros() as usize).min(V)
    }

    /// The bytes from a record's start that hold everything a tile reads when the fragment
    /// shader reads the varyings `read`.
    pub fn bytes_read(read: u64) -> usize {
        Self::PLANES_AT + Self::planes_read(read) * std::mem::size_of::<Plane>()
    }

    /// This record made `r` in what a tile reads of it: the header and the first `planes`
    /// planes (the rest are left as they are: a kept slot's later lines are not written).
    #[inline(always)]
    pub fn set_from(&mut self, r: &TriRecord<V>, planes: usize) {
        self.xy = r.xy;
        self.boxf = r.boxf;
        self.z = r.z;
        self.inv_w = r.inv_w;
        // (Each plane tested, not a slice of a length known at run time: no call to memcpy.)
        for k in 0..V {
            if k < planes {
                self.var_w[k] = r.var_w[k];
            }
        }
    }

    /// A record of a box clipped to a target (`coverage`'s: each value in 0..=`MAX_SIZE`).
    #[inline(always)]
    pub fn new(xy: [[i32; 2]; 3], bbox: [i32; 4], front: bool, z: Plane, inv_w: Plane, var_w: [Plane; V]) -> Self {
        debug_assert!(bbox.iter().all(|&b| (0..=MAX_SIZE as i32).contains(&b)), "box {bbox:?} outside a target");
        let boxf = [bbox[0] as u16 | (front as u16) << 15, bbox[1] as u16, bbox[2] as u16, bbox[3] as u16];
        TriRecord { xy, boxf, z, inv_w, var_w }
    }

    /// The pixel box [x0, x1) × [y0, y1) as x0, y0, x1, y1.
    #[inline(always)]
    pub fn bbox(&self) -> [i32; 4] {
        let b = self.boxf;
        [(b[0] & 0x7fff) as i32, b[1] as i32, b[2] as i32, b[3] as i32]
    }

    /// Whether the triangle is front-facing.
    #[inline(always)]
    pub fn front(&self) -> bool {
        self.boxf[0] >> 15 != 0
    }

    /// The record of `t`, None when a coordinate does not fit i32 or the box is not inside
    /// 0..=`MAX_SIZE` (a box clipped to a target always is).
    #[inline(always)]
    pub fn of(t: &Tri<V>) -> Option<TriRecord<V>> {
        let g = &t.geom;
        if !g.bbox.iter().all(|&b| (0..=MAX_SIZE as i32).contains(&b)) {
            return None;
        }
        // Vertex 0 from the origin (exactly its coordinates over SUB), then each next one
        // along its edge: vertex i + 1 = vertex i + (b_i, −a_i).
        let s = SUB as f64;
        let v0 = [(g.origin[0] * s) as i64, (g.origin[1] * s) as i64];
        let v1 = [v0[0] + g.eb[0], v0[1] - g.ea[0]];
        let v2 = [v1[0] + g.eb[1], v1[1] - g.ea[1]];
        let small = |v: [i64; 2]| Some([i32::try_from(v[0]).ok()?, i32::try_from(v[1]).ok()?]);
        Some(TriRecord::new([small(v0)?, small(v1)?, small(v2)?], g.bbox, g.front, g.z, g.inv_w, t.var_w))
    }

    /// The setup's `TriGeom` (the same integers and planes).
    #[inline(always)]
    pub fn geom(&self) -> TriGeom {
        let v = self.xy.map(|[x, y]| [x as i64, y as i64]);
        let (ea, eb, ec) = edge_functions(v);
        TriGeom {
            ea,
            eb,
            ec,
            bbox: self.bbox(),
            origin: origin_of(v[0]),
            z: self.z,
            inv_w: self.inv_w,
            front: self.front(),
        }
    }
}

/// The widest and tallest (in sub-pixels) a record's triangle may be for `block_mask`: its
/// edge values over a block are then far inside i32.
const BLOCK_EXTENT: i32 = 16 * SUB as i32;

/// Whether the triangle of vertices `v` is at most `BLOCK_EXTENT` wide and tall: whether
/// each edge spans at most that in x and in y (of three points, the two farthest apart in x
/// are an edge's ends, and so in y). The spans are differences of i32 that wrap; they are
/// still exact tests, because a drawn triangle lies in its viewport, so its true spans are at
/// most `MAX_VIEWPORT`·SUB < 2^31.3 sub-pixels, and a wrapped one (2^32 less) is then far
/// past the limit (asserted below; |i32::MIN| read as u32 is 2^31, past it too).
#[inline(always)]
fn small_edges(v: [[i32; 2]; 3]) -> bool {
    (0..3).all(|i| {
        let (p, q) = (v[i], v[(i + 1) % 3]);
        let span = |c: usize| q[c].wrapping_sub(p[c]).wrapping_abs() as u32;
        span(0) <= BLOCK_EXTENT as u32 && span(1) <= BLOCK_EXTENT as u32
    })
}
// A wrapped span, 2^32 less its true value, is past the limit for every true one a viewport
// allows.
const _: () = assert!(MAX_VIEWPORT * (SUB as f64) < ((1u64 << 32) - BLOCK_EXTENT as u64 - 1) as f64);

impl<const V: usize> TriRecord<V> {
    /// The coverage of a small triangle in the block of 8×8 pixels from (xb, yb), inside the
    /// pixels [x0, x1) × [y0, y1) (its box in the tile, within the block): byte r is row
    /// yb + r, bit c column xb + c — the mask `TriGeom::mask_rows` gives there, shifted into
    /// the block. From the vertices directly: edge i's function written from its own first
    /// vertex, E(p) = −dy·(px − xi) + dx·(py − yi) − bias, is the setup's (`edge_functions`:
    /// a·px + b·py + c with c = dy·xi − dx·yi − bias) term for term, and for a triangle at
    /// most `BLOCK_EXTENT` wide and tall every value over the block is below 2^27 in
    /// magnitude, so the i32 lanes are exact. None for a larger triangle.
    #[inline(always)]
    pub fn block_mask<const AVX2: bool>(&self, xb: i64, yb: i64, [x0, y0, x1, y1]: [i64; 4]) -> Option<u64> {
        // The block's first centre (bounded by the box, which is near the vertices).
        let (px, py) = ((xb * SUB + HALF) as i32, (yb * SUB + HALF) as i32);
        // The same integers in lanes: the three edges' set-up at once (the scalar form below
        // is mostly moves between registers and the stack),
        // the rows' signs straight into quad order, cut to the box by the windows' tables.
        #[cfg(all(target_arch = "x86_64", not(feature = "portable-lanes")))]
        if AVX2 {
            let window = quad_window([x0, y0, x1, y1], xb, yb);
            // SAFETY: `AVX2` is true only in code compiled for AVX2, which runs only where the
            // CPU has it (raster::isa).
            return unsafe { block_avx2(&self.xy, px, py) }.map(|cov| cov & window);
        }
        let window = ((1u64 << (x1 - xb)) - 1) & !((1u64 << (x0 - xb)) - 1);
        let bits = self.block_rows(px, py, y1 - yb, window)?;
        // Row yb is outside the box when y0 is odd.
        Some(quads_of_rows(if y0 > yb { bits & !0xff } else { bits }))
    }

    /// `block_mask`'s rows (byte r: row r) from the block's first centre (px, py), in portable
    /// lanes: None past `BLOCK_EXTENT`.
    #[inline(always)]
    fn block_rows(&self, px: i32, py: i32, rows: i64, window: u64) -> Option<u64> {
        let v = self.xy;
        if !small_edges(v) {
            return None;
        }
        let (mut k, mut sx, mut dk) = ([0i32; 3], [0i32; 3], [0i32; 3]);
        for i in 0..3 {
            let (p, q) = (v[i], v[(i + 1) % 3]);
            let (dx, dy) = (q[0] - p[0], q[1] - p[1]);
            // `edge_functions`' bias, in i32: 1 for an exclusive edge, (dy, dx) ≥ (0, 0).
            let key = dy + (dx >> 31);
            let bias = 1 + (key >> 31);
            k[i] = -dy * (px - p[0]) + dx * (py - p[1]) - bias;
            (sx[i], dk[i]) = (-dy * SUB as i32, dx * SUB as i32);
        }
        Some(rows_for::<false>(k, sx, dk, rows, window))
    }
}

/// A block's coverage by rows (byte r: row r, bit c: column c) in quad order: bits 4q … 4q + 3
/// are quad q = 4k + j's lanes — bit 4q + l lane l: columns 2j and 2j + 1 of row 2k (lanes 0
/// and 1), then of row 2k + 1 (2 and 3). Each row's four pairs of columns spread to every
/// fourth pair of bits, the even rows' into the nibbles' low halves and the odd rows' into
/// their high halves.
#[inline(always)]
pub const fn quads_of_rows(rows: u64) -> u64 {
    const EVEN_ROWS: u64 = 0x00ff_00ff_00ff_00ff;
    // Within each 16 bits, the low byte's pairs of bits to bits 0–1, 4–5, 8–9 and 12–13.
    const fn spread(x: u64) -> u64 {
        let x = (x | x << 4) & 0x0f0f_0f0f_0f0f_0f0f;
        (x | x << 2) & 0x3333_3333_3333_3333
    }
    spread(rows & EVEN_ROWS) | spread((rows >> 8) & EVEN_ROWS) << 2
}

/// The box [x0, x1) × [y0, y1)'s pixels in the block from (xb, yb) (x0 − xb and y0 − yb 0 or
/// 1, x1 − xb and y1 − yb at most 8), in quad order: the AVX2 block masks' window.
#[cfg(all(target_arch = "x86_64", not(feature = "portable-lanes")))]
#[inline(always)]
fn quad_window([x0, y0, x1, y1]: [i64; 4], xb: i64, yb: i64) -> u64 {
    let (c0, c1, r0, r1) = ((x0 - xb) as usize, (x1 - xb) as usize, (y0 - yb) as usize, (y1 - yb) as usize);
    QUAD_COLUMNS[c0 & 1][c1 & 15] & QUAD_ROWS[r0 & 1][r1 & 15]
}

/// The columns c0 … c1 − 1 (c0 ∈ {0, 1}, c1 ≤ 8) of every row of a block, in quad order
/// (`quads_of_rows`).
#[cfg(all(target_arch = "x86_64", not(feature = "portable-lanes")))]
static QUAD_COLUMNS: [[u64; 16]; 2] = window_table(false);

/// The rows r0 … r1 − 1 (r0 ∈ {0, 1}, r1 ≤ 8) of a block, in quad order.
#[cfg(all(target_arch = "x86_64", not(feature = "portable-lanes")))]
static QUAD_ROWS: [[u64; 16]; 2] = window_table(true);

/// `QUAD_COLUMNS` (`rows` false) or `QUAD_ROWS`: entry [lo][hi] the run lo … hi − 1 of the
/// block's columns in every row, or of its rows whole.
#[cfg(all(target_arch = "x86_64", not(feature = "portable-lanes")))]
const fn window_table(rows: bool) -> [[u64; 16]; 2] {
    // The bits lo … hi − 1 of a u64 (hi ≤ 64).
    const fn run(lo: u32, hi: u32) -> u64 {
        (if hi == 64 { !0 } else { (1u64 << hi) - 1 }) & !((1u64 << lo) - 1)
    }
    let mut t = [[0u64; 16]; 2];
    let mut lo = 0;
    while lo < 2 {
        let mut hi = lo;
        while hi <= 8 {
            let by_rows = if rows {
                run(8 * lo as u32, 8 * hi as u32)
            } else {
                run(lo as u32, hi as u32) * 0x0101_0101_0101_0101
            };
            t[lo][hi] = quads_of_rows(by_rows);
            hi += 1;
        }
        lo += 1;
    }
    t
}

/// The masks of `rows` rows of eight columns (byte r: row r, bit c: column c, within
/// `window`): a column is covered where no edge value k[i] + c·sx[i] + r·dk[i] is negative,
/// every value exact in i32 (the callers' bounds). In 256-bit lanes (`rows_avx2`) in code
/// compiled for AVX2, else in portable lanes — the same integers, so the same masks
/// (`mask_rows_are_the_spans` and `block_masks_are_the_coverage` run both).
#[inline(always)]
fn rows_for<const AVX2: bool>(k: [i32; 3], sx: [i32; 3], dk: [i32; 3], rows: i64, window: u64) -> u64 {
    // (The portable lanes' build has no AVX2 form.)
    #[cfg(all(target_arch = "x86_64", not(feature = "portable-lanes")))]
    if AVX2 {
        // SAFETY: `AVX2` is true only in code compiled for AVX2, which runs only where the
        // CPU has it (raster::isa).
        return unsafe { rows_avx2(k, sx, dk, rows, window) };
    }
    rows_portable(k, sx, dk, rows, window)
}

/// `rows_avx2`'s masks in portable lanes (`covered`): eight columns k[i] + c·sx[i] of each
/// edge, four by additions and four more by one step of four, each row dk[i] more.
#[inline(always)]
fn rows_portable(k: [i32; 3], sx: [i32; 3], dk: [i32; 3], rows: i64, window: u64) -> u64 {
    let mut e: EdgeLanes = [[0i32; MASK_COLUMNS as usize]; 3];
    for i in 0..3 {
        let lo = [k[i], k[i] + sx[i], k[i] + 2 * sx[i], k[i] + 3 * sx[i]];
        let sx4 = 4 * sx[i];
        e[i] = [lo[0], lo[1], lo[2], lo[3], lo[0] + sx4, lo[1] + sx4, lo[2] + sx4, lo[3] + sx4];
    }
    let mut bits = 0u64;
    for r in 0..rows {
        bits |= (covered(&e) as u64 & window) << (8 * r);
        for i in 0..3 {
            for c in 0..MASK_COLUMNS as usize {
                e[i][c] += dk[i];
            }
        }
    }
    bits
}

/// The canonical vertex order of a triangle of snapped vertices `v` (submission order) with
/// doubled signed area `a2`: counter-clockwise, then rotated so the lowest (y, then x) vertex
/// comes first, so the same triangle gives the same setup whatever its winding or first vertex.
/// The setup's vertex k is `v[order[k]]`.
#[inline(always)]
pub fn canonical_order(v: [[i64; 2]; 3], a2: i64) -> [usize; 3] {
    let ccw = if a2 < 0 { [0, 2, 1] } else { [0, 1, 2] };
    // (The first lowest, as `min_by_key` gives it, written out: the iterator was a call a
    // triangle.)
    let below = |i: usize, j: usize| (v[ccw[i]][1], v[ccw[i]][0]) < (v[ccw[j]][1], v[ccw[j]][0]);
    let low01 = if below(1, 0) { 1 } else { 0 };
    let first = if below(2, low01) { 2 } else { low01 };
    [ccw[first], ccw[(first + 1) % 3], ccw[(first + 2) % 3]]
}

/// `setup_triangle` without the varyings' planes, and what computes them: the rasterizer
/// computes them only for a triangle some fragment of which survives the early tests (the
/// same planes, later).
#[inline(always)]
pub fn setup_geometry<const V: usize>(
    v: [&WinVert<V>; 3],
    cull: CullFace,
    front_face: FrontFace,
    offset: Option<PolygonOffset>,
    clamp: [i64; 4],
) -> Option<(TriGeom, PlaneSource<'_, V>)> {
    let xy = [[v[0].x, v[0].y], [v[1].x, v[1].y], [v[2].x, v[2].y]];
    let Coverage { area2: a2, front, bbox } = coverage_xy(xy, cull, front_face, clamp)?;
    // (References are reordered, not the vertices: with their varyings they are large.)
    let order = canonical_order(xy, a2);
    let v = [v[order[0]], v[order[1]], v[order[2]]];
    let area = a2.abs();

    let (ea, eb, ec) = edge_functions([[v[0].x, v[0].y], [v[1].x, v[1].y], [v[2].x, v[2].y]]);

    let s = SUB as f64;
    let [x0, y0] = origin_of([v[0].x, v[0].y]);
    let (x1, y1) = ((v[1].x - v[0].x) as f64 / s, (v[1].y - v[0].y) as f64 / s);
    let (x2, y2) = ((v[2].x - v[0].x) as f64 / s, (v[2].y - v[0].y) as f64 / s);
    let inv_d = (s * s) / area as f64;
    let d = [x1, y1, x2, y2];
    let plane = |f0: f64, f1: f64, f2: f64| plane_of(f0, f1, f2, d, inv_d);
    let mut z = plane(v[0].z, v[1].z, v[2].z);
    if let Some(o) = offset {
        let m = z.dx.abs().max(z.dy.abs());
        let zmax = v.iter().map(|p| p.z.abs()).fold(0.0, f64::max);
        z.c += m * o.factor as f64 + offset_unit_r(zmax) * o.units as f64;
    }
    let inv_w = plane(v[0].inv_w, v[1].inv_w, v[2].inv_w);
    Some((TriGeom { ea, eb, ec, bbox, origin: [x0, y0], z, inv_w, front }, PlaneSource { v, d, inv_d }))
}

/// max(|∂z/∂x|, |∂z/∂y|) of the depth plane of a triangle of window vertices in submission
/// order (polygon mode LINE's offset slope, over a polygon's first three vertices), from the
/// plane `setup_geometry` would set up; 0 for zero area.
pub fn depth_slope<const V: usize>(v: [&WinVert<V>; 3]) -> f64 {
    let xy = [[v[0].x, v[0].y], [v[1].x, v[1].y], [v[2].x, v[2].y]];
    let a2 = (xy[1][0] - xy[0][0]) as i128 * (xy[2][1] - xy[0][1]) as i128
        - (xy[2][0] - xy[0][0]) as i128 * (xy[1][1] - xy[0][1]) as i128;
    if a2 == 0 {
        return 0.0;
    }
    let order = canonical_order(xy, if a2 < 0 { -1 } else { 1 });
    let v = [v[order[0]], v[order[1]], v[order[2]]];
    let s = SUB as f64;
    let (x1, y1) = ((v[1].x - v[0].x) as f64 / s, (v[1].y - v[0].y) as f64 / s);
    let (x2, y2) = ((v[2].x - v[0].x) as f64 / s, (v[2].y - v[0].y) as f64 / s);
    let z = plane_of(v[0].z, v[1].z, v[2].z, [x1, y1, x2, y2], (s * s) / a2.unsigned_abs() as f64);
    z.dx.abs().max(z.dy.abs())
}

impl<const V: usize> Tri<V> {
    /// Makes the varyings with bit k of `mask` flat, with the provoking vertex's `values`.
    #[inline]
    pub fn set_flat(&mut self, mask: u64, values: &[f32; V]) {
        set_flat_planes(&mut self.var_w, mask, values);
    }
}

/// Varying k's plane, for each bit k of `mask`, made flat: {c: the provoking vertex's value,
/// dx = dy = 0} (`Tri::set_flat`, and the rasterizer's lazily computed planes).
#[inline]
pub fn set_flat_planes<const V: usize>(planes: &mut [Plane; V], mask: u64, values: &[f32; V]) {
    if mask == 0 {
        return;
    }
    for k in 0..V {
        if mask & (1 << k) != 0 {
            planes[k] = Plane { c: values[k] as f64, dx: 0.0, dy: 0.0 };
        }
    }
}

impl TriGeom {
    /// The covered pixels [lo, hi) of row y, from the edge functions alone (exact integers),
    /// intersected with [xlo, xhi); an empty span may come back as any (l, h) with l ≥ h.
    /// The one-row form: the rasterizer takes a triangle's rows in turn (`row_spans`,
    /// `spans_from`), and both are tested against this.
    ///
    /// Each edge's bound is estimated with one f64 division and settled by one exact i64
    /// test, with selects rather than branches: a small triangle's edges cross its rows at
    /// places no predictor guesses, and the mispredictions cost more than the arithmetic.
    /// The estimate x0 (the root r = −k/step, clamped to [xlo − 1, xhi + 1], truncated) only
    /// says which integer to test; the test decides. Why one test suffices: where r lies in
    /// (or near) the window, |r| < 2^15 and the quotient's relative error (k rounded to f64,
    /// then divided) of about 2^−52 is below 2^−37, while a root that is not an integer lies
    /// at least 1/|step| > 2^−30 from one (|step| < 2^30 is checked: an edge more than 16384
    /// pixels tall goes to `span_search`). So truncation lands on the bound's integer
    /// neighbour on the known side: a rising edge's first covered x is x0 or x0 + 1, a falling
    /// edge's last x0 − 1 or x0; where r is beyond the clamp, x0 is the clamp and its test
    /// keeps or empties the window. `spans_are_exactly_the_covered_centres` and
    /// `spans_of_far_reaching_triangles` compare with per-pixel coverage.
    #[inline]
    pub fn span(&self, y: i64, xlo: i64, xhi: i64) -> (i64, i64) {
        if xlo >= xhi {
            return (xlo, xlo);
        }
        if (self.ea[0].unsigned_abs() | self.ea[1].unsigned_abs() | self.ea[2].unsigned_abs()) >= STEEP {
            return self.span_search(y, xlo, xhi);
        }
        let py = y * SUB + HALF;
        let (mut lo, mut hi) = (xlo, xhi);
        let mut outside = false;
        let (elo, ehi) = ((xlo - 1) as f64, (xhi + 1) as f64);
        for i in 0..3 {
            let a = self.ea[i];
            // E(x) = a·(SUB·x + HALF) + b·py + c + bias = step·x + k; x is covered by this
            // edge iff E(x) ≥ 0.
            let k = a * HALF + self.eb[i] * py + self.ec[i];
            let step = a * SUB;
            // A horizontal edge divides by 1 instead of 0 (its estimate is not used).
            let divisor = step | (step == 0) as i64;
            let miss;
            (lo, hi, miss) = settle_edge(-(k as f64) / divisor as f64, elo, ehi, step, k, lo, hi);
            outside |= miss;
        }
        (lo, if outside { lo } else { hi })
    }

    /// `span` by search (its way for coordinates whose edge values an f64 estimate cannot
    /// place within one pixel; also its tested reference). Per edge, two exact tests at the window's ends settle most edges without a division
    /// (the window wholly inside the half-plane, or wholly outside). Otherwise the bound lies
    /// strictly inside the window: it is estimated with one f64 division, clamped into the
    /// window, and corrected by exact i64 tests, so the result is the exact integer bound (the
    /// estimate only saves the cost of an i64 division; it never decides a pixel).
    #[cold]
    pub fn span_search(&self, y: i64, xlo: i64, xhi: i64) -> (i64, i64) {
        let py = y * SUB + HALF;
        let (mut lo, mut hi) = (xlo, xhi);
        if lo >= hi {
            return (lo, lo);
        }
        for i in 0..3 {
            let a = self.ea[i];
            // E(x) = a·(SUB·x + HALF) + b·py + c + bias ≥ 0, i.e. step·x + k ≥ 0
            let k = a * HALF + self.eb[i] * py + self.ec[i];
            let step = a * SUB;
            let inside = |x: i64| step * x + k >= 0;
            if step > 0 {
                // E rises with x: the span starts at the smallest x with E ≥ 0.
                if inside(lo) {
                    continue;
                }
                if !inside(hi - 1) {
                    return (lo, lo);
                }
                // lo < bound ≤ hi − 1
                let e = -(k as f64) / step as f64;
                let mut x = e.clamp((lo + 1) as f64, (hi - 1) as f64) as i64;
                while !inside(x) {
                    x += 1;
                }
                while inside(x - 1) {
                    x -= 1;
                }
                lo = x;
            } else if step < 0 {
                // E falls with x: the span ends after the largest x with E ≥ 0.
                if inside(hi - 1) {
                    continue;
                }
                if !inside(lo) {
                    return (lo, lo);
                }
                // lo ≤ last < hi − 1
                let e = k as f64 / -(step as f64);
                let mut x = e.clamp(lo as f64, (hi - 2) as f64) as i64;
                while !inside(x) {
                    x -= 1;
                }
                while inside(x + 1) {
                    x += 1;
                }
                hi = x + 1;
            } else if k < 0 {
                return (lo, lo);
            }
        }
        (lo, hi)
    }

    /// `span` for the rows y0, y0 + 1, … in turn (`SpanWalker::next_row`): the same spans, with
    /// each edge's bound found once at y0 and then carried to the next row in exact integer
    /// steps, as a scanline rasterizer walks its edges (a triangle several rows tall needs no
    /// division per row).
    #[inline]
    pub fn spans_from(&self, y0: i64, xlo: i64, xhi: i64) -> SpanWalker {
        let py = y0 * SUB + HALF;
        let mut edges = [EdgeWalk::default(); 3];
        for i in 0..3 {
            let a = self.ea[i];
            // E at pixel x of row y0 is step·x + k; one row up adds dk.
            let (step, k, dk) = (a * SUB, a * HALF + self.eb[i] * py + self.ec[i], self.eb[i] * SUB);
            edges[i] = if step > 0 {
                // First covered x: ⌈−k/step⌉ = ⌊(−k + step − 1)/step⌋.
                EdgeWalk::new(Bound::Low, -k + step - 1, -dk, step)
            } else if step < 0 {
                // Last covered x: ⌊k/−step⌋.
                EdgeWalk::new(Bound::High, k, dk, -step)
            } else {
                EdgeWalk { bound: Bound::Level, q: k, dq: dk, ..EdgeWalk::default() }
            };
        }
        SpanWalker { edges, xlo, xhi }
    }

    /// `span` for the rows y0, y0 + 1, … in turn (`RowSpans::next_row`), with what does not
    /// change from row to row found once: each edge's value at the row start is carried by an
    /// exact integer step, and its estimate multiplies by the edge's reciprocal instead of
    /// dividing. The same spans (`row_spans_are_the_spans`): the estimate's relative error
    /// grows from about 2^−52 to 2^−51, still far below a root's 2^−30 from an integer.
    #[inline]
    pub fn row_spans(&self, y0: i64, xlo: i64, xhi: i64) -> RowSpans {
        let py = y0 * SUB + HALF;
        let steep = (self.ea[0].unsigned_abs() | self.ea[1].unsigned_abs() | self.ea[2].unsigned_abs()) >= STEEP;
        let mut edges = [RowEdge::default(); 3];
        for i in 0..3 {
            let a = self.ea[i];
            let step = a * SUB;
            // A horizontal edge multiplies by 1 instead of 1/0 (its estimate is not used).
            let divisor = step | (step == 0) as i64;
            edges[i] = RowEdge {
                k: a * HALF + self.eb[i] * py + self.ec[i],
                dk: self.eb[i] * SUB,
                step,
                neg_inv: -1.0 / divisor as f64,
            };
        }
        RowSpans { edges, xlo, xhi, y: y0, elo: (xlo - 1) as f64, ehi: (xhi + 1) as f64, steep }
    }

    /// Whether the centre of pixel (x, y) is covered: the per-pixel form of `span`, for tests.
    pub fn covers(&self, x: i64, y: i64) -> bool {
        let (px, py) = (x * SUB + HALF, y * SUB + HALF);
        (0..3).all(|i| self.ea[i] * px + self.eb[i] * py + self.ec[i] >= 0)
    }
}

/// Edges at least this tall (in sub-pixels: |a| = |dy|) are beyond `span`'s estimate
/// argument (|step| < 2^30) and searched instead.
const STEEP: u64 = 1 << (30 - SUBPIXEL_BITS);

/// One edge in `RowSpans`: E(x) = step·x + k on the current row, k rising by dk a row;
/// neg_inv = −1/step (1 for a horizontal edge).
#[derive(Clone, Copy, Debug, Default)]
struct RowEdge {
    k: i64,
    dk: i64,
    step: i64,
    neg_inv: f64,
}

/// The spans of consecutive rows of one triangle, each found as `span` finds it
/// (`Tri::row_spans`).
pub struct RowSpans {
    edges: [RowEdge; 3],
    xlo: i64,
    xhi: i64,
    y: i64,
    elo: f64,
    ehi: f64,
    /// An edge too tall for the estimate: every row goes to `span_search`.
    steep: bool,
}

impl RowSpans {
    /// The next row's span [lo, hi) (empty when lo ≥ hi).
    #[inline]
    pub fn next_row(&mut self, tri: &TriGeom) -> (i64, i64) {
        let (xlo, xhi) = (self.xlo, self.xhi);
        let y = self.y;
        self.y += 1;
        if self.steep || xlo >= xhi {
            return if xlo >= xhi { (xlo, xlo) } else { tri.span_search(y, xlo, xhi) };
        }
        let (mut lo, mut hi) = (xlo, xhi);
        let mut outside = false;
        for e in &mut self.edges {
            let (k, step) = (e.k, e.step);
            e.k += e.dk;
            let miss;
            (lo, hi, miss) = settle_edge(k as f64 * e.neg_inv, self.elo, self.ehi, step, k, lo, hi);
            outside |= miss;
        }
        (lo, if outside { lo } else { hi })
    }
}

/// One edge's part of a row's span (`TriGeom::span`, `RowSpans`): the estimate `e` of where
/// E(x) = step·x + k crosses 0, clamped to [elo, ehi] = [xlo − 1, xhi + 1] and truncated, names
/// the integer whose exact test settles the bound (`span` argues why one test suffices); the
/// span [lo, hi) narrowed by it, and whether the edge is horizontal and misses the row (a
/// horizontal edge covers the whole row or none of it). Selects, not branches.
#[inline(always)]
fn settle_edge(e: f64, elo: f64, ehi: f64, step: i64, k: i64, lo: i64, hi: i64) -> (i64, i64, bool) {
    let e = if e > elo { e } else { elo };
    let e = if e < ehi { e } else { ehi };
    // SAFETY: e lies in [xlo − 1, xhi + 1], finite and well inside i64.
    let x0: i64 = unsafe { e.to_int_unchecked() };
    let covered = step * x0 + k >= 0;
    let first = x0 + !covered as i64;
    let end = x0 + covered as i64;
    let lo = if (step > 0) & (first > lo) { first } else { lo };
    let hi = if (step < 0) & (end < hi) { end } else { hi };
    (lo, hi, (step == 0) & (k < 0))
}

/// Widest window (in columns) and most rows that `TriGeom::mask_rows` takes.
pub const MASK_COLUMNS: i64 = 8;
pub const MASK_ROWS: i64 = 8;

/// The spans of consecutive rows of a small triangle, from their coverage masks: one byte a
/// row, found all at once by `TriGeom::mask_rows`.
pub struct MaskRows {
    /// Byte r: the covered columns xlo … xlo + 7 of row r (the next row in the low byte).
    bits: u64,
    xlo: i64,
}

type EdgeLanes = [[i32; MASK_COLUMNS as usize]; 3];

impl TriGeom {
    /// `span` for the rows y0 … y0 + rows − 1 in turn (`MaskRows::next_row`), for a window of at
    /// most `MASK_COLUMNS` columns and `MASK_ROWS` rows: each row's covered centres as a bit
    /// mask, from the edge functions themselves (E ≥ 0 at every centre, as `covers`), so
    /// nothing is estimated; the mask of a row of a convex triangle is one run, and its ends
    /// are the span. The edge values are exact in i32 lanes, stepped a row at a time by exact
    /// additions, where every one of them over the window and rows is below 2^31 in magnitude,
    /// which is checked: None otherwise (a large or far-reaching triangle), and for larger
    /// windows. (All rows are found here, in registers: carried from row to row through
    /// memory, the lanes' reloads stalled on their stores.)
    #[inline(always)]
    pub fn mask_rows(&self, y0: i64, rows: i64, xlo: i64, xhi: i64) -> Option<MaskRows> {
        self.mask_rows_for::<false>(y0, rows, xlo, xhi)
    }

    /// `mask_rows` as compiled for an instruction set: `AVX2` true only inside code compiled
    /// for AVX2 (scan.rs's `raster_triangle_avx2`), where each row's eight columns of the three
    /// edges are one 256-bit register apiece (`rows_avx2`) rather than two 128-bit halves —
    /// the same integers, so the same masks (`mask_rows_are_the_spans` runs both).
    #[inline(always)]
    pub fn mask_rows_for<const AVX2: bool>(&self, y0: i64, rows: i64, xlo: i64, xhi: i64) -> Option<MaskRows> {
        let n = xhi - xlo;
        if n <= 0 || n > MASK_COLUMNS || !(0..=MASK_ROWS).contains(&rows) {
            return None;
        }
        let (px, py) = (xlo * SUB + HALF, y0 * SUB + HALF);
        let (k0, sx0, dk) = self.edge_lanes(px, py, rows)?;
        let bits = rows_for::<AVX2>(k0, sx0, dk, rows, (1u64 << n) - 1);
        Some(MaskRows { bits, xlo })
    }

    /// The coverage of the pixels [x0, x1) × [y0, y1) — a box inside the block of 8×8 pixels
    /// from (xb, yb) = (x0 & !1, y0 & !1) — in quad order (`quads_of_rows`), from the edge
    /// functions as `mask_rows` takes them (None where they do not fit its i32 lanes): the
    /// block's mask `raster_triangle_body` walks, made in that order rather than moved into it.
    /// `AVX2` as for `mask_rows_for`.
    #[inline(always)]
    pub fn block_quads_for<const AVX2: bool>(&self, [x0, y0, x1, y1]: [i64; 4]) -> Option<u64> {
        let (xb, yb) = (x0 & !1, y0 & !1);
        let (n, rows) = (x1 - xb, y1 - yb);
        if x0 >= x1 || y0 >= y1 || n > MASK_COLUMNS || rows > MASK_ROWS {
            return None;
        }
        let (k, sx, dk) = self.edge_lanes(xb * SUB + HALF, yb * SUB + HALF, rows)?;
        #[cfg(all(target_arch = "x86_64", not(feature = "portable-lanes")))]
        if AVX2 {
            let window = quad_window([x0, y0, x1, y1], xb, yb);
            // SAFETY: `AVX2` is true only in code compiled for AVX2, which runs only where the
            // CPU has it (raster::isa).
            return Some(unsafe { quads_avx2(k, sx, dk) } & window);
        }
        let window = ((1u64 << n) - 1) & !((1u64 << (x0 - xb)) - 1);
        let bits = rows_for::<false>(k, sx, dk, rows, window);
        // Row yb is outside the box when y0 is odd.
        Some(quads_of_rows(if y0 > yb { bits & !0xff } else { bits }))
    }

    /// Each edge's value at the centre (px, py) in sub-pixels, its step a column and a row, in
    /// i32, where every value over eight columns and `rows` rows from there is exact in i32;
    /// None otherwise.
    #[inline(always)]
    fn edge_lanes(&self, px: i64, py: i64, rows: i64) -> Option<([i32; 3], [i32; 3], [i32; 3])> {
        let (mut k0, mut sx0, mut dk) = ([0i32; 3], [0i32; 3], [0i32; 3]);
        for i in 0..3 {
            let (a, b) = (self.ea[i], self.eb[i]);
            let (ua, ub) = (a.unsigned_abs(), b.unsigned_abs());
            // Edges this long never pass the bound below; the test keeps the products in range.
            if (ua | ub) >= 1 << 22 {
                return None;
            }
            let k = a * px + b * py + self.ec[i];
            let (sx, sy) = (a * SUB, b * SUB);
            // |k| + 7·|sx| + rows·|sy|, with |sx| = SUB·|a| and |sy| = SUB·|b|. (|k| < 2^63 and
            // the rest is below 2^34, so the u64 sum cannot wrap.)
            let most = k.unsigned_abs() + ((ua * (MASK_COLUMNS - 1) as u64 + ub * rows as u64) << SUBPIXEL_BITS);
            if most > i32::MAX as u64 {
                return None;
            }
            // Exact in i32 now (bounded above).
            (k0[i], sx0[i], dk[i]) = (k as i32, sx as i32, sy as i32);
        }
        Some((k0, sx0, dk))
    }
}

/// Bit c: column c's centre is covered — all three edge values ≥ 0, that is, their OR has no
/// sign bit. (SSE2 on x86-64; the portable form elsewhere, and on x86-64 too under
/// the `portable-lanes` feature, which CI tests.)
#[cfg(all(target_arch = "x86_64", not(feature = "portable-lanes")))]
#[inline(always)]
fn covered(e: &EdgeLanes) -> u32 {
    use std::arch::x86_64::*;
    // SAFETY: SSE2 is part of x86-64; the loads read 4 of the 8 lanes of each array.
    unsafe {
        let half = |h: usize| {
            let l = |i: usize| _mm_loadu_si128(e[i].as_ptr().add(4 * h) as *const __m128i);
            let any_negative = _mm_or_si128(_mm_or_si128(l(0), l(1)), l(2));
            _mm_movemask_ps(_mm_castsi128_ps(any_negative)) as u32
        };
        !(half(0) | half(1) << 4) & 0xff
    }
}

/// `mask_rows`'s rows in 256-bit lanes: edge i's value at column c of the first row is
/// k[i] + c·sx[i] (a multiply-low of values whose product is below 2^31, checked by the
/// caller, so exact), each next row dk[i] more; row r's mask (byte r) has bit c set iff no
/// edge is negative there, within `window`.
#[cfg(all(target_arch = "x86_64", not(feature = "portable-lanes")))]
#[target_feature(enable = "avx2,bmi1,bmi2,lzcnt,popcnt")]
#[inline]
unsafe fn rows_avx2(k: [i32; 3], sx: [i32; 3], dk: [i32; 3], rows: i64, window: u64) -> u64 {
    use std::arch::x86_64::*;
    let c = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    let lane = |i: usize| _mm256_add_epi32(_mm256_set1_epi32(k[i]), _mm256_mullo_epi32(c, _mm256_set1_epi32(sx[i])));
    let e = [lane(0), lane(1), lane(2)];
    let d = [_mm256_set1_epi32(dk[0]), _mm256_set1_epi32(dk[1]), _mm256_set1_epi32(dk[2])];
    // SAFETY: compiled for AVX2, as this function is.
    unsafe { rows_avx2_lanes(e, d, rows, window) }
}

/// `block_quads_for`'s eight rows in 256-bit lanes, in quad order (`cover_avx2`), from the
/// edges' values and steps as `rows_avx2` takes them. (Its three lines of lane set-up are
/// `rows_avx2`'s, written again on purpose: shared through a function, and so too the
/// portable tail of `block_mask` and `block_quads_for`, LLVM lays out the scan loop's AVX2
/// copy worse.)
#[cfg(all(target_arch = "x86_64", not(feature = "portable-lanes")))]
#[target_feature(enable = "avx2,bmi1,bmi2,lzcnt,popcnt")]
#[inline]
unsafe fn quads_avx2(k: [i32; 3], sx: [i32; 3], dk: [i32; 3]) -> u64 {
    use std::arch::x86_64::*;
    let c = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    let lane = |i: usize| _mm256_add_epi32(_mm256_set1_epi32(k[i]), _mm256_mullo_epi32(c, _mm256_set1_epi32(sx[i])));
    let d = [_mm256_set1_epi32(dk[0]), _mm256_set1_epi32(dk[1]), _mm256_set1_epi32(dk[2])];
    // SAFETY: compiled for AVX2, as this function is.
    unsafe { cover_avx2::<true>([lane(0), lane(1), lane(2)], d) }
}

/// `block_mask` in 256-bit lanes from the canonical vertices `xy`, the block's first centre
/// (px, py) in sub-pixels: the same test of the extent (the largest minus the smallest
/// coordinate, wrapping, read as u32), the same bias, edge values and steps as the scalar
/// form, each a lane of three (vertex i and vertex i + 1 side by side), then
/// `rows_avx2_lanes`. (`block_masks_are_the_coverage` checks it against the scalar form.)
#[cfg(all(target_arch = "x86_64", not(feature = "portable-lanes")))]
#[target_feature(enable = "avx2,bmi1,bmi2,lzcnt,popcnt")]
#[inline]
unsafe fn block_avx2(xy: &[[i32; 2]; 3], px: i32, py: i32) -> Option<u64> {
    use std::arch::x86_64::*;
    // x0 y0 x1 y1 | x2 y2 0 0.
    let lo = unsafe { _mm_loadu_si128(xy.as_ptr() as *const __m128i) };
    let hi = unsafe { _mm_loadl_epi64(xy.as_ptr().add(2) as *const __m128i) };
    let v = _mm256_inserti128_si256::<1>(_mm256_castsi128_si256(lo), hi);
    // Lanes 0–2: x of vertex i (p) and of vertex i + 1 (q); lanes 4–6 their y.
    let p = _mm256_permutevar8x32_epi32(v, _mm256_setr_epi32(0, 2, 4, 0, 1, 3, 5, 1));
    let q = _mm256_permutevar8x32_epi32(v, _mm256_setr_epi32(2, 4, 0, 2, 3, 5, 1, 3));
    // The edges' spans (lane 3 repeats edge 0's; `small_edges` says why they are the extent's
    // test): |d| ≤ BLOCK_EXTENT as u32 iff max_u32(|d|, limit) = limit, in every lane.
    let d = _mm256_sub_epi32(q, p);
    let limit = _mm256_set1_epi32(BLOCK_EXTENT);
    let within = _mm256_cmpeq_epi32(_mm256_max_epu32(_mm256_abs_epi32(d), limit), limit);
    if _mm256_movemask_ps(_mm256_castsi256_ps(within)) != 0xff {
        return None;
    }
    let (dx, dy) = (_mm256_castsi256_si128(d), _mm256_extracti128_si256::<1>(d));
    let (xs, ys) = (_mm256_castsi256_si128(p), _mm256_extracti128_si256::<1>(p));
    // `edge_functions`' bias, 1 for an exclusive edge: 1 + ((dy + (dx >> 31)) >> 31).
    let key = _mm_add_epi32(dy, _mm_srai_epi32::<31>(dx));
    let bias = _mm_add_epi32(_mm_set1_epi32(1), _mm_srai_epi32::<31>(key));
    // k = −dy·(px − xi) + dx·(py − yi) − bias; a column's step −dy·SUB, a row's dx·SUB.
    let along = _mm_mullo_epi32(dx, _mm_sub_epi32(_mm_set1_epi32(py), ys));
    let across = _mm_mullo_epi32(dy, _mm_sub_epi32(_mm_set1_epi32(px), xs));
    let k = _mm256_castsi128_si256(_mm_sub_epi32(_mm_sub_epi32(along, across), bias));
    let sx = _mm256_castsi128_si256(_mm_sub_epi32(_mm_setzero_si128(), _mm_slli_epi32::<{ SUBPIXEL_BITS as i32 }>(dy)));
    let dk = _mm256_castsi128_si256(_mm_slli_epi32::<{ SUBPIXEL_BITS as i32 }>(dx));
    let c = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    let at = |x: __m256i, i: i32| _mm256_permutevar8x32_epi32(x, _mm256_set1_epi32(i));
    let lane = |i: i32| _mm256_add_epi32(at(k, i), _mm256_mullo_epi32(c, at(sx, i)));
    // SAFETY: compiled for AVX2, as this function is.
    Some(unsafe { cover_avx2::<true>([lane(0), lane(1), lane(2)], [at(dk, 0), at(dk, 1), at(dk, 2)]) })
}

/// `rows_avx2`'s rows from the edges' first row `e` (lane c: column c) and their steps a
/// row `d`.
#[cfg(all(target_arch = "x86_64", not(feature = "portable-lanes")))]
#[target_feature(enable = "avx2,bmi1,bmi2,lzcnt,popcnt")]
#[inline]
unsafe fn rows_avx2_lanes(
    e: [std::arch::x86_64::__m256i; 3],
    d: [std::arch::x86_64::__m256i; 3],
    rows: i64,
    window: u64,
) -> u64 {
    // SAFETY: compiled for AVX2, as this function is.
    let bits = unsafe { cover_avx2::<false>(e, d) };
    // Rows 0 … rows − 1 (rows ≤ 8), each within the window.
    let row_window = window * 0x0101_0101_0101_0101;
    let wanted = if rows >= MASK_ROWS { !0 } else { (1u64 << (8 * rows)) - 1 };
    bits & row_window & wanted
}

/// The coverage of eight rows of eight columns from the edges' first row `e` (lane c: column
/// c) and their steps a row `d` (a pixel covered where no edge is negative), by rows (byte r:
/// row r) or, `QUADS`, in quad order (`quads_of_rows`); the rows past those wanted may wrap,
/// and the callers mask them off.
#[cfg(all(target_arch = "x86_64", not(feature = "portable-lanes")))]
#[target_feature(enable = "avx2,bmi1,bmi2,lzcnt,popcnt")]
#[inline]
unsafe fn cover_avx2<const QUADS: bool>(e: [std::arch::x86_64::__m256i; 3], d: [std::arch::x86_64::__m256i; 3]) -> u64 {
    use std::arch::x86_64::*;
    let [mut e0, mut e1, mut e2] = e;
    let [d0, d1, d2] = d;
    // All eight rows, without a branch on how many are wanted (the loop's exit, at a row
    // count that changes from triangle to triangle, was mispredicted), the rows past `rows`
    // masked off after: their values may wrap, and are never read.
    let mut row = || {
        let any_negative = _mm256_or_si256(_mm256_or_si256(e0, e1), e2);
        e0 = _mm256_add_epi32(e0, d0);
        e1 = _mm256_add_epi32(e1, d1);
        e2 = _mm256_add_epi32(e2, d2);
        any_negative
    };
    // Four rows' signs to one bit a lane: saturating packs keep each sign, and leave in each
    // 128-bit half the four rows' columns 0–3 (low half) or 4–7 (high), row by row (four
    // bytes each: rows a, b, c, d's columns 0–3, then their columns 4–7). By rows, a permute
    // puts each row's two fours side by side, so bit 8r + c is row r, column c. (A movemask,
    // a shift and an or a row cost 18 instructions more an entry.) In quad order, the
    // permute puts each pair of rows' fours in one half (a, b, a, b: the lower pair; c, d, c,
    // d), and a shuffle within the halves the four lanes of each quad together (a's two
    // columns, b's two).
    let order =
        if QUADS { _mm256_setr_epi32(0, 1, 4, 5, 2, 3, 6, 7) } else { _mm256_setr_epi32(0, 4, 1, 5, 2, 6, 3, 7) };
    let quad_lanes = _mm256_setr_epi8(
        0, 1, 4, 5, 2, 3, 6, 7, 8, 9, 12, 13, 10, 11, 14, 15, 0, 1, 4, 5, 2, 3, 6, 7, 8, 9, 12, 13, 10, 11, 14, 15,
    );
    let mut four = || {
        let (a, b, c, d) = (row(), row(), row(), row());
        let signs = _mm256_packs_epi16(_mm256_packs_epi32(a, b), _mm256_packs_epi32(c, d));
        let signs = _mm256_permutevar8x32_epi32(signs, order);
        let signs = if QUADS { _mm256_shuffle_epi8(signs, quad_lanes) } else { signs };
        !(_mm256_movemask_epi8(signs) as u32) as u64
    };
    const _: () = assert!(MASK_ROWS == 8 && MASK_COLUMNS == 8, "two fours of rows of eight lanes");
    four() | four() << 32
}

#[cfg(any(not(target_arch = "x86_64"), feature = "portable-lanes"))]
#[inline(always)]
fn covered(e: &EdgeLanes) -> u32 {
    let mut bits = 0u32;
    for c in 0..MASK_COLUMNS as usize {
        let v = e[0][c] | e[1][c] | e[2][c];
        bits |= ((v >= 0) as u32) << c;
    }
    bits
}

impl MaskRows {
    /// All rows' masks: byte r is row y0 + r, bit c of it column xlo + c.
    #[inline(always)]
    pub fn bits(&self) -> u64 {
        self.bits
    }

    /// The next row's covered columns and the column of bit 0.
    #[inline(always)]
    pub fn next_bits_at(&mut self) -> (u32, i64) {
        (self.next_bits(), self.xlo)
    }

    /// The next row's covered columns: bit c is column xlo + c.
    #[inline(always)]
    pub fn next_bits(&mut self) -> u32 {
        let row = (self.bits & 0xff) as u32;
        self.bits >>= 8;
        row
    }

    /// The next row's span [lo, hi) (empty when lo ≥ hi).
    #[inline(always)]
    pub fn next_row(&mut self) -> (i64, i64) {
        let row = self.next_bits();
        // An empty row gives (xlo + 32, xlo): empty, without a branch.
        (self.xlo + row.trailing_zeros() as i64, self.xlo + 32 - row.leading_zeros() as i64)
    }
}

/// The spans of consecutive rows of one triangle (`Tri::spans_from`).
pub struct SpanWalker {
    edges: [EdgeWalk; 3],
    xlo: i64,
    xhi: i64,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
enum Bound {
    /// The edge's x bound is where the span starts (E rises with x).
    Low,
    /// … where it ends (E falls with x).
    High,
    /// E is constant along the row: all or nothing (q holds E, dq its step).
    #[default]
    Level,
}

/// ⌊M/D⌋ of an edge's row-linear numerator M (D > 0) as quotient and remainder, stepped per
/// row by ⌊dM/D⌋ and dM mod D with a carry: exact integers throughout.
#[derive(Clone, Copy, Debug, Default)]
struct EdgeWalk {
    bound: Bound,
    q: i64,
    r: i64,
    d: i64,
    dq: i64,
    dr: i64,
}

/// ⌊m/d⌋ and m mod d for d > 0: an f64 estimate (m, d < 2^53 are exact in f64, the quotient
/// off by at most one) corrected by exact tests.
#[inline]
fn floor_div(m: i64, d: i64) -> (i64, i64) {
    let mut q = floor_i64(m as f64 / d as f64);
    let mut r = m - q * d;
    while r < 0 {
        q -= 1;
        r += d;
    }
    while r >= d {
        q += 1;
        r -= d;
    }
    (q, r)
}

impl EdgeWalk {
    #[inline]
    fn new(bound: Bound, m: i64, dm: i64, d: i64) -> EdgeWalk {
        let (q, r) = floor_div(m, d);
        let (dq, dr) = floor_div(dm, d);
        EdgeWalk { bound, q, r, d, dq, dr }
    }
}

impl EdgeWalk {
    /// One row up: M += dM, its quotient and remainder carried (a level edge's q is E itself).
    #[inline(always)]
    fn step(&mut self) {
        self.q += self.dq;
        if self.bound != Bound::Level {
            self.r += self.dr;
            let carry = (self.r >= self.d) as i64;
            self.r -= carry * self.d;
            self.q += carry;
        }
    }
}

impl SpanWalker {
    /// The current row's span (as `Tri::span` gives it), then one row up.
    #[inline]
    pub fn next_row(&mut self) -> (i64, i64) {
        let (mut lo, mut hi) = (self.xlo, self.xhi);
        let mut empty = false;
        for e in &mut self.edges {
            match e.bound {
                Bound::Low => lo = lo.max(e.q),
                Bound::High => hi = hi.min(e.q + 1),
                Bound::Level => empty |= e.q < 0,
            }
            e.step();
        }
        if empty || lo >= hi { (self.xlo, self.xlo) } else { (lo, hi) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_rounding_matches_std() {
        for &x in &[0.5, 1.5, 2.5, -0.5, -1.5, 1e15 + 0.5, -3.4999, 7.5000001, 123456.789, -0.0, 0.0, 3e17] {
            assert_eq!(round_ties_even(x), x.round_ties_even(), "{x}");
            if x.abs() < 1e17 {
                assert_eq!(floor_i64(x), x.floor() as i64, "{x}");
            }
        }
        // `snap` is the rounding `to_window` used before it, up to the window's limit.
        let lim = MAX_WINDOW.next_down();
        for &x in &[0.5 / 256.0, 1.5 / 256.0, -2.5 / 256.0, 1e9 + 0.5 / 256.0, -7.7, 0.0, -0.0, lim, -lim] {
            assert_eq!(snap(x), (x * SUB as f64).round_ties_even() as i64, "{x}");
        }
        let mut s = 0x9e37_79b9_7f4a_7c15u64;
        for _ in 0..10_000 {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let x = f64::from_bits(s) % MAX_WINDOW;
            if x.is_finite() {
                assert_eq!(snap(x), (x * SUB as f64).round_ties_even() as i64, "{x}");
            }
        }
    }

    /// `span(y, xlo, xhi)` is exactly the covered pixel centres of row y within [xlo, xhi).
    fn assert_span_is_coverage(t: &TriGeom, y: i64, xlo: i64, xhi: i64, case: usize) {
        let (lo, hi) = t.span(y, xlo, xhi);
        for x in xlo - 2..xhi + 2 {
            let want = x >= xlo && x < xhi && t.covers(x, y);
            assert_eq!(x >= lo && x < hi, want, "case {case} row {y} x {x}: span {lo}..{hi} in {xlo}..{xhi}");
        }
    }

    #[test]
    fn offset_unit_is_the_power_of_two() {
        for bits in (0..=0xff).map(|b: u32| b << 23).chain([1, 0x7f_ffff, 0x3f80_0001, 0x7f7f_ffff]) {
            let z = f32::from_bits(bits);
            let biased = (bits >> 23) as i32;
            let e = if biased == 0 { -126 } else { biased - 127 };
            if z.is_finite() {
                assert_eq!(offset_unit_r(z as f64), 2f64.powi(e - 23), "z = {z:e}");
            }
        }
        assert_eq!(offset_unit_r(1.0), 2f64.powi(-23));
        assert_eq!(offset_unit_r(0.0), 2f64.powi(-149));
    }

    #[test]
    fn shifts_are_euclidean_divisions() {
        let mut rng = crate::test_rng::XorShift::new(0x6a09_e667_f3bc_c909u64);
        for case in 0..100_000 {
            let x = match case % 4 {
                0 => rng.below(1 << 20) - (1 << 19),
                1 => rng.below(1 << 50) - (1 << 49),
                2 => [i64::MIN, i64::MIN + 1, -257, -256, -255, -1, 0, 1, 255, 256, i64::MAX][case / 4 % 11],
                _ => (rng.below(1 << 62) - (1 << 61)) * 2 - (case % 8) as i64,
            };
            for bits in [SUBPIXEL_BITS, 6, 1] {
                assert_eq!(floor_div_pow2(x, bits), x.div_euclid(1 << bits), "{x} >> {bits}");
            }
        }
    }

    #[test]
    fn spans_are_exactly_the_covered_centres() {
        let mut rng = crate::test_rng::XorShift::new(0x853c_49e6_748f_ea9bu64);
        let mut rnd = move |n: i64| rng.below(n);
        let vert = |x: i64, y: i64| WinVert::<0> { x, y, z: 0.5, inv_w: 1.0, var_w: [] };
        let mut rows = 0;
        for case in 0..3000 {
            // Sub-pixel vertices in a 40-pixel square, some snapped to centres and edges,
            // some very thin or huge relative to the window.
            let c = |r: &mut dyn FnMut(i64) -> i64| {
                let v = r(40 * SUB);
                if case % 3 == 0 { (v / SUB) * SUB + HALF } else { v }
            };
            let v = [vert(c(&mut rnd), c(&mut rnd)), vert(c(&mut rnd), c(&mut rnd)), vert(c(&mut rnd), c(&mut rnd))];
            let Some(t) =
                setup_triangle([&v[0], &v[1], &v[2]], CullFace::None, FrontFace::Ccw, None, [-10, -10, 50, 50])
            else {
                continue;
            };
            for y in -2..42 {
                let (xlo, xhi) = (rnd(30) - 5, rnd(30) + 15);
                assert_span_is_coverage(&t.geom, y, xlo, xhi, case);
                rows += 1;
            }
        }
        assert!(rows > 50_000);
    }

    /// Triangles reaching far outside the window (a vertex millions of pixels away, as a
    /// huge viewport allows), the window a million pixels from the origin and one edge nearly
    /// horizontal: edge values near 2^59, beyond f64's exact integers, where only the exact
    /// tests may decide a pixel.
    #[test]
    fn spans_of_far_reaching_triangles() {
        let mut rng = crate::test_rng::XorShift::new(0x6a09_e667_f3bc_c908u64);
        let mut rnd = move |n: i64| rng.below(n);
        let vert = |x: i64, y: i64| WinVert::<0> { x, y, z: 0.5, inv_w: 1.0, var_w: [] };
        let mut rows = 0;
        for case in 0..4000 {
            // Vertices 2 million pixels out (edges too tall for `span`'s estimate, searched),
            // or just under 16384 pixels (estimated, with steps near 2^30). (Edge values stay
            // below 2^62: i64 products of larger coordinates would overflow.)
            let far = if case % 3 == 0 { 1i64 << 29 } else { (1 << 21) - 1 - rnd(1 << 12) };
            // The window sits a million pixels from the origin on odd cases (edge values near
            // 2^59), and one edge is nearly horizontal (a small step per pixel).
            let (ox, oy) = if case % 2 == 1 { (rnd(far / 2) / SUB, rnd(far / 2) / SUB) } else { (0, 0) };
            let near = |r: &mut dyn FnMut(i64) -> i64, o: i64| o * SUB + r(40 * SUB);
            let a = vert(near(&mut rnd, ox), near(&mut rnd, oy));
            let v = [
                a,
                vert(a.x + far - rnd(far / 3), a.y + rnd(7) - 3),
                vert(a.x + rnd(2 * far) - far, a.y + if case % 4 < 2 { far } else { -far } + rnd(1000)),
            ];
            let clamp = [i64::MIN / 4, i64::MIN / 4, i64::MAX / 4, i64::MAX / 4];
            let Some(t) = setup_triangle([&v[0], &v[1], &v[2]], CullFace::None, FrontFace::Ccw, None, clamp) else {
                continue;
            };
            for y in oy - 2..oy + 42 {
                let (xlo, xhi) = (ox + rnd(30) - 5, ox + rnd(30) + 15);
                assert_span_is_coverage(&t.geom, y, xlo, xhi, case);
                rows += 1;
            }
        }
        assert!(rows > 50_000);
    }

    /// A random triangle within `size` sub-pixels (its vertices on pixel centres when
    /// `snapped`), every 7th case a sliver — the third vertex a few sub-pixels off the first
    /// edge — set up inside `clamp`.
    fn random_triangle(
        rnd: &mut impl FnMut(i64) -> i64,
        case: usize,
        size: i64,
        snapped: bool,
        clamp: [i64; 4],
    ) -> Option<TriGeom> {
        let vert = |x: i64, y: i64| WinVert::<0> { x, y, z: 0.5, inv_w: 1.0, var_w: [] };
        let mut c = || if snapped { (rnd(size) / SUB) * SUB + HALF } else { rnd(size) };
        let mut v = [vert(c(), c()), vert(c(), c()), vert(c(), c())];
        if case % 7 == 0 {
            let (a, b) = (v[0], v[1]);
            v[2] = vert((a.x + b.x) / 2 + rnd(5) - 2, (a.y + b.y) / 2 + rnd(5) - 2);
        }
        setup_triangle([&v[0], &v[1], &v[2]], CullFace::None, FrontFace::Ccw, None, clamp).map(|t| t.geom)
    }

    /// Each row's span from `next` (rows `ys` in turn) against `span` (an empty span may come
    /// back as any empty pair); returns how many were not empty.
    fn assert_rows_are_spans(
        t: &TriGeom,
        ys: std::ops::Range<i64>,
        xlo: i64,
        xhi: i64,
        mut next: impl FnMut() -> (i64, i64),
        case: usize,
    ) -> usize {
        let empty = |s: (i64, i64)| s.0 >= s.1;
        let mut spanned = 0;
        for y in ys {
            let (got, want) = (next(), t.span(y, xlo, xhi));
            assert!(got == want || empty(got) && empty(want), "case {case} row {y}: {got:?}, span {want:?}");
            spanned += !empty(want) as usize;
        }
        spanned
    }

    /// The walker against `span`, row by row, over random windows and runs of rows, on
    /// triangles of every shape: sub-pixel vertices (whose edge remainders meet the carry
    /// exactly now and then — the case a walker gets wrong by one), long thin slivers, and
    /// vertices on pixel centres.
    #[test]
    fn walked_spans_are_the_spans() {
        let mut rng = crate::test_rng::XorShift::new(0x2545_f491_4f6c_dd1du64);
        let mut rnd = move |n: i64| rng.below(n);
        let (mut rows, mut spanned) = (0, 0);
        for case in 0..40_000 {
            let size = [3, 12, 40, 200][case % 4] * SUB;
            let Some(t) = random_triangle(&mut rnd, case, size, case % 5 == 0, [-5, -5, 300, 300]) else {
                continue;
            };
            let px = size / SUB;
            let (xlo, xhi, y0) = (rnd(px + 4) - 2, rnd(px + 4) - 2 + rnd(px + 2), rnd(px + 4) - 2);
            let mut walk = t.spans_from(y0, xlo, xhi);
            spanned += assert_rows_are_spans(&t, y0..y0 + px + 2, xlo, xhi, || walk.next_row(), case);
            rows += px + 2;
        }
        assert!(rows > 1_000_000 && spanned > 200_000, "{rows} rows, {spanned} non-empty");
    }

    /// `RowSpans` against `span`, row by row, on the walker test's triangles and on
    /// far-reaching ones (steep edges, searched).
    #[test]
    fn row_spans_are_the_spans() {
        let mut rng = crate::test_rng::XorShift::new(0x1f83_d9ab_fb41_bd6bu64);
        let mut rnd = move |n: i64| rng.below(n);
        let (mut rows, mut spanned) = (0, 0);
        for case in 0..40_000 {
            let size = [3, 12, 40, 200, 1 << 16][case % 5] * SUB;
            let clamp = [i64::MIN / 4, i64::MIN / 4, i64::MAX / 4, i64::MAX / 4];
            let Some(t) = random_triangle(&mut rnd, case, size, case % 3 == 0, clamp) else {
                continue;
            };
            let px = (size / SUB).min(300);
            let (xlo, xhi, y0) = (rnd(px + 4) - 2, rnd(px + 4) - 2 + rnd(px + 2), rnd(px + 4) - 2);
            let mut each = t.row_spans(y0, xlo, xhi);
            spanned += assert_rows_are_spans(&t, y0..y0 + 12, xlo, xhi, || each.next_row(&t), case);
            rows += 12;
        }
        assert!(rows > 400_000 && spanned > 30_000, "{rows} rows, {spanned} non-empty");
    }

    /// `MaskRows` against `span`, row by row, for windows of one to eight columns, on
    /// triangles from a few pixels to far-reaching ones; near the i32 bound (edges about 2048
    /// pixels long) some are taken and some refused, and every one taken must agree.
    #[test]
    fn mask_rows_are_the_spans() {
        let mut rng = crate::test_rng::XorShift::new(0x3c6e_f372_fe94_f82bu64);
        let mut rnd = move |n: i64| rng.below(n);
        let (mut taken, mut refused, mut spanned, mut wide_checked) = (0, 0, 0, 0);
        let avx2 = crate::raster::isa::Isa::avx2();
        for case in 0..60_000 {
            let size = [3, 8, 40, 200, 2048, 1 << 16][case % 6] * SUB;
            let clamp = [i64::MIN / 4, i64::MIN / 4, i64::MAX / 4, i64::MAX / 4];
            let Some(t) = random_triangle(&mut rnd, case, size, case % 3 == 0, clamp) else {
                continue;
            };
            // Windows in and around the triangle's box.
            let b = t.bbox.map(|c| c as i64);
            let (w, h) = ((b[2] - b[0]).min(300), (b[3] - b[1]).min(300));
            let (xlo, y0) = (b[0] + rnd(w + 4) - 3, b[1] + rnd(h + 4) - 3);
            let xhi = xlo + 1 + rnd(MASK_COLUMNS);
            let rows = 1 + rnd(MASK_ROWS);
            // The AVX2 form (where this CPU has AVX2) gives the same masks, and refuses the same.
            let wide = avx2.map(|_| t.mask_rows_for::<true>(y0, rows, xlo, xhi).map(|m| m.bits()));
            let Some(mut m) = t.mask_rows(y0, rows, xlo, xhi) else {
                assert!(wide.is_none_or(|w| w.is_none()), "case {case}: refused by one form only");
                refused += 1;
                continue;
            };
            if let Some(w) = wide {
                assert_eq!(w, Some(m.bits()), "case {case}: the AVX2 masks");
                wide_checked += 1;
            }
            taken += 1;
            spanned += assert_rows_are_spans(&t, y0..y0 + rows, xlo, xhi, || m.next_row(), case);
            assert!(t.mask_rows(y0, rows, xlo, xlo + MASK_COLUMNS + 1).is_none(), "too wide a window");
        }
        assert!(taken > 30_000 && refused > 5_000 && spanned > 20_000, "{taken} taken, {refused} refused, {spanned}");
        assert!(avx2.is_none() || wide_checked == taken, "{wide_checked} of {taken} checked in AVX2");
    }

    /// A small record's block coverage (`TriRecord::block_mask`, both forms) is the triangle's
    /// coverage of each pixel centre in the box, over triangles from 3 to 20 pixels across and
    /// far-reaching ones clamped to a few (past `BLOCK_EXTENT` refused), corners on pixel centres half the time (edges through
    /// centres: the tie rule), far from the origin, clamped boxes, every block and tile place.
    #[test]
    fn block_masks_are_the_coverage() {
        let mut rng = crate::test_rng::XorShift::new(0x5be0_cd19_137e_2179u64);
        let mut rnd = move |n: i64| rng.below(n);
        let avx2 = crate::raster::isa::Isa::avx2();
        let (mut taken, mut refused, mut covered, mut setup_blocks) = (0, 0, 0, 0);
        for case in 0..60_000 {
            // (The last, far-reaching and clamped to a few pixels: the i32 lanes would wrap.)
            let size = [3, 5, 8, 12, 16, 20, 1 << 13][case % 7] * SUB;
            let centres = case % 2 == 0;
            let (ox, oy) = (rnd(4000) * SUB, rnd(3000) * SUB);
            let vert = |x: i64, y: i64| WinVert::<1> { x, y, z: 0.5, inv_w: 1.0, var_w: [0.25] };
            let mut c = |o: i64| o + if centres { (rnd(size) / SUB) * SUB + HALF } else { rnd(size) };
            let v = [vert(c(ox), c(oy)), vert(c(ox), c(oy)), vert(c(ox), c(oy))];
            let clamp = if case % 5 == 0 || size > 20 * SUB {
                // A few pixels somewhere inside the vertices' box.
                let lo = |k: fn(&WinVert<1>) -> i64| v.iter().map(k).min().unwrap() / SUB;
                let hi = |k: fn(&WinVert<1>) -> i64| v.iter().map(k).max().unwrap() / SUB;
                let (cx, cy) = (
                    lo(|p| p.x) + rnd(hi(|p| p.x) - lo(|p| p.x) + 1),
                    lo(|p| p.y) + rnd(hi(|p| p.y) - lo(|p| p.y) + 1),
                );
                [cx - rnd(3), cy - rnd(3), cx + 1 + rnd(6), cy + 1 + rnd(6)]
            } else {
                [0, 0, MAX_SIZE as i64, MAX_SIZE as i64]
            };
            let cull = [CullFace::None, CullFace::Back][case % 2];
            let Some(t) = setup_triangle([&v[0], &v[1], &v[2]], cull, FrontFace::Ccw, None, clamp) else { continue };
            let rec = TriRecord::of(&t).expect("small coordinates");
            // A tile the box reaches (64-pixel tiles), the box clipped to it, its block.
            let b = t.geom.bbox.map(|c| c as i64);
            let (tx, ty) = ((b[0] + rnd(b[2] - b[0])) >> 6 << 6, (b[1] + rnd(b[3] - b[1])) >> 6 << 6);
            let (x0, y0, x1, y1) = (b[0].max(tx), b[1].max(ty), b[2].min(tx + 64), b[3].min(ty + 64));
            let (xb, yb) = (x0 & !1, y0 & !1);
            if x0 >= x1 || y0 >= y1 || x1 - xb > MASK_COLUMNS || y1 - yb > MASK_ROWS {
                continue;
            }
            let got = rec.block_mask::<false>(xb, yb, [x0, y0, x1, y1]);
            if let Some(a) = avx2 {
                let _ = a;
                assert_eq!(rec.block_mask::<true>(xb, yb, [x0, y0, x1, y1]), got, "case {case}: the AVX2 form");
            }
            let Some(got) = got else {
                let xy = rec.xy;
                let span =
                    |k: usize| (xy.iter().map(|p| p[k]).max().unwrap() - xy.iter().map(|p| p[k]).min().unwrap()) as i64;
                assert!(span(0).max(span(1)) > 16 * SUB, "case {case}: a small triangle refused");
                refused += 1;
                continue;
            };
            let mut want = 0u64;
            for y in y0..y1 {
                for x in x0..x1 {
                    want |= (t.geom.covers(x, y) as u64) << (8 * (y - yb) + (x - xb));
                }
            }
            let want = quads_of_rows(want);
            assert_eq!(got, want, "case {case}: {:?}, box {:?} in block ({xb}, {yb})", rec.xy, [x0, y0, x1, y1]);
            // The setup's own block (`TriGeom::block_quads_for`, both forms), where its edge
            // values fit its lanes.
            let from_setup = t.geom.block_quads_for::<false>([x0, y0, x1, y1]);
            assert!(from_setup.is_none_or(|m| m == want), "case {case}: the setup's block");
            if avx2.is_some() {
                assert_eq!(t.geom.block_quads_for::<true>([x0, y0, x1, y1]), from_setup, "case {case}: its AVX2 form");
            }
            setup_blocks += from_setup.is_some() as usize;
            taken += 1;
            covered += want.count_ones();
        }
        assert!(
            taken > 15_000 && refused > 60 && covered > 50_000 && setup_blocks > 15_000,
            "{taken} taken, {refused} refused, {covered} covered, {setup_blocks} from the setup"
        );
    }

    /// `quads_of_rows` puts each pixel of a block where its quad's lanes are: row 2k + i,
    /// column 2j + c at bit 4(4k + j) + 2i + c, for every pixel alone and random masks.
    #[test]
    fn quad_order_is_each_pixels_lane() {
        let place = |r: u64, c: u64| 4 * (4 * (r / 2) + c / 2) + 2 * (r % 2) + c % 2;
        for r in 0..8 {
            for c in 0..8 {
                assert_eq!(quads_of_rows(1 << (8 * r + c)), 1 << place(r, c), "row {r}, column {c}");
            }
        }
        let mut rng = crate::test_rng::XorShift::new(0x9e37_79b9_7f4a_7c15);
        for _ in 0..1000 {
            let rows = rng.next_u64();
            let want = (0..64).filter(|&b| rows >> b & 1 != 0).fold(0u64, |m, b| m | 1 << place(b / 8, b % 8));
            assert_eq!(quads_of_rows(rows), want, "{rows:#x}");
        }
    }

    /// The tie rule's bias from shifts is the rule as written: an edge is inclusive iff it runs
    /// downwards, or exactly right-to-left — over all sign cases and the largest deltas.
    #[test]
    fn tie_bias_is_top_left() {
        let big = 1i64 << 48;
        let ds = [-big, -(big - 1), -257, -2, -1, 0, 1, 2, 257, big - 1, big];
        for dx in ds {
            for dy in ds {
                let v = [[5, 7], [5 + dx, 7 + dy], [5 + dx + 3, 7 + dy - 9]];
                let (_, _, ec) = edge_functions(v);
                let exact = dy * v[0][0] - dx * v[0][1];
                let inclusive = dy < 0 || (dy == 0 && dx < 0);
                assert_eq!(ec[0], exact - !inclusive as i64, "dx {dx}, dy {dy}");
            }
        }
    }

    /// A record gives back its triangle's setup, integer for integer and bit for bit, over
    /// both windings, every first vertex, negative coordinates and the i32 limits; a
    /// coordinate past them, or a box past the largest target, keeps the `Tri` (no record).
    #[test]
    fn records_give_back_the_setup() {
        let mut rng = crate::test_rng::XorShift::new(0x9e37_79b9_7f4a_7c15);
        let mut rnd = move |n: i64| rng.below(n);
        let geom_bits = |g: &TriGeom| {
            let p = |p: &Plane| [p.c.to_bits(), p.dx.to_bits(), p.dy.to_bits()];
            (g.ea, g.eb, g.ec, g.bbox, g.origin.map(f64::to_bits), p(&g.z), p(&g.inv_w), g.front)
        };
        let (mut kept, mut wide) = (0, 0);
        for case in 0..20_000 {
            let vert = |x: i64, y: i64, z: f64| WinVert::<2> { x, y, z, inv_w: 1.0 / (1.0 + z), var_w: [z, -z] };
            // Spreads up to the widest a draw can give (`MAX_VIEWPORT`: coordinates of one
            // triangle differ by at most 1e7·256 sub-pixels), and past i32 (case 2).
            let far = [1i64 << 8, 1 << 20, 1 << 29, 1 << 30][case % 4];
            assert!((2 * far) as f64 <= MAX_VIEWPORT * SUB as f64);
            // Half the cases clipped to the largest target (around its centre where the
            // triangle is small), half not clipped at all (their boxes reach past it).
            let in_target = case % 8 < 4;
            let centre = if in_target && case % 4 < 2 { (MAX_SIZE as i64 / 2) * SUB } else { 0 };
            let base = if case % 4 == 2 { i32::MAX as i64 - far / 2 } else { centre };
            let mut c = || base + rnd(2 * far) - far;
            let v = [vert(c(), c(), 0.25), vert(c(), c(), 0.5), vert(c(), c(), 0.75)];
            let clamp = if in_target {
                [0, 0, MAX_SIZE as i64, MAX_SIZE as i64]
            } else {
                [i64::MIN / 4, i64::MIN / 4, i64::MAX / 4, i64::MAX / 4]
            };
            let Some(t) = setup_triangle([&v[0], &v[1], &v[2]], CullFace::None, FrontFace::Ccw, None, clamp) else {
                continue;
            };
            let fits = v.iter().all(|p| i32::try_from(p.x).is_ok() && i32::try_from(p.y).is_ok())
                && t.geom.bbox.iter().all(|&b| (0..=MAX_SIZE as i32).contains(&b));
            match TriRecord::of(&t) {
                Some(r) => {
                    assert!(fits, "case {case}: a record of coordinates past i32 or of a box past a target");
                    assert_eq!(geom_bits(&r.geom()), geom_bits(&t.geom), "case {case}");
                    let planes = |p: &[Plane; 2]| p.map(|p| [p.c.to_bits(), p.dx.to_bits(), p.dy.to_bits()]);
                    assert_eq!(planes(&r.var_w), planes(&t.var_w), "case {case}");
                    kept += 1;
                }
                None => {
                    assert!(!fits, "case {case}: no record of coordinates inside i32 and a box inside a target");
                    wide += 1;
                }
            }
        }
        assert!(kept > 4_000 && wide > 5_000, "{kept} records, {wide} kept as Tri");
    }

    /// The walk's arithmetic on its own: q after j steps is ⌊(m + j·dm)/d⌋ exactly, including
    /// the steps whose remainder lands on d (small d makes them common).
    #[test]
    fn edge_walks_are_exact_floors() {
        let mut rng = crate::test_rng::XorShift::new(0x9e37_79b9_7f4a_7c15u64);
        let mut rnd = move |n: i64| rng.below(2 * n) - n;
        for case in 0..20_000 {
            let scale = [4, 300, 1 << 20, 1 << 40][case % 4];
            let (m, dm, d) = (rnd(scale), rnd(scale), rnd(scale).abs().max(1));
            assert_eq!(floor_div(m, d), (m.div_euclid(d), m.rem_euclid(d)), "{m} / {d}");
            let mut e = EdgeWalk::new(Bound::Low, m, dm, d);
            for j in 0..40 {
                assert_eq!(e.q, (m + j * dm).div_euclid(d), "case {case}: ({m} + {j}·{dm}) / {d}");
                e.step();
            }
        }
    }

    #[test]
    fn offset_r_for_float_depth() {
        assert_eq!(offset_unit_r(0.5), 2f64.powi(-24));
        assert_eq!(offset_unit_r(0.75), 2f64.powi(-24));
        assert_eq!(offset_unit_r(1.0), 2f64.powi(-23));
        assert_eq!(offset_unit_r(0.0), 2f64.powi(-149));
    }
}
