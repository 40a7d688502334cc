//! 2D textures and samplers (GL 4.6 §8.14): RGBA8 and R32F formats with box-filtered mipmaps;
//! REPEAT and CLAMP_TO_EDGE; NEAREST, LINEAR and LINEAR_MIPMAP_LINEAR with the level of detail
//! from the quad's derivatives; and depth-compare sampling for shadow maps (sampler2DShadow,
//! shadow2DProj), NEAREST or LINEAR (percentage-closer filtering).
//!
//! Choices GL leaves open, fixed here (docs/raster.md §Textures):
//! - Bilinear weights use 8 fractional bits, as GPU texture units do: α = ⌊frac·256⌋/256. The
//!   same for colour filtering and for PCF, so PCF results are multiples of 1/65536.
//! - λ = log2 ρ with ρ = max(‖∂(u,v)/∂x‖, ‖∂(u,v)/∂y‖) in texels (GL's formula, no
//!   approximation); magnification when λ ≤ 0.
//! - Mipmaps: level k+1 has size max(1, ⌊size/2⌋) and each texel is the mean of the 2×2 texels
//!   below it (indices clamped), so for odd sizes the last row/column of the finer level is not
//!   used. RGBA8 levels are the exact mean of the four 8-bit values rounded to nearest, ties to
//!   even (`mean4_u8`); R32F levels (¼ of the f32 sum).
//! - Shadow lookups with q = 0 or non-finite coordinates return 1 (unshadowed).

use super::state::CompareFunc;
use super::target::{Framebuffer, TILE, TILE_PIXELS};
use super::window::floor_i64;

/// An image file's texels as one RGBA8 level: (width, height, texels with row 0 at t = 0, the
/// file's bottom row).
pub fn read_rgba8_level(path: &std::path::Path) -> Result<(usize, usize, Vec<[u8; 4]>), String> {
    let img = crate::io::read_image(path, "texture")?;
    Ok(rgba8_level(&img))
}

/// A decoded image as one RGBA8 level, bottom row first (GL's t = 0).
pub fn rgba8_level(img: &image::DynamicImage) -> (usize, usize, Vec<[u8; 4]>) {
    let img = img.to_rgba8();
    let (w, h) = (img.width() as usize, img.height() as usize);
    let texels = (0..h).rev().flat_map(|j| (0..w).map(move |i| (i, j)));
    (w, h, texels.map(|(i, j)| img.get_pixel(i as u32, j as u32).0).collect())
}

/// The size of the mip level below a w×h level: max(1, ⌊w/2⌋) × max(1, ⌊h/2⌋).
pub fn mip_size(w: usize, h: usize) -> (usize, usize) {
    ((w / 2).max(1), (h / 2).max(1))
}

/// The mean of four 8-bit values from their sum, rounded to nearest with ties to even.
pub fn mean4_u8(sum: u32) -> u8 {
    let (q, r) = (sum / 4, sum % 4);
    (q + (r > 2 || (r == 2 && q % 2 == 1)) as u32) as u8
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Rgba8,
    R32F,
}

/// A level's texels, row 0 at t = 0 (GL's bottom row), as floats (RGBA8 as c/255). R32F keeps
/// one float per texel (a 2048² shadow map is 16 MB, not 64).
#[derive(Clone, Debug)]
pub enum Texels {
    Rgba(Vec<[f32; 4]>),
    Red(Vec<f32>),
    /// One float per texel in a framebuffer's tile-major order (TILE×TILE squares, `tiles_x`
    /// of them per row): a depth attachment sampled in place, as a GL depth texture bound to
    /// an FBO is, without a read-back.
    RedTiled {
        data: Vec<f32>,
        tiles_x: usize,
        clears: ClearState,
    },
}

/// A depth attachment's clear bookkeeping, kept while it is sampled as a texture so that the
/// next frame's clear of the returned target still fills only the tiles written.
#[derive(Clone, Debug)]
pub struct ClearState {
    cleared: [Option<u128>; 3],
    dirty: Vec<u8>,
}

#[derive(Clone, Debug)]
pub struct Level {
    pub width: usize,
    pub height: usize,
    pub data: Texels,
}

#[derive(Clone, Debug)]
pub struct Texture {
    pub format: Format,
    pub levels: Vec<Level>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "SCREAMING_SNAKE_CASE")]
pub enum Wrap {
    Repeat,
    ClampToEdge,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "SCREAMING_SNAKE_CASE")]
pub enum Filter {
    Nearest,
    Linear,
    /// Minification only: trilinear.
    LinearMipmapLinear,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Sampler {
    pub wrap_s: Wrap,
    pub wrap_t: Wrap,
    pub min: Filter,
    /// Nearest or Linear.
    pub mag: Filter,
    /// GL_TEXTURE_COMPARE_MODE = COMPARE_REF_TO_TEXTURE with this function (LEQUAL for shadows).
    pub compare: Option<CompareFunc>,
}

impl Sampler {
    pub const LINEAR_REPEAT: Sampler = Sampler {
        wrap_s: Wrap::Repeat,
        wrap_t: Wrap::Repeat,
        min: Filter::LinearMipmapLinear,
        mag: Filter::Linear,
        compare: None,
    };
    /// The shadow sampler: clamp, LEQUAL compare, NEAREST (hard) or LINEAR (PCF).
    pub fn shadow(filter: Filter) -> Sampler {
        Sampler {
            wrap_s: Wrap::ClampToEdge,
            wrap_t: Wrap::ClampToEdge,
            min: filter,
            mag: filter,
            compare: Some(CompareFunc::LessEqual),
        }
    }
}

const FRAC_BITS: u32 = 8;

/// ⌊a·256⌋/256 for a in [0, 1) (truncation is the floor for non-negative values).
#[inline]
fn quantize_weight(a: f32) -> f32 {
    let s = (1u32 << FRAC_BITS) as f32;
    ((a * s) as i32) as f32 / s
}

#[inline(always)]
fn wrap_index(i: i64, n: usize, wrap: Wrap) -> usize {
    match wrap {
        // For a power of two the Euclidean remainder is the low bits (two's complement keeps
        // them right for negative i too): a mask instead of a 64-bit division, four of which
        // a bilinear fetch made (`repeat_of_a_power_of_two_is_the_euclidean_remainder`).
        // (n & (n − 1), not `is_power_of_two`: without POPCNT that is a loop.)
        Wrap::Repeat if n & (n - 1) == 0 => (i & (n as i64 - 1)) as usize,
        Wrap::Repeat => i.rem_euclid(n as i64) as usize,
        Wrap::ClampToEdge => i.clamp(0, n as i64 - 1) as usize,
    }
}

/// Texel (i, j)'s place in a framebuffer's tile-major storage (target.rs).
#[inline(always)]
fn tiled_index(i: usize, j: usize, tiles_x: usize) -> usize {
    tiled_row(j, tiles_x) + tiled_col(i)
}

/// The part of `tiled_index` that depends on the row only.
#[inline(always)]
fn tiled_row(j: usize, tiles_x: usize) -> usize {
    (j / TILE) * tiles_x * TILE_PIXELS + (j % TILE) * TILE
}

/// The part of `tiled_index` that depends on the column only.
#[inline(always)]
fn tiled_col(i: usize) -> usize {
    (i / TILE) * TILE_PIXELS + i % TILE
}

/// A depth attachment's clear bookkeeping as a texture sees it: tiles whose `dirty` entry lacks
/// `DEPTH_DIRTY` hold `value` in every texel (target.rs keeps this true). Only the SSE2 PCF
/// path reads it (the portable one fetches every texel).
#[derive(Clone, Copy)]
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
struct CleanTiles<'a> {
    dirty: &'a [u8],
    tiles_x: usize,
    value: f32,
}

/// The depth attachment's index in `ClearState::cleared` and its bit in `dirty`.
const DEPTH_ATTACHMENT: usize = 1;
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
const DEPTH_DIRTY: u8 = 1 << DEPTH_ATTACHMENT;

/// Where a single-channel level keeps texel (i, j): `data[row(j) + col(i)]`.
#[derive(Clone, Copy, Debug)]
enum Layout {
    /// Row-major, `width` texels a row.
    Rows { width: usize },
    /// A framebuffer's tile-major storage (`tiled_index`).
    Tiles { tiles_x: usize },
}

impl Layout {
    #[inline(always)]
    fn row(self, j: usize) -> usize {
        match self {
            Layout::Rows { width } => j * width,
            Layout::Tiles { tiles_x } => tiled_row(j, tiles_x),
        }
    }

