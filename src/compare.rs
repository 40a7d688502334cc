//! Image comparison for other renderers' CI (`prtref compare A B`): PSNR, RMSE, max error, the
//! pixels off by more than 1, 2 and 8 levels, coverage mismatch, and an amplified heat map.
//!
//! Errors are measured per pixel as the largest channel difference over R, G, B, in 8-bit levels
//! (|a − b|·255; float images are compared in the same units, unclamped). RMSE is over all
//! channels of all pixels, in [0, 1] units; PSNR = 20·log10(1 / RMSE), infinite when equal.
//! Coverage (geometry vs background) comes from alpha when either image has alpha < 1, else from
//! a given background colour; a pixel whose coverage differs counts as a coverage mismatch.

use std::path::Path;

#[derive(Clone, Debug, PartialEq)]
pub struct Report {
    pub width: u32,
    pub height: u32,
    pub rmse: f64,
    pub psnr: f64,
    /// Largest per-pixel error, in levels.
    pub max_error: f64,
    /// Pixels whose error exceeds 1, 2 and 8 levels.
    pub over_1: usize,
    pub over_2: usize,
    pub over_8: usize,
    /// Pixels whose error exceeds the tolerance.
    pub over_tolerance: usize,
    pub coverage_mismatch: Option<usize>,
}

pub struct Images {
    pub a: image::Rgba32FImage,
    pub b: image::Rgba32FImage,
}

/// Loads both images (PNG, EXR, HDR, …); any problem names the file.
pub fn load(a: &Path, b: &Path) -> Result<Images, String> {
    let read = |p: &Path| {
        image::open(p).map(|i| i.to_rgba32f()).map_err(|e| format!("{}: cannot read image: {e}", p.display()))
    };
    let (a_img, b_img) = (read(a)?, read(b)?);
    if a_img.dimensions() != b_img.dimensions() {
        return Err(format!(
            "{} is {}×{} but {} is {}×{}",
            a.display(),
            a_img.width(),
            a_img.height(),
            b.display(),
            b_img.width(),
            b_img.height()
        ));
    }
    Ok(Images { a: a_img, b: b_img })
}

fn pixel_error(p: &image::Rgba<f32>, q: &image::Rgba<f32>) -> f64 {
    (0..3).map(|k| ((p.0[k] - q.0[k]) as f64).abs() * 255.0).fold(0.0, f64::max)
}

/// Compares; `tolerance` in levels; `background` (0–255 RGB) for coverage without alpha.
pub fn compare(im: &Images, tolerance: f64, background: Option<[u8; 3]>) -> Report {
    let (mut sq, mut max_error) = (0.0f64, 0.0f64);
    let (mut o1, mut o2, mut o8, mut ot) = (0, 0, 0, 0);
    let use_alpha = im.a.pixels().chain(im.b.pixels()).any(|p| p.0[3] < 1.0);
    let covered = |p: &image::Rgba<f32>| -> Option<bool> {
        if use_alpha {
            Some(p.0[3] > 0.0)
        } else {
            background.map(|bg| (0..3).any(|k| ((p.0[k] * 255.0) as f64 - bg[k] as f64).abs() > 0.5))
        }
    };
    let mut mismatch = if use_alpha || background.is_some() { Some(0) } else { None };
    for (p, q) in im.a.pixels().zip(im.b.pixels()) {
        for k in 0..3 {
            let d = (p.0[k] - q.0[k]) as f64;
            sq += d * d;
        }
        let e = pixel_error(p, q);
        max_error = max_error.max(e);
        o1 += (e > 1.0) as usize;
        o2 += (e > 2.0) as usize;
        o8 += (e > 8.0) as usize;
        ot += (e > tolerance) as usize;
        if let (Some(m), Some(a), Some(b)) = (mismatch.as_mut(), covered(p), covered(q)) {
            *m += (a != b) as usize;
        }
    }
    let n = (im.a.width() as f64 * im.a.height() as f64 * 3.0).max(1.0);
    let rmse = (sq / n).sqrt();
    let psnr = if rmse == 0.0 { f64::INFINITY } else { 20.0 * (1.0 / rmse).log10() };
    Report {
        width: im.a.width(),
        height: im.a.height(),
        rmse,
        psnr,
        max_error,
        over_1: o1,
        over_2: o2,
        over_8: o8,
        over_tolerance: ot,
        coverage_mismatch: mismatch,
    }
}

