//! Rasterizer throughput (issue: reference rasterizer), each on 1 and 2 threads:
//! (a) 100K triangles of ~10 pixels at 1280×720 with a trivial shader (triangles/s);
//! (b) a full-screen depth-only fill at 2048² (pixels/s);
//! (c) a full-screen quad at 1280×720 with a Phong-like shader and one shadow-compare fetch.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use prtref::raster::texture::{Filter, Sampler, Texture};
use prtref::raster::*;

struct PassVs;
impl VertexShader<4> for PassVs {
    type Vertex = [f32; 8];
    fn shade(&self, v: &[f32; 8]) -> VsOut<4> {
        VsOut { position: [v[0], v[1], v[2], v[3]], varyings: [v[4], v[5], v[6], v[7]] }
    }
}

struct FlatFs;
impl FragmentShader<4> for FlatFs {
    fn shade(&self, f: &Fragment<4>) -> Option<[f32; 4]> {
        Some([f.varyings[0], f.varyings[1], 0.5, 1.0])
    }
}

/// Phong-like: normal from two varyings, N·L, (R·V)^64, one PCF shadow fetch — per fragment
/// (`shade`) and for a whole quad in lane arrays (`shade_quad`, the same bits per lane).
struct PhongFs<'a> {
    shadow: &'a Texture,
    sampler: Sampler,
}
impl PhongFs<'_> {
    #[inline(always)]
    fn light(v0: f32, v1: f32, lit: f32) -> f32 {
        let (nx, ny) = (v0 * 2.0 - 1.0, v1 * 2.0 - 1.0);
        let nz = (1.0 - (nx * nx + ny * ny).min(1.0)).sqrt();
        let l = [0.3f32, 0.5, 0.81];
        let ndl = (nx * l[0] + ny * l[1] + nz * l[2]).max(0.0);
        let rz = 2.0 * ndl * nz - l[2];
        let spec = prtref::math::powi_f32(rz.max(0.0), 64);
        (0.6 + 0.4 * lit) * (0.8 * ndl + spec)
    }
}
impl FragmentShader<4> for PhongFs<'_> {
    fn shade(&self, f: &Fragment<4>) -> Option<[f32; 4]> {
        let v = f.varyings;
        let lit = self.shadow.shadow_proj(&self.sampler, [v[0], v[1], v[2], 1.0]);
        let c = Self::light(v[0], v[1], lit);
        Some([c, c, c, 1.0])
    }
    fn shade_quad(&self, q: &Quad<4>, alive: [bool; 4]) -> [Option<[f32; 4]>; 4] {
        let v = [q.varying(0), q.varying(1), q.varying(2)];
        let c = |l: usize| [v[0][l], v[1][l], v[2][l], 1.0];
        let lit = self.shadow.shadow_proj4(&self.sampler, [c(0), c(1), c(2), c(3)], alive);
        let out = |l: usize| {
            let c = Self::light(v[0][l], v[1][l], lit[l]);
            Some([c, c, c, 1.0])
        };
        [out(0), out(1), out(2), out(3)]
    }
}

fn rng(seed: &mut u64) -> f32 {
    *seed ^= *seed << 13;
    *seed ^= *seed >> 7;
    *seed ^= *seed << 17;
    (*seed >> 40) as f32 / (1u64 << 24) as f32
}

fn pool(t: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new().num_threads(t).build().unwrap()
}

fn quad(z: f32) -> (Vec<[f32; 8]>, Vec<u32>) {
    let v = vec![
        [-1.0, -1.0, z, 1.0, 0.0, 0.0, 0.5, 0.0],
        [1.0, -1.0, z, 1.0, 1.0, 0.0, 0.5, 0.0],
        [1.0, 1.0, z, 1.0, 1.0, 1.0, 0.5, 0.0],
        [-1.0, 1.0, z, 1.0, 0.0, 1.0, 0.5, 0.0],
    ];
    (v, vec![0, 1, 2, 0, 2, 3])
}

fn bench(c: &mut Criterion) {
    let (w, h) = (1280usize, 720usize);
    // (a) 100K ~10-pixel triangles (right triangles with 4.5-pixel legs).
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
    let idx: Vec<u32> = (0..300_000).collect();
    let mut g = c.benchmark_group("raster");
    g.sample_size(10)
        .measurement_time(std::time::Duration::from_secs(3))
        .warm_up_time(std::time::Duration::from_millis(500));
    let mut fb = Framebuffer::new(w, h, Attachments::COLOR_DEPTH).unwrap();
    let st = RasterState::new(w, h).with_depth(CompareFunc::Less, true);
    g.throughput(Throughput::Elements(100_000));
    for t in [1, 2] {
        let p = pool(t);
        g.bench_with_input(BenchmarkId::new("a_100k_small_triangles_1280x720", t), &t, |b, _| {
            b.iter(|| {
                p.install(|| {
                    fb.clear_depth(1.0);
                    draw(&mut fb, &st, &PassVs, &FlatFs, &verts, &idx, Topology::Triangles, Exec::Parallel).unwrap()
                })
            })
        });
    }
    // (b) full-screen depth-only fill at 2048².
    let n = 2048;
    let mut depth = Framebuffer::new(n, n, Attachments::DEPTH).unwrap();
    let dst = RasterState::new(n, n).with_depth(CompareFunc::Less, true);
    let (qv, qi) = quad(0.0);
    g.throughput(Throughput::Elements((n * n) as u64));
    for t in [1, 2] {
        let p = pool(t);
        g.bench_with_input(BenchmarkId::new("b_depth_only_fill_2048", t), &t, |b, _| {
            b.iter(|| {
                p.install(|| {
                    depth.clear_depth(1.0);
                    draw(&mut depth, &dst, &PassVs, &NoColor, &qv, &qi, Topology::Triangles, Exec::Parallel).unwrap()
                })
            })
        });
    }
    // (c) full-screen Phong-like shading with one PCF shadow fetch per pixel.
    let sm: Vec<f32> = (0..256 * 256).map(|i| (i % 256) as f32 / 256.0 * 0.5 + 0.4).collect();
    let shadow = Texture::r32f(256, 256, &sm, false).unwrap();
    let fs = PhongFs { shadow: &shadow, sampler: Sampler::shadow(Filter::Linear) };
    let mut fb = Framebuffer::new(w, h, Attachments::COLOR_DEPTH).unwrap();
    g.throughput(Throughput::Elements((w * h) as u64));
    for t in [1, 2] {
        let p = pool(t);
        g.bench_with_input(BenchmarkId::new("c_phong_shadow_fullscreen_1280x720", t), &t, |b, _| {
            b.iter(|| {
                p.install(|| {
                    fb.clear_depth(1.0);
                    draw(&mut fb, &st, &PassVs, &fs, &qv, &qi, Topology::Triangles, Exec::Parallel).unwrap()
                })
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
