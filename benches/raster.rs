//! Rasterizer throughput (issue: reference rasterizer), each on 1 and 2 threads:
//! (a) 100K triangles of ~10 pixels at 1280×720 with a trivial shader (triangles/s);
//! (b) a full-screen depth-only fill at 2048² (pixels/s);
//! (c) a full-screen quad at 1280×720 with a Phong-like shader and one shadow-compare fetch.
//! The workloads live in `workloads/` (shared with `benches/raster_profile.rs`).

mod workloads;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use prtref::raster::*;
use workloads::*;

fn pool(t: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new().num_threads(t).build().unwrap()
}

fn bench(c: &mut Criterion) {
    let (w, h) = (1280usize, 720usize);
    // (a) 100K ~10-pixel triangles (right triangles with 4.5-pixel legs).
    let (verts, idx) = small_triangles(w, h);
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
    let shadow = ramp_shadow_map();
    let fs = phong(&shadow);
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
