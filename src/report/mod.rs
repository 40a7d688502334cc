//! Error against run time for every knob of the pipeline (`prtref report`, docs/report.md):
//! the transfer of eq 13-2 (samples N, hemi-cube resolution R, hemi-cube vs ray cast), the
//! band count B (the truncation of eq 13-1's sum), the per-frame light projection (eq 9's
//! Monte Carlo vs the closed form vs SH rotation), and what each costs in the final image.
//!
//! The reference is the ray-cast oracle with 10⁶ stratified samples, on a seeded subset of
//! the vertices (every vertex of a 25K-vertex mesh at 10⁶ rays each would take hours). Its
//! seed differs from the pipeline's, so its samples are independent of the ones under test.
//! Direct shading, for the band sweep, integrates V·cos·L without SH: the light's cone is
//! sampled directly (stratified in solid angle), each sample's visibility ray cast, and any
//! SH-only environment light is integrated over the 10⁶ reference directions.
//!
//! Everything measured here is deterministic except the wall times.

pub mod plot;

use crate::io::FramebufferImages;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use glam::DVec3;
use rand_core::Rng;
use rayon::prelude::*;

use crate::prt::transfer::Method;
use crate::prt::{self, bvh::Bvh, raycast, transfer};
use crate::render::frame::Renderer;
use crate::render::light::LightSh;
use crate::scene::{LightProjection, Scene, TransferKind};
use crate::sh::rotate::ShRotation;
use crate::sh::{SampleSet, ShTable, basis, zonal};

/// The reference and sweep sizes.
#[derive(Clone, Debug)]
pub struct Options {
    pub quick: bool,
    /// Vertices in the seeded subset the errors are measured on.
    pub vertices: usize,
    /// Samples of the ray-cast reference.
    pub ref_samples: usize,
    /// Stratified samples inside the light's cone for direct shading (a square).
    pub cone_samples: usize,
    pub samples: Vec<usize>,
    pub resolutions: Vec<usize>,
    /// Frames of the light-projection sweep (the scene's animation).
    pub frames: usize,
    /// Image size of the image-space comparison; None: the scene's.
    pub image: Option<(usize, usize)>,
    pub progress: bool,
}

impl Options {
    pub fn full() -> Options {
        Options {
            quick: false,
            vertices: 256,
            ref_samples: 1_000_000,
            cone_samples: 128 * 128,
            samples: vec![100, 400, 1_600, 10_000, 40_000],
            resolutions: vec![16, 32, 64, 128, 256],
            frames: 12,
            image: None,
            progress: true,
        }
    }

    /// Under a minute on the car: transfer only on the subset (whole-mesh times estimated),
    /// image space only for the light projections.
    pub fn quick() -> Options {
        Options {
            quick: true,
            vertices: 32,
            ref_samples: 1_000_000,
            cone_samples: 64 * 64,
            samples: vec![100, 400, 1_600, 10_000],
            resolutions: vec![16, 32, 64],
            frames: 4,
            image: None,
            progress: true,
        }
    }
}

/// Bands of the reference transfer (the band sweep's maximum).
pub const REF_BANDS: usize = 8;
const SUBSET_SEED: u64 = 0x5245_504f_5254; // "REPORT"
const REF_SEED: u64 = 0x4f52_4143_4c45; // "ORACLE"

/// The vertices the errors are measured on: (object, vertex) of shadowed-transfer objects.
pub struct Subset {
    pub ids: Vec<(usize, usize)>,
    pub positions: Vec<[f64; 3]>,
    pub normals: Vec<[f64; 3]>,
    /// Vertices of all shadowed-transfer objects together.
    pub total: usize,
}

/// `m` distinct vertices drawn by a seeded partial Fisher–Yates shuffle, in mesh order.
pub fn subset(scene: &Scene, m: usize) -> Result<Subset, String> {
    let all: Vec<(usize, usize)> = scene
        .objects
        .iter()
        .enumerate()
        .filter(|(_, o)| o.transfer == TransferKind::Shadowed)
        .flat_map(|(i, o)| (0..o.mesh.positions.len()).map(move |v| (i, v)))
        .collect();
    if all.is_empty() {
        return Err(format!("{}: no object has transfer = \"shadowed\"; nothing to report on", scene.path.display()));
    }
    let mut ids = all.clone();
    let m = m.clamp(1, all.len());
    let mut rng = rand_pcg::Pcg64::new(SUBSET_SEED as u128, 0x0a02_bdbf_7bb3_c0a7_u128);
    for k in 0..m {
        let r = ((rng.next_u64() as u128 * (ids.len() - k) as u128) >> 64) as usize;
        ids.swap(k, k + r);
    }
    ids.truncate(m);
    ids.sort_unstable();
    let positions = ids.iter().map(|&(o, v)| scene.objects[o].mesh.positions[v]).collect();
    let normals = ids.iter().map(|&(o, v)| scene.objects[o].mesh.normals[v]).collect();
    Ok(Subset { ids, positions, normals, total: all.len() })
}

/// The oracle on the subset: transfer at [`REF_BANDS`] bands and direct shading.
pub struct Reference {
    pub samples: usize,
    pub cone_samples: usize,
    /// REF_BANDS² per vertex.
    pub q: Vec<f64>,
    /// ∫ V cos L for the frame-0 light (cone + environment), per vertex.
    pub direct: Vec<f64>,
    pub seconds: f64,
}

/// An orthonormal (t, b) completing the unit `a`.
fn frame_of(a: DVec3) -> (DVec3, DVec3) {
    let helper = if a.x.abs() < 0.9 { DVec3::X } else { DVec3::Y };
    let t = a.cross(helper).normalize();
    (t, a.cross(t))
}

