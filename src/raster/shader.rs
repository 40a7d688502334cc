//! The programmable stages as traits (euc's shape): a vertex shader maps one vertex to a clip
//! position and V varyings; a fragment shader maps one interpolated fragment to a colour or a
//! discard. V is a const generic, so varyings live in fixed arrays and nothing allocates per
//! fragment.
//!
//! Derivatives: fragments are shaded in 2×2 quads, as GPUs do. Every lane of a quad — helper
//! lanes outside the primitive too — has its varyings interpolated at its own pixel centre, so
//! `dfdx`/`dfdy` of any varying, or of any function of the varyings (`dfdx_of`), are exact
//! finite differences across the quad (GLSL's dFdxFine/dFdyFine). Shaders are pure functions,
//! so not computing a helper lane's colour — it is never written — is the same as running it.

use super::window::Plane;

/// What a vertex shader produces.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VsOut<const V: usize> {
    /// gl_Position, in clip space.
    pub position: [f32; 4],
    pub varyings: [f32; V],
}

pub trait VertexShader<const V: usize>: Sync {
    type Vertex: Sync;
    /// Bit k set: varying k is `flat`, taken from the provoking vertex (the last vertex of a
    /// triangle or line, GL's default GL_LAST_VERTEX_CONVENTION) instead of interpolated.
    const FLAT: u64 = 0;
    fn shade(&self, v: &Self::Vertex) -> VsOut<V>;
}

/// One fragment handed to a fragment shader.
#[derive(Clone, Copy, Debug)]
pub struct Fragment<'a, const V: usize> {
    /// gl_FragCoord: (x + 0.5, y + 0.5, window depth, 1/w_clip).
    pub frag_coord: [f32; 4],
    /// gl_FrontFacing (always true for lines).
    pub front_facing: bool,
    pub varyings: [f32; V],
    /// The varyings of the four lanes of this fragment's quad: (x0,y0), (x0+1,y0), (x0,y0+1),
    /// (x0+1,y0+1) in window coordinates (y up).
    pub quad: &'a [[f32; V]; 4],
    /// This fragment's lane in `quad`.
    pub lane: usize,
}

impl<const V: usize> Fragment<'_, V> {
    /// dFdx of varying k: right lane minus left lane of this fragment's row of the quad.
    #[inline]
    pub fn dfdx(&self, k: usize) -> f32 {
        let r = self.lane & 2;
        self.quad[r + 1][k] - self.quad[r][k]
    }

    /// dFdy of varying k: upper lane minus lower lane of this fragment's column (y up).
    #[inline]
    pub fn dfdy(&self, k: usize) -> f32 {
        let c = self.lane & 1;
        self.quad[c + 2][k] - self.quad[c][k]
    }

    /// dFdx of any function of the varyings, evaluated on the two lanes of this row.
    #[inline]
    pub fn dfdx_of(&self, f: impl Fn(&[f32; V]) -> f32) -> f32 {
        let r = self.lane & 2;
        f(&self.quad[r + 1]) - f(&self.quad[r])
    }

    /// dFdy of any function of the varyings, evaluated on the two lanes of this column.
    #[inline]
    pub fn dfdy_of(&self, f: impl Fn(&[f32; V]) -> f32) -> f32 {
        let c = self.lane & 1;
        f(&self.quad[c + 2]) - f(&self.quad[c])
    }
}

/// The four fragments of a 2×2 quad, lanes in `Fragment::quad`'s order, varyings read by
/// varying (four lanes each: the shape lane-array shaders compute in).
///
/// Varyings are computed when read: a quad from the rasterizer holds the triangle's planes
/// and evaluates varying k for its four lanes in `varying(k)` (the same operations as
/// interpolating every varying up front, so the same bits), so a shader pays only for the
/// varyings it reads on the path it takes. Read each varying once and keep it. gl_FragCoord
/// likewise (`frag_coord`): most shaders never read it.
#[derive(Clone, Copy, Debug)]
pub struct Quad<'a, const V: usize> {
    pub front_facing: bool,
    coord: Coord<'a>,
    varyings: Varyings<'a, V>,
}

