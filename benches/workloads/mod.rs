//! The rasterizer benchmark's workloads (issue: reference rasterizer), shared by
//! `benches/raster.rs` (criterion, 1 and 2 threads) and `examples/raster_profile.rs` (one
//! thread, for instruction counts under cachegrind): the shaders and the geometry of
//! (a) 100K ~10-pixel triangles, (b) a full-screen depth-only fill, (c) a full-screen quad with
//! a Phong-like shader and one PCF shadow fetch.
#![allow(dead_code)] // each user takes what it needs

use prtref::math::{max_sel, min_sel, powi_f32};
use prtref::raster::lanes::F32x4;
use prtref::raster::texture::{Filter, Sampler, Texture};
use prtref::raster::*;

pub struct PassVs;
impl VertexShader<4> for PassVs {
    type Vertex = [f32; 8];
    fn shade(&self, v: &[f32; 8]) -> VsOut<4> {
        VsOut { position: [v[0], v[1], v[2], v[3]], varyings: [v[4], v[5], v[6], v[7]] }
    }
}

/// The trivial shader: (v0, v1, 0.5, 1), also in quad form (the two varyings it reads, and
/// no others, interpolated for the quad).
pub struct FlatFs;
impl FragmentShader<4> for FlatFs {
    /// Varyings 0 and 1 (of the vertex shader's four).
    fn varyings_read(&self) -> u64 {
        0b11
    }
    fn shade(&self, f: &Fragment<4>) -> Option<[f32; 4]> {
        Some([f.varyings[0], f.varyings[1], 0.5, 1.0])
    }
    #[inline(always)]
    fn shade_quad(&self, q: &Quad<4>, _alive: [bool; 4]) -> [Option<[f32; 4]>; 4] {
        let (r, g) = (q.varying(0), q.varying(1));
        let lane = |i: usize| Some([r[i], g[i], 0.5, 1.0]);
        [lane(0), lane(1), lane(2), lane(3)]
    }
}

/// Phong-like: normal from two varyings, N·L, (R·V)^64, one PCF shadow fetch — per fragment
/// (`shade`) and for a whole quad in lane arrays (`shade_quad`, the same bits per lane).
pub struct PhongFs<'a> {
    pub shadow: &'a Texture,
    pub sampler: Sampler,
}
impl PhongFs<'_> {
    #[inline(always)]
    fn light(v0: f32, v1: f32, lit: f32) -> f32 {
        let (nx, ny) = (v0 * 2.0 - 1.0, v1 * 2.0 - 1.0);
        let nz = (1.0 - min_sel(nx * nx + ny * ny, 1.0)).sqrt();
        let l = [0.3f32, 0.5, 0.81];
        let ndl = max_sel(nx * l[0] + ny * l[1] + nz * l[2], 0.0);
        let rz = 2.0 * ndl * nz - l[2];
        let spec = powi_f32(max_sel(rz, 0.0), 64);
        (0.6 + 0.4 * lit) * (0.8 * ndl + spec)
    }
}
impl FragmentShader<4> for PhongFs<'_> {
    /// Varyings 0, 1 and 2 (of the vertex shader's four).
    fn varyings_read(&self) -> u64 {
        0b111
    }
    fn shade(&self, f: &Fragment<4>) -> Option<[f32; 4]> {
        let v = f.varyings;
        let lit = self.shadow.shadow_proj(&self.sampler, [v[0], v[1], v[2], 1.0]);
        let c = Self::light(v[0], v[1], lit);
        Some([c, c, c, 1.0])
    }
    /// `light` for the four lanes in `F32x4` lanes (each line is `light`'s line for every lane,
    /// so the same bits: `tests/bench_workloads.rs` renders both ways and compares).
    #[inline(always)]
    fn shade_quad(&self, q: &Quad<4>, alive: [bool; 4]) -> [Option<[f32; 4]>; 4] {
        let v = [q.varying(0), q.varying(1), q.varying(2)];
        let lit = F32x4::new(self.shadow.shadow_proj4(&self.sampler, [v[0], v[1], v[2], [1.0; 4]], alive));
        let (nx, ny) = (F32x4::new(v[0]) * 2.0 - 1.0, F32x4::new(v[1]) * 2.0 - 1.0);
        let nz = (1.0 - (nx * nx + ny * ny).min(F32x4::splat(1.0))).sqrt();
        let l = [0.3f32, 0.5, 0.81];
        let ndl = (nx * l[0] + ny * l[1] + nz * l[2]).max(F32x4::splat(0.0));
        let rz = 2.0 * ndl * nz - l[2];
        let spec = rz.max(F32x4::splat(0.0)).powi(64);
        let c = ((0.6 + 0.4 * lit) * (0.8 * ndl + spec)).to_array();
        let lane = |i: usize| Some([c[i], c[i], c[i], 1.0]);
        [lane(0), lane(1), lane(2), lane(3)]
    }
}

pub fn rng(seed: &mut u64) -> f32 {
    *seed ^= *seed << 13;
    *seed ^= *seed >> 7;
    *seed ^= *seed << 17;
    (*seed >> 40) as f32 / (1u64 << 24) as f32
}

pub fn quad(z: f32) -> (Vec<[f32; 8]>, Vec<u32>) {
    let v = vec![
        [-1.0, -1.0, z, 1.0, 0.0, 0.0, 0.5, 0.0],
        [1.0, -1.0, z, 1.0, 1.0, 0.0, 0.5, 0.0],
        [1.0, 1.0, z, 1.0, 1.0, 1.0, 0.5, 0.0],
        [-1.0, 1.0, z, 1.0, 0.0, 1.0, 0.5, 0.0],
    ];
    (v, vec![0, 1, 2, 0, 2, 3])
}

/// (a)'s geometry at w×h: 100K right triangles with 4.5-pixel legs (about 10 pixels each),
/// random position and depth, as a vertex list and its indices.
pub fn small_triangles(w: usize, h: usize) -> (Vec<[f32; 8]>, Vec<u32>) {
    let mut s = 0x1234_5678u64;
    let mut verts = Vec::with_capacity(300_000);
    let (lx, ly) = (2.0 * 4.5 / w as f32, 2.0 * 4.5 / h as f32);
    for _ in 0..100_000 {
        let (x, y, z) = (rng(&mut s) * 1.98 - 0.99, rng(&mut s) * 1.98 - 0.99, rng(&mut s) * 1.8 - 0.9);
        let c = rng(&mut s);
        verts.push([x, y, z, 1.0, c, 0.2, 0.0, 0.0]);
        verts.push([x + lx, y, z, 1.0, c, 0.4, 0.0, 0.0]);
        verts.push([x, y + ly, z, 1.0, c, 0.6, 0.0, 0.0]);
    }
    (verts, (0..300_000).collect())
}

/// (c)'s shadow map: a 256² ramp of depths in [0.4, 0.9).
pub fn ramp_shadow_map() -> Texture {
    let sm: Vec<f32> = (0..256 * 256).map(|i| (i % 256) as f32 / 256.0 * 0.5 + 0.4).collect();
    Texture::r32f(256, 256, &sm, false).unwrap()
}

/// (c)'s shader over `shadow`.
pub fn phong(shadow: &Texture) -> PhongFs<'_> {
    PhongFs { shadow, sampler: Sampler::shadow(Filter::Linear) }
}
