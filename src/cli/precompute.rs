//! `prtref precompute SCENE.toml`: per-vertex transfer for every object that receives it, one
//! coefficient file per object, with progress on a terminal and a summary at the end.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::{Args, ValueEnum};
use prtref::prt::{self, npy, transfer::Method};
use prtref::scene::Scene;

use super::Failure;

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum VisArg {
    Hemicube,
    Raycast,
}

#[derive(Args, Debug)]
pub struct PrecomputeArgs {
    /// The scene file (TOML, docs/scene.md).
    pub scene: PathBuf,
    /// Sample directions N (√N×√N strata); default from the scene, else 10,000.
    #[arg(long, value_parser = prtref::flags::samples)]
    pub samples: Option<usize>,
    /// SH bands (n² coefficients per vertex, 1..=32); default from the scene, else 4.
    #[arg(long, value_parser = prtref::flags::bands)]
    pub bands: Option<usize>,
    /// Hemi-cube resolution R (front face R×R, even, 2..=4096).
    #[arg(long, value_parser = prtref::flags::hemicube_res)]
    pub hemicube_res: Option<usize>,
    #[arg(long, value_enum)]
    pub visibility: Option<VisArg>,
    /// V ≡ 1 for every object that receives transfer.
    #[arg(long)]
    pub unshadowed: bool,
    /// ε as a fraction of the scene's bounding-box diagonal.
    #[arg(long, value_parser = prtref::flags::epsilon)]
    pub epsilon: Option<f64>,
    /// Output folder for the NAME.prt files (default out/prt/SCENE-STEM).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Also write NAME.positions/normals/indices(/coeffs).npy for every object here.
    #[arg(long)]
    pub npy: Option<PathBuf>,
    /// Worker threads (default: all cores). The output is the same for any count.
    #[arg(long, value_parser = prtref::flags::threads)]
    pub threads: Option<usize>,
    #[arg(long)]
    pub quiet: bool,
}

/// Peak resident memory of this process (VmHWM), where the OS reports it.
pub fn peak_memory_mib() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}

pub fn default_out(scene: &Path) -> PathBuf {
    let stem = scene.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "scene".into());
    Path::new("out").join("prt").join(stem)
}

