//! The rasterizer benchmark's workloads (`benches/raster.rs`, docs/render.md) as a plain
//! program, for a profiler or an instruction counter: criterion's bench is the speed check,
//! this is the magnifying glass.
//!
//!     cargo bench --bench raster_profile -- WORKLOAD [DRAWS] [par]
//!     cargo bench --bench raster_profile --no-run    # prints the executable's path, for
//!     valgrind --tool=cachegrind --cache-sim=no target/release/deps/raster_profile-HASH c 3
//!
//! A bench target (built only by `cargo bench` and `--all-targets`, with the bench profile's
//! debug info) rather than an example, which `cargo test` would build every time.
//!
//! Workloads: `a` (100K small triangles, a flat shader), `b` (a depth-only fill at 2048²),
//! `c` (Phong + PCF, full screen). DRAWS (default 1) draws are made on this thread, or on
//! rayon's pool (RAYON_NUM_THREADS threads) with `par`; `--raster` is not parsed here:
//! `PRTREF_RASTER=spec` draws with the specification engine.

#[path = "../benches/workloads/mod.rs"]
mod workloads;

use prtref::raster::*;
use workloads::*;

fn main() {
    // `cargo bench` appends --bench to the arguments it passes.
    let mut args = std::env::args().skip(1).filter(|a| a != "--bench");
    let which = args.next().unwrap_or_else(|| "c".into());
    let n: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(1);
    let exec = if args.next().as_deref() == Some("par") { Exec::Parallel } else { Exec::Serial };
    let (w, h) = (1280usize, 720usize);
    let st = RasterState::new(w, h).with_depth(CompareFunc::Less, true);
    let t = std::time::Instant::now();
    match which.as_str() {
        "a" => {
            let (verts, idx) = small_triangles(w, h);
            let mut fb = Framebuffer::new(w, h, Attachments::COLOR_DEPTH).unwrap();
            for _ in 0..n {
                fb.clear_depth(1.0);
                draw(&mut fb, &st, &PassVs, &FlatFs, &verts, &idx, Topology::Triangles, exec).unwrap();
            }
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
            eprintln!("raster_profile: unknown workload {other:?} (a, b or c)");
            std::process::exit(2);
        }
    }
    println!("{which}: {:.2} ms per draw", t.elapsed().as_secs_f64() * 1000.0 / n.max(1) as f64);
}