/// The heat map: each pixel's error × `gain` on a black → red → yellow → white ramp.
pub fn heat_map(im: &Images, gain: f64) -> image::RgbaImage {
    let mut out = image::RgbaImage::new(im.a.width(), im.a.height());
    for ((p, q), o) in im.a.pixels().zip(im.b.pixels()).zip(out.pixels_mut()) {
        let t = (pixel_error(p, q) * gain / 255.0).clamp(0.0, 3.0);
        let ch = |x: f64| (x.clamp(0.0, 1.0) * 255.0).round() as u8;
        *o = image::Rgba([ch(t), ch(t - 1.0), ch(t - 2.0), 255]);
    }
    out
}

impl Report {
    pub fn to_json(&self, tolerance: f64, max_bad: usize, pass: bool) -> String {
        let psnr = if self.psnr.is_finite() { format!("{:.4}", self.psnr) } else { "null".into() };
        let cov = self.coverage_mismatch.map_or("null".to_string(), |c| c.to_string());
        format!(
            "{{\"width\": {}, \"height\": {}, \"rmse\": {:.6e}, \"psnr_db\": {psnr}, \"max_error_levels\": {:.4}, \"over_1\": {}, \"over_2\": {}, \"over_8\": {}, \"tolerance_levels\": {tolerance}, \"over_tolerance\": {}, \"max_bad_pixels\": {max_bad}, \"coverage_mismatch\": {cov}, \"pass\": {pass}}}",
            self.width,
            self.height,
            self.rmse,
            self.max_error,
            self.over_1,
            self.over_2,
            self.over_8,
            self.over_tolerance
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn img(w: u32, h: u32, f: impl Fn(u32, u32) -> [f32; 4]) -> image::Rgba32FImage {
        image::Rgba32FImage::from_fn(w, h, |x, y| image::Rgba(f(x, y)))
    }

    #[test]
    fn metrics_by_hand() {
        let a = img(4, 1, |_, _| [0.5, 0.5, 0.5, 1.0]);
        let b = img(4, 1, |x, _| if x == 0 { [0.5 + 3.0 / 255.0, 0.5, 0.5, 1.0] } else { [0.5, 0.5, 0.5, 1.0] });
        let r = compare(&Images { a, b }, 2.0, None);
        assert!((r.max_error - 3.0).abs() < 1e-4);
        assert_eq!((r.over_1, r.over_2, r.over_8, r.over_tolerance), (1, 1, 0, 1));
        // One channel of 12 off by 3/255.
        let want = ((3.0f64 / 255.0).powi(2) / 12.0).sqrt();
        assert!((r.rmse - want).abs() < 1e-6, "{}", r.rmse);
        assert_eq!(r.coverage_mismatch, None);
        let same = compare(&Images { a: img(2, 2, |_, _| [0.1; 4]), b: img(2, 2, |_, _| [0.1; 4]) }, 1.0, None);
        assert!(same.psnr.is_infinite() && same.rmse == 0.0);
    }

    #[test]
    fn coverage_from_background_and_alpha() {
        let bg = [0.0, 0.0, 0.0, 1.0];
        let a = img(3, 1, |x, _| if x == 0 { [1.0, 1.0, 1.0, 1.0] } else { bg });
        let b = img(3, 1, |x, _| if x <= 1 { [1.0, 1.0, 1.0, 1.0] } else { bg });
        let r = compare(&Images { a: a.clone(), b: b.clone() }, 1.0, Some([0, 0, 0]));
        assert_eq!(r.coverage_mismatch, Some(1));
        let a2 = img(2, 1, |x, _| [0.2, 0.2, 0.2, if x == 0 { 0.0 } else { 1.0 }]);
        let b2 = img(2, 1, |_, _| [0.2, 0.2, 0.2, 1.0]);
        assert_eq!(compare(&Images { a: a2, b: b2 }, 1.0, None).coverage_mismatch, Some(1));
        let h = heat_map(&Images { a, b }, 3.0);
        assert_eq!(h.get_pixel(0, 0).0, [0, 0, 0, 255]);
        assert_eq!(h.get_pixel(1, 0).0, [255, 255, 255, 255]);
    }
}