    #[inline(always)]
    fn col(self, i: usize) -> usize {
        match self {
            Layout::Rows { .. } => i,
            Layout::Tiles { .. } => tiled_col(i),
        }
    }
}

/// A float texture coordinate scaled to texels, made safe for integer conversion.
#[inline]
fn scaled(u: f32, n: usize) -> f64 {
    let v = u as f64 * n as f64;
    if v.is_nan() { 0.0 } else { v.clamp(-1.0e15, 1.0e15) }
}

impl Level {
    /// Texel (i, j) as RGBA (R32F reads as (r, 0, 0, 1)).
    #[inline]
    pub fn texel(&self, i: usize, j: usize) -> [f32; 4] {
        match &self.data {
            Texels::Rgba(t) => t[j * self.width + i],
            Texels::Red(t) => [t[j * self.width + i], 0.0, 0.0, 1.0],
            Texels::RedTiled { data, tiles_x, .. } => [data[tiled_index(i, j, *tiles_x)], 0.0, 0.0, 1.0],
        }
    }

    /// The red channel of texel (i, j).
    #[inline]
    pub fn red(&self, i: usize, j: usize) -> f32 {
        match &self.data {
            Texels::Rgba(t) => t[j * self.width + i][0],
            Texels::Red(t) => t[j * self.width + i],
            Texels::RedTiled { data, tiles_x, .. } => data[tiled_index(i, j, *tiles_x)],
        }
    }

    fn nearest(&self, uv: [f32; 2], s: &Sampler) -> [f32; 4] {
        let i = wrap_index(floor_i64(scaled(uv[0], self.width)), self.width, s.wrap_s);
        let j = wrap_index(floor_i64(scaled(uv[1], self.height)), self.height, s.wrap_t);
        self.texel(i, j)
    }

    /// The four texels and 8-bit weights of a bilinear footprint.
    #[inline]
    fn footprint(&self, uv: [f32; 2], s: &Sampler) -> ([(usize, usize); 4], f32, f32) {
        let x = scaled(uv[0], self.width) - 0.5;
        let y = scaled(uv[1], self.height) - 0.5;
        let (i0, j0) = (floor_i64(x), floor_i64(y));
        let a = quantize_weight((x - i0 as f64) as f32);
        let b = quantize_weight((y - j0 as f64) as f32);
        let i = [wrap_index(i0, self.width, s.wrap_s), wrap_index(i0 + 1, self.width, s.wrap_s)];
        let j = [wrap_index(j0, self.height, s.wrap_t), wrap_index(j0 + 1, self.height, s.wrap_t)];
        ([(i[0], j[0]), (i[1], j[0]), (i[0], j[1]), (i[1], j[1])], a, b)
    }

    fn linear(&self, uv: [f32; 2], s: &Sampler) -> [f32; 4] {
        let (t, a, b) = self.footprint(uv, s);
        let c = [
            self.texel(t[0].0, t[0].1),
            self.texel(t[1].0, t[1].1),
            self.texel(t[2].0, t[2].1),
            self.texel(t[3].0, t[3].1),
        ];
        let mut out = [0.0; 4];
        for k in 0..4 {
            let bottom = c[0][k] * (1.0 - a) + c[1][k] * a;
            let top = c[2][k] * (1.0 - a) + c[3][k] * a;
            out[k] = bottom * (1.0 - b) + top * b;
        }
        out
    }
}

impl Texture {
    /// A texture from RGBA8 texels, row 0 at t = 0 (bottom). `mipmaps` builds the full chain.
    pub fn rgba8(width: usize, height: usize, texels: &[[u8; 4]], mipmaps: bool) -> Result<Texture, String> {
        check_size(width, height, texels.len())?;
        let base =
            Level { width, height, data: Texels::Rgba(texels.iter().map(|p| p.map(|c| c as f32 / 255.0)).collect()) };
        Ok(Texture::with_chain(Format::Rgba8, base, mipmaps))
    }

    /// A single-channel float texture (the red channel; g = b = 0, a = 1 as GL's R32F reads).
    pub fn r32f(width: usize, height: usize, texels: &[f32], mipmaps: bool) -> Result<Texture, String> {
        check_size(width, height, texels.len())?;
        let base = Level { width, height, data: Texels::Red(texels.to_vec()) };
        Ok(Texture::with_chain(Format::R32F, base, mipmaps))
    }

    /// An image file as an RGBA8 texture (the file's top row becomes t = 1).
    pub fn load_rgba8(path: &std::path::Path, mipmaps: bool) -> Result<Texture, String> {
        let (w, h, texels) = read_rgba8_level(path)?;
        Texture::rgba8(w, h, &texels, mipmaps).map_err(|e| format!("{}: {e}", path.display()))
    }

    fn with_chain(format: Format, base: Level, mipmaps: bool) -> Texture {
        let mut levels = vec![base];
        loop {
            let prev = levels.last().expect("base level");
            if !mipmaps || (prev.width == 1 && prev.height == 1) {
                break;
            }
            let (w, h) = mip_size(prev.width, prev.height);
            let mut texels = Vec::with_capacity(w * h);
            for j in 0..h {
                for i in 0..w {
                    let (i0, i1) = ((2 * i).min(prev.width - 1), (2 * i + 1).min(prev.width - 1));
                    let (j0, j1) = ((2 * j).min(prev.height - 1), (2 * j + 1).min(prev.height - 1));
                    let four = [prev.texel(i0, j0), prev.texel(i1, j0), prev.texel(i0, j1), prev.texel(i1, j1)];
                    let mut c = [0.0f32; 4];
                    for k in 0..4 {
                        c[k] = match format {
                            // The exact mean of four 8-bit values, rounded to nearest, ties to
                            // even: an integer rule a backend can reproduce bit for bit.
                            Format::Rgba8 => {
                                let sum: u32 = four.iter().map(|t| super::target::unorm8(t[k]) as u32).sum();
                                mean4_u8(sum) as f32 / 255.0
                            }
                            Format::R32F => (four[0][k] + four[1][k] + four[2][k] + four[3][k]) * 0.25,
                        };
                    }
                    texels.push(c);
                }
            }
            let data = if format == Format::R32F {
                Texels::Red(texels.iter().map(|c: &[f32; 4]| c[0]).collect())
            } else {
                Texels::Rgba(texels)
            };
            levels.push(Level { width: w, height: h, data });
        }
        Texture { format, levels }
    }

    /// An RGBA8 texture from every level given (glTexImage2D per level): level k + 1 must be
    /// `mip_size` of level k, down to 1×1. What a bundle's shipped chain loads through, and how
    /// a level can differ from the box filter (the conformance kit's coloured levels).
    pub fn rgba8_levels(levels: &[(usize, usize, Vec<[u8; 4]>)]) -> Result<Texture, String> {
        let mut out = vec![];
        for (k, (w, h, texels)) in levels.iter().enumerate() {
            check_size(*w, *h, texels.len()).map_err(|e| format!("level {k}: {e}"))?;
            if let Some(prev) = out.last().map(|l: &Level| (l.width, l.height))
                && mip_size(prev.0, prev.1) != (*w, *h)
            {
                let want = mip_size(prev.0, prev.1);
                return Err(format!("level {k} is {w}×{h}, expected {}×{}", want.0, want.1));
            }
            out.push(Level {
                width: *w,
                height: *h,
                data: Texels::Rgba(texels.iter().map(|p| p.map(|c| c as f32 / 255.0)).collect()),
            });
        }
        match out.last() {
            None => Err("no levels".into()),
            Some(l) if out.len() > 1 && (l.width, l.height) != (1, 1) => {
                Err(format!("the chain stops at {}×{}; a mipmapped texture goes down to 1×1", l.width, l.height))
            }
            _ => Ok(Texture { format: Format::Rgba8, levels: out }),
        }
    }

    /// Level k's texels as RGBA8, row 0 at t = 0.
    pub fn level_rgba8(&self, k: usize) -> Vec<[u8; 4]> {
        let l = &self.levels[k];
        (0..l.height).flat_map(|j| (0..l.width).map(move |i| l.texel(i, j).map(super::target::unorm8))).collect()
    }

    pub fn width(&self) -> usize {
        self.levels[0].width
    }

    pub fn height(&self) -> usize {
        self.levels[0].height
    }

