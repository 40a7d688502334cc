//! Image comparison for other renderers' CI (`prtref compare A B`): PSNR, RMSE, max error, the
//! pixels off by more than 1, 2 and 8 levels, coverage mismatch, and an amplified heat map.
//!
//! Errors are measured per pixel as the largest channel difference over R, G, B, in 8-bit levels:
//! when both inputs are 8-bit images, exactly, as integers |a − b|; otherwise (either input is
//! a float or 16-bit image) as |a − b|·255 of the values in [0, 1] units, unclamped, in f64. RMSE is over all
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
    /// Both inputs' 8-bit levels, when both are 8-bit images: their errors are then integers,
    /// counted exactly (a level's c/255 in f32 would make an exact 1-level difference
    /// 1.0000001 levels).
    pub levels: Option<(image::RgbaImage, image::RgbaImage)>,
}

impl Images {
    /// Two 8-bit images, compared in integer levels.
    pub fn from_rgba8(a: image::RgbaImage, b: image::RgbaImage) -> Images {
        let f = |i: &image::RgbaImage| image::DynamicImage::ImageRgba8(i.clone()).to_rgba32f();
        Images { a: f(&a), b: f(&b), levels: Some((a, b)) }
    }

    /// Two float images, compared in [0, 1] units × 255.
    pub fn from_float(a: image::Rgba32FImage, b: image::Rgba32FImage) -> Images {
        Images { a, b, levels: None }
    }

    /// Pixel `i`'s error in levels: the largest of its R, G, B differences.
    fn error(&self, i: usize) -> f64 {
        match &self.levels {
            Some((a, b)) => {
                let (p, q) = (&a.as_raw()[4 * i..4 * i + 3], &b.as_raw()[4 * i..4 * i + 3]);
                (0..3).map(|k| p[k].abs_diff(q[k])).max().unwrap_or(0) as f64
            }
            None => {
                let (p, q) = (&self.a.as_raw()[4 * i..4 * i + 3], &self.b.as_raw()[4 * i..4 * i + 3]);
                (0..3).map(|k| ((p[k] - q[k]) as f64).abs() * 255.0).fold(0.0, f64::max)
            }
        }
    }

    /// The first pixel with the largest error (its index, row-major from the top-left) and
    /// the error; None for empty images.
    pub fn worst(&self) -> Option<(usize, f64)> {
        let n = self.a.width() as usize * self.a.height() as usize;
        (0..n).map(|i| (i, self.error(i))).fold(None, |best, (i, e)| match best {
            Some((_, b)) if b >= e => best,
            _ => Some((i, e)),
        })
    }

    /// Channel k of pixel i of image a or b, in [0, 1] units (exact levels / 255 for 8-bit).
    fn value(&self, second: bool, i: usize, k: usize) -> f64 {
        match &self.levels {
            Some((a, b)) => (if second { b } else { a }).as_raw()[4 * i + k] as f64 / 255.0,
            None => (if second { &self.b } else { &self.a }).as_raw()[4 * i + k] as f64,
        }
    }
}

/// `--background`'s value: "R,G,B" in 8-bit levels (0–255), or in [0, 1] units when any
/// component has a decimal point (the scene's `background`), rounded to levels by
/// `target::unorm8`, the rule the PNG writer applies to the cleared pixels.
pub fn parse_background(s: &str) -> Result<[u8; 3], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let bad = || format!("--background '{s}' is not R,G,B in 0..=255 or in [0, 1]");
    if parts.len() != 3 {
        return Err(bad());
    }
    let float = parts.iter().any(|p| p.contains('.'));
    let mut out = [0u8; 3];
    for (o, p) in out.iter_mut().zip(&parts) {
        *o = if float {
            let v: f32 = p.parse().map_err(|_| bad())?;
            if !(0.0..=1.0).contains(&v) {
                return Err(bad());
            }
            crate::raster::target::unorm8(v)
        } else {
            p.parse().map_err(|_| bad())?
        };
    }
    Ok(out)
}

