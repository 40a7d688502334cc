//! `prtref compare A B`: exit 0 within tolerance, 1 over it, 2 on bad input.

use std::path::PathBuf;

use clap::Args;
use prtref::compare;

use super::Failure;

#[derive(Args, Debug)]
pub struct CompareArgs {
    pub a: PathBuf,
    pub b: PathBuf,
    /// Write the amplified error heat map here (PNG).
    #[arg(long)]
    pub diff: Option<PathBuf>,
    /// A pixel is bad when its largest channel error exceeds this many 8-bit levels.
    #[arg(long, default_value_t = 1.0, value_parser = prtref::flags::at_least("tolerance", 0.0))]
    pub tolerance: f64,
    /// How many bad pixels are allowed.
    #[arg(long, default_value_t = 0)]
    pub max_bad_pixels: usize,
    /// Background colour for coverage when the images have no alpha: R,G,B as 8-bit levels
    /// (0–255), or as the scene's floats in [0, 1] (any component with a '.'), which are
    /// rounded to levels as the image writer rounds them (ties to even).
    #[arg(long, value_name = "R,G,B", value_parser = prtref::flags::background)]
    pub background: Option<[u8; 3]>,
    /// An edge mask (`prtref export`'s frames/frame_NNN.edges.png): pixels it marks (nonzero:
    /// silhouettes and creases) are counted apart and not against --max-bad-pixels.
    #[arg(long, value_name = "MASK.png")]
    pub edge_mask: Option<PathBuf>,
    /// Heat-map gain (error levels × gain / 255 on the ramp).
    #[arg(long, default_value_t = 16.0, value_parser = prtref::flags::positive("gain"))]
    pub gain: f64,
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: CompareArgs) -> Result<(), Failure> {
    let background = a.background;
    let im = compare::load(&a.a, &a.b).map_err(Failure::Usage)?;
    let r = compare::compare(&im, a.tolerance, background);
    let split = match &a.edge_mask {
        None => None,
        Some(p) => {
            let mask = prtref::io::read_image(p, "the edge mask").map_err(Failure::Usage)?.to_luma8();
            Some(
                compare::split_by_mask(&im, a.tolerance, &mask)
                    .map_err(|e| Failure::Usage(format!("{}: {e}", p.display())))?,
            )
        }
    };
    // With a mask, only interior pixels count against the allowance.
    let counted = split.map_or(r.over_tolerance, |(interior, _)| interior);
    if let Some(d) = &a.diff {
        prtref::io::write_png_atomic(&compare::heat_map(&im, a.gain), d).map_err(Failure::Run)?;
    }
    let pass = counted <= a.max_bad_pixels;
    if a.json {
        let json = r.to_json(a.tolerance, a.max_bad_pixels, pass);
        match split {
            None => println!("{json}"),
            Some((interior, edge)) => {
                let mut v: serde_json::Value = serde_json::from_str(&json).expect("valid JSON");
                v["interior_over_tolerance"] = interior.into();
                v["edge_over_tolerance"] = edge.into();
                println!("{v}");
            }
        }
    } else {
        println!("{} vs {} ({}×{})", a.a.display(), a.b.display(), r.width, r.height);
        println!("  PSNR {:.2} dB, RMSE {:.3e}, max error {:.2} levels", r.psnr, r.rmse, r.max_error);
        println!("  pixels off by > 1 / 2 / 8 levels: {} / {} / {}", r.over_1, r.over_2, r.over_8);
        if let Some(c) = r.coverage_mismatch {
            println!("  coverage mismatch: {c} pixels");
        }
        if let Some((_, edge)) = split {
            println!("  {edge} silhouette or crease pixels over {} levels (the edge mask's; not counted)", a.tolerance);
        }
        println!(
            "  {} {}pixels over {} levels (allowed {}): {}",
            counted,
            if split.is_some() { "interior " } else { "" },
            a.tolerance,
            a.max_bad_pixels,
            if pass { "PASS" } else { "FAIL" }
        );
    }
    if pass {
        Ok(())
    } else {
        Err(Failure::Run(format!(
            "{} pixels differ by more than {} levels (allowed {})",
            counted, a.tolerance, a.max_bad_pixels
        )))
    }
}