    /// The level of detail λ for the given derivatives of (u, v).
    pub fn lod(&self, duv_dx: [f32; 2], duv_dy: [f32; 2]) -> f32 {
        let (w, h) = (self.width() as f32, self.height() as f32);
        let rx = ((duv_dx[0] * w).powi(2) + (duv_dx[1] * h).powi(2)).sqrt();
        let ry = ((duv_dy[0] * w).powi(2) + (duv_dy[1] * h).powi(2)).sqrt();
        let rho = rx.max(ry);
        if rho > 0.0 { libm::log2f(rho) } else { f32::NEG_INFINITY }
    }

    /// texture2D / textureGrad: samples at `uv` with the given derivatives.
    pub fn sample(&self, s: &Sampler, uv: [f32; 2], duv_dx: [f32; 2], duv_dy: [f32; 2]) -> [f32; 4] {
        let lambda = self.lod(duv_dx, duv_dy);
        self.sample_lod(s, uv, lambda)
    }

    /// textureLod: samples at an explicit λ.
    pub fn sample_lod(&self, s: &Sampler, uv: [f32; 2], lambda: f32) -> [f32; 4] {
        let base = &self.levels[0];
        if !(lambda > 0.0) {
            return match s.mag {
                Filter::Nearest => base.nearest(uv, s),
                _ => base.linear(uv, s),
            };
        }
        match s.min {
            Filter::Nearest => base.nearest(uv, s),
            Filter::Linear => base.linear(uv, s),
            Filter::LinearMipmapLinear => {
                let top = (self.levels.len() - 1) as f32;
                let d = lambda.min(top);
                let l0 = d.floor() as usize;
                let l1 = (l0 + 1).min(self.levels.len() - 1);
                let f = d - d.floor();
                let a = self.levels[l0].linear(uv, s);
                if l1 == l0 || f == 0.0 {
                    return a;
                }
                let b = self.levels[l1].linear(uv, s);
                let mut out = [0.0; 4];
                for k in 0..4 {
                    out[k] = a[k] * (1.0 - f) + b[k] * f;
                }
                out
            }
        }
    }

    /// shadow2DProj: compares r/q (unclamped: a float depth texture) with the stored depth at (s/q, t/q) using the
    /// sampler's compare function (level 0); NEAREST gives 0 or 1, LINEAR weights the four
    /// comparison results bilinearly (PCF) with 8-bit weights.
    pub fn shadow_proj(&self, s: &Sampler, stpq: [f32; 4]) -> f32 {
        let q = stpq[3];
        if q == 0.0 || !stpq.iter().all(|c| c.is_finite()) {
            return 1.0;
        }
        let uv = [stpq[0] / q, stpq[1] / q];
        // Not clamped: GL clamps the reference only for fixed-point depth formats (§8.23.1);
        // a float depth texture compares r/q as it is.
        let reference = stpq[2] / q;
        let base = &self.levels[0];
        // One comparison per texel, chosen once per lookup rather than once per texel.
        match s.compare.unwrap_or(CompareFunc::LessEqual) {
            CompareFunc::LessEqual => base.shadow(s, uv, |d| reference <= d),
            CompareFunc::Less => base.shadow(s, uv, |d| reference < d),
            CompareFunc::Greater => base.shadow(s, uv, |d| reference > d),
            CompareFunc::GreaterEqual => base.shadow(s, uv, |d| reference >= d),
            CompareFunc::Equal => base.shadow(s, uv, |d| reference == d),
            CompareFunc::NotEqual => base.shadow(s, uv, |d| reference != d),
            CompareFunc::Always => 1.0,
            CompareFunc::Never => 0.0,
        }
    }

    /// shadow2DProj for the four lanes of a quad, the coordinates by component as a quad's
    /// varyings come (`stpq[0]` is s at the four lanes, … `stpq[3]` is q; `alive` marks the
    /// lanes whose result is used): per lane exactly `shadow_proj`'s result. The shadow sampler
    /// every renderer uses — LINEAR (PCF), CLAMP_TO_EDGE, LEQUAL on an R32F texture — runs in
    /// lane arrays (inlined into the shader: handing the lanes over through memory cost more
    /// than the lookup); any other sampler goes lane by lane.
    #[inline(always)]
    pub fn shadow_proj4(&self, s: &Sampler, stpq: [[f32; 4]; 4], alive: [bool; 4]) -> [f32; 4] {
        let base = &self.levels[0];
        let fast = s.mag != Filter::Nearest
            && s.wrap_s == Wrap::ClampToEdge
            && s.wrap_t == Wrap::ClampToEdge
            && matches!(s.compare, None | Some(CompareFunc::LessEqual));
        match (&base.data, fast) {
            (Texels::Red(t), true) => base.pcf4(t, Layout::Rows { width: base.width }, None, stpq),
            (Texels::RedTiled { data, tiles_x, clears }, true) => {
                let clean = clears.cleared[DEPTH_ATTACHMENT].map(|bits| CleanTiles {
                    dirty: &clears.dirty,
                    tiles_x: *tiles_x,
                    value: f32::from_bits(bits as u32),
                });
                base.pcf4(data, Layout::Tiles { tiles_x: *tiles_x }, clean, stpq)
            }
            _ => self.shadow_proj_lanes(s, stpq, alive),
        }
    }

    /// `shadow_proj4` lane by lane.
    #[inline(never)]
    fn shadow_proj_lanes(&self, s: &Sampler, stpq: [[f32; 4]; 4], alive: [bool; 4]) -> [f32; 4] {
        let mut out = [1.0; 4];
        for l in 0..4 {
            if alive[l] {
                out[l] = self.shadow_proj(s, [stpq[0][l], stpq[1][l], stpq[2][l], stpq[3][l]]);
            }
        }
        out
    }

    /// The depth attachment of `fb` as an R32F texture without mipmaps, sampled in place (the
    /// storage moves, nothing is copied): GL's depth texture attached to an FBO.
    pub fn from_depth_attachment(mut fb: Framebuffer) -> Result<Texture, String> {
        if !fb.attachments.depth {
            return Err("the framebuffer has no depth attachment to sample".into());
        }
        // Sampling reads the storage: clears still pending are done now.
        fb.resolve_clears();
        let base = Level {
            width: fb.width,
            height: fb.height,
            data: Texels::RedTiled {
                data: fb.depth,
                tiles_x: fb.tiles_x,
                clears: ClearState { cleared: fb.cleared, dirty: fb.dirty },
            },
        };
        Ok(Texture { format: Format::R32F, levels: vec![base] })
    }

    /// The inverse of `from_depth_attachment`: the storage back as a depth-only framebuffer
    /// (its contents are the texture's), so a pass can render into it again without
    /// allocating. None for textures of any other origin.
    pub fn into_depth_attachment(self) -> Option<Framebuffer> {
        let base = self.levels.into_iter().next()?;
        match base.data {
            Texels::RedTiled { data, tiles_x, clears } => Some(Framebuffer::from_depth_storage(
                base.width,
                base.height,
                tiles_x,
                data,
                clears.cleared,
                clears.dirty,
            )),
            _ => None,
        }
    }
}

/// One axis of `pcf4_lanes` for four lanes (x86-64): x = f64(u)·n − 0.5 clamped to [−2, n],
/// ⌊x⌋ as i32 and the 8-bit weight ⌊f32(x − ⌊x⌋)·256⌋/256 — the reference arithmetic, for
/// any size n ≤ 2^14.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn pcf_axis_f64(u: std::arch::x86_64::__m128, n: usize) -> (std::arch::x86_64::__m128i, std::arch::x86_64::__m128) {
    use std::arch::x86_64::*;
    // SAFETY: SSE2 is in the x86-64 baseline.
    unsafe {
        let nn = _mm_set1_pd(n as u32 as f64);
        let (half, lo_bound, unit) = (_mm_set1_pd(0.5), _mm_set1_pd(-2.0), _mm_set1_pd(1.0));
        let part = |p: __m128| -> (__m128i, __m128) {
            let x = _mm_sub_pd(_mm_mul_pd(_mm_cvtps_pd(p), nn), half);
            let x = _mm_min_pd(_mm_max_pd(x, lo_bound), nn);
            let tr = _mm_cvtepi32_pd(_mm_cvttpd_epi32(x));
            let fl = _mm_sub_pd(tr, _mm_and_pd(_mm_cmpgt_pd(tr, x), unit));
            (_mm_cvttpd_epi32(fl), _mm_cvtpd_ps(_mm_sub_pd(x, fl)))
        };
        let (i_lo, f_lo) = part(u);
        let (i_hi, f_hi) = part(_mm_movehl_ps(u, u));
        (_mm_unpacklo_epi64(i_lo, i_hi), pcf_weight(_mm_movelh_ps(f_lo, f_hi)))
    }
}