#[derive(Clone, Copy, Debug)]
enum Coord<'a> {
    /// coord[l]: gl_FragCoord of lane l.
    Values([[f32; 4]; 4]),
    /// From the rasterizer: the quad's lower-left pixel, and each lane's window depth and 1/w.
    Pixels { x: i64, y: i64, z: &'a [f32; 4], inv_w: &'a [f64; 4] },
}

#[derive(Clone, Copy, Debug)]
enum Varyings<'a, const V: usize> {
    /// varyings[k][l]: varying k at lane l.
    Values(&'a [[f32; 4]; V]),
    Planes(Interpolant<'a, V>),
}

/// A triangle's varying planes at one quad: each lane's offset from the triangle's origin and
/// each lane's w = 1 / (1/w plane).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Interpolant<'a, const V: usize> {
    pub planes: &'a [Plane; V],
    pub rx: [f64; 4],
    pub ry: [f64; 4],
    pub w: [f64; 4],
    /// Bit k: the shader does not read varying k (`FragmentShader::varyings_read`): its plane
    /// may not have been set up, and it reads as 0.
    unread: u64,
    /// The varyings not interpolated from their planes: the unread ones, and the flat ones
    /// (their value the plane's c).
    fixed: u64,
}

impl<'a, const V: usize> Interpolant<'a, V> {
    #[inline(always)]
    pub fn new(planes: &'a [Plane; V], rx: [f64; 4], ry: [f64; 4], w: [f64; 4], m: VaryingMasks) -> Self {
        Interpolant { planes, rx, ry, w, unread: m.unread, fixed: m.flat | m.unread }
    }
}

/// What a draw's varyings are, found once a draw: bit k of `flat`, varying k is flat (the
/// vertex shader's `FLAT`); of `unread`, the fragment shader does not read it (not in its
/// `varyings_read`).
#[derive(Clone, Copy, Debug)]
pub(crate) struct VaryingMasks {
    pub flat: u64,
    pub unread: u64,
}

impl<'a, const V: usize> Quad<'a, V> {
    /// A quad with its varyings given: `varyings[k][l]` is varying k at lane l.
    pub fn new(frag_coord: [[f32; 4]; 4], front_facing: bool, varyings: &'a [[f32; 4]; V]) -> Self {
        Quad { front_facing, coord: Coord::Values(frag_coord), varyings: Varyings::Values(varyings) }
    }

    /// The rasterizer's quad with lower-left pixel (x, y): lane l's gl_FragCoord is
    /// (x + l % 2 + 0.5, y + l / 2 + 0.5, z[l], inv_w[l]).
    pub(crate) fn interpolated(
        (x, y): (i64, i64),
        z: &'a [f32; 4],
        inv_w: &'a [f64; 4],
        front_facing: bool,
        planes: Interpolant<'a, V>,
    ) -> Self {
        Quad { front_facing, coord: Coord::Pixels { x, y, z, inv_w }, varyings: Varyings::Planes(planes) }
    }

    /// gl_FragCoord of lane l: the pixel centre, window depth, 1/w.
    #[inline]
    pub fn frag_coord(&self, l: usize) -> [f32; 4] {
        match self.coord {
            Coord::Values(c) => c[l],
            Coord::Pixels { x, y, z, inv_w } => {
                let (px, py) = (x + (l & 1) as i64, y + (l >> 1) as i64);
                [px as f32 + 0.5, py as f32 + 0.5, z[l], inv_w[l] as f32]
            }
        }
    }

    /// Varying k at the four lanes. From the rasterizer: GL/Vulkan's perspective-correct
    /// f = Σ(a_i f_i/w_i) / Σ(a_i/w_i), as the f/w plane times the lane's w (helpers too:
    /// they feed the derivatives); a flat varying is the provoking vertex's value.
    #[inline(always)]
    pub fn varying(&self, k: usize) -> [f32; 4] {
        match &self.varyings {
            Varyings::Values(v) => v[k],
            Varyings::Planes(p) => {
                if p.fixed & (1 << k) != 0 {
                    // The plane's c, unless unread: then 0 whatever its plane holds (a record
                    // may keep an earlier draw's plane there). A select, not a second branch.
                    let c = p.planes[k].c as f32;
                    return [if p.unread & (1 << k) != 0 { 0.0 } else { c }; 4];
                }
                let v = p.planes[k].at4(&p.rx, &p.ry);
                let w = p.w;
                [(v[0] * w[0]) as f32, (v[1] * w[1]) as f32, (v[2] * w[2]) as f32, (v[3] * w[3]) as f32]
            }
        }
    }

