//! `prtref conformance`: write the kit, draw it (as prtref, or emulating a backend's mistake),
//! and check a backend's images against it. Exit 0 when every rule passes, 1 when one fails,
//! 2 on bad input (a missing kit file or image, an image of the wrong size).

use std::path::PathBuf;

use clap::Args;
use prtref::conformance::{self, Emulation};

use super::Failure;

#[derive(Args, Debug)]
#[command(group(clap::ArgGroup::new("action").required(true).args(["out", "check"])))]
pub struct ConformanceArgs {
    /// Write the kit (cases, textures, reference images, kit.json) into this folder; with
    /// --draw, write the drawn images (RULE.png) here instead.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Check a backend's images: DIR/RULE.png for every rule of the kit.
    #[arg(long, value_name = "DIR")]
    pub check: Option<PathBuf>,
    /// The kit to check against or to draw (default: the --check folder).
    #[arg(long, value_name = "KIT")]
    pub kit: Option<PathBuf>,
    /// Draw every case of --kit into --out as a backend would hand its images in.
    #[arg(long, requires = "kit", requires = "out")]
    pub draw: bool,
    /// With --draw: draw as a backend with this mistake (or latitude) would; `--emulate list`
    /// names them.
    #[arg(long, value_name = "NAME", requires = "draw")]
    pub emulate: Option<String>,
    /// Print the verdicts as JSON.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: ConformanceArgs) -> Result<(), Failure> {
    if let (Some(out), false) = (&a.out, a.draw) {
        let cases = conformance::write_kit(out).map_err(Failure::Run)?;
        println!("conformance kit: {} cases in {}", cases.len(), out.display());
        println!("{:<30} {:<44} {:>6} {:>5}", "rule", "section", "levels", "bad");
        for c in &cases {
            println!("{:<30} {:<44} {:>6} {:>5}", c.rule, c.section, c.tolerance.levels, c.tolerance.max_bad_pixels);
        }
        println!(
            "draw each RULE/case.json, save RULE.png into one folder, then: prtref conformance --check FOLDER --kit {}",
            out.display()
        );
        return Ok(());
    }
    if a.draw {
        let (kit, out) = (a.kit.as_ref().expect("required"), a.out.as_ref().expect("required"));
        let emulate = match a.emulate.as_deref() {
            None => None,
            Some("list") => {
                for e in Emulation::ALL {
                    println!(
                        "{:<24} {} (breaks {})",
                        e.name(),
                        e.what(),
                        e.breaks().unwrap_or("nothing: a latitude GL allows")
                    );
                }
                return Ok(());
            }
            Some(s) => Some(Emulation::parse(s).ok_or_else(|| {
                Failure::Usage(format!("--emulate {s:?}: not a known emulation (--emulate list names them)"))
            })?),
        };
        let files = conformance::draw_kit(kit, out, emulate).map_err(Failure::Usage)?;
        println!("{} images in {}", files.len(), out.display());
        return Ok(());
    }
    let theirs = a.check.as_ref().expect("the group requires --out or --check");
    let kit = a.kit.as_ref().unwrap_or(theirs);
    let verdicts = conformance::check(kit, theirs).map_err(Failure::Usage)?;
    let failed: Vec<&str> = verdicts.iter().filter(|v| !v.pass).map(|v| v.rule.as_str()).collect();
    if a.json {
        let rows: Vec<serde_json::Value> = verdicts
            .iter()
            .map(|v| {
                serde_json::json!({
                    "rule": v.rule, "section": v.section, "pass": v.pass,
                    "tolerance_levels": v.tolerance.levels, "max_bad_pixels": v.tolerance.max_bad_pixels,
                    "bad_pixels": v.bad_pixels,
                    "worst": v.worst.map(|(x, y, e)| serde_json::json!({"x": x, "y": y, "levels": e})),
                })
            })
            .collect();
        println!("{}", serde_json::json!({ "pass": failed.is_empty(), "rules": rows }));
    } else {
        println!("{:<30} {:<6} {:>10} {:>9}  {:<22} section", "rule", "result", "tolerance", "bad px", "worst pixel");
        for v in &verdicts {
            let worst = v.worst.map_or("-".to_string(), |(x, y, e)| format!("({x}, {y}) {e} levels"));
            println!(
                "{:<30} {:<6} {:>10} {:>9}  {:<22} {}",
                v.rule,
                if v.pass { "pass" } else { "FAIL" },
                format!("{}/{}", v.tolerance.levels, v.tolerance.max_bad_pixels),
                v.bad_pixels,
                worst,
                v.section
            );
        }
        println!("{} of {} rules pass", verdicts.len() - failed.len(), verdicts.len());
    }
    if failed.is_empty() { Ok(()) } else { Err(Failure::Run(format!("rules failed: {}", failed.join(", ")))) }
}