/// `pcf_axis_f64` for a power-of-two size n ≤ 2^14, in f32 and with the same results where
/// they matter: the floor exactly, and the weight exactly wherever the two indices stay
/// apart after the edge clamp (where they meet, the blend of two equal 0-or-1 values is that
/// value for any weight). Why: y = u·n is exact in f32 (a power of two scales the exponent;
/// overflow only beyond the clamp), clamping y to [−1, n + 1] moves only coordinates whose
/// both indices are already the edge's, ⌊y⌋ and g = y − ⌊y⌋ are exact, and so is the
/// footprint: for g ≥ ½ it is ⌊y⌋ with fraction g − ½ (exact), for g < ½ it is ⌊y⌋ − 1 with
/// fraction g + ½, one rounding of the exact value to f32 where the reference rounds the
/// same value to f64 first. `pcf_axis_forms_agree` compares the two on every f32 y in
/// [−1, 2^14 + 1] (ignored: minutes; CI runs a dense sample).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn pcf_axis_pow2(u: std::arch::x86_64::__m128, n: usize) -> (std::arch::x86_64::__m128i, std::arch::x86_64::__m128) {
    use std::arch::x86_64::*;
    // SAFETY: SSE2 is in the x86-64 baseline.
    unsafe {
        let y = _mm_mul_ps(u, _mm_set1_ps(n as f32));
        // maxps gives its second operand for a NaN lane: −1, a number (the lane is invalid
        // and replaced by 1 in the end).
        let y = _mm_min_ps(_mm_max_ps(y, _mm_set1_ps(-1.0)), _mm_set1_ps(n as f32 + 1.0));
        let ti = _mm_cvttps_epi32(y);
        let t = _mm_cvtepi32_ps(ti);
        let above = _mm_cmpgt_ps(t, y);
        let fl = _mm_sub_ps(t, _mm_and_ps(above, _mm_set1_ps(1.0)));
        let g = _mm_sub_ps(y, fl);
        let low = _mm_cmplt_ps(g, _mm_set1_ps(0.5));
        // g + ½ where g < ½, g − ½ elsewhere: −½ with its sign bit flipped in the low lanes.
        let frac = _mm_add_ps(g, _mm_xor_ps(_mm_set1_ps(-0.5), _mm_and_ps(low, _mm_set1_ps(-0.0))));
        // ⌊y⌋ − 1 in the low lanes (the masks are −1 where set).
        let floor = _mm_add_epi32(_mm_add_epi32(ti, _mm_castps_si128(above)), _mm_castps_si128(low));
        (floor, pcf_weight(frac))
    }
}

/// ⌊f·256⌋/256 for four fractions f in [0, 1] (`quantize_weight`).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn pcf_weight(f: std::arch::x86_64::__m128) -> std::arch::x86_64::__m128 {
    use std::arch::x86_64::*;
    // SAFETY: SSE2 is in the x86-64 baseline.
    unsafe {
        let q256 = _mm_cvtepi32_ps(_mm_cvttps_epi32(_mm_mul_ps(f, _mm_set1_ps(256.0))));
        _mm_mul_ps(q256, _mm_set1_ps(1.0 / 256.0))
    }
}

impl Level {
    /// Depth comparison at `uv` (level 0, `pass` the comparison against a stored depth):
    /// NEAREST gives 0 or 1, LINEAR the bilinear weights of the four results (PCF).
    ///
    /// Written out for speed (it runs once per shadowed fragment): the same operations as
    /// `nearest` and `footprint` + `linear`, in the same order, so the same results; the
    /// texel address splits into a row part and a column part, computed once for the two
    /// rows and the two columns of the footprint.
    #[inline]
    fn shadow(&self, s: &Sampler, uv: [f32; 2], pass: impl Fn(f32) -> bool) -> f32 {
        let rows = Layout::Rows { width: self.width };
        match &self.data {
            Texels::Red(t) => self.shadow_in(|k| t[k], rows, s, uv, pass),
            Texels::RedTiled { data, tiles_x, .. } => {
                self.shadow_in(|k| data[k], Layout::Tiles { tiles_x: *tiles_x }, s, uv, pass)
            }
            // Depth compared with an RGBA texture's red channel (rare: depth lives in R32F).
            Texels::Rgba(t) => self.shadow_in(|k| t[k][0], rows, s, uv, pass),
        }
    }

    /// `shadow` on storage where the compared value of texel (i, j) is
    /// `texel(layout.row(j) + layout.col(i))`.
    #[inline(always)]
    fn shadow_in(
        &self,
        texel: impl Fn(usize) -> f32,
        layout: Layout,
        s: &Sampler,
        uv: [f32; 2],
        pass: impl Fn(f32) -> bool,
    ) -> f32 {
        let (w, h) = (self.width, self.height);
        let (row, col) = (|j| layout.row(j), |i| layout.col(i));
        let v = |r: usize, c: usize| if pass(texel(r + c)) { 1.0f32 } else { 0.0 };
        match s.mag {
            Filter::Nearest => {
                let i = wrap_index(floor_i64(scaled(uv[0], w)), w, s.wrap_s);
                let j = wrap_index(floor_i64(scaled(uv[1], h)), h, s.wrap_t);
                v(row(j), col(i))
            }
            _ => {
                let x = scaled(uv[0], w) - 0.5;
                let y = scaled(uv[1], h) - 0.5;
                let (i0, j0) = (floor_i64(x), floor_i64(y));
                let a = quantize_weight((x - i0 as f64) as f32);
                let b = quantize_weight((y - j0 as f64) as f32);
                let (c0, c1) = (col(wrap_index(i0, w, s.wrap_s)), col(wrap_index(i0 + 1, w, s.wrap_s)));
                let (r0, r1) = (row(wrap_index(j0, h, s.wrap_t)), row(wrap_index(j0 + 1, h, s.wrap_t)));
                let bottom = v(r0, c0) * (1.0 - a) + v(r0, c1) * a;
                let top = v(r1, c0) * (1.0 - a) + v(r1, c1) * a;
                bottom * (1.0 - b) + top * b
            }
        }
    }

    /// PCF with LEQUAL and CLAMP_TO_EDGE for four lanes, texel (i, j) at `data[row(j) +
    /// col(i)]`. Per lane the operations of `shadow_proj` → `shadow_in`, with two changes that
    /// cannot change a result: the texel coordinate is clamped to [−2, size] before its floor
    /// (beyond, both clamped indices are already the edge's, and a bilinear blend of two equal
    /// 0-or-1 values is that value whatever its weight), so the floor fits an i32; and lanes
    /// with q = 0 or a non-finite coordinate are computed on sanitised values and then replaced
    /// by shadow_proj's 1.
    #[inline(always)]
    fn pcf4(&self, data: &[f32], layout: Layout, clean: Option<CleanTiles>, stpq: [[f32; 4]; 4]) -> [f32; 4] {
        #[cfg(target_arch = "x86_64")]
        {
            self.pcf4_sse2(data, layout, clean, stpq)
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            let _ = clean;
            self.pcf4_lanes(data, layout, stpq)
        }
    }

