//! `prtref report SCENE`: error against run time for every knob (src/report/, docs/report.md),
//! written as report.md, one CSV per table and log–log PNG plots.

use std::path::PathBuf;

use clap::Args;
use prtref::report::{self, Options};
use prtref::scene::Scene;

use super::Failure;

#[derive(Args, Debug)]
pub struct ReportArgs {
    pub scene: PathBuf,
    /// Output folder (default out/report/SCENE-STEM).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The reduced sweep (under a minute on the car): transfer on the subset only, whole-mesh
    /// times estimated, image space for the light projections only.
    #[arg(long)]
    pub quick: bool,
    /// Vertices in the error subset (default 256, quick 32; 1..=1000000).
    #[arg(long, value_parser = prtref::flags::report_vertices)]
    pub vertices: Option<usize>,
    /// Samples of the ray-cast reference (default 10⁶; 10⁴..=10⁸).
    #[arg(long, value_parser = prtref::flags::ref_samples)]
    pub ref_samples: Option<usize>,
    /// Image size WxH of the image-space comparison (default from the scene).
    #[arg(long, value_name = "WxH", value_parser = prtref::flags::size)]
    pub size: Option<(usize, usize)>,
    /// Where the transfer cache lives for the quick sweep's images (default out/prt/SCENE-STEM).
    #[arg(long)]
    pub cache: Option<PathBuf>,
    #[arg(long, value_parser = prtref::flags::threads)]
    pub threads: Option<usize>,
    #[arg(long)]
    pub quiet: bool,
}

pub fn run(a: ReportArgs) -> Result<(), Failure> {
    let pool = super::thread_pool(a.threads)?;
    let mut opts = if a.quick { Options::quick() } else { Options::full() };
    if let Some(v) = a.vertices {
        opts.vertices = v;
    }
    if let Some(n) = a.ref_samples {
        opts.ref_samples = n;
    }
    if a.size.is_some() {
        opts.image = a.size;
    }
    opts.progress = !a.quiet;
    let scene = Scene::load(&a.scene).map_err(Failure::Run)?;
    let stem = a.scene.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "scene".into());
    let out = a.out.unwrap_or_else(|| PathBuf::from("out").join("report").join(&stem));
    let cache = a.cache.unwrap_or_else(|| super::precompute::default_out(&a.scene));
    let rep = pool.install(|| report::run(&scene, &opts, &cache)).map_err(Failure::Run)?;
    let w = |name: &str, bytes: &[u8]| prtref::io::write_atomic(&out.join(name), bytes).map_err(Failure::Run);
    for t in rep.tables() {
        w(&format!("{}.csv", t.name), t.csv().as_bytes())?;
    }
    for (name, p) in rep.plots() {
        let img = p.draw().map_err(Failure::Run)?;
        prtref::io::write_png_atomic(&img, &out.join(name)).map_err(Failure::Run)?;
    }
    let md = rep.markdown();
    w("report.md", md.as_bytes())?;
    if !a.quiet {
        println!("{md}");
    }
    println!("report written to {} in {:.1} s", out.join("report.md").display(), rep.total_s);
    Ok(())
}
