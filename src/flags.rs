//! The command line's values: every flag's text parsed and range-checked here, as clap value
//! parsers, so a bad flag exits 2 before any scene is read or any work starts (docs/robustness.md).
//!
//! Each parser either refuses its text with a message that names the flag and the allowed
//! range, or returns a value inside that range: finite in the type it is used in, never a
//! zero-length direction, never a count of zero. The fuzz target `flags` (fuzz/) feeds them
//! arbitrary text and checks that promise; `tests/fuzz_corpus.rs` replays its corpus.
//!
//! The knobs of the precompute (samples, bands, hemi-cube resolution, ε) are checked by the
//! rules of [`crate::prt::Options`], the same ones a scene's `[precompute]` section meets.

use std::ops::RangeInclusive;

/// The largest image side any command renders: the scene's `[image]` bound.
pub const MAX_SIDE: usize = crate::scene::MAX_IMAGE_SIDE;
/// Worker threads a command starts at most.
pub const THREADS: RangeInclusive<usize> = 1..=1024;
/// Frames of the moving light a command renders or exports at most.
pub const FRAMES: RangeInclusive<usize> = 1..=10_000;
/// The SH tools' band count (the basis has no limit; bands² values per direction must fit in
/// a terminal's patience and in memory).
pub const SH_BANDS: RangeInclusive<usize> = 1..=4096;

fn count(flag: &str, s: &str, range: &RangeInclusive<usize>) -> Result<usize, String> {
    let n: usize = s.trim().parse().map_err(|_| format!("--{flag} '{s}' is not a whole number"))?;
    if !range.contains(&n) {
        return Err(format!("--{flag} must be in {}..={}, got {n}", range.start(), range.end()));
    }
    Ok(n)
}

/// `--size WxH`: each side in 1..=[`MAX_SIDE`].
pub fn size(s: &str) -> Result<(usize, usize), String> {
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(|| format!("--size '{s}' is not WxH"))?;
    let side = |t: &str, what: &str| t.trim().parse::<usize>().map_err(|_| format!("--size '{s}': bad {what}"));
    let (w, h) = (side(w, "width")?, side(h, "height")?);
    if w == 0 || h == 0 || w > MAX_SIDE || h > MAX_SIDE {
        return Err(format!("--size {w}x{h} is outside 1..={MAX_SIDE} per side"));
    }
    Ok((w, h))
}

/// `--threads N`, in [`THREADS`].
pub fn threads(s: &str) -> Result<usize, String> {
    count("threads", s, &THREADS)
}

/// `--frames N`, in [`FRAMES`].
pub fn frames(s: &str) -> Result<usize, String> {
    count("frames", s, &FRAMES)
}

/// `--bands N` of the SH tools, in [`SH_BANDS`].
pub fn sh_bands(s: &str) -> Result<usize, String> {
    count("bands", s, &SH_BANDS)
}

/// A sample count N of the SH tools (`sh project --samples`): at least 1; with the band count
/// the table's size is checked where both are known.
pub fn sh_samples(s: &str) -> Result<usize, String> {
    count("samples", s, &(1..=usize::MAX))
}

/// The precompute's `--samples`, by [`crate::prt::check_samples`].
pub fn samples(s: &str) -> Result<usize, String> {
    let n = count("samples", s, &(0..=usize::MAX))?;
    crate::prt::check_samples(n).map_err(|m| format!("--{m}"))?;
    Ok(n)
}

/// The precompute's `--bands`, by [`crate::prt::check_bands`].
pub fn bands(s: &str) -> Result<usize, String> {
    let n = count("bands", s, &(0..=usize::MAX))?;
    crate::prt::check_bands(n).map_err(|m| format!("--{m}"))?;
    Ok(n)
}

/// `--hemicube-res R`, by [`crate::prt::check_hemicube_res`].
pub fn hemicube_res(s: &str) -> Result<usize, String> {
    let n = count("hemicube-res", s, &(0..=usize::MAX))?;
    crate::prt::check_hemicube_res(n).map_err(|m| format!("--{}", m.replacen("hemicube_res", "hemicube-res", 1)))?;
    Ok(n)
}

/// `--epsilon E`, by [`crate::prt::check_epsilon`].
pub fn epsilon(s: &str) -> Result<f64, String> {
    let e: f64 = s.trim().parse().map_err(|_| format!("--epsilon '{s}' is not a number"))?;
    crate::prt::check_epsilon(e).map_err(|m| format!("--{m}"))?;
    Ok(e)
}

/// A finite real flag that meets `ok`, which `rule` states ("≥ 0", "> 0").
fn real(flag: &str, s: &str, ok: impl Fn(f64) -> bool, rule: &str) -> Result<f64, String> {
    let v: f64 = s.trim().parse().map_err(|_| format!("--{flag} '{s}' is not a number"))?;
    if !(v.is_finite() && ok(v)) {
        return Err(format!("--{flag} must be finite and {rule}, got {v}"));
    }
    Ok(v)
}