    /// `pcf4_lanes` in SSE2 registers (part of every x86-64 CPU): the same IEEE operations per
    /// lane — divisions, f32 → f64, the f64 products, floors and fractions, the 8-bit weights,
    /// the comparisons and the bilinear blend in the same order — so the same bits. Where SSE's
    /// min/max treat NaN or signed zeros differently from Rust's clamp, the lane is either
    /// invalid (replaced by 1) or the value only enters a comparison that cannot tell them
    /// apart (−0 ≤ d ⇔ 0 ≤ d); `four_lane_shadow_lookups_match_one_lane_lookups` checks both
    /// this and the portable form against `shadow_proj`.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn pcf4_sse2(&self, data: &[f32], layout: Layout, clean: Option<CleanTiles>, stpq: [[f32; 4]; 4]) -> [f32; 4] {
        use std::arch::x86_64::*;
        let (w, h) = (self.width, self.height);
        // Texel addresses are computed in 32-bit lanes with 16-bit multiplies and clamps
        // (below), exact for sizes up to 2^14 (MAX_SIZE); every address lies in 0..=last, so
        // one check of `last` makes all the loads below in bounds.
        let last = layout.row(h - 1) + layout.col(w - 1);
        if w > 1 << 14 || h > 1 << 14 || last >= data.len() {
            return self.pcf4_lanes(data, layout, stpq);
        }
        const _: () = assert!(TILE == 64 && TILE_PIXELS == 4096, "the shifts below are TILE's");
        // SAFETY: SSE2 is in the x86-64 baseline; the intrinsics below are SSE/SSE2, their
        // loads read the four f32 of each `stpq[k]`, and the unchecked loads read data[k] (and,
        // for a pair, data[k + 1], itself a texel's address) for addresses k ≤ last < data.len():
        // the texel indices are clamped to [0, w − 1] × [0, h − 1], where row and col rise.
        unsafe {
            let lane = |k: usize| _mm_loadu_ps(stpq[k].as_ptr());
            let (s, t, r, q) = (lane(0), lane(1), lane(2), lane(3));
            let zero = _mm_setzero_ps();
            let one = _mm_set1_ps(1.0);
            // x − x is 0 exactly for finite x (NaN for ±∞ and NaN).
            let finite = |x: __m128| _mm_cmpeq_ps(_mm_sub_ps(x, x), zero);
            let valid = _mm_and_ps(
                _mm_and_ps(_mm_cmpneq_ps(q, zero), finite(q)),
                _mm_and_ps(_mm_and_ps(finite(s), finite(t)), finite(r)),
            );
            // s/q, t/q, r/q; with q = 1 in every lane (an orthographic light's shadow
            // coordinates) each quotient is its dividend, bit for bit, without the divisions.
            let unit_q = _mm_movemask_ps(_mm_cmpeq_ps(q, one)) == 0xf;
            let over_q = |x: __m128| if unit_q { x } else { _mm_div_ps(x, q) };
            let reference = over_q(r);
            // Each axis: the footprint's first texel index ⌊x⌋ (x = coordinate·size − 0.5) and
            // its 8-bit weight, then both indices (⌊x⌋ and ⌊x⌋ + 1) clamped to the edge. The
            // clamps run on the i32 floors with 16-bit max/min: every value lies in
            // [−2, size + 1] ⊂ [−2^15, 2^15), where a lane's two 16-bit halves clamp to the
            // same result as the 32-bit value would (a negative value's halves are both < 0).
            let axis = |u: __m128, n: usize| -> (__m128i, __m128i, __m128) {
                // (n ≥ 1; `is_power_of_two` counts bits, a libcall-like loop without POPCNT.)
                let pow2 = n & (n - 1) == 0;
                let (floor, weight) = if pow2 { pcf_axis_pow2(u, n) } else { pcf_axis_f64(u, n) };
                let (zero_i, last) = (_mm_setzero_si128(), _mm_set1_epi32(n as i32 - 1));
                let edge = |i: __m128i| _mm_min_epi16(_mm_max_epi16(i, zero_i), last);
                (edge(floor), edge(_mm_add_epi32(floor, _mm_set1_epi32(1))), weight)
            };
            let (i0, i1, a) = axis(over_q(s), w);
            let (j0, j1, b) = axis(over_q(t), h);
            // `Layout::row` and `Layout::col` on four lanes: madd_epi16 of (v, 0) pairs with
            // (m, 0) pairs is v·m for v, m < 2^15.
            let low6 = _mm_set1_epi32(TILE as i32 - 1);
            let row = |j: __m128i| match layout {
                Layout::Rows { width } => _mm_madd_epi16(j, _mm_set1_epi32(width as i32)),
                Layout::Tiles { tiles_x } => _mm_add_epi32(
                    _mm_slli_epi32::<12>(_mm_madd_epi16(_mm_srli_epi32::<6>(j), _mm_set1_epi32(tiles_x as i32))),
                    _mm_slli_epi32::<6>(_mm_and_si128(j, low6)),
                ),
            };
            let col = |i: __m128i| match layout {
                Layout::Rows { .. } => i,
                Layout::Tiles { .. } => {
                    _mm_add_epi32(_mm_slli_epi32::<12>(_mm_srli_epi32::<6>(i)), _mm_and_si128(i, low6))
                }
            };
            // A quad whose footprints all lie in one tile still holding its clear value (the
            // shadow map where nothing was drawn): the four comparisons of every lane agree,
            // and the blend of four equal 0-or-1 values is that value for any 8-bit weights
            // ((1 − a) + a = 1 exactly), so the lookup is the one comparison, without fetches.
            let cleared = if let Some(c) = clean {
                // Lane minimum and maximum with 16-bit min/max (indices are below 2^14).
                let lanes_min = |v: __m128i| {
                    let v = _mm_min_epi16(v, _mm_shuffle_epi32::<0b01_00_11_10>(v));
                    _mm_cvtsi128_si32(_mm_min_epi16(v, _mm_shuffle_epi32::<0b10_11_00_01>(v))) as usize
                };
                let lanes_max = |v: __m128i| {
                    let v = _mm_max_epi16(v, _mm_shuffle_epi32::<0b01_00_11_10>(v));
                    _mm_cvtsi128_si32(_mm_max_epi16(v, _mm_shuffle_epi32::<0b10_11_00_01>(v))) as usize
                };
                let (ilo, ihi) = (lanes_min(i0), lanes_max(i1));
                let (jlo, jhi) = (lanes_min(j0), lanes_max(j1));
                let untouched = ilo / TILE == ihi / TILE && jlo / TILE == jhi / TILE && {
                    let t = (jlo / TILE) * c.tiles_x + ilo / TILE;
                    c.dirty.get(t).is_some_and(|d| d & DEPTH_DIRTY == 0)
                };
                untouched.then(|| _mm_and_ps(_mm_cmple_ps(reference, _mm_set1_ps(c.value)), one))
            } else {
                None
            };
            let f = cleared.unwrap_or_else(|| {
                let (c0, c1, r0, r1) = (col(i0), col(i1), row(j0), row(j1));
                let addresses = |addr: __m128i| {
                    let mut k = [0i32; 4];
                    _mm_storeu_si128(k.as_mut_ptr() as *mut __m128i, addr);
                    k
                };
                // The four texels of every lane, as (bottom-left, bottom-right, top-left,
                // top-right) lane vectors. Where each lane's right column is its left one's
                // neighbour in memory (not clamped at an edge, not across a tile's column
                // boundary) one 8-byte load per lane and row reads both texels; else one load
                // per texel. The same values either way.
                let adjacent =
                    _mm_movemask_ps(_mm_castsi128_ps(_mm_cmpeq_epi32(c1, _mm_add_epi32(c0, _mm_set1_epi32(1)))));
                let texels = if adjacent == 0xf {
                    let pairs = |addr: __m128i| {
                        let k = addresses(addr);
                        // Texels k and k + 1: k + 1 is a lane's right texel, so ≤ last.
                        let p = |l: usize| {
                            _mm_castsi128_ps(_mm_loadl_epi64(data.as_ptr().add(k[l] as usize) as *const __m128i))
                        };
                        let (lo, hi) = (_mm_movelh_ps(p(0), p(1)), _mm_movelh_ps(p(2), p(3)));
                        (_mm_shuffle_ps::<0b10_00_10_00>(lo, hi), _mm_shuffle_ps::<0b11_01_11_01>(lo, hi))
                    };
                    let ((d00, d01), (d10, d11)) = (pairs(_mm_add_epi32(r0, c0)), pairs(_mm_add_epi32(r1, c0)));
                    [d00, d01, d10, d11]
                } else {
                    let fetch = |addr: __m128i| {
                        let k = addresses(addr);
                        let d = |l: usize| *data.get_unchecked(k[l] as usize);
                        _mm_setr_ps(d(0), d(1), d(2), d(3))
                    };
                    [
                        fetch(_mm_add_epi32(r0, c0)),
                        fetch(_mm_add_epi32(r0, c1)),
                        fetch(_mm_add_epi32(r1, c0)),
                        fetch(_mm_add_epi32(r1, c1)),
                    ]
                };
                let v = |d: __m128| _mm_and_ps(_mm_cmple_ps(reference, d), one);
                let (na, nb) = (_mm_sub_ps(one, a), _mm_sub_ps(one, b));
                let bottom = _mm_add_ps(_mm_mul_ps(v(texels[0]), na), _mm_mul_ps(v(texels[1]), a));
                let top = _mm_add_ps(_mm_mul_ps(v(texels[2]), na), _mm_mul_ps(v(texels[3]), a));
                _mm_add_ps(_mm_mul_ps(bottom, nb), _mm_mul_ps(top, b))
            });
            let out = _mm_or_ps(_mm_and_ps(valid, f), _mm_andnot_ps(valid, one));
            let mut o = [0f32; 4];
            _mm_storeu_ps(o.as_mut_ptr(), out);
            o
        }
    }

    /// The portable form of `pcf4` (on x86-64 its tested reference, and the SSE2 form's way
    /// for sizes beyond 2^14).
    #[inline(always)]
    fn pcf4_lanes(&self, data: &[f32], layout: Layout, stpq: [[f32; 4]; 4]) -> [f32; 4] {
        let (row, col) = (|j| layout.row(j), |i| layout.col(i));
        let (w, h) = (self.width, self.height);
        let mut out = [0f32; 4];
        let mut valid = [false; 4];
        let (mut x, mut y, mut reference) = ([0f64; 4], [0f64; 4], [0f32; 4]);
        for l in 0..4 {
            let c = [stpq[0][l], stpq[1][l], stpq[2][l], stpq[3][l]];
            let q = c[3];
            valid[l] = q != 0.0 && c[0].is_finite() && c[1].is_finite() && c[2].is_finite() && q.is_finite();
            reference[l] = c[2] / q;
            // scaled(u, n) − 0.5, clamped: NaN gives scaled's 0 − 0.5; ±∞ and all beyond
            // ±1e15 land on the same clamp bound as scaled's ±1e15 would.
            let coord = |u: f32, n: usize| {
                let v = u as f64 * n as f64 - 0.5;
                if v.is_nan() { -0.5 } else { v.clamp(-2.0, n as f64) }
            };
            x[l] = coord(c[0] / q, w);
            y[l] = coord(c[1] / q, h);
        }
        for l in 0..4 {
            // SAFETY: x, y are in [−2, size] with size ≤ MAX_SIZE (never NaN), and the
            // fractions in [0, 1]: every conversion below is in range, where the unchecked
            // conversion is the checked one without its NaN and saturation fix-ups.
            let floor = |x: f64| {
                let i: i32 = unsafe { x.to_int_unchecked() };
                if (i as f64) > x { i - 1 } else { i }
            };
            let weight = |f: f32| {
                let q: i32 = unsafe { (f * 256.0).to_int_unchecked() };
                q as f32 / 256.0
            };
            let (i0, j0) = (floor(x[l]), floor(y[l]));
            let a = weight((x[l] - i0 as f64) as f32);
            let b = weight((y[l] - j0 as f64) as f32);
            let ci = |i: i32, n: usize| i.clamp(0, n as i32 - 1) as usize;
            let (c0, c1) = (col(ci(i0, w)), col(ci(i0 + 1, w)));
            let (r0, r1) = (row(ci(j0, h)), row(ci(j0 + 1, h)));
            let r = reference[l];
            let v = |k: usize| if r <= data[k] { 1.0f32 } else { 0.0 };
            let bottom = v(r0 + c0) * (1.0 - a) + v(r0 + c1) * a;
            let top = v(r1 + c0) * (1.0 - a) + v(r1 + c1) * a;
            let f = bottom * (1.0 - b) + top * b;
            out[l] = if valid[l] { f } else { 1.0 };
        }
        out
    }
}