pub fn run(a: PrecomputeArgs) -> Result<(), Failure> {
    let pool = super::thread_pool(a.threads)?;
    let t_all = Instant::now();
    let t_load = Instant::now();
    let mut scene = Scene::load(&a.scene).map_err(Failure::Run)?;
    let load_s = t_load.elapsed().as_secs_f64();
    let mut opts = scene.settings.options();
    if let Some(n) = a.samples {
        opts.samples = n;
    }
    if let Some(b) = a.bands {
        opts.bands = b;
    }
    if let Some(e) = a.epsilon {
        opts.epsilon = e;
    }
    match a.visibility {
        Some(VisArg::Raycast) => opts.method = Method::Raycast,
        Some(VisArg::Hemicube) => opts.method = Method::Hemicube { res: scene.settings.hemicube_res },
        None => {}
    }
    if let (Some(r), Method::Hemicube { res }) = (a.hemicube_res, &mut opts.method) {
        *res = r;
    }
    // Each flag met its own rule when parsed and the scene its own when loaded: what is left
    // is a combination (samples × bands² too large a table), which the flags made.
    let problems = opts.problems();
    if !problems.is_empty() {
        return Err(Failure::Usage(problems.join("\n")));
    }
    if a.unshadowed {
        for o in &mut scene.objects {
            if o.transfer == prtref::scene::TransferKind::Shadowed {
                o.transfer = prtref::scene::TransferKind::Unshadowed;
            }
        }
    }
    let receivers: usize = scene
        .objects
        .iter()
        .filter(|o| o.transfer != prtref::scene::TransferKind::None)
        .map(|o| o.mesh.positions.len())
        .sum();
    let bar = if !a.quiet && std::io::stderr().is_terminal() {
        let b = indicatif::ProgressBar::new(receivers as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template("{spinner} {pos}/{len} vertices [{bar:40}] {per_sec} eta {eta}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        Some(b)
    } else {
        None
    };
    let tick = || {
        if let Some(b) = &bar {
            b.inc(1);
        }
    };
    let (results, timings, stats) =
        pool.install(|| prt::precompute(&scene.prt_objects(), &opts, &tick)).map_err(Failure::Run)?;
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let out_dir = a.out.clone().unwrap_or_else(|| default_out(&a.scene));
    let t_write = Instant::now();
    let mut bytes = 0u64;
    let mut files = vec![];
    for r in &results {
        let o = &scene.objects[r.object];
        let path = out_dir.join(format!("{}.prt", o.name));
        r.file.write(&path).map_err(Failure::Run)?;
        bytes += std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
        files.push(path);
    }
    if let Some(dir) = &a.npy {
        for (i, o) in scene.objects.iter().enumerate() {
            let v = o.mesh.positions.len();
            let flat = |a: &[[f64; 3]]| a.iter().flat_map(|p| p.map(|c| c as f32)).collect::<Vec<f32>>();
            npy::write_f32(&dir.join(format!("{}.positions.npy", o.name)), &[v, 3], &flat(&o.mesh.positions))
                .map_err(Failure::Run)?;
            npy::write_f32(&dir.join(format!("{}.normals.npy", o.name)), &[v, 3], &flat(&o.mesh.normals))
                .map_err(Failure::Run)?;
            let idx: Vec<u32> = o.mesh.indices.iter().flatten().copied().collect();
            npy::write_u32(&dir.join(format!("{}.indices.npy", o.name)), &[o.mesh.indices.len(), 3], &idx)
                .map_err(Failure::Run)?;
            if let Some(r) = results.iter().find(|r| r.object == i) {
                let n2 = opts.bands * opts.bands;
                npy::write_f32(&dir.join(format!("{}.coeffs.npy", o.name)), &[v, n2], &r.file.coeffs)
                    .map_err(Failure::Run)?;
            }
        }
    }
    let write_s = t_write.elapsed().as_secs_f64();
    if !a.quiet {
        let total = t_all.elapsed().as_secs_f64();
        let method = match opts.method {
            Method::Hemicube { res } => format!("hemicube R={res}"),
            m => m.name().to_string(),
        };
        eprintln!(
            "precompute {}: {} objects, {} triangles, {} receiving vertices",
            a.scene.display(),
            scene.objects.len(),
            scene.triangle_count(),
            receivers
        );
        eprintln!(
            "  N = {}, {} bands, visibility {method}, ε = {:e} × diagonal",
            opts.samples, opts.bands, opts.epsilon
        );
        eprintln!(
            "  load {load_s:.2} s, table {:.3} s, bvh {:.3} s, transfer {:.2} s ({:.0} vertices/s), write {write_s:.2} s, total {total:.2} s",
            timings.table,
            timings.bvh,
            timings.transfer,
            receivers as f64 / timings.transfer.max(1e-9)
        );
        for o in &scene.objects {
            let m = &o.mesh;
            if m.dropped_faces + m.duplicate_faces + m.fallback_normals > 0 {
                eprintln!(
                    "  {}: dropped {} degenerate and {} repeated faces; {} vertices took their largest face's normal",
                    o.name, m.dropped_faces, m.duplicate_faces, m.fallback_normals
                );
            }
        }
        let drawn = stats.triangles_drawn.load(std::sync::atomic::Ordering::Relaxed);
        let rays = stats.rays.load(std::sync::atomic::Ordering::Relaxed);
        if drawn > 0 {
            eprintln!("  {drawn} triangles rasterized ({:.0} per vertex)", drawn as f64 / receivers.max(1) as f64);
        }
        if rays > 0 {
            eprintln!("  {rays} rays cast");
        }
        if let Some(m) = peak_memory_mib() {
            eprintln!("  peak memory {m:.0} MiB");
        }
        for f in &files {
            eprintln!("  wrote {}", f.display());
        }
        eprintln!("  {bytes} bytes of coefficients");
    }
    Ok(())
}