    /// The varyings by lane (`Fragment::quad`'s layout).
    #[inline]
    pub fn by_lane(&self) -> [[f32; V]; 4] {
        let mut out = [[0f32; V]; 4];
        for k in 0..V {
            let v = self.varying(k);
            for l in 0..4 {
                out[l][k] = v[l];
            }
        }
        out
    }

    /// Lane l as the `Fragment` that `FragmentShader::shade` takes; `by_lane` is
    /// `self.by_lane()`, made once for the quad.
    #[inline]
    pub fn fragment<'b>(&self, l: usize, by_lane: &'b [[f32; V]; 4]) -> Fragment<'b, V> {
        Fragment {
            frag_coord: self.frag_coord(l),
            front_facing: self.front_facing,
            varyings: by_lane[l],
            quad: by_lane,
            lane: l,
        }
    }
}
/// The mask of all `v` varyings, bit k for varying k (every bit for 64 or more).
pub const fn all_varyings(v: usize) -> u64 {
    if v >= 64 { u64::MAX } else { (1u64 << v) - 1 }
}

pub trait FragmentShader<const V: usize>: Sync {
    /// Whether `shade` may return `None` (GLSL `discard`). A shader that never discards gets
    /// early depth and stencil tests; the results are identical either way (docs/raster.md).
    const DISCARDS: bool = false;

    /// The varyings this shader may read, bit k for varying k (the default: all) — a GL
    /// program's active varyings, which its linker finds and we are told. The rasterizer may
    /// leave the others out (the lane setup of a triangle soup computes no plane for them, and
    /// a record's lines holding only such planes are neither written nor read); on a triangle
    /// any other reads as 0.0 in `Quad::varying` and `Fragment::varyings` (a line's are
    /// interpolated from its vertices as ever), never as a value left by another triangle or
    /// draw. The answer must not change during a draw.
    #[inline]
    fn varyings_read(&self) -> u64 {
        u64::MAX
    }

    /// The fragment's colour, or `None` to discard it.
    fn shade(&self, frag: &Fragment<V>) -> Option<[f32; 4]>;

    /// The lanes of a quad at once: for every lane with `alive[l]`, exactly what `shade`
    /// returns for `quad.fragment(l, &quad.by_lane())` (the other lanes' results are ignored).
    /// The default calls `shade` lane by lane; a shader may override it to compute in lane arrays, the
    /// SIMD shape GPUs shade in — the same operations in the same order per lane, so the same
    /// bits (tests compare the two).
    #[inline]
    fn shade_quad(&self, quad: &Quad<V>, alive: [bool; 4]) -> [Option<[f32; 4]>; 4] {
        shade_lanes(self, quad, alive)
    }
}

/// `shade` for each alive lane of a quad: `shade_quad`'s default, and the path an override
/// falls back to for the configurations it does not write in lane arrays.
#[inline]
pub fn shade_lanes<const V: usize, FS: FragmentShader<V> + ?Sized>(
    fs: &FS,
    quad: &Quad<V>,
    alive: [bool; 4],
) -> [Option<[f32; 4]>; 4] {
    let by_lane = quad.by_lane();
    let mut out = [None; 4];
    for l in 0..4 {
        if alive[l] {
            out[l] = fs.shade(&quad.fragment(l, &by_lane));
        }
    }
    out
}

/// A fragment shader for targets without colour: never invoked when it cannot discard.
pub struct NoColor;

impl<const V: usize> FragmentShader<V> for NoColor {
    fn shade(&self, _: &Fragment<V>) -> Option<[f32; 4]> {
        Some([0.0; 4])
    }
}