fn check_size(width: usize, height: usize, n: usize) -> Result<(), String> {
    if width == 0 || height == 0 || width > super::target::MAX_SIZE || height > super::target::MAX_SIZE {
        return Err(format!("texture size {width}×{height} is outside 1..={}", super::target::MAX_SIZE));
    }
    if n != width * height {
        return Err(format!("texture {width}×{height} needs {} texels, got {n}", width * height));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::raster::target::Attachments;

    #[test]
    fn repeat_of_a_power_of_two_is_the_euclidean_remainder() {
        for n in [1usize, 2, 4, 64, 1 << 14, 3, 6, 100] {
            let m = n as i64;
            for i in (-5 * m - 3..5 * m + 3).chain([i64::MIN / 2, i64::MAX / 2, -1e15 as i64, 1e15 as i64]) {
                assert_eq!(wrap_index(i, n, Wrap::Repeat), i.rem_euclid(m) as usize, "i = {i}, n = {n}");
            }
        }
    }

    fn checker() -> Texture {
        // 4×2: texel (i, j) red = i·64, green = j·255.
        let t: Vec<[u8; 4]> = (0..8).map(|k| [((k % 4) * 64) as u8, ((k / 4) * 255) as u8, 0, 255]).collect();
        Texture::rgba8(4, 2, &t, true).unwrap()
    }

    #[test]
    fn nearest_and_wrap() {
        let t = checker();
        let s = Sampler { min: Filter::Nearest, mag: Filter::Nearest, ..Sampler::LINEAR_REPEAT };
        assert_eq!(t.sample_lod(&s, [0.30, 0.2], -1.0)[0], 64.0 / 255.0);
        assert_eq!(t.sample_lod(&s, [1.30, 0.2], -1.0)[0], 64.0 / 255.0); // REPEAT
        let c = Sampler { wrap_s: Wrap::ClampToEdge, ..s };
        assert_eq!(t.sample_lod(&c, [1.30, 0.2], -1.0)[0], 192.0 / 255.0);
        assert_eq!(t.sample_lod(&c, [-5.0, 0.2], -1.0)[0], 0.0);
        assert_eq!(t.sample_lod(&s, [0.1, 0.9], -1.0)[1], 1.0);
    }

    #[test]
    fn bilinear_by_hand() {
        let t = checker();
        let s = Sampler { wrap_s: Wrap::ClampToEdge, wrap_t: Wrap::ClampToEdge, ..Sampler::LINEAR_REPEAT };
        // u = 0.25 is texel coordinate 1.0 → between texels 0 and 1 at α = 0.5.
        let c = t.sample_lod(&s, [0.25, 0.25], -1.0);
        assert!((c[0] - 32.0 / 255.0).abs() < 1e-7, "{c:?}");
        // v = 0.5 → texel y 0.5, between rows 0 and 1 at β = 0.5.
        let c = t.sample_lod(&s, [0.125, 0.5], -1.0);
        assert!((c[1] - 0.5).abs() < 1e-7, "{c:?}");
        // Weights are 8-bit: α = 0.3 becomes 76/256.
        let u = (0.5 + 0.3) / 4.0;
        let c = t.sample_lod(&s, [u, 0.25], -1.0);
        let a = 76.0 / 256.0;
        assert!((c[0] - a * 64.0 / 255.0).abs() < 1e-7, "{c:?}");
    }

    #[test]
    fn mip_chain_and_lod() {
        let t = checker();
        assert_eq!(t.levels.len(), 3); // 4×2, 2×1, 1×1
        assert_eq!((t.levels[1].width, t.levels[1].height), (2, 1));
        // Level 1 texel 0 = mean of (0, 64, 0, 64) reds = 32, of (0, 0, 255, 255) greens = 127.5 → 128.
        let l1 = t.levels[1].texel(0, 0);
        assert_eq!(l1[0], 32.0 / 255.0);
        assert_eq!(l1[1], 128.0 / 255.0);
        // ρ = 2 texels per pixel → λ = 1.
        assert!((t.lod([0.5, 0.0], [0.0, 0.0]) - 1.0).abs() < 1e-6);
        assert!((t.lod([0.0, 0.0], [0.0, 2.0]) - 2.0).abs() < 1e-6);
        // Trilinear at λ = 0.5 is the mean of levels 0 and 1 (bilinear each).
        let s = Sampler { wrap_s: Wrap::ClampToEdge, wrap_t: Wrap::ClampToEdge, ..Sampler::LINEAR_REPEAT };
        let uv = [0.25, 0.5];
        let a = t.levels[0].linear(uv, &s);
        let b = t.levels[1].linear(uv, &s);
        let c = t.sample_lod(&s, uv, 0.5);
        for k in 0..4 {
            assert!((c[k] - 0.5 * (a[k] + b[k])).abs() < 1e-6);
        }
        // Beyond the last level, the last level.
        assert_eq!(t.sample_lod(&s, uv, 10.0), t.levels[2].texel(0, 0));
    }

    #[test]
    fn mip_means_round_to_nearest_even() {
        for sum in 0..=1020u32 {
            assert_eq!(mean4_u8(sum) as f64, (sum as f64 / 4.0).round_ties_even(), "sum {sum}");
        }
        // (1, 2, 2, 1) → 1.5 → 2; (0, 1, 1, 1) → 0.75 → 1; (2, 3, 3, 2) → 2.5 → 2.
        let t = Texture::rgba8(2, 2, &[[1, 0, 2, 255], [2, 1, 3, 255], [2, 1, 3, 255], [1, 1, 2, 255]], true).unwrap();
        assert_eq!(t.level_rgba8(1), vec![[2, 1, 2, 255]]);
    }

    #[test]
    fn explicit_levels_load_and_are_checked() {
        let t = checker();
        let levels: Vec<_> =
            (0..t.levels.len()).map(|k| (t.levels[k].width, t.levels[k].height, t.level_rgba8(k))).collect();
        let u = Texture::rgba8_levels(&levels).unwrap();
        for k in 0..t.levels.len() {
            assert_eq!(u.level_rgba8(k), t.level_rgba8(k));
        }
        let mut short = levels.clone();
        short.pop();
        assert!(Texture::rgba8_levels(&short).unwrap_err().contains("stops at 2×1"));
        let mut wrong = levels.clone();
        wrong[1] = (3, 1, vec![[0; 4]; 3]);
        assert!(Texture::rgba8_levels(&wrong).unwrap_err().contains("level 1 is 3×1, expected 2×1"));
    }

    fn l_filter() -> Sampler {
        Sampler::shadow(Filter::Linear)
    }

    #[test]
    fn shadow_compare() {
        // Depths 0.2 | 0.8 side by side.
        let t = Texture::r32f(2, 1, &[0.2, 0.8], false).unwrap();
        let n = Sampler::shadow(Filter::Nearest);
        assert_eq!(t.shadow_proj(&n, [0.25, 0.5, 0.5, 1.0]), 0.0); // 0.5 > 0.2: shadowed
        assert_eq!(t.shadow_proj(&n, [0.75, 0.5, 0.5, 1.0]), 1.0); // 0.5 ≤ 0.8: lit
        assert_eq!(t.shadow_proj(&n, [1.5, 1.0, 1.0, 2.0]), 1.0); // divided by q
        assert_eq!(t.shadow_proj(&n, [0.25, 0.5, 0.2, 1.0]), 1.0); // LEQUAL: equal is lit
        assert_eq!(t.shadow_proj(&n, [0.25, 0.5, -3.0, 1.0]), 1.0); // −3 ≤ 0.2
        // Float depth: the reference is not clamped, so r/q > 1 fails LEQUAL even against 1.0.
        let far = Texture::r32f(1, 1, &[1.0], false).unwrap();
        assert_eq!(far.shadow_proj(&n, [0.5, 0.5, 1.25, 1.0]), 0.0);
        assert_eq!(far.shadow_proj(&n, [0.5, 0.5, 1.0, 1.0]), 1.0);
        assert_eq!(far.shadow_proj(&l_filter(), [0.5, 0.5, 1.25, 1.0]), 0.0);
        let l = Sampler::shadow(Filter::Linear);
        // Centre between the texels: half lit.
        assert_eq!(t.shadow_proj(&l, [0.5, 0.5, 0.5, 1.0]), 0.5);
        // At s = 0.6: x = 0.7 → α = ⌊0.7·256⌋/256 = 179/256 of the lit texel.
        assert_eq!(t.shadow_proj(&l, [0.6, 0.5, 0.5, 1.0]), 179.0 / 256.0);
        assert_eq!(t.shadow_proj(&l, [0.6, 0.5, 0.5, 0.0]), 1.0);
    }

    /// A depth target filled with `depth(x, y)`, as the linear R32F texture of its read-back
    /// and as the same target sampled in place.
    fn depth_pair(w: usize, h: usize, depth: impl Fn(usize, usize) -> f32) -> (Texture, Texture) {
        let mut fb = Framebuffer::new(w, h, Attachments::DEPTH).unwrap();
        for y in 0..h {
            for x in 0..w {
                let i = fb.index(x, y);
                fb.depth[i] = depth(x, y);
            }
        }
        fb.touch_all();
        (Texture::r32f(w, h, &fb.read_depth(), false).unwrap(), Texture::from_depth_attachment(fb).unwrap())
    }

    #[test]
    fn depth_compare_on_an_rgba_texture_reads_its_red_channel() {
        let red: Vec<f32> = (0..64).map(|k| ((k * 37) % 64) as f32 / 63.0).collect();
        let rgba: Vec<[u8; 4]> = red.iter().map(|&r| [(r * 255.0).round() as u8, 7, 200, 255]).collect();
        let as_rgba = Texture::rgba8(8, 8, &rgba, false).unwrap();
        let as_red = Texture::r32f(8, 8, &rgba.iter().map(|c| c[0] as f32 / 255.0).collect::<Vec<_>>(), false).unwrap();
        for filter in [Filter::Nearest, Filter::Linear] {
            let s = Sampler::shadow(filter);
            for k in 0..400 {
                let c = [(k % 23) as f32 / 20.0 - 0.05, (k % 19) as f32 / 17.0 - 0.05, (k % 7) as f32 / 6.0, 1.0];
                assert_eq!(as_rgba.shadow_proj(&s, c).to_bits(), as_red.shadow_proj(&s, c).to_bits(), "{c:?}");
            }
        }
    }

    #[test]
    fn depth_attachment_samples_as_its_read_back() {
        // 130×70 spans partial tiles on both axes: every lookup of the in-place (tiled) texture
        // must equal the same lookup on the linear read-back.
        let (w, h) = (130, 70);
        let (linear, tiled) = depth_pair(w, h, |x, y| ((x * 7 + y * 13) % 97) as f32 / 97.0);
        for filter in [Filter::Nearest, Filter::Linear] {
            let s = Sampler::shadow(filter);
            for k in 0..2000 {
                let (u, v, r) = ((k % 53) as f32 / 50.0 - 0.02, (k % 47) as f32 / 44.0 - 0.03, (k % 11) as f32 / 10.0);
                assert_eq!(linear.shadow_proj(&s, [u, v, r, 1.0]), tiled.shadow_proj(&s, [u, v, r, 1.0]), "{k}");
            }
        }
        assert_eq!(
            linear.sample_lod(&Sampler::LINEAR_REPEAT, [0.3, 0.6], 0.0),
            tiled.sample_lod(&Sampler::LINEAR_REPEAT, [0.3, 0.6], 0.0)
        );
        let back = tiled.into_depth_attachment().unwrap();
        assert_eq!((back.width, back.height, back.tiles_x, back.tiles_y), (w, h, 3, 2));
        assert_eq!(back.depth_at(129, 69), ((129 * 7 + 69 * 13) % 97) as f32 / 97.0);
        assert!(linear.into_depth_attachment().is_none());
        assert!(Texture::from_depth_attachment(Framebuffer::new(4, 4, Attachments::STENCIL).unwrap()).is_err());
    }

    #[test]
    fn four_lane_shadow_lookups_match_one_lane_lookups() {
        // Sizes off and on powers of two (the SSE2 form's two footprint computations).
        for (w, h) in [(70, 130), (64, 128)] {
            four_lane_lookups_at(w, h);
        }
    }

    fn four_lane_lookups_at(w: usize, h: usize) {
        let (linear, tiled) = depth_pair(w, h, |x, y| ((x * 11 + y * 5) % 89) as f32 / 88.0);
        let mut rng = crate::test_rng::XorShift::new(0x2545_f491_4f6c_dd1du64);
        let mut rnd = move || rng.unit();
        let specials =
            [0.0, -0.0, 1.0, -1.0, 1e30, -1e30, f32::INFINITY, f32::NAN, 1e-40, 0.5 / w as f32, 1.0 + 0.5 / w as f32];
        let samplers = [
            Sampler::shadow(Filter::Linear),
            Sampler::shadow(Filter::Nearest),
            Sampler { compare: Some(CompareFunc::Greater), ..Sampler::shadow(Filter::Linear) },
            Sampler { wrap_s: Wrap::Repeat, ..Sampler::shadow(Filter::Linear) },
        ];
        for case in 0..20_000 {
            let mut c = [[0f32; 4]; 4];
            for lane in &mut c {
                for (k, x) in lane.iter_mut().enumerate() {
                    *x = if rnd() < 0.05 {
                        specials[(rnd() * specials.len() as f32) as usize % specials.len()]
                    } else if k == 3 {
                        0.5 + rnd() * 1.5
                    } else {
                        rnd() * 1.4 - 0.2
                    };
                }
            }
            let alive = [true, case % 2 == 0, true, case % 3 == 0];
            // c[l] is lane l's (s, t, r, q); the four-lane forms take them by component.
            let by_component = [0, 1, 2, 3].map(|k| [c[0][k], c[1][k], c[2][k], c[3][k]]);
            for t in [&linear, &tiled] {
                let s = &samplers[case % samplers.len()];
                let got = t.shadow_proj4(s, by_component, alive);
                for l in 0..4 {
                    if alive[l] {
                        let want = t.shadow_proj(s, c[l]);
                        assert_eq!(got[l].to_bits(), want.to_bits(), "case {case} lane {l}: {:?}", c[l]);
                    }
                }
                // The portable lane form too (on x86-64 `shadow_proj4` runs the SSE2 one).
                if case % samplers.len() == 0 {
                    let base = &t.levels[0];
                    let portable = match &base.data {
                        Texels::Red(d) => base.pcf4_lanes(d, Layout::Rows { width: w }, by_component),
                        Texels::RedTiled { data, tiles_x, .. } => {
                            base.pcf4_lanes(data, Layout::Tiles { tiles_x: *tiles_x }, by_component)
                        }
                        Texels::Rgba(_) => unreachable!(),
                    };
                    for l in 0..4 {
                        assert_eq!(
                            portable[l].to_bits(),
                            t.shadow_proj(s, c[l]).to_bits(),
                            "portable, case {case} lane {l}"
                        );
                    }
                }
            }
        }
    }

    /// The in-place shadow map skips the fetches of a quad whose texels all lie in a tile
    /// untouched since the last clear: its results must be the texels' results. Some tiles
    /// written (and marked), the rest at the clear value; quads near and across tile edges, and
    /// references equal to the clear value (where LEQUAL and LESS differ).
    #[test]
    fn lookups_in_untouched_tiles_match_the_texels() {
        let (w, h) = (300, 200);
        let mut fb = Framebuffer::new(w, h, Attachments::DEPTH).unwrap();
        fb.clear_depth(0.625);
        fb.resolve_clears();
        for (tx, ty) in [(1, 1), (2, 1), (4, 3), (0, 0)] {
            for y in ty * TILE..((ty + 1) * TILE).min(h) {
                for x in tx * TILE..((tx + 1) * TILE).min(w) {
                    let i = fb.index(x, y);
                    fb.depth[i] = ((x * 7 + y * 3) % 50) as f32 / 50.0;
                }
            }
            fb.touch(ty * fb.tiles_x + tx);
        }
        let map = Texture::from_depth_attachment(fb).unwrap();
        let s = Sampler::shadow(Filter::Linear);
        let mut rng = crate::test_rng::XorShift::new(0x853c_49e6_748f_ea9bu64);
        let mut rnd = move || rng.unit();
        let mut clean = 0;
        for case in 0..40_000 {
            // A quad's four lanes a texel or two apart around a random point.
            let (u, v) = (rnd() * 1.1 - 0.05, rnd() * 1.1 - 0.05);
            let reference = if case % 3 == 0 { 0.625 } else { rnd() };
            let lane = |k: usize| [u + (k & 1) as f32 * 1.3 / w as f32, v + (k >> 1) as f32 * 1.3 / h as f32];
            let c = [0, 1, 2, 3].map(lane);
            let stpq =
                [[c[0][0], c[1][0], c[2][0], c[3][0]], [c[0][1], c[1][1], c[2][1], c[3][1]], [reference; 4], [1.0; 4]];
            let got = map.shadow_proj4(&s, stpq, [true; 4]);
            for l in 0..4 {
                let want = map.shadow_proj(&s, [c[l][0], c[l][1], reference, 1.0]);
                assert_eq!(got[l].to_bits(), want.to_bits(), "case {case} lane {l}: {:?} r {reference}", c[l]);
            }
            let tile = |x: f32, n: usize| (((x * n as f32 - 0.5).floor().clamp(0.0, n as f32 - 1.0)) as usize) / TILE;
            let written = [(1, 1), (2, 1), (4, 3), (0, 0)];
            if (0..4).all(|l| !written.contains(&(tile(c[l][0], w), tile(c[l][1], h)))) {
                clean += 1;
            }
        }
        assert!(clean > 10_000, "{clean} quads in untouched tiles");
    }

    /// Every f32 coordinate u whose texel coordinate u·n lies in [−1.5, n + 1.5], in bit
    /// patterns `step` apart: `pcf_axis_pow2` must give `pcf_axis_f64`'s edge-clamped indices,
    /// and its weight wherever those differ. Returns the number of lanes compared.
    #[cfg(target_arch = "x86_64")]
    fn compare_pcf_axes(n: usize, step: u32) -> u64 {
        use std::arch::x86_64::*;
        let edge = |i: i32| i.clamp(0, n as i32 - 1);
        let hi = ((n as f32 + 1.5) / n as f32).to_bits();
        let lo = (-1.5 / n as f32).to_bits();
        let mut compared = 0u64;
        // Positive patterns 0..=hi, then negative ones from −0 to lo (bits rise as |u| does).
        for (start, end) in [(0u32, hi), (0x8000_0000, lo)] {
            let mut b = start;
            while b <= end {
                let u = [0, 1, 2, 3].map(|k| f32::from_bits((b + k * step).min(end)));
                // SAFETY: SSE2 is in the x86-64 baseline.
                let (got, want) = unsafe {
                    let v = _mm_loadu_ps(u.as_ptr());
                    let out = |(i, w): (__m128i, __m128)| {
                        let (mut ii, mut ww) = ([0i32; 4], [0f32; 4]);
                        _mm_storeu_si128(ii.as_mut_ptr() as *mut __m128i, i);
                        _mm_storeu_ps(ww.as_mut_ptr(), w);
                        (ii, ww)
                    };
                    (out(pcf_axis_pow2(v, n)), out(pcf_axis_f64(v, n)))
                };
                for l in 0..4 {
                    let (g, w) = ((edge(got.0[l]), edge(got.0[l] + 1)), (edge(want.0[l]), edge(want.0[l] + 1)));
                    assert_eq!(g, w, "n {n}, u {:e} ({:#x}): indices", u[l], u[l].to_bits());
                    if w.0 != w.1 {
                        assert_eq!(got.1[l].to_bits(), want.1[l].to_bits(), "n {n}, u {:e}: weight", u[l]);
                    }
                }
                compared += 4;
                b = match b.checked_add(4 * step) {
                    Some(next) => next,
                    None => break,
                };
            }
        }
        compared
    }

    /// The f32 footprint for power-of-two sizes against the f64 reference: densely (every
    /// 61st f32 for the largest size, every 13th for a small one) here, and the beyond-range
    /// and non-finite coordinates the clamps must take.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn pcf_axis_forms_agree() {
        assert!(compare_pcf_axes(1 << 14, 61) > 30_000_000);
        assert!(compare_pcf_axes(4, 13) > 100_000_000);
        use std::arch::x86_64::*;
        for n in [1usize, 2, 256, 2048, 1 << 14] {
            let far = [1e30f32, -1e30, f32::MAX, -f32::MAX, f32::INFINITY, f32::NEG_INFINITY, 3.0, -2.0];
            for u in far.chunks(4) {
                // SAFETY: SSE2 is in the x86-64 baseline.
                let (got, want) = unsafe {
                    let v = _mm_loadu_ps(u.as_ptr());
                    let first = |i: __m128i| {
                        let mut ii = [0i32; 4];
                        _mm_storeu_si128(ii.as_mut_ptr() as *mut __m128i, i);
                        ii
                    };
                    (first(pcf_axis_pow2(v, n).0), first(pcf_axis_f64(v, n).0))
                };
                let edge = |i: i32| (i.clamp(0, n as i32 - 1), (i + 1).clamp(0, n as i32 - 1));
                for l in 0..4 {
                    assert_eq!(edge(got[l]), edge(want[l]), "n {n}, u {}", u[l]);
                }
            }
        }
    }

    /// `pcf_axis_forms_agree` on every f32 for every power-of-two size (about two billion
    /// coordinates a size; `cargo test --release -- --ignored pcf_axis_every_f32`).
    #[cfg(target_arch = "x86_64")]
    #[test]
    #[ignore]
    fn pcf_axis_every_f32() {
        for k in 0..=14 {
            compare_pcf_axes(1 << k, 1);
        }
    }

    #[test]
    fn bad_sizes() {
        assert!(Texture::rgba8(2, 2, &[[0; 4]; 3], false).is_err());
        assert!(Texture::r32f(0, 2, &[], false).is_err());
        assert!(
            Texture::load_rgba8(std::path::Path::new("/nonexistent/t.png"), false)
                .unwrap_err()
                .contains("/nonexistent/t.png")
        );
    }
}
