//! `prtref render SCENE`: frame 0 as PNG (and the linear float image), or with --frames the
//! light moving every frame and the per-pass times as median/min/max ms with fps.

use prtref::io::FramebufferImages;
use std::path::PathBuf;

use clap::Args;
use prtref::render::frame::{Mode, Renderer};
use prtref::render::{self, plan::FramePlan};
use prtref::scene::Scene;

use super::Failure;

#[derive(Args, Debug)]
pub struct RenderArgs {
    pub scene: PathBuf,
    /// The 8-bit PNG of frame 0 (default out/render/SCENE-STEM.png).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Also the linear float image of frame 0 (OpenEXR).
    #[arg(long)]
    pub float: Option<PathBuf>,
    /// Render this many frames (1..=10000), the light moving each frame, and report per-pass times.
    #[arg(long, default_value_t = 1, value_parser = prtref::flags::frames)]
    pub frames: usize,
    /// Image size WxH (default from the scene).
    #[arg(long, value_name = "WxH", value_parser = prtref::flags::size)]
    pub size: Option<(usize, usize)>,
    #[arg(long, value_parser = prtref::flags::threads)]
    pub threads: Option<usize>,
    /// Print the timings as JSON.
    #[arg(long)]
    pub json: bool,
    /// Print the frame plan (which passes and shader variants run) and stop.
    #[arg(long)]
    pub explain: bool,
    /// hybrid | shl | shl-specular | fixed-function | fixed-function-phong | wireframe
    #[arg(long, default_value = "hybrid", value_parser = prtref::flags::mode)]
    pub mode: Mode,
    /// Where the transfer cache lives (default out/prt/SCENE-STEM).
    #[arg(long)]
    pub cache: Option<PathBuf>,
}

fn stats(v: &[f64]) -> (f64, f64, f64) {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let med = if s.len() % 2 == 1 { s[s.len() / 2] } else { 0.5 * (s[s.len() / 2 - 1] + s[s.len() / 2]) };
    (med, s[0], s[s.len() - 1])
}

pub fn run(a: RenderArgs) -> Result<(), Failure> {
    let pool = super::thread_pool(a.threads)?;
    let scene = Scene::load(&a.scene).map_err(Failure::Run)?;
    if a.explain {
        print!("{}", FramePlan::new(&scene).explain(&scene));
        return Ok(());
    }
    let (w, h) = a.size.unwrap_or((scene.image.width, scene.image.height));
    let cache = a.cache.clone().unwrap_or_else(|| super::precompute::default_out(&a.scene));
    let (transfer, note) = pool.install(|| render::load_or_precompute(&scene, &cache)).map_err(Failure::Run)?;
    if !a.json {
        eprintln!("{note}");
    }
    let renderer = Renderer::new(&scene, &transfer, w, h).map_err(Failure::Run)?;
    let mut times = vec![];
    let mut first = None;
    // Frames after the first reuse one set of targets, as an interactive loop would.
    let mut targets = render::frame::FrameTargets::default();
    for f in 0..a.frames {
        let t = pool.install(|| renderer.render_mode_into(f, a.mode, &mut targets));
        if f == 0 {
            first = targets.image.take();
        }
        times.push(t);
    }
    let fb = first.expect("at least one frame");
    let stem = a.scene.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "scene".into());
    let out = a.out.clone().unwrap_or_else(|| PathBuf::from("out/render").join(format!("{stem}.png")));
    fb.save_png(&out).map_err(Failure::Run)?;
    if let Some(fp) = &a.float {
        fb.save_exr(fp).map_err(Failure::Run)?;
    }
    let col = |f: fn(&render::frame::FrameTimes) -> Option<f64>| -> Option<(f64, f64, f64)> {
        let v: Vec<f64> = times.iter().filter_map(f).collect();
        (!v.is_empty()).then(|| stats(&v))
    };
    let passes = [
        ("light", col(|t| Some(t.light_ms))),
        ("shadow", col(|t| t.shadow_ms)),
        ("main", col(|t| Some(t.main_ms))),
        ("total", col(|t| Some(t.total_ms))),
    ];
    let fps = passes[3].1.map_or(0.0, |t| 1000.0 / t.0.max(1e-9));
    // What the times were measured with: threads, the rasterizer engine and the fast engine's
    // instruction set (the same images in every combination; raster::Engine, raster::isa).
    let (threads, isa) = (pool.current_num_threads(), prtref::raster::isa::Isa::current().name());
    let engine = prtref::raster::Engine::current().name();
    if a.json {
        let items: Vec<String> = passes
            .iter()
            .map(|(n, s)| match s {
                Some((m, lo, hi)) => {
                    format!("\"{n}\": {{\"median_ms\": {m:.3}, \"min_ms\": {lo:.3}, \"max_ms\": {hi:.3}}}")
                }
                None => format!("\"{n}\": null"),
            })
            .collect();
        let mem = super::precompute::peak_memory_mib().map_or("null".to_string(), |m| format!("{m:.1}"));
        println!(
            "{{\"scene\": \"{}\", \"width\": {w}, \"height\": {h}, \"frames\": {}, \"threads\": {threads}, \"raster\": \"{engine}\", \"isa\": \"{isa}\", {}, \"fps\": {fps:.2}, \"peak_memory_mib\": {mem}, \"image\": \"{}\"}}",
            a.scene.display(),
            a.frames,
            items.join(", "),
            out.display()
        );
    } else {
        println!(
            "{} {w}×{h}, {} frame(s), {threads} thread(s), {engine} engine, inner loops in {isa} → {}",
            a.scene.display(),
            a.frames,
            out.display()
        );
        for (n, s) in &passes {
            match s {
                Some((m, lo, hi)) => println!("  {n:<6} median {m:8.2} ms  min {lo:8.2}  max {hi:8.2}"),
                None => println!("  {n:<6} (not planned)"),
            }
        }
        println!("  {fps:.1} fps (median frame)");
        if let Some(m) = super::precompute::peak_memory_mib() {
            println!("  peak memory {m:.0} MiB");
        }
    }
    Ok(())
}

#[derive(Args, Debug)]
pub struct ExportArgs {
    pub scene: PathBuf,
    #[arg(long)]
    pub out: PathBuf,
    /// Frames of the moving light to export (1..=10000).
    #[arg(long, default_value_t = 1, value_parser = prtref::flags::frames)]
    pub frames: usize,
    #[arg(long, value_name = "WxH", value_parser = prtref::flags::size)]
    pub size: Option<(usize, usize)>,
    #[arg(long, value_parser = prtref::flags::threads)]
    pub threads: Option<usize>,
    #[arg(long)]
    pub cache: Option<PathBuf>,
}

pub fn export(a: ExportArgs) -> Result<(), Failure> {
    let pool = super::thread_pool(a.threads)?;
    let scene = Scene::load(&a.scene).map_err(Failure::Run)?;
    let (w, h) = a.size.unwrap_or((scene.image.width, scene.image.height));
    let cache = a.cache.clone().unwrap_or_else(|| super::precompute::default_out(&a.scene));
    let (transfer, note) = pool.install(|| render::load_or_precompute(&scene, &cache)).map_err(Failure::Run)?;
    eprintln!("{note}");
    let renderer = Renderer::new(&scene, &transfer, w, h).map_err(Failure::Run)?;
    let files = pool.install(|| render::bundle::export(&renderer, a.frames, &a.out)).map_err(Failure::Run)?;
    println!("wrote {} files into {} (bundle.json lists them with their SHA-256)", files.len(), a.out.display());
    Ok(())
}
