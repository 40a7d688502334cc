//! Lights as spherical functions L(s) (docs/paper.md eq 13-1): each can be evaluated at a direction,
//! projected by Monte Carlo (eq 9) and, where one exists, projected in closed form
//! (zonal.rs: cone, clamped cosine, sky, Green's test light). An environment map has no closed
//! form and is always projected by Monte Carlo over the sample set.
//!
//! The `SPEC` strings of the CLI (`prtref sh project --light SPEC`) parse into [`Light`]:
//! `directional:X,Y,Z[,ALPHA_DEG]`, `cone:X,Y,Z,ALPHA_DEG[,RADIANCE]`, `cosine:X,Y,Z`,
//! `sky:A,B[,UX,UY,UZ]`, `green`, `env:PATH` (see docs/sh.md).

use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use super::basis::{self, DirectionError};
use super::project::ShTable;
use super::zonal;

/// A lat-long environment image, linear RGB. Row 0 is θ = 0 (+z), column 0 is φ = 0 (+x),
/// φ growing towards +y; lookups are bilinear, wrapping in φ and clamped in θ.
#[derive(Clone, Debug)]
pub struct EnvMap {
    pub path: PathBuf,
    pub width: usize,
    pub height: usize,
    pub rgb: Vec<[f32; 3]>,
}

impl EnvMap {
    /// Loads PNG, Radiance HDR or OpenEXR (by the image crate). 8-bit images are taken as
    /// linear values in [0, 1], unconverted.
    pub fn load(path: &Path) -> Result<EnvMap, String> {
        let img = crate::io::read_image(path, "environment map")?;
        let img = img.to_rgb32f();
        let (w, h) = (img.width() as usize, img.height() as usize);
        if w == 0 || h == 0 {
            return Err(format!("{}: environment map is empty", path.display()));
        }
        let rgb: Vec<[f32; 3]> = img.pixels().map(|p| p.0).collect();
        if let Some(i) = rgb.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
            return Err(format!("{}: pixel ({}, {}) is not finite", path.display(), i % w, i / w));
        }
        Ok(EnvMap { path: path.to_path_buf(), width: w, height: h, rgb })
    }

    /// Bilinear RGB at a unit direction.
    pub fn lookup(&self, d: [f64; 3]) -> [f64; 3] {
        let theta = libm::acos(d[2].clamp(-1.0, 1.0));
        let mut phi = libm::atan2(d[1], d[0]);
        if phi < 0.0 {
            phi += 2.0 * PI;
        }
        let u = phi / (2.0 * PI) * self.width as f64 - 0.5;
        let v = (theta / PI * self.height as f64 - 0.5).clamp(0.0, (self.height - 1) as f64);
        let (u0, v0) = (u.floor(), v.floor());
        let (fu, fv) = (u - u0, v - v0);
        let w = self.width as i64;
        let x0 = (u0 as i64).rem_euclid(w) as usize;
        let x1 = (u0 as i64 + 1).rem_euclid(w) as usize;
        let y0 = v0 as usize;
        let y1 = (y0 + 1).min(self.height - 1);
        let px = |x: usize, y: usize| self.rgb[y * self.width + x];
        let mut out = [0.0; 3];
        for (c, o) in out.iter_mut().enumerate() {
            let a = px(x0, y0)[c] as f64 * (1.0 - fu) + px(x1, y0)[c] as f64 * fu;
            let b = px(x0, y1)[c] as f64 * (1.0 - fu) + px(x1, y1)[c] as f64 * fu;
            *o = a * (1.0 - fv) + b * fv;
        }
        out
    }
}