/// Loads both images (PNG, EXR, HDR, …); any problem names the file.
pub fn load(a: &Path, b: &Path) -> Result<Images, String> {
    let (a_in, b_in) = (crate::io::read_image(a, "image")?, crate::io::read_image(b, "image")?);
    let is_8bit = |i: &image::DynamicImage| {
        use image::ColorType::*;
        matches!(i.color(), L8 | La8 | Rgb8 | Rgba8)
    };
    let (a_img, b_img) = (a_in.to_rgba32f(), b_in.to_rgba32f());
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
    if is_8bit(&a_in) && is_8bit(&b_in) {
        return Ok(Images { a: a_img, b: b_img, levels: Some((a_in.to_rgba8(), b_in.to_rgba8())) });
    }
    Ok(Images::from_float(a_img, b_img))
}

/// Compares; `tolerance` in levels; `background` (0–255 RGB) for coverage without alpha.
pub fn compare(im: &Images, tolerance: f64, background: Option<[u8; 3]>) -> Report {
    let (mut sq, mut max_error) = (0.0f64, 0.0f64);
    let (mut o1, mut o2, mut o8, mut ot) = (0, 0, 0, 0);
    let use_alpha = im.a.pixels().chain(im.b.pixels()).any(|p| p.0[3] < 1.0);
    // A pixel is background where it has alpha 0 (when either image has alpha), else where it
    // is the background colour: exactly for 8-bit images, to within half a level for float.
    let covered = |second: bool, i: usize| -> Option<bool> {
        if use_alpha {
            Some(im.value(second, i, 3) > 0.0)
        } else {
            background.map(|bg| (0..3).any(|k| (im.value(second, i, k) * 255.0 - bg[k] as f64).abs() > 0.5))
        }
    };
    let mut mismatch = if use_alpha || background.is_some() { Some(0) } else { None };
    for i in 0..(im.a.width() as usize * im.a.height() as usize) {
        for k in 0..3 {
            let d = im.value(false, i, k) - im.value(true, i, k);
            sq += d * d;
        }
        let e = im.error(i);
        max_error = max_error.max(e);
        o1 += (e > 1.0) as usize;
        o2 += (e > 2.0) as usize;
        o8 += (e > 8.0) as usize;
        ot += (e > tolerance) as usize;
        if let (Some(m), Some(a), Some(b)) = (mismatch.as_mut(), covered(false, i), covered(true, i)) {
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

/// Pixels over `tolerance` split by an edge mask (nonzero = a silhouette or crease pixel, as
/// `prtref export` writes `frames/frame_NNN.edges.png`): (interior, edge) counts. The mask must
/// have the images' size.
pub fn split_by_mask(im: &Images, tolerance: f64, mask: &image::GrayImage) -> Result<(usize, usize), String> {
    if mask.dimensions() != im.a.dimensions() {
        let (w, h) = mask.dimensions();
        return Err(format!("the edge mask is {w}×{h} but the images are {}×{}", im.a.width(), im.a.height()));
    }
    let (mut interior, mut edge) = (0, 0);
    for (i, m) in mask.as_raw().iter().enumerate() {
        if im.error(i) > tolerance {
            if *m == 0 {
                interior += 1;
            } else {
                edge += 1;
            }
        }
    }
    Ok((interior, edge))
}

/// The heat map: each pixel's error × `gain` on a black → red → yellow → white ramp.
pub fn heat_map(im: &Images, gain: f64) -> image::RgbaImage {
    let mut out = image::RgbaImage::new(im.a.width(), im.a.height());
    for (i, o) in out.pixels_mut().enumerate() {
        let t = (im.error(i) * gain / 255.0).clamp(0.0, 3.0);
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
        let r = compare(&Images::from_float(a, b), 2.0, None);
        assert!((r.max_error - 3.0).abs() < 1e-4);
        assert_eq!((r.over_1, r.over_2, r.over_8, r.over_tolerance), (1, 1, 0, 1));
        // One channel of 12 off by 3/255.
        let want = ((3.0f64 / 255.0).powi(2) / 12.0).sqrt();
        assert!((r.rmse - want).abs() < 1e-6, "{}", r.rmse);
        assert_eq!(r.coverage_mismatch, None);
        let same = compare(&Images::from_float(img(2, 2, |_, _| [0.1; 4]), img(2, 2, |_, _| [0.1; 4])), 1.0, None);
        assert!(same.psnr.is_infinite() && same.rmse == 0.0);
    }

    #[test]
    fn coverage_from_background_and_alpha() {
        let bg = [0.0, 0.0, 0.0, 1.0];
        let a = img(3, 1, |x, _| if x == 0 { [1.0, 1.0, 1.0, 1.0] } else { bg });
        let b = img(3, 1, |x, _| if x <= 1 { [1.0, 1.0, 1.0, 1.0] } else { bg });
        let r = compare(&Images::from_float(a.clone(), b.clone()), 1.0, Some([0, 0, 0]));
        assert_eq!(r.coverage_mismatch, Some(1));
        let a2 = img(2, 1, |x, _| [0.2, 0.2, 0.2, if x == 0 { 0.0 } else { 1.0 }]);
        let b2 = img(2, 1, |_, _| [0.2, 0.2, 0.2, 1.0]);
        assert_eq!(compare(&Images::from_float(a2, b2), 1.0, None).coverage_mismatch, Some(1));
        let h = heat_map(&Images::from_float(a, b), 3.0);
        assert_eq!(h.get_pixel(0, 0).0, [0, 0, 0, 255]);
        assert_eq!(h.get_pixel(1, 0).0, [255, 255, 255, 255]);
    }

    /// 8-bit inputs differing by exactly 1 or 2 levels in one channel, at every base level:
    /// a 1-level pair is never over 1, a 2-level pair always over 1 and never over 2 (in
    /// f32 units of c/255 some exact 1-level pairs came out 1.0000001 levels).
    #[test]
    fn an_edge_mask_splits_the_bad_pixels() {
        let a = image::RgbaImage::from_fn(4, 1, |x, _| image::Rgba([10 * x as u8, 0, 0, 255]));
        let b = image::RgbaImage::from_pixel(4, 1, image::Rgba([0, 0, 0, 255]));
        let im = Images::from_rgba8(a, b);
        // Errors 0, 10, 20, 30; the mask marks pixels 2 and 3.
        let mask = image::GrayImage::from_fn(4, 1, |x, _| image::Luma([if x >= 2 { 128 } else { 0 }]));
        assert_eq!(split_by_mask(&im, 5.0, &mask), Ok((1, 2)));
        assert_eq!(split_by_mask(&im, 25.0, &mask), Ok((0, 1)));
        assert!(split_by_mask(&im, 5.0, &image::GrayImage::new(2, 2)).unwrap_err().contains("2×2"));
    }

    #[test]
    fn backgrounds_parse_as_levels_or_as_scene_floats() {
        assert_eq!(parse_background("10, 20,30"), Ok([10, 20, 30]));
        // 0.1·255 = 25.5 → 26 (ties to even: 25 is odd), 0.5 → 127.5 → 128, 1.0 → 255.
        assert_eq!(parse_background("0.1,0.5,1.0"), Ok([26, 128, 255]));
        assert_eq!(parse_background("0,0.5,1"), Ok([0, 128, 255]));
        for bad in ["1,2", "256,0,0", "0.5,1.5,0", "a,b,c", "-1,0,0"] {
            assert!(parse_background(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn eight_bit_levels_are_counted_exactly() {
        for d in [1u8, 2] {
            let n = 256 - d as u32;
            let a = image::RgbaImage::from_fn(n, 3, |x, y| {
                let mut p = [90, 90, 90, 255];
                p[y as usize] = x as u8;
                image::Rgba(p)
            });
            let b = image::RgbaImage::from_fn(n, 3, |x, y| {
                let mut p = [90, 90, 90, 255];
                p[y as usize] = x as u8 + d;
                image::Rgba(p)
            });
            let r = compare(&Images::from_rgba8(a.clone(), b.clone()), 1.0, None);
            let all = 3 * n as usize;
            assert_eq!(r.max_error, d as f64);
            assert_eq!(
                (r.over_1, r.over_2, r.over_tolerance),
                (if d == 1 { 0 } else { all }, 0, if d == 1 { 0 } else { all })
            );
            // The same pixels as float images of c/255: the old way, which miscounted.
            let f = |i: &image::RgbaImage| image::DynamicImage::ImageRgba8(i.clone()).to_rgba32f();
            let rf = compare(&Images::from_float(f(&a), f(&b)), 1.0, None);
            if d == 1 {
                assert!(rf.over_1 > 0, "the float comparison of c/255 values was expected to miscount");
            }
        }
    }
}