/// A real flag that must be finite and at least `min` (`--tolerance`: ≥ 0).
pub fn at_least(flag: &'static str, min: f64) -> impl Fn(&str) -> Result<f64, String> + Clone + Send + Sync {
    move |s: &str| real(flag, s, |v| v >= min, &format!("≥ {min}"))
}

/// A real flag that must be finite and above zero (`--gain`).
pub fn positive(flag: &'static str) -> impl Fn(&str) -> Result<f64, String> + Clone + Send + Sync {
    move |s: &str| real(flag, s, |v| v > 0.0, "> 0")
}

/// "x,y,z": three finite numbers (in f64, the type the SH tools evaluate in).
pub fn vec3(text: &str) -> Result<[f64; 3], String> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(format!("'{text}' is not x,y,z"));
    }
    let mut v = [0.0f64; 3];
    for (o, p) in v.iter_mut().zip(&parts) {
        *o = p.parse().map_err(|_| format!("'{p}' in '{text}' is not a number"))?;
        if !o.is_finite() {
            return Err(format!("'{p}' in '{text}' is not finite"));
        }
    }
    Ok(v)
}

/// `--dir X,Y,Z`: a direction the SH basis can evaluate at: three finite numbers, not all
/// zero, by [`crate::sh::basis::normalize`]'s rule (which scales before it squares, so 1e-300
/// and 1e300 components are directions too).
pub fn direction(text: &str) -> Result<[f64; 3], String> {
    let v = vec3(text).map_err(|e| format!("--dir {e}"))?;
    crate::sh::basis::normalize(v).map_err(|e| format!("--dir '{text}': {e}"))?;
    Ok(v)
}

/// `--background R,G,B`, by [`crate::compare::parse_background`].
pub fn background(s: &str) -> Result<[u8; 3], String> {
    crate::compare::parse_background(s)
}

/// `--mode NAME` of `render`.
pub fn mode(s: &str) -> Result<crate::render::frame::Mode, String> {
    crate::render::frame::Mode::parse(s).ok_or_else(|| {
        format!("--mode '{s}': expected hybrid, shl, shl-specular, fixed-function, fixed-function-phong or wireframe")
    })
}

/// `--light SPEC` of `sh project`, by [`crate::sh::Light::parse`].
pub fn light(s: &str) -> Result<crate::sh::Light, String> {
    crate::sh::Light::parse(s)
}

/// `report --vertices N`: in 1..=1,000,000.
pub fn report_vertices(s: &str) -> Result<usize, String> {
    count("vertices", s, &(1..=1_000_000))
}

/// `report --ref-samples N`: in 10,000..=100,000,000.
pub fn ref_samples(s: &str) -> Result<usize, String> {
    count("ref-samples", s, &(10_000..=100_000_000))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_and_sizes_keep_their_ranges() {
        assert_eq!(size("640x480"), Ok((640, 480)));
        assert_eq!(size(" 2 X 3 "), Ok((2, 3)));
        for bad in ["0x10", "10x0", "16385x1", "axb", "10", "-1x4", "1x1x1", "99999999999999999999x1"] {
            assert!(size(bad).is_err(), "{bad}");
        }
        assert_eq!(threads("2"), Ok(2));
        for bad in ["0", "1025", "-1", "two", ""] {
            assert!(threads(bad).unwrap_err().contains("--threads"), "{bad}");
        }
        assert!(frames("10001").unwrap_err().contains("1..=10000"));
        assert!(samples("0").unwrap_err().starts_with("--samples"));
        assert!(bands("33").unwrap_err().starts_with("--bands"));
        assert!(hemicube_res("63").unwrap_err().starts_with("--hemicube-res"));
        assert_eq!(hemicube_res("64"), Ok(64));
    }

    #[test]
    fn reals_are_finite_in_range() {
        assert_eq!(epsilon("1e-4"), Ok(1e-4));
        for bad in ["nan", "inf", "0", "1", "-1e-4", "x"] {
            assert!(epsilon(bad).is_err(), "{bad}");
        }
        let tol = at_least("tolerance", 0.0);
        assert_eq!(tol("0"), Ok(0.0));
        for bad in ["-0.5", "nan", "inf", "1e400"] {
            assert!(tol(bad).unwrap_err().contains("--tolerance"), "{bad}");
        }
        let gain = positive("gain");
        assert!(gain("0").is_err() && gain("-inf").is_err() && gain("NaN").is_err());
        assert_eq!(gain("16"), Ok(16.0));
    }

    #[test]
    fn directions_are_finite_and_non_zero() {
        assert_eq!(direction("0, 0, 1"), Ok([0.0, 0.0, 1.0]));
        for bad in ["0,0,0", "nan,0,1", "inf,0,0", "1e400,0,0", "1,2", "1,2,3,4", "a,b,c"] {
            assert!(direction(bad).unwrap_err().contains("--dir"), "{bad}");
        }
        // Tiny or huge but finite: normalize scales before it squares.
        assert!(direction("1e-300,0,0").is_ok() && direction("1e300,1e300,1e300").is_ok());
    }
}