/// Stratified directions uniform in solid angle inside the cone of half-angle α about `axis`.
pub fn cone_directions(axis: DVec3, alpha: f64, n: usize, seed: u64) -> Vec<DVec3> {
    let k = crate::sh::sampling::isqrt(n).max(1);
    let (t, b) = frame_of(axis);
    let mut rng = rand_pcg::Pcg64::new(seed as u128 ^ (0x636f_6e65_u128 << 64), 0x0a02_bdbf_7bb3_c0a7_u128);
    let mut unit = || (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
    let one_minus_cos = 2.0 * libm::sin(alpha / 2.0).powi(2);
    let mut out = Vec::with_capacity(k * k);
    for j in 0..k {
        for i in 0..k {
            let (u, v) = ((i as f64 + unit()) / k as f64, (j as f64 + unit()) / k as f64);
            let c = 1.0 - u * one_minus_cos;
            let s = libm::sqrt((1.0 - c * c).max(0.0));
            let phi = 2.0 * std::f64::consts::PI * v;
            out.push(t * (s * libm::cos(phi)) + b * (s * libm::sin(phi)) + axis * c);
        }
    }
    out
}

/// Computes the reference: parallel over vertices within blocks of samples, each vertex's sums
/// in sample order, so the result does not depend on the thread count.
pub fn reference(scene: &Scene, bvh: &Bvh, sub: &Subset, opts: &Options) -> Reference {
    let t0 = Instant::now();
    let n2 = REF_BANDS * REF_BANDS;
    let m = sub.positions.len();
    let eps = scene.settings.epsilon * scene.diagonal();
    let tmin = eps * prt::hemicube::NEAR_OVER_EPS;
    let set = SampleSet::stratified(opts.ref_samples, REF_SEED);
    let w = set.weight();
    let mut q = vec![0.0; m * n2];
    let mut env = vec![0.0; m];
    const BLOCK: usize = 8192;
    for block in set.samples.chunks(BLOCK) {
        let mut y = vec![0.0; block.len() * n2];
        y.par_chunks_mut(n2).zip(block.par_iter()).for_each(|(row, s)| basis::eval_unit(REF_BANDS, s.dir, row));
        let lenv: Vec<f64> =
            block.iter().map(|s| scene.environment.iter().map(|l| l.eval(s.dir)).sum::<f64>()).collect();
        q.par_chunks_mut(n2).zip(env.par_iter_mut()).enumerate().for_each(|(v, (qv, ev))| {
            let n = DVec3::from(sub.normals[v]);
            let eye = DVec3::from(sub.positions[v]) + n * eps;
            let mut stack = Vec::new();
            for (k, s) in block.iter().enumerate() {
                let d = DVec3::from(s.dir);
                let c = d.dot(n);
                if c <= 0.0 || raycast::occluded(bvh, &raycast::Ray::new(eye, d), tmin, &mut stack) {
                    continue;
                }
                for (a, b) in qv.iter_mut().zip(&y[k * n2..(k + 1) * n2]) {
                    *a += c * b;
                }
                *ev += c * lenv[k];
            }
        });
    }
    q.iter_mut().for_each(|c| *c *= w);
    // The cone of the directional light, normalised to unit power: E = mean of V·cos over it.
    let light = LightSh::new(&scene.light, 1, scene.settings.seed);
    let dirs = cone_directions(light.direction(0), scene.light.angle.to_radians(), opts.cone_samples, REF_SEED);
    let direct: Vec<f64> = (0..m)
        .into_par_iter()
        .map(|v| {
            let n = DVec3::from(sub.normals[v]);
            let eye = DVec3::from(sub.positions[v]) + n * eps;
            let mut stack = Vec::new();
            let mut sum = 0.0;
            for d in &dirs {
                let c = d.dot(n);
                if c > 0.0 && !raycast::occluded(bvh, &raycast::Ray::new(eye, *d), tmin, &mut stack) {
                    sum += c;
                }
            }
            sum / dirs.len() as f64 + env[v] * w
        })
        .collect();
    Reference { samples: opts.ref_samples, cone_samples: dirs.len(), q, direct, seconds: t0.elapsed().as_secs_f64() }
}

/// Errors of per-vertex transfer (bands² each) against the reference's first bands².
#[derive(Clone, Copy, Debug, Default)]
pub struct CoeffError {
    /// √(mean over vertices of |q − q_ref|²).
    pub rms: f64,
    /// |q − q_ref| / |q_ref| over all vertices' coefficients together.
    pub rel_l2: f64,
    /// Irradiance E = L·q under the frame-0 light: √Σ(E − E_ref)² / √Σ E_ref².
    pub irr_rms: f64,
    /// max |E − E_ref| / max |E_ref|.
    pub irr_max: f64,
}

pub fn coeff_error(q: &[f64], reference: &Reference, bands: usize, light: &[f64]) -> CoeffError {
    let (n2, r2) = (bands * bands, REF_BANDS * REF_BANDS);
    let m = q.len() / n2;
    let (mut d2, mut r2sum, mut e2, mut er2, mut emax, mut ermax) = (0.0, 0.0, 0.0, 0.0, 0.0f64, 0.0f64);
    for v in 0..m {
        let (a, b) = (&q[v * n2..(v + 1) * n2], &reference.q[v * r2..v * r2 + n2]);
        for (x, y) in a.iter().zip(b) {
            d2 += (x - y) * (x - y);
            r2sum += y * y;
        }
        let (e, er) = (crate::sh::dot(a, light), crate::sh::dot(b, light));
        e2 += (e - er) * (e - er);
        er2 += er * er;
        emax = emax.max((e - er).abs());
        ermax = ermax.max(er.abs());
    }
    let div = |a: f64, b: f64| if b > 0.0 { a / b } else { a };
    CoeffError {
        rms: (d2 / m.max(1) as f64).sqrt(),
        rel_l2: div(d2.sqrt(), r2sum.sqrt()),
        irr_rms: div(e2.sqrt(), er2.sqrt()),
        irr_max: div(emax, ermax),
    }
}

/// The image metrics of one frame against the reference configuration's frame.
#[derive(Clone, Copy, Debug)]
pub struct ImageError {
    pub rmse: f64,
    pub psnr: f64,
    /// Largest per-pixel error, in 8-bit levels.
    pub max: f64,
    /// Pixels off by more than one level.
    pub over_1: usize,
}

pub fn image_error(a: &image::RgbaImage, b: &image::RgbaImage) -> ImageError {
    let im = crate::compare::Images::from_rgba8(a.clone(), b.clone());
    let r = crate::compare::compare(&im, 1.0, None);
    ImageError { rmse: r.rmse, psnr: r.psnr, max: r.max_error, over_1: r.over_1 }
}

/// Which points are on the Pareto front of (time, error): no other point is at least as good
/// in both and better in one.
pub fn pareto(points: &[(f64, f64)]) -> Vec<bool> {
    points.iter().map(|&(t, e)| !points.iter().any(|&(t2, e2)| t2 <= t && e2 <= e && (t2 < t || e2 < e))).collect()
}

/// Least-squares slope of log y against log x.
pub fn log_slope(points: &[(f64, f64)]) -> Option<f64> {
    let p: Vec<(f64, f64)> =
        points.iter().filter(|p| p.0 > 0.0 && p.1 > 0.0).map(|p| (p.0.log10(), p.1.log10())).collect();
    if p.len() < 2 {
        return None;
    }
    let n = p.len() as f64;
    let (mx, my) = (p.iter().map(|a| a.0).sum::<f64>() / n, p.iter().map(|a| a.1).sum::<f64>() / n);
    let sxx: f64 = p.iter().map(|a| (a.0 - mx).powi(2)).sum();
    let sxy: f64 = p.iter().map(|a| (a.0 - mx) * (a.1 - my)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

/// A table cell: text, a number, or a Pareto mark.
#[derive(Clone, Debug)]
pub enum Cell {
    T(String),
    F(f64),
    I(u64),
    Front(bool),
}

impl Cell {
    fn md(&self) -> String {
        match self {
            Cell::T(s) => s.clone(),
            Cell::F(x) => fmt3(*x),
            Cell::I(x) => x.to_string(),
            Cell::Front(b) => {
                if *b {
                    "★".into()
                } else {
                    String::new()
                }
            }
        }
    }

    fn csv(&self) -> String {
        match self {
            Cell::T(s) => {
                if s.contains([',', '"']) {
                    format!("\"{}\"", s.replace('"', "\"\""))
                } else {
                    s.clone()
                }
            }
            Cell::F(x) => format!("{x:e}"),
            Cell::I(x) => x.to_string(),
            Cell::Front(b) => (*b as u8).to_string(),
        }
    }
}

/// Three significant digits, plain for moderate magnitudes.
pub fn fmt3(x: f64) -> String {
    if !x.is_finite() {
        return if x.is_nan() {
            "–".into()
        } else if x > 0.0 {
            "∞".into()
        } else {
            "−∞".into()
        };
    }
    let a = x.abs();
    if a == 0.0 {
        "0".into()
    } else if (0.01..10_000.0).contains(&a) {
        let digits = (2 - a.log10().floor() as i32).max(0) as usize;
        format!("{x:.digits$}")
    } else {
        format!("{x:.2e}")
    }
}

#[derive(Clone, Debug)]
pub struct Table {
    pub name: &'static str,
    pub headers: Vec<&'static str>,
    pub rows: Vec<Vec<Cell>>,
}

impl Table {
    pub fn markdown(&self) -> String {
        let mut s = format!("| {} |\n|", self.headers.join(" | "));
        for _ in &self.headers {
            s.push_str("---|");
        }
        s.push('\n');
        for r in &self.rows {
            let _ = writeln!(s, "| {} |", r.iter().map(Cell::md).collect::<Vec<_>>().join(" | "));
        }
        s
    }

    pub fn csv(&self) -> String {
        let mut s = self.headers.join(",") + "\n";
        for r in &self.rows {
            s += &(r.iter().map(Cell::csv).collect::<Vec<_>>().join(",") + "\n");
        }
        s
    }
}

/// One transfer configuration's measurements.
#[derive(Clone, Debug)]
pub struct TransferRow {
    pub method: Method,
    pub samples: usize,
    /// Wall seconds for the whole mesh (measured, or per-vertex × vertices when `estimated`).
    pub whole_s: f64,
    pub per_vertex_us: f64,
    pub estimated: bool,
    pub error: CoeffError,
    pub image: Option<ImageError>,
    pub front: bool,
}

impl TransferRow {
    pub fn label(&self) -> String {
        match self.method {
            Method::Hemicube { res } => format!("hemi-cube R={res} N={}", self.samples),
            m => format!("{} N={}", m.name(), self.samples),
        }
    }
}

#[derive(Clone, Debug)]
pub struct ConvergenceRow {
    pub sampler: &'static str,
    pub samples: usize,
    pub per_vertex_us: f64,
    pub error: CoeffError,
}

#[derive(Clone, Debug)]
pub struct BandRow {
    pub bands: usize,
    /// |L − L_B| / |L| of the directional light's cone.
    pub light_trunc: f64,
    /// Shading from the reference transfer truncated to B bands vs direct: relative RMS, max.
    pub shade_rms: f64,
    pub shade_max: f64,
    /// The pipeline at B bands (hemi-cube, the scene's N and R) vs direct.
    pub pipeline_rms: f64,
    pub per_vertex_us: f64,
    pub whole_s: f64,
    pub front: bool,
}

#[derive(Clone, Debug)]
pub struct LightRow {
    pub label: String,
    /// Median seconds per frame.
    pub per_frame_s: f64,
    /// One-off seconds (the Monte Carlo table).
    pub setup_s: f64,
    /// Max over frames of |c − c_closed| / |c_closed|.
    pub coeff_err: f64,
    /// Irradiance over the subset (reference transfer), relative RMS, max over frames.
    pub irr_err: f64,
    pub image: Option<ImageError>,
    pub front: bool,
}

pub struct Report {
    pub scene: PathBuf,
    pub quick: bool,
    pub bands: usize,
    pub subset: usize,
    pub total_vertices: usize,
    pub reference: Reference,
    pub bvh_s: f64,
    pub image_size: Option<(usize, usize)>,
    pub image_reference: Option<String>,
    pub transfer: Vec<TransferRow>,
    pub convergence: Vec<ConvergenceRow>,
    pub slopes: Vec<(&'static str, Option<f64>)>,
    pub bands_rows: Vec<BandRow>,
    pub light: Vec<LightRow>,
    pub light_frames: usize,
    pub light_degrees: f64,
    /// The light cone's half-angle, degrees.
    pub light_angle: f64,
    /// The scene's N and R: the N sweep runs at R, the R sweep at N.
    pub base_samples: usize,
    pub base_res: usize,
    pub notes: Vec<String>,
    pub total_s: f64,
}

fn say(opts: &Options, s: &str) {
    if opts.progress {
        eprintln!("[report] {s}");
    }
}

fn extract(transfer: &[Option<Vec<f32>>], sub: &Subset, n2: usize) -> Vec<f64> {
    let mut q = Vec::with_capacity(sub.ids.len() * n2);
    for &(o, v) in &sub.ids {
        let c = transfer[o].as_ref().expect("shadowed objects have transfer");
        q.extend(c[v * n2..(v + 1) * n2].iter().map(|&x| x as f64));
    }
    q
}

fn median_time(mut f: impl FnMut()) -> f64 {
    let mut times = vec![];
    let start = Instant::now();
    while times.len() < 5 || (start.elapsed().as_secs_f64() < 0.05 && times.len() < 10_000) {
        let t = Instant::now();
        f();
        times.push(t.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    times[times.len() / 2]
}

/// Transfer of the subset's vertices with `table` and `method`, and the wall seconds per vertex.
fn subset_transfer(
    scene: &Scene,
    bvh: &Bvh,
    sub: &Subset,
    table: &ShTable,
    method: Method,
) -> Result<(Vec<f64>, f64), String> {
    let eps = scene.settings.epsilon * scene.diagonal();
    let inp = transfer::TransferInput { table, bvh, method, eps, far: 2.0 * scene.diagonal(), cull: true };
    let t = Instant::now();
    let q = transfer::compute(&inp, &sub.positions, &sub.normals, &transfer::TransferStats::default(), &|| {})?;
    Ok((q, t.elapsed().as_secs_f64() / sub.ids.len() as f64))
}

/// Runs every sweep. `image` size and whole-mesh runs as `opts` says.
pub fn run(scene: &Scene, opts: &Options, cache: &Path) -> Result<Report, String> {
    let t_all = Instant::now();
    let bands = scene.settings.bands;
    let n2 = bands * bands;
    let sub = subset(scene, opts.vertices)?;
    let t = Instant::now();
    let bvh = prt::bvh_of(&scene.prt_objects());
    let bvh_s = t.elapsed().as_secs_f64();
    let mut notes = vec![];
    say(
        opts,
        &format!("reference: ray cast, {} samples, {} of {} vertices", opts.ref_samples, sub.ids.len(), sub.total),
    );
    let reference = reference(scene, &bvh, &sub, opts);
    say(opts, &format!("reference done in {:.1} s", reference.seconds));
    let light0 =
        LightSh::with_environment(&scene.light, &scene.environment, bands, scene.settings.seed).coefficients(0);
    let can_render = bands <= 4;
    if !can_render {
        notes.push(format!("the renderer takes at most 4 bands; the scene has {bands}, so no image-space comparison"));
    }
    let (iw, ih) = opts.image.unwrap_or((scene.image.width, scene.image.height));

    // Transfer: the N sweep at the scene's R, the R sweep at the scene's N, ray cast.
    let (base_n, base_r) = (scene.settings.samples, scene.settings.hemicube_res);
    let mut configs: Vec<(Method, usize)> = vec![];
    let mut push = |c: (Method, usize)| {
        if !configs.contains(&c) {
            configs.push(c)
        }
    };
    for &n in &opts.samples {
        push((Method::Hemicube { res: base_r }, n));
    }
    for &r in &opts.resolutions {
        push((Method::Hemicube { res: r }, base_n));
    }
    let max_n = opts.samples.iter().copied().max().unwrap_or(base_n).max(base_n);
    push((Method::Raycast, base_n));
    if !opts.quick {
        push((Method::Raycast, max_n));
    }
    let mut rows = vec![];
    let mut images: Vec<Option<image::RgbaImage>> = vec![];
    let mut base_transfer: Option<Vec<Option<Vec<f32>>>> = None;
    for &(method, n) in &configs {
        let table = ShTable::new(SampleSet::stratified(n, scene.settings.seed), bands);
        let (q, whole_s, per_vertex_us, img) = if opts.quick {
            let (q, pv) = subset_transfer(scene, &bvh, &sub, &table, method)?;
            (q, pv * sub.total as f64, pv * 1e6, None)
        } else {
            let popts =
                prt::Options { samples: n, bands, seed: scene.settings.seed, method, epsilon: scene.settings.epsilon };
            let (res, times, _) = prt::precompute(&scene.prt_objects(), &popts, &|| {})?;
            let mut tr: Vec<Option<Vec<f32>>> = vec![None; scene.objects.len()];
            for r in res {
                tr[r.object] = Some(r.file.coeffs);
            }
            let whole = times.table + times.transfer;
            let q = extract(&tr, &sub, n2);
            let img = if can_render { Some(Renderer::new(scene, &tr, iw, ih)?.render(0).0.to_image()) } else { None };
            if method == (Method::Hemicube { res: base_r }) && n == base_n {
                base_transfer = Some(tr);
            }
            (q, whole, times.transfer / sub.total as f64 * 1e6, img)
        };
        let error = coeff_error(&q, &reference, bands, &light0);
        let row = TransferRow {
            method,
            samples: n,
            whole_s,
            per_vertex_us,
            estimated: opts.quick,
            error,
            image: None,
            front: false,
        };
        say(opts, &format!("transfer {}: {:.2} s, rel L2 {:.3e}", row.label(), whole_s, error.rel_l2));
        rows.push(row);
        images.push(img);
    }
    let image_reference = if !opts.quick && can_render {
        let k = rows.iter().position(|r| r.method == Method::Raycast && r.samples == max_n).expect("pushed above");
        let refimg = images[k].clone().expect("rendered");
        for (r, img) in rows.iter_mut().zip(&images) {
            r.image = img.as_ref().map(|i| image_error(i, &refimg));
        }
        Some(format!("ray cast N={max_n} (whole mesh), frame 0 at {iw}×{ih}"))
    } else {
        None
    };
    let front = pareto(&rows.iter().map(|r| (r.whole_s, r.error.rel_l2)).collect::<Vec<_>>());
    rows.iter_mut().zip(front).for_each(|(r, f)| r.front = f);

    // Convergence in N with exact (ray-cast) visibility: stratified vs plain random samples.
    let mut convergence = vec![];
    let mut conv_n = opts.samples.clone();
    conv_n.sort_unstable();
    for sampler in ["stratified", "random"] {
        for &n in &conv_n {
            let set = if sampler == "stratified" {
                SampleSet::stratified(n, scene.settings.seed)
            } else {
                SampleSet::uniform_random(n, scene.settings.seed)
            };
            let table = ShTable::new(set, bands);
            let (q, pv) = subset_transfer(scene, &bvh, &sub, &table, Method::Raycast)?;
            let pv = pv * 1e6;
            convergence.push(ConvergenceRow {
                sampler,
                samples: n,
                per_vertex_us: pv,
                error: coeff_error(&q, &reference, bands, &light0),
            });
        }
    }
    let slopes = ["stratified", "random"]
        .into_iter()
        .map(|s| {
            let p: Vec<(f64, f64)> =
                convergence.iter().filter(|r| r.sampler == s).map(|r| (r.samples as f64, r.error.rms)).collect();
            (s, log_slope(&p))
        })
        .collect();
    say(opts, "convergence done");

    // Bands 1..=8: truncation of the light and of the shading, and the pipeline at B bands.
    let alpha = scene.light.angle.to_radians();
    let zon = zonal::cone_normalized(REF_BANDS, alpha);
    let omega = crate::sh::lights::cone_solid_angle(alpha);
    let light8 =
        LightSh::with_environment(&scene.light, &scene.environment, REF_BANDS, scene.settings.seed).coefficients(0);
    let r2 = REF_BANDS * REF_BANDS;
    let direct_rms = (reference.direct.iter().map(|e| e * e).sum::<f64>() / reference.direct.len() as f64).sqrt();
    let direct_max = reference.direct.iter().fold(0.0f64, |a, e| a.max(e.abs()));
    let mut bands_rows = vec![];
    for b in 1..=REF_BANDS {
        let b2 = b * b;
        let kept: f64 = zon[..b].iter().map(|z| z * z).sum();
        let light_trunc = (1.0 - omega * kept).max(0.0).sqrt();
        let shade = |q: &[f64], stride: usize| -> (f64, f64) {
            let (mut s2, mut mx) = (0.0, 0.0f64);
            for (v, d) in reference.direct.iter().enumerate() {
                let e = crate::sh::dot(&q[v * stride..v * stride + b2], &light8[..b2]);
                s2 += (e - d) * (e - d);
                mx = mx.max((e - d).abs());
            }
            let rms = (s2 / reference.direct.len() as f64).sqrt();
            (rms / direct_rms.max(f64::MIN_POSITIVE), mx / direct_max.max(f64::MIN_POSITIVE))
        };
        let (shade_rms, shade_max) = shade(&reference.q, r2);
        let table = ShTable::new(SampleSet::stratified(base_n, scene.settings.seed), b);
        let (q, pv) = subset_transfer(scene, &bvh, &sub, &table, Method::Hemicube { res: base_r })?;
        let (pipeline_rms, _) = shade(&q, b2);
        bands_rows.push(BandRow {
            bands: b,
            light_trunc,
            shade_rms,
            shade_max,
            pipeline_rms,
            per_vertex_us: pv * 1e6,
            whole_s: pv * sub.total as f64,
            front: false,
        });
    }
    let front = pareto(&bands_rows.iter().map(|r| (r.whole_s, r.pipeline_rms)).collect::<Vec<_>>());
    bands_rows.iter_mut().zip(front).for_each(|(r, f)| r.front = f);
    say(opts, "bands done");

    // Light projection over the scene's animation.
    let mut anim = scene.light.clone();
    if anim.animation.degrees_per_frame == 0.0 {
        anim.animation.degrees_per_frame = 15.0;
        notes.push("the scene's light does not move; the light sweep turns it 15° per frame".into());
    }
    let frames = opts.frames.max(2);
    let closed = LightSh::with_environment(
        &with_projection(&anim, LightProjection::ClosedForm),
        &[],
        bands,
        scene.settings.seed,
    );
    let cf: Vec<Vec<f64>> = (0..frames).map(|f| closed.coefficients(f)).collect();
    let mut light_rows = vec![];
    let irr_of = |c: &[f64]| -> Vec<f64> {
        (0..sub.ids.len()).map(|v| crate::sh::dot(&reference.q[v * r2..v * r2 + n2], c)).collect()
    };
    let cf_irr: Vec<Vec<f64>> = cf.iter().map(|c| irr_of(c)).collect();
    let rel = |a: &[f64], b: &[f64]| -> f64 {
        let d: f64 = a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum();
        let r: f64 = b.iter().map(|y| y * y).sum();
        if r > 0.0 { (d / r).sqrt() } else { d.sqrt() }
    };
    let eval_method = |label: String, proj: LightProjection, n: usize, light_rows: &mut Vec<LightRow>| {
        let t = Instant::now();
        let sh = LightSh::with_samples(&with_projection(&anim, proj), &[], bands, scene.settings.seed, n);
        let setup_s = t.elapsed().as_secs_f64();
        let (mut ce, mut ie) = (0.0f64, 0.0f64);
        for f in 0..frames {
            let c = sh.coefficients(f);
            ce = ce.max(rel(&c, &cf[f]));
            ie = ie.max(rel(&irr_of(&c), &cf_irr[f]));
        }
        let last = frames - 1;
        let per_frame_s = match proj {
            LightProjection::Rotation => {
                let f0 = sh.coefficients(0);
                let rot = sh.rotation(last);
                median_time(|| {
                    std::hint::black_box(ShRotation::new(bands, rot).apply(&f0));
                })
            }
            _ => median_time(|| {
                std::hint::black_box(sh.coefficients(last));
            }),
        };
        light_rows.push(LightRow {
            label,
            per_frame_s,
            setup_s,
            coeff_err: ce,
            irr_err: ie,
            image: None,
            front: false,
        });
    };
    eval_method("closed form".into(), LightProjection::ClosedForm, 1, &mut light_rows);
    for &n in &opts.samples {
        eval_method(format!("Monte Carlo N={n}"), LightProjection::MonteCarlo, n, &mut light_rows);
    }
    eval_method("SH rotation of frame 0".into(), LightProjection::Rotation, 1, &mut light_rows);
    if can_render {
        let tr = match base_transfer {
            Some(t) => t,
            None => {
                let (t, line) = crate::render::load_or_precompute(scene, cache)?;
                notes.push(format!("light images use the scene's cached transfer ({line})"));
                t
            }
        };
        let mut r = Renderer::new(scene, &tr, iw, ih)?;
        let mut imgs = vec![];
        let specs: Vec<(LightProjection, usize)> = std::iter::once((LightProjection::ClosedForm, 1))
            .chain(opts.samples.iter().map(|&n| (LightProjection::MonteCarlo, n)))
            .chain(std::iter::once((LightProjection::Rotation, 1)))
            .collect();
        for (proj, n) in specs {
            r.light =
                LightSh::with_samples(&with_projection(&anim, proj), &scene.environment, bands, scene.settings.seed, n);
            imgs.push(r.render(frames - 1).0.to_image());
        }
        for (row, img) in light_rows.iter_mut().zip(&imgs) {
            row.image = Some(image_error(img, &imgs[0]));
        }
    }
    let front = pareto(&light_rows.iter().map(|r| (r.per_frame_s, r.coeff_err)).collect::<Vec<_>>());
    light_rows.iter_mut().zip(front).for_each(|(r, f)| r.front = f);
    say(opts, "light projection done");

    Ok(Report {
        scene: scene.path.clone(),
        quick: opts.quick,
        bands,
        subset: sub.ids.len(),
        total_vertices: sub.total,
        reference,
        bvh_s,
        image_size: can_render.then_some((iw, ih)),
        image_reference,
        transfer: rows,
        convergence,
        slopes,
        bands_rows,
        light: light_rows,
        light_frames: frames,
        light_degrees: anim.animation.degrees_per_frame,
        light_angle: scene.light.angle,
        base_samples: base_n,
        base_res: base_r,
        notes,
        total_s: t_all.elapsed().as_secs_f64(),
    })
}

fn with_projection(spec: &crate::scene::LightSpec, p: LightProjection) -> crate::scene::LightSpec {
    crate::scene::LightSpec { projection: p, ..spec.clone() }
}

impl Report {
    pub fn tables(&self) -> Vec<Table> {
        // The image metrics and the front mark close the transfer and light tables alike.
        const IMAGE_HEADERS: [&str; 5] = ["image RMSE", "PSNR dB", "max levels", "pixels > 1/255", "front"];
        let img_cells = |i: &Option<ImageError>| -> Vec<Cell> {
            match i {
                Some(e) => vec![Cell::F(e.rmse), Cell::F(e.psnr), Cell::F(e.max), Cell::I(e.over_1 as u64)],
                None => vec![Cell::T("–".into()); 4],
            }
        };
        let transfer = Table {
            name: "transfer",
            headers: vec![
                "configuration",
                "visibility",
                "N",
                "R",
                "whole mesh s",
                "µs/vertex",
                "coeff RMS",
                "coeff rel L2",
                "irradiance rel RMS",
                "irradiance rel max",
            ]
            .into_iter()
            .chain(IMAGE_HEADERS)
            .collect(),
            rows: self
                .transfer
                .iter()
                .map(|r| {
                    let mut v = vec![
                        Cell::T(r.label()),
                        Cell::T(r.method.name().into()),
                        Cell::I(r.samples as u64),
                        match r.method {
                            Method::Hemicube { res } => Cell::I(res as u64),
                            _ => Cell::T("–".into()),
                        },
                        Cell::F(r.whole_s),
                        Cell::F(r.per_vertex_us),
                        Cell::F(r.error.rms),
                        Cell::F(r.error.rel_l2),
                        Cell::F(r.error.irr_rms),
                        Cell::F(r.error.irr_max),
                    ];
                    v.extend(img_cells(&r.image));
                    v.push(Cell::Front(r.front));
                    v
                })
                .collect(),
        };
        let convergence = Table {
            name: "convergence",
            headers: vec!["sampler", "N", "µs/vertex", "coeff RMS", "coeff rel L2", "irradiance rel RMS"],
            rows: self
                .convergence
                .iter()
                .map(|r| {
                    vec![
                        Cell::T(r.sampler.into()),
                        Cell::I(r.samples as u64),
                        Cell::F(r.per_vertex_us),
                        Cell::F(r.error.rms),
                        Cell::F(r.error.rel_l2),
                        Cell::F(r.error.irr_rms),
                    ]
                })
                .collect(),
        };
        let bands = Table {
            name: "bands",
            headers: vec![
                "B",
                "coefficients",
                "light truncation rel L2",
                "shading rel RMS (reference transfer)",
                "shading rel max",
                "shading rel RMS (pipeline)",
                "µs/vertex",
                "whole mesh s (est.)",
                "front",
            ],
            rows: self
                .bands_rows
                .iter()
                .map(|r| {
                    vec![
                        Cell::I(r.bands as u64),
                        Cell::I((r.bands * r.bands) as u64),
                        Cell::F(r.light_trunc),
                        Cell::F(r.shade_rms),
                        Cell::F(r.shade_max),
                        Cell::F(r.pipeline_rms),
                        Cell::F(r.per_vertex_us),
                        Cell::F(r.whole_s),
                        Cell::Front(r.front),
                    ]
                })
                .collect(),
        };
        let light = Table {
            name: "light",
            headers: vec!["projection", "µs/frame", "setup ms", "coeff rel L2 (max over frames)", "irradiance rel RMS"]
                .into_iter()
                .chain(IMAGE_HEADERS)
                .collect(),
            rows: self
                .light
                .iter()
                .map(|r| {
                    let mut v = vec![
                        Cell::T(r.label.clone()),
                        Cell::F(r.per_frame_s * 1e6),
                        Cell::F(r.setup_s * 1e3),
                        Cell::F(r.coeff_err),
                        Cell::F(r.irr_err),
                    ];
                    v.extend(img_cells(&r.image));
                    v.push(Cell::Front(r.front));
                    v
                })
                .collect(),
        };
        vec![transfer, convergence, bands, light]
    }

    pub fn plots(&self) -> Vec<(&'static str, plot::Plot)> {
        use plot::{PALETTE, Plot, RefSlope, Series};
        let (base_n, base_r) = (self.base_samples, self.base_res);
        let mut n_series = Series { name: format!("hemi-cube N sweep (R={base_r})"), rgb: PALETTE[0], points: vec![] };
        let mut r_series = Series { name: format!("hemi-cube R sweep (N={base_n})"), rgb: PALETTE[1], points: vec![] };
        let mut ray = Series { name: "ray cast".into(), rgb: PALETTE[2], points: vec![] };
        let mut rows: Vec<&TransferRow> = self.transfer.iter().collect();
        rows.sort_by_key(|r| r.samples);
        for r in &rows {
            let p = (r.whole_s, r.error.rel_l2);
            match r.method {
                Method::Hemicube { res } if res == base_r => n_series.points.push(p),
                Method::Raycast => ray.points.push(p),
                _ => {}
            }
        }
        rows.sort_by_key(|r| match r.method {
            Method::Hemicube { res } => res,
            _ => 0,
        });
        for r in &rows {
            if matches!(r.method, Method::Hemicube { .. }) && r.samples == base_n {
                r_series.points.push((r.whole_s, r.error.rel_l2));
            }
        }
        let front: Vec<(f64, f64)> =
            self.transfer.iter().filter(|r| r.front).map(|r| (r.whole_s, r.error.rel_l2)).collect();
        let time_label =
            if self.quick { "whole-mesh seconds (estimated from the subset)" } else { "whole-mesh seconds" };
        let transfer = Plot {
            title: "Transfer: coefficient error vs time".into(),
            x_label: time_label.into(),
            y_label: "relative L2 error of the transfer vectors vs the 1e6-ray reference".into(),
            series: vec![n_series, r_series, ray],
            front,
            refs: vec![],
        };
        let mut conv_series = vec![];
        for (k, (s, slope)) in self.slopes.iter().enumerate() {
            let pts: Vec<(f64, f64)> =
                self.convergence.iter().filter(|r| r.sampler == *s).map(|r| (r.samples as f64, r.error.rms)).collect();
            let name = match slope {
                Some(k) => format!("{s} (ray cast), slope {k:.2}"),
                None => format!("{s} (ray cast)"),
            };
            conv_series.push(Series { name, rgb: PALETTE[k], points: pts });
        }
        let anchor = conv_series.first().and_then(|s| s.points.first().copied()).unwrap_or((1.0, 1.0));
        let convergence = Plot {
            title: "Monte Carlo convergence of the transfer".into(),
            x_label: "samples N".into(),
            y_label: "RMS coefficient error over the subset".into(),
            series: conv_series,
            front: vec![],
            refs: [-0.5, -0.75, -1.0].iter().map(|&k| RefSlope { label: format!("N^{k}"), slope: k, anchor }).collect(),
        };
        let bands = Plot {
            title: "Bands: shading error vs precompute time".into(),
            x_label: "whole-mesh seconds (estimated), B = 1..8".into(),
            y_label: "shading relative RMS error vs direct V cos L integration".into(),
            series: vec![
                Series {
                    name: "pipeline (hemi-cube) at B bands".into(),
                    rgb: PALETTE[0],
                    points: self.bands_rows.iter().map(|r| (r.whole_s, r.pipeline_rms)).collect(),
                },
                Series {
                    name: "reference transfer truncated to B".into(),
                    rgb: PALETTE[3],
                    points: self.bands_rows.iter().map(|r| (r.whole_s, r.shade_rms)).collect(),
                },
            ],
            front: self.bands_rows.iter().filter(|r| r.front).map(|r| (r.whole_s, r.pipeline_rms)).collect(),
            refs: vec![],
        };
        let per_coeff = Plot {
            title: "Bands: error vs coefficients".into(),
            x_label: "coefficients B^2 (B = 1..8)".into(),
            y_label: "relative error vs direct integration (shading) and vs the cone (light)".into(),
            series: vec![
                Series {
                    name: "shading, pipeline (hemi-cube)".into(),
                    rgb: PALETTE[0],
                    points: self.bands_rows.iter().map(|r| ((r.bands * r.bands) as f64, r.pipeline_rms)).collect(),
                },
                Series {
                    name: "shading, reference transfer truncated".into(),
                    rgb: PALETTE[3],
                    points: self.bands_rows.iter().map(|r| ((r.bands * r.bands) as f64, r.shade_rms)).collect(),
                },
                Series {
                    name: "the light's own truncation".into(),
                    rgb: PALETTE[4],
                    points: self.bands_rows.iter().map(|r| ((r.bands * r.bands) as f64, r.light_trunc)).collect(),
                },
            ],
            front: vec![],
            refs: vec![],
        };
        let floor = 1e-17;
        let light = Plot {
            title: "Light projection: error vs time per frame".into(),
            x_label: "seconds per frame".into(),
            y_label: "relative L2 error of the light's SH vs the closed form (floored at 1e-17)".into(),
            series: self
                .light
                .iter()
                .enumerate()
                .map(|(k, r)| Series {
                    name: r.label.clone(),
                    rgb: PALETTE[k % PALETTE.len()],
                    points: vec![(r.per_frame_s, r.coeff_err.max(floor))],
                })
                .collect(),
            front: self.light.iter().filter(|r| r.front).map(|r| (r.per_frame_s, r.coeff_err.max(floor))).collect(),
            refs: vec![],
        };
        vec![
            ("transfer.png", transfer),
            ("convergence.png", convergence),
            ("bands.png", bands),
            ("bands_coefficients.png", per_coeff),
            ("light.png", light),
        ]
    }

    pub fn markdown(&self) -> String {
        let t = self.tables();
        let mut s = String::new();
        let _ = writeln!(s, "# prtref report: {}\n", self.scene.display());
        let _ = writeln!(
            s,
            "{} sweep, {} bands. Errors are measured on {} of the {} vertices with shadowed transfer \
             (a seeded subset), against a ray-cast reference with {} stratified samples and {} bands \
             (computed in {:.1} s, seed independent of the pipeline's). Direct shading integrates V·cos·L \
             over {} stratified directions inside the light's cone. BVH build {:.2} s. Total report time {:.1} s.\n",
            if self.quick { "Quick" } else { "Full" },
            self.bands,
            self.subset,
            self.total_vertices,
            self.reference.samples,
            REF_BANDS,
            self.reference.seconds,
            self.reference.cone_samples,
            self.bvh_s,
            self.total_s
        );
        for n in &self.notes {
            let _ = writeln!(s, "- Note: {n}");
        }
        let _ = writeln!(s, "\n## Transfer (N, R, visibility)\n");
        let _ = writeln!(
            s,
            "{}. Image metrics compare frame 0 with {}. ★ = Pareto front of (whole-mesh time, coefficient rel L2).\n",
            if self.quick {
                "Transfer computed on the subset only; whole-mesh seconds = per-vertex time × vertices (estimated)"
            } else {
                "Every configuration precomputed on the whole mesh (wall time of table + transfer, 2 threads)"
            },
            self.image_reference.as_deref().unwrap_or("nothing (quick sweep: no whole-mesh transfer)")
        );
        s += &t[0].markdown();
        let _ = writeln!(s, "\n![transfer](transfer.png)\n\n## Convergence in N (ray-cast visibility)\n");
        for (name, slope) in &self.slopes {
            let _ = writeln!(
                s,
                "- {name}: measured RMS slope {} (theory: {})",
                slope.map(|k| format!("{k:.2}")).unwrap_or_else(|| "–".into()),
                if *name == "stratified" { "about −0.75 to −1" } else { "−0.5" }
            );
        }
        s.push('\n');
        s += &t[1].markdown();
        let _ = writeln!(s, "\n![convergence](convergence.png)\n\n## Bands B = 1…{REF_BANDS}\n");
        let _ = writeln!(
            s,
            "Light truncation: |L − L_B| / |L| of the unit-power cone ({}° half-angle). Shading: E_B = Σ_(i<B²) L_i q_i \
             against direct integration, relative to the RMS (max) of the direct values. The pipeline column precomputes \
             at B bands with the scene's hemi-cube and N; its time is per vertex on the subset × vertices. ★ = front of \
             (time, pipeline error). The renderer itself takes at most 4 bands (the paper's 16 coefficients).\n",
            fmt3(self.light_angle)
        );
        s += &t[2].markdown();
        let _ = writeln!(
            s,
            "\n![bands](bands.png)\n\n![bands by coefficients](bands_coefficients.png)\n\n## Light projection per frame\n"
        );
        let _ = writeln!(
            s,
            "Over {} frames of the light turning {}° per frame; errors are the maximum over frames against the closed \
             form; irradiance uses the reference transfer on the subset; images compare the last frame with the closed \
             form's. Per-frame time is the median of repeated projections (the rotation's includes building the rotation \
             matrices); setup is the one-off Monte Carlo table.\n",
            self.light_frames,
            fmt3(self.light_degrees)
        );
        s += &t[3].markdown();
        s += "\n![light](light.png)\n";
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pareto_front_by_hand() {
        let p = [(1.0, 0.5), (2.0, 0.1), (2.0, 0.2), (3.0, 0.1), (0.5, 0.9), (4.0, 0.01)];
        assert_eq!(pareto(&p), vec![true, true, false, false, true, true]);
        // Equal points do not dominate each other.
        assert_eq!(pareto(&[(1.0, 1.0), (1.0, 1.0)]), vec![true, true]);
    }

    #[test]
    fn slope_of_a_power_law() {
        let p: Vec<(f64, f64)> = [10.0, 100.0, 1000.0].iter().map(|&n: &f64| (n, 3.0 * n.powf(-0.75))).collect();
        assert!((log_slope(&p).unwrap() + 0.75).abs() < 1e-12);
        assert_eq!(log_slope(&p[..1]), None);
        assert_eq!(log_slope(&[(1.0, 1.0), (1.0, 2.0)]), None);
    }

    #[test]
    fn three_significant_digits() {
        assert_eq!(fmt3(0.012345), "0.0123");
        assert_eq!(fmt3(123.45), "123");
        assert_eq!(fmt3(1.5), "1.50");
        assert_eq!(fmt3(2.5e-5), "2.50e-5");
        assert_eq!(fmt3(0.0), "0");
        assert_eq!(fmt3(f64::INFINITY), "∞");
    }

    #[test]
    fn cone_directions_are_inside_and_uniform() {
        let axis = DVec3::new(0.3, -0.5, 0.8).normalize();
        let alpha = 0.2f64;
        let d = cone_directions(axis, alpha, 4096, 3);
        assert_eq!(d.len(), 4096);
        assert!(d.iter().all(|v| (v.length() - 1.0).abs() < 1e-12 && v.dot(axis) >= libm::cos(alpha) - 1e-12));
        // Uniform in solid angle: the mean of cos is (1 + cos α)/2.
        let mean = d.iter().map(|v| v.dot(axis)).sum::<f64>() / d.len() as f64;
        assert!((mean - (1.0 + libm::cos(alpha)) / 2.0).abs() < 1e-5, "{mean}");
    }

    #[test]
    fn csv_quotes_and_markdown_marks() {
        let t = Table {
            name: "t",
            headers: vec!["a", "b", "c"],
            rows: vec![vec![Cell::T("x, y".into()), Cell::F(0.5), Cell::Front(true)]],
        };
        assert_eq!(t.csv(), "a,b,c\n\"x, y\",5e-1,1\n");
        assert!(t.markdown().contains("| x, y | 0.500 | ★ |"));
    }
}
