//! `prtref figures` and `prtref demo`.

use prtref::io::FramebufferImages;
use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use prtref::render::frame::Renderer;
use prtref::scene::Scene;

use super::Failure;

#[derive(Args, Debug)]
pub struct FiguresArgs {
    #[arg(long, default_value = "out/figures")]
    pub out: PathBuf,
    /// The folder of the scene files (models/ of this repository).
    #[arg(long, default_value = "models")]
    pub models: PathBuf,
    #[arg(long, value_parser = prtref::flags::threads)]
    pub threads: Option<usize>,
}

#[derive(Args, Debug)]
pub struct DemoArgs {
    #[arg(long, default_value = "out/demo")]
    pub out: PathBuf,
    #[arg(long, default_value = "models")]
    pub models: PathBuf,
    /// Frames of the moving light.
    #[arg(long, default_value_t = 8, value_parser = prtref::flags::frames)]
    pub frames: usize,
    #[arg(long, value_parser = prtref::flags::threads)]
    pub threads: Option<usize>,
}

pub fn figures(a: FiguresArgs) -> Result<(), Failure> {
    let pool = super::thread_pool(a.threads)?;
    let (done, skipped) = pool.install(|| prtref::figures::render_figures(&a.models, &a.out, false));
    for d in &done {
        println!("wrote {d}");
    }
    for s in &skipped {
        eprintln!("{s}");
    }
    if done.is_empty() {
        return Err(Failure::Run("no figure could be made".into()));
    }
    Ok(())
}

pub fn demo(a: DemoArgs) -> Result<(), Failure> {
    let pool = super::thread_pool(a.threads)?;
    let path = a.models.join("demo.toml");
    let t0 = Instant::now();
    let scene = Scene::load(&path).map_err(Failure::Run)?;
    let cache = super::precompute::default_out(&path);
    let (transfer, note) = pool.install(|| prtref::render::load_or_precompute(&scene, &cache)).map_err(Failure::Run)?;
    println!("{note}");
    let r = Renderer::new(&scene, &transfer, scene.image.width, scene.image.height).map_err(Failure::Run)?;
    let mut total = vec![];
    for f in 0..a.frames {
        let (fb, t) = pool.install(|| r.render(f));
        let p = a.out.join(format!("frame_{f:03}.png"));
        fb.save_png(&p).map_err(Failure::Run)?;
        total.push(t.total_ms);
    }
    total.sort_by(f64::total_cmp);
    println!(
        "rendered {} frames of {} ({}×{}) into {}: median {:.1} ms per frame",
        a.frames,
        path.display(),
        scene.image.width,
        scene.image.height,
        a.out.display(),
        total[total.len() / 2]
    );
    let (done, skipped) = pool.install(|| prtref::figures::render_figures(&a.models, &a.out, true));
    for d in &done {
        println!("wrote {d}");
    }
    for s in &skipped {
        println!("{s}");
    }
    println!("demo done in {:.1} s", t0.elapsed().as_secs_f64());
    Ok(())
}