/// A light as a function on the sphere; all axes are unit directions *towards* the light.
#[derive(Clone, Debug)]
pub enum Light {
    /// Uniform radiance inside a cone of half-angle `half_angle` (radians) about `axis`.
    Cone { axis: [f64; 3], half_angle: f64, radiance: f64 },
    /// A directional light: the cone scaled to unit total power, so α → 0 is the delta.
    Directional { axis: [f64; 3], half_angle: f64 },
    /// max(axis·s, 0): the unshadowed transfer of a vertex with normal `axis`.
    ClampedCosine { axis: [f64; 3] },
    /// a + b·max(up·s, 0).
    Sky { up: [f64; 3], a: f64, b: f64 },
    /// Green (2003): max(0, 5cosθ − 4) + max(0, −4 sinθ cos(φ − 2.5) − 3).
    Green,
    /// A lat-long image; the projected scalar is its Rec. 709 luminance.
    Environment(EnvMap),
}

/// The axis of Green's second lobe: −4 sinθ cos(φ − 2.5) = 4 s·d with d = −(cos 2.5, sin 2.5, 0).
fn green_second_axis() -> [f64; 3] {
    [-libm::cos(2.5), -libm::sin(2.5), 0.0]
}

fn dot3(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

impl Light {
    /// L(s) at a unit direction.
    pub fn eval(&self, s: [f64; 3]) -> f64 {
        match self {
            Light::Cone { axis, half_angle, radiance } => {
                if in_cone(*axis, *half_angle, s) {
                    *radiance
                } else {
                    0.0
                }
            }
            Light::Directional { axis, half_angle } => {
                if in_cone(*axis, *half_angle, s) {
                    1.0 / cone_solid_angle(*half_angle)
                } else {
                    0.0
                }
            }
            Light::ClampedCosine { axis } => dot3(*axis, s).max(0.0),
            Light::Sky { up, a, b } => a + b * dot3(*up, s).max(0.0),
            Light::Green => (5.0 * s[2] - 4.0).max(0.0) + (4.0 * dot3(green_second_axis(), s) - 3.0).max(0.0),
            Light::Environment(env) => {
                let c = env.lookup(s);
                0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]
            }
        }
    }

    /// The exact coefficients (zonal.rs), or `None` where no closed form exists.
    pub fn closed_form(&self, bands: usize) -> Option<Vec<f64>> {
        Some(match self {
            Light::Cone { axis, half_angle, radiance } => {
                let z: Vec<f64> = zonal::cone(bands, *half_angle).iter().map(|v| v * radiance).collect();
                zonal::to_axis(&z, *axis)
            }
            Light::Directional { axis, half_angle } => {
                zonal::to_axis(&zonal::cone_normalized(bands, *half_angle), *axis)
            }
            Light::ClampedCosine { axis } => zonal::to_axis(&zonal::clamped_cosine(bands), *axis),
            Light::Sky { up, a, b } => {
                let mut z: Vec<f64> = zonal::clamped_cosine(bands).iter().map(|v| v * b).collect();
                if let Some(z0) = z.first_mut() {
                    *z0 += a * 2.0 * PI.sqrt();
                }
                zonal::to_axis(&z, *up)
            }
            Light::Green => {
                let c1 = zonal::to_axis(&zonal::ramp(bands, 5.0, 4.0), [0.0, 0.0, 1.0]);
                let c2 = zonal::to_axis(&zonal::ramp(bands, 4.0, 3.0), green_second_axis());
                c1.iter().zip(&c2).map(|(a, b)| a + b).collect()
            }
            Light::Environment(_) => return None,
        })
    }

    /// eq 9 over the table's samples. A delta light (directional with α = 0) has no Monte Carlo
    /// estimate: no sample ever lands in it.
    pub fn project_mc(&self, table: &ShTable) -> Result<Vec<f64>, String> {
        if let Light::Directional { half_angle, .. } = self
            && *half_angle <= 0.0
        {
            return Err("a directional light with zero angular radius is a delta: it has only a closed-form projection (give ALPHA_DEG > 0 for Monte Carlo)".into());
        }
        Ok(table.project(|s| self.eval(s.dir)))
    }

    /// Parses a CLI SPEC (module docs). Axes are normalised; angles are in degrees.
    pub fn parse(spec: &str) -> Result<Light, String> {
        let (kind, rest) = spec.split_once(':').unwrap_or((spec, ""));
        let nums = || -> Result<Vec<f64>, String> {
            if rest.trim().is_empty() {
                return Ok(vec![]);
            }
            rest.split(',')
                .map(|t| {
                    let v: f64 = t.trim().parse().map_err(|_| format!("light '{spec}': '{t}' is not a number"))?;
                    if v.is_finite() { Ok(v) } else { Err(format!("light '{spec}': '{t}' is not finite")) }
                })
                .collect()
        };
        let axis = |v: &[f64]| -> Result<[f64; 3], String> {
            basis::normalize([v[0], v[1], v[2]]).map_err(|e: DirectionError| format!("light '{spec}': {e}"))
        };
        let angle = |deg: f64| -> Result<f64, String> {
            if (0.0..=180.0).contains(&deg) {
                Ok(deg.to_radians())
            } else {
                Err(format!("light '{spec}': angle {deg}° is outside [0, 180]"))
            }
        };
        let want = |v: &[f64], lo: usize, hi: usize, form: &str| -> Result<(), String> {
            if v.len() < lo || v.len() > hi { Err(format!("light '{spec}': expected {form}")) } else { Ok(()) }
        };
        match kind {
            "directional" => {
                let v = nums()?;
                want(&v, 3, 4, "directional:X,Y,Z[,ALPHA_DEG]")?;
                Ok(Light::Directional { axis: axis(&v)?, half_angle: angle(*v.get(3).unwrap_or(&0.0))? })
            }
            "cone" => {
                let v = nums()?;
                want(&v, 4, 5, "cone:X,Y,Z,ALPHA_DEG[,RADIANCE]")?;
                Ok(Light::Cone { axis: axis(&v)?, half_angle: angle(v[3])?, radiance: *v.get(4).unwrap_or(&1.0) })
            }
            "cosine" => {
                let v = nums()?;
                want(&v, 3, 3, "cosine:X,Y,Z")?;
                Ok(Light::ClampedCosine { axis: axis(&v)? })
            }
            "sky" => {
                let v = nums()?;
                want(&v, 2, 5, "sky:A,B[,UX,UY,UZ]")?;
                let up = if v.len() == 5 {
                    axis(&v[2..])?
                } else if v.len() == 2 {
                    [0.0, 0.0, 1.0]
                } else {
                    return Err(format!("light '{spec}': expected sky:A,B[,UX,UY,UZ]"));
                };
                Ok(Light::Sky { up, a: v[0], b: v[1] })
            }
            "green" => {
                if !rest.is_empty() {
                    return Err(format!("light '{spec}': 'green' takes no parameters"));
                }
                Ok(Light::Green)
            }
            "env" => {
                if rest.is_empty() {
                    return Err(format!("light '{spec}': expected env:PATH"));
                }
                Ok(Light::Environment(EnvMap::load(Path::new(rest))?))
            }
            _ => Err(format!(
                "light '{spec}': unknown kind '{kind}' (expected directional, cone, cosine, sky, green or env)"
            )),
        }
    }
}

fn in_cone(axis: [f64; 3], half_angle: f64, s: [f64; 3]) -> bool {
    dot3(axis, s) >= libm::cos(half_angle)
}

/// 2π(1 − cos α), as 4π sin²(α/2) so small cones keep their digits.
pub fn cone_solid_angle(half_angle: f64) -> f64 {
    let h = libm::sin(half_angle / 2.0);
    4.0 * PI * h * h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_errors_name_the_problem() {
        assert!(Light::parse("cone:0,0,1").unwrap_err().contains("ALPHA_DEG"));
        assert!(Light::parse("cosine:0,0,0").unwrap_err().contains("zero length"));
        assert!(Light::parse("cone:0,0,1,200").unwrap_err().contains("outside"));
        assert!(Light::parse("blob").unwrap_err().contains("unknown kind"));
        assert!(Light::parse("sky:1,x").unwrap_err().contains("not a number"));
        assert!(Light::parse("env:/nonexistent/x.hdr").unwrap_err().contains("/nonexistent/x.hdr"));
        assert!(matches!(Light::parse("green"), Ok(Light::Green)));
    }
}
