//! The light of each frame (docs/paper.md §3.1 step 4): its direction (turned by the scene's
//! animation) and its SH coefficients, projected in closed form (the cone's zonal
//! coefficients turned to the direction), by Monte Carlo over the paper's 10,000 samples, or by
//! SH rotation of frame 0's coefficients.
//!
//! The cone is normalised to unit power (∫L = 1), so an unshadowed vertex facing the light gets
//! L·T → cos θ, and the shader's vertex colour is cos θ × diffuse × light colour.

use glam::DVec3;

use crate::scene::{LightProjection, LightSpec};
use crate::sh::lights::Light;
use crate::sh::rotate::{self, ShRotation};
use crate::sh::{SampleSet, ShTable, zonal};

pub struct LightSh {
    pub spec: LightSpec,
    pub bands: usize,
    table: Option<ShTable>,
    frame0: Vec<f64>,
    /// The environment's SH (sky, area lights, environment maps): static, added every frame.
    environment: Vec<f64>,
}

impl LightSh {
    pub fn new(spec: &LightSpec, bands: usize, seed: u64) -> LightSh {
        LightSh::with_environment(spec, &[], bands, seed)
    }

    /// With SH-only lights besides the directional one, projected once: in closed form where
    /// they have one, else by Monte Carlo over the paper's 10,000 samples (environment maps).
    pub fn with_environment(spec: &LightSpec, env: &[Light], bands: usize, seed: u64) -> LightSh {
        LightSh::with_samples(spec, env, bands, seed, crate::sh::PAPER_SAMPLES)
    }

    /// As [`LightSh::with_environment`] with `samples` Monte Carlo directions instead of the
    /// paper's 10,000 (the report's light-projection sweep).
    pub fn with_samples(spec: &LightSpec, env: &[Light], bands: usize, seed: u64, samples: usize) -> LightSh {
        let needs_table =
            spec.projection == LightProjection::MonteCarlo || env.iter().any(|e| e.closed_form(bands).is_none());
        let table = needs_table.then(|| ShTable::new(SampleSet::stratified(samples.max(1), seed), bands));
        let mut environment = vec![0.0; bands * bands];
        for e in env {
            let c = match e.closed_form(bands) {
                Some(c) => c,
                None => e
                    .project_mc(table.as_ref().expect("table for environment maps"))
                    .unwrap_or_else(|_| vec![0.0; bands * bands]),
            };
            environment.iter_mut().zip(&c).for_each(|(a, b)| *a += b);
        }
        let mut l = LightSh { spec: spec.clone(), bands, table, frame0: vec![], environment };
        l.frame0 = l.closed_form(0);
        l
    }

    /// The rotation of frame k (about the animation axis, right-handed).
    pub fn rotation(&self, frame: usize) -> [[f64; 3]; 3] {
        let a = &self.spec.animation;
        let axis = DVec3::from(a.axis).normalize_or(DVec3::Y);
        rotate::axis_angle(axis.to_array(), (a.degrees_per_frame * frame as f64).to_radians())
    }

    /// The unit direction towards the light in frame k.
    pub fn direction(&self, frame: usize) -> DVec3 {
        let d = DVec3::from(self.spec.direction).normalize();
        DVec3::from(rotate::mat_vec(&self.rotation(frame), d.to_array())).normalize()
    }

    fn closed_form(&self, frame: usize) -> Vec<f64> {
        zonal::to_axis(
            &zonal::cone_normalized(self.bands, self.spec.angle.to_radians()),
            self.direction(frame).to_array(),
        )
    }

    /// The light's SH coefficients in frame k: the directional light plus the environment.
    pub fn coefficients(&self, frame: usize) -> Vec<f64> {
        let mut c = self.directional(frame);
        c.iter_mut().zip(&self.environment).for_each(|(a, b)| *a += b);
        c
    }

    fn directional(&self, frame: usize) -> Vec<f64> {
        match self.spec.projection {
            LightProjection::ClosedForm => self.closed_form(frame),
            LightProjection::MonteCarlo => {
                let light = Light::Directional {
                    axis: self.direction(frame).to_array(),
                    half_angle: self.spec.angle.to_radians(),
                };
                light
                    .project_mc(self.table.as_ref().expect("table for Monte Carlo"))
                    .unwrap_or_else(|_| self.closed_form(frame))
            }
            LightProjection::Rotation => {
                if frame == 0 {
                    self.frame0.clone()
                } else {
                    ShRotation::new(self.bands, self.rotation(frame)).apply(&self.frame0)
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_three_projections_agree() {
        let spec = LightSpec { angle: 20.0, ..Default::default() };
        let cf = LightSh::new(&spec, 4, 1);
        let mc = LightSh::new(&LightSpec { projection: LightProjection::MonteCarlo, ..spec.clone() }, 4, 1);
        let rot = LightSh::new(&LightSpec { projection: LightProjection::Rotation, ..spec.clone() }, 4, 1);
        for frame in [0, 1, 7, 40] {
            let (a, b, c) = (cf.coefficients(frame), mc.coefficients(frame), rot.coefficients(frame));
            for i in 0..16 {
                assert!((a[i] - c[i]).abs() < 1e-12, "rotation, frame {frame}, i={i}");
                assert!((a[i] - b[i]).abs() < 0.03, "Monte Carlo, frame {frame}, i={i}: {} vs {}", a[i], b[i]);
            }
        }
    }
}
