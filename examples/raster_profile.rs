//! The rasterizer benchmark's workloads on one thread, for profiles and instruction counts
//! (the criterion bench `benches/raster.rs` is the speed check; this is the magnifying glass):
//!
//!     cargo build --release --example raster_profile
//!     valgrind --tool=cachegrind --cache-sim=no target/release/examples/raster_profile c 1
//!     valgrind --tool=cachegrind --cache-sim=no target/release/examples/raster_profile c 3
//!
//! Half the difference of the two counts is one draw (the rest is set-up). Workloads: `a`
//! (100K small triangles), `a-sorted` (the same in tile order), `a-cheap` (the same, its
//! shader's `CHEAP_QUADS` against a costly copy, alternating), `a-scale` (the same density of
//! the same triangles on a target SCALE times smaller each way: what the buffers' and records'
//! size costs), `a-grid` (every triangle at the same place in its pair of rows and columns: the
//! same work without the branches that vary), `b` (depth-only fill at 2048²), `c` (Phong + PCF,
//! full screen).

#[path = "../benches/workloads/mod.rs"]
mod workloads;

use prtref::raster::*;
use workloads::*;

fn main() {
    let mut args = std::env::args().skip(1);
    let which = args.next().unwrap_or_else(|| "c".into());
    let n: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(1);
    // A third argument `par`: the draws on rayon's pool (RAYON_NUM_THREADS threads), as the
    // criterion bench runs them, instead of on this thread alone.
    let exec = if args.next().as_deref() == Some("par") { Exec::Parallel } else { Exec::Serial };
    let (w, h) = (1280usize, 720usize);
    let st = RasterState::new(w, h).with_depth(CompareFunc::Less, true);
    let t = std::time::Instant::now();
    match which.as_str() {
        "a" => {
            let (verts, idx) = small_triangles(w, h);
            small_draws(n, (w, h), &st, exec, &verts, &idx);
        }
        // (a)'s triangles (the same legs, in pixels) and density on a target SCALE times
        // smaller each way: 1/SCALE² of the triangles, the colour, depth and records, so that
        // more of them stay in the caches; prints the time per 100K triangles (docs/raster.md,
        // session 26).
        "a-scale" => {
            let f: usize =
                std::env::var("SCALE").ok().and_then(|v| v.parse().ok()).filter(|f| (1..=16).contains(f)).unwrap_or(2);
            let (w, h) = (w / f, h / f);
            let st = RasterState::new(w, h).with_depth(CompareFunc::Less, true);
            let (mut verts, _) = small_triangles(w, h);
            verts.truncate(3 * (100_000 / (f * f)));
            let idx: Vec<u32> = (0..verts.len() as u32).collect();
            let t = std::time::Instant::now();
            small_draws(n, (w, h), &st, exec, &verts, &idx);
            let per = t.elapsed().as_secs_f64() * 1e3 / n.max(1) as f64 * (300_000.0 / verts.len() as f64);
            println!("a-scale {f}: {per:.2} ms per 100K triangles");
        }
        // (a) with each triangle moved (by under two pixels) so that its first corner lies
        // 0.3 pixels into an even pixel pair both ways: every triangle covers the same
        // pixels of its block, so coverage, quad counts and loop trips do not vary between
        // triangles (docs/raster.md, session 26).
        "a-grid" => {
            let (mut verts, idx) = small_triangles(w, h);
            let (sx, sy) = (0.5 * w as f32, 0.5 * h as f32);
            for t in verts.chunks_mut(3) {
                let (x, y) = ((t[0][0] + 1.0) * sx, (t[0][1] + 1.0) * sy);
                let (gx, gy) = ((x / 2.0).floor() * 2.0 + 0.3, (y / 2.0).floor() * 2.0 + 0.3);
                let (dx, dy) = (gx / sx - 1.0 - t[0][0], gy / sy - 1.0 - t[0][1]);
                for v in t.iter_mut() {
                    v[0] += dx;
                    v[1] += dy;
                }
            }
            small_draws(n, (w, h), &st, exec, &verts, &idx);
        }
        // (a)'s triangles in tile order (rows of 64-pixel tiles, then columns, by each
        // triangle's first vertex): the same work with the records of a tile side by side in
        // memory, to tell what the records' scattered reads cost (docs/raster.md, session 24).
        "a-sorted" => {
            let (verts, _) = small_triangles(w, h);
            let mut tris: Vec<&[[f32; 8]]> = verts.chunks(3).collect();
            let tile_of = |t: &[[f32; 8]]| {
                let (x, y) = ((t[0][0] + 1.0) * 0.5 * w as f32, (t[0][1] + 1.0) * 0.5 * h as f32);
                ((y / 64.0) as i32, (x / 64.0) as i32)
            };
            tris.sort_by_key(|t| tile_of(t));
            let verts: Vec<[f32; 8]> = tris.into_iter().flatten().copied().collect();
            let idx: Vec<u32> = (0..verts.len() as u32).collect();
            small_draws(n, (w, h), &st, exec, &verts, &idx);
        }
        // (a) drawn alternately with its shader as it is (`CHEAP_QUADS`) and as a costly
        // one (the same shader, the flag false: the quad loop branches on every quad's depth
        // test), draw by draw in one process, so that both see the same phase of this
        // machine's drifting speed; prints the median ratio of their times.
        "a-cheap" => {
            let (verts, idx) = small_triangles(w, h);
            let mut fb = Framebuffer::new(w, h, Attachments::COLOR_DEPTH).unwrap();
            let (mut ratio, mut costly) = (Vec::new(), Vec::new());
            for i in 0..n {
                let mut time = |cheap: bool| {
                    fb.clear_depth(1.0);
                    let t0 = std::time::Instant::now();
                    if cheap {
                        draw(&mut fb, &st, &PassVs, &FlatFs, &verts, &idx, Topology::Triangles, exec).unwrap();
                    } else {
                        draw(&mut fb, &st, &PassVs, &Costly(FlatFs), &verts, &idx, Topology::Triangles, exec).unwrap();
                    }
                    t0.elapsed().as_secs_f64()
                };
                // (Each pair in either order, alternating.)
                let (c, k) = if i % 2 == 0 {
                    let c = time(true);
                    (c, time(false))
                } else {
                    let k = time(false);
                    (time(true), k)
                };
                ratio.push(c / k);
                costly.push(k);
            }
            ratio.sort_by(f64::total_cmp);
            costly.sort_by(f64::total_cmp);
            let q = |v: &[f64], p: f64| v[((v.len() - 1) as f64 * p) as usize];
            println!(
                "cheap / costly: median {:.3} (quartiles {:.3} {:.3}); costly median {:.2} ms",
                q(&ratio, 0.5),
                q(&ratio, 0.25),
                q(&ratio, 0.75),
                q(&costly, 0.5) * 1e3
            );
        }
        "b" => {
            let mut fb = Framebuffer::new(2048, 2048, Attachments::DEPTH).unwrap();
            let st = RasterState::new(2048, 2048).with_depth(CompareFunc::Less, true);
            let (qv, qi) = quad(0.0);
            for _ in 0..n {
                fb.clear_depth(1.0);
                draw(&mut fb, &st, &PassVs, &NoColor, &qv, &qi, Topology::Triangles, exec).unwrap();
            }
        }
        "c" => {
            let shadow = ramp_shadow_map();
            let fs = phong(&shadow);
            let mut fb = Framebuffer::new(w, h, Attachments::COLOR_DEPTH).unwrap();
            let (qv, qi) = quad(0.0);
            for _ in 0..n {
                fb.clear_depth(1.0);
                draw(&mut fb, &st, &PassVs, &fs, &qv, &qi, Topology::Triangles, exec).unwrap();
            }
        }
        other => {
            eprintln!("raster_profile: unknown workload {other:?} (a, a-sorted, a-cheap, a-scale, a-grid, b or c)");
            std::process::exit(2);
        }
    }
    println!("{which}: {:.2} ms per draw", t.elapsed().as_secs_f64() * 1000.0 / n.max(1) as f64);
}

/// A shader as another but for `CHEAP_QUADS`, false.
struct Costly<F>(F);
impl<F: FragmentShader<4>> FragmentShader<4> for Costly<F> {
    fn varyings_read(&self) -> u64 {
        self.0.varyings_read()
    }
    fn shade(&self, f: &Fragment<4>) -> Option<[f32; 4]> {
        self.0.shade(f)
    }
    #[inline(always)]
    fn shade_quad(&self, q: &Quad<4>, alive: [bool; 4]) -> [Option<[f32; 4]>; 4] {
        self.0.shade_quad(q, alive)
    }
}

/// `n` draws of (a)'s shaders over `verts` into a target of `w` × `h`, its depth cleared
/// before each.
fn small_draws(n: usize, (w, h): (usize, usize), st: &RasterState, exec: Exec, verts: &[[f32; 8]], idx: &[u32]) {
    let mut fb = Framebuffer::new(w, h, Attachments::COLOR_DEPTH).unwrap();
    for _ in 0..n {
        fb.clear_depth(1.0);
        draw(&mut fb, st, &PassVs, &FlatFs, verts, idx, Topology::Triangles, exec).unwrap();
    }
}
