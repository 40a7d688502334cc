//! Argument parsing (clap derive) and dispatch to the pipeline stages.

mod compare;
mod conformance;
mod figures;
mod precompute;
mod render;
mod report;
mod sh;

use clap::{Parser, Subcommand};

/// prtref: a deterministic CPU reference renderer for hybrid PRT + shadow map + Phong (Kim 2015).
#[derive(Parser, Debug)]
#[command(name = "prtref", version, about)]
pub struct Cli {
    /// The rasterizer engine: fast (the default) or spec, the specification engine (the same
    /// bytes, slower; docs/raster.md). Also PRTREF_RASTER.
    #[arg(long, global = true, value_name = "ENGINE", value_parser = prtref::raster::Engine::parse)]
    pub raster: Option<prtref::raster::Engine>,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Per-vertex PRT transfer for a scene (hemi-cube or ray-cast visibility).
    Precompute(precompute::PrecomputeArgs),
    /// Write a reference bundle (arrays, matrices, textures, our images) for other renderers.
    Export(render::ExportArgs),
    /// Compare two images (PSNR, RMSE, bad pixels, coverage, heat map): exit 0 within
    /// tolerance, 1 over it, 2 on bad input.
    Compare(compare::CompareArgs),
    /// The conformance kit: one small case per rule with its reference and tolerance
    /// (--out), and the per-rule check of a backend's images (--check): exit 0, 1 or 2.
    Conformance(conformance::ConformanceArgs),
    /// The default demo: precompute (cached) and render models/demo.toml, frames and figures.
    Demo(figures::DemoArgs),
    /// The paper's figures 6, 10, 11 and 12 as labelled sheets (skipped where a mesh is absent).
    Figures(figures::FiguresArgs),
    /// Error against run time for every knob (samples, hemi-cube resolution, visibility, bands,
    /// light projection), as report.md, CSV tables and log–log plots.
    Report(report::ReportArgs),
    /// Render a scene with the hybrid method (SH lighting + shadow map + Phong specular).
    Render(render::RenderArgs),
    /// Spherical-harmonics tools: evaluate the basis, project lights.
    Sh {
        #[command(subcommand)]
        command: sh::ShCommand,
    },
}

/// How a command failed: `Usage` exits 2, `Run` exits 1.
#[derive(Debug)]
pub enum Failure {
    Usage(String),
    Run(String),
}

pub fn run(cli: Cli) -> Result<(), Failure> {
    if let Some(e) = cli.raster {
        prtref::raster::Engine::set_default(e);
    }
    match cli.command {
        Command::Sh { command } => sh::run(command),
        Command::Precompute(a) => precompute::run(a),
        Command::Render(a) => render::run(a),
        Command::Demo(a) => figures::demo(a),
        Command::Compare(a) => compare::run(a),
        Command::Conformance(a) => conformance::run(a),
        Command::Export(a) => render::export(a),
        Command::Figures(a) => figures::figures(a),
        Command::Report(a) => report::run(a),
    }
}

/// A rayon pool with `threads` workers (default: all cores; `flags::threads` bounds the flag).
pub fn thread_pool(threads: Option<usize>) -> Result<rayon::ThreadPool, Failure> {
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(t) = threads {
        b = b.num_threads(t);
    }
    b.build().map_err(|e| Failure::Run(format!("cannot start {threads:?} threads: {e}")))
}
