//! `prtref sh basis` and `prtref sh project`.

use std::io::Write;
use std::path::PathBuf;

use clap::Subcommand;
use prtref::sh::{self, Light, SampleSet, ShTable, basis};

use super::Failure;

#[derive(Subcommand, Debug)]
pub enum ShCommand {
    /// Print every y_l^m (l < BANDS) at a direction, in full precision.
    Basis {
        /// Band count n (n² values), 1..=4096.
        #[arg(long, value_parser = prtref::flags::sh_bands)]
        bands: usize,
        /// One direction x,y,z (normalised before evaluation).
        #[arg(
            long,
            value_name = "X,Y,Z",
            allow_hyphen_values = true,
            conflicts_with = "dirs",
            required_unless_present = "dirs",
            value_parser = prtref::flags::direction
        )]
        dir: Option<[f64; 3]>,
        /// A CSV file of directions, one x,y,z per line (a non-numeric first line is a header).
        #[arg(long, value_name = "FILE.csv")]
        dirs: Option<PathBuf>,
    },
    /// Project a light to SH and print its coefficients.
    Project {
        /// directional:X,Y,Z[,ALPHA_DEG] | cone:X,Y,Z,ALPHA_DEG[,RADIANCE] | cosine:X,Y,Z |
        /// sky:A,B[,UX,UY,UZ] | green | env:PATH
        #[arg(long, value_name = "SPEC", allow_hyphen_values = true, value_parser = prtref::flags::light)]
        light: Light,
        #[arg(long, value_parser = prtref::flags::sh_bands)]
        bands: usize,
        /// Monte Carlo sample count (√N×√N strata).
        #[arg(long, default_value_t = sh::PAPER_SAMPLES, value_parser = prtref::flags::sh_samples)]
        samples: usize,
        /// Sampler seed.
        #[arg(long, default_value_t = sh::DEFAULT_SEED)]
        seed: u64,
        /// Use the exact projection instead of Monte Carlo (not available for env).
        #[arg(long)]
        closed_form: bool,
    },
}

fn write_out(out: &mut impl Write, line: std::fmt::Arguments) -> Result<(), Failure> {
    out.write_fmt(line).and_then(|_| out.write_all(b"\n")).map_err(|e| Failure::Run(format!("writing to stdout: {e}")))
}

pub fn run(cmd: ShCommand) -> Result<(), Failure> {
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    match cmd {
        ShCommand::Basis { bands, dir, dirs } => {
            let mut y = vec![0.0; bands * bands];
            if let Some(v) = dir {
                basis::eval(bands, v, &mut y).map_err(|e| Failure::Usage(format!("--dir {v:?}: {e}")))?;
                write_out(&mut out, format_args!("l,m,index,value"))?;
                for (i, v) in y.iter().enumerate() {
                    let (l, m) = sh::lm(i);
                    write_out(&mut out, format_args!("{l},{m},{i},{:e}", v + 0.0))?;
                }
            } else if let Some(path) = dirs {
                let text = prtref::io::read_text(&path, prtref::io::MAX_MESH_BYTES).map_err(Failure::Run)?;
                write_out(&mut out, format_args!("x,y,z,l,m,index,value"))?;
                for (ln, line) in text.lines().enumerate() {
                    let line = line.trim();
                    if line.is_empty() || line.starts_with('#') {
                        continue;
                    }
                    let v = match prtref::flags::vec3(line) {
                        Ok(v) => v,
                        Err(_) if ln == 0 && line.chars().any(|c| c.is_ascii_alphabetic()) => continue,
                        Err(e) => return Err(Failure::Run(format!("{}:{}: {e}", path.display(), ln + 1))),
                    };
                    basis::eval(bands, v, &mut y)
                        .map_err(|e| Failure::Run(format!("{}:{}: {e}", path.display(), ln + 1)))?;
                    for (i, val) in y.iter().enumerate() {
                        let (l, m) = sh::lm(i);
                        write_out(&mut out, format_args!("{},{},{},{l},{m},{i},{:e}", v[0], v[1], v[2], val + 0.0))?;
                    }
                }
            }
        }
        ShCommand::Project { light, bands, samples, seed, closed_form } => {
            let c = if closed_form {
                light.closed_form(bands).ok_or_else(|| {
                    Failure::Usage("this light has no closed-form projection; drop --closed-form".into())
                })?
            } else {
                if samples.saturating_mul(bands * bands) > 400_000_000 {
                    return Err(Failure::Usage(format!(
                        "--samples {samples} × {} coefficients is too large a table",
                        bands * bands
                    )));
                }
                let table = ShTable::new(SampleSet::stratified(samples, seed), bands);
                light.project_mc(&table).map_err(Failure::Usage)?
            };
            write_out(&mut out, format_args!("index,l,m,value"))?;
            for (i, v) in c.iter().enumerate() {
                let (l, m) = sh::lm(i);
                write_out(&mut out, format_args!("{i},{l},{m},{:e}", v + 0.0))?;
            }
        }
    }
    out.flush().map_err(|e| Failure::Run(format!("writing to stdout: {e}")))
}
