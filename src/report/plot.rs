//! Log–log plots for the report, drawn with tiny-skia and lettered with the 8×8 bitmap font
//! of figures.rs, so a plot is the same bytes for the same numbers on every machine.
//!
//! A plot has series of (x, y) points joined in order, an optional Pareto front (ringed and
//! joined by a thick grey staircase), and optional reference slopes (dashed lines y ∝ x^k
//! through an anchor point), which is how the convergence plot shows N^−0.5 … N^−1 beside the
//! measured rate.

use tiny_skia::{Color, FillRule, Paint, PathBuilder, Pixmap, Stroke, StrokeDash, Transform};

use crate::text::draw_text;

pub struct Series {
    pub name: String,
    pub rgb: [u8; 3],
    pub points: Vec<(f64, f64)>,
}

pub struct RefSlope {
    pub label: String,
    pub slope: f64,
    pub anchor: (f64, f64),
}

pub struct Plot {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    /// Points of the Pareto front (any series), in any order.
    pub front: Vec<(f64, f64)>,
    pub refs: Vec<RefSlope>,
}

pub const PALETTE: [[u8; 3]; 6] =
    [[31, 119, 180], [214, 39, 40], [44, 160, 44], [148, 103, 189], [255, 127, 14], [23, 190, 207]];

const W: u32 = 900;
const H: u32 = 560;
const LEFT: f32 = 86.0;
const RIGHT: f32 = 290.0;
const TOP: f32 = 44.0;
const BOTTOM: f32 = 64.0;

/// A log axis: its ends and its labelled ticks.
#[derive(Clone, Debug, PartialEq)]
struct Axis {
    lo: f64,
    hi: f64,
    ticks: Vec<f64>,
}

/// Mantissas of the "nice" values an axis may end or tick at.
const NICE: [f64; 10] = [1.0, 1.2, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0];

/// The axis covering the positive finite values: whole decades with a tick at each when the
/// data span a decade or more; otherwise the nearest nice values around them, ticked at every
/// nice value between (so a knob whose time hardly changes is not squashed into a corner).
fn axis(v: impl Iterator<Item = f64>) -> Axis {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for x in v.filter(|x| x.is_finite() && *x > 0.0) {
        lo = lo.min(x);
        hi = hi.max(x);
    }
    if !lo.is_finite() {
        return Axis { lo: 1.0, hi: 10.0, ticks: vec![1.0, 10.0] };
    }
    let nice = |k: i32| NICE.iter().map(move |m| m * 10f64.powi(k));
    let (ka, kb) = (lo.log10().floor() as i32, hi.log10().floor() as i32);
    let below = nice(ka).filter(|&c| c <= lo * (1.0 + 1e-12)).fold(10f64.powi(ka), f64::max);
    let above =
        (ka..=kb + 1).flat_map(nice).find(|&c| c >= hi * (1.0 - 1e-12) && c > below).unwrap_or(10f64.powi(kb + 1));
    if above / below >= 10.0 {
        let (a, mut b) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
        if b <= a {
            b = a + 1;
        }
        return Axis { lo: 10f64.powi(a), hi: 10f64.powi(b), ticks: (a..=b).map(|k| 10f64.powi(k)).collect() };
    }
    let ticks =
        (ka..=kb + 1).flat_map(nice).filter(|&c| c >= below * (1.0 - 1e-12) && c <= above * (1.0 + 1e-12)).collect();
    Axis { lo: below, hi: above, ticks }
}

fn paint(rgb: [u8; 3]) -> Paint<'static> {
    let mut p = Paint::default();
    p.set_color_rgba8(rgb[0], rgb[1], rgb[2], 255);
    p.anti_alias = true;
    p
}

fn tick_label(v: f64) -> String {
    let k = v.log10().round() as i32;
    if (v / 10f64.powi(k) - 1.0).abs() < 1e-9 {
        return match k {
            0 => "1".into(),
            1 => "10".into(),
            2 => "100".into(),
            _ => format!("1e{k}"),
        };
    }
    if (0.01..10_000.0).contains(&v) {
        let s = format!("{v:.4}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        format!("{v:.1e}")
    }
}

impl Plot {
    /// The plot as an RGBA8 image; points that are not positive and finite are left out (and
    /// said so under the legend).
    pub fn draw(&self) -> Result<image::RgbaImage, String> {
        let mut pm = Pixmap::new(W, H).ok_or("plot canvas")?;
        pm.fill(Color::from_rgba8(255, 255, 255, 255));
        let pts = || self.series.iter().flat_map(|s| s.points.iter().copied());
        let (xa, ya) = (axis(pts().map(|p| p.0)), axis(pts().map(|p| p.1)));
        let (xl, xr) = (xa.lo.log10(), xa.hi.log10());
        let (yl, yr) = (ya.lo.log10(), ya.hi.log10());
        let (pw, ph) = (W as f32 - LEFT - RIGHT, H as f32 - TOP - BOTTOM);
        let map = move |x: f64, y: f64| -> (f32, f32) {
            let u = (x.log10() - xl) / (xr - xl);
            let v = (y.log10() - yl) / (yr - yl);
            (LEFT + u as f32 * pw, TOP + ph - v as f32 * ph)
        };
        let ok = |p: &(f64, f64)| p.0.is_finite() && p.1.is_finite() && p.0 > 0.0 && p.1 > 0.0;
        let grid = Stroke { width: 1.0, ..Stroke::default() };
        // Decade grid and labels.
        for &t in &xa.ticks {
            let (x, _) = map(t, ya.lo);
            line(&mut pm, (x, TOP), (x, TOP + ph), [225, 225, 225], &grid);
            let s = tick_label(t);
            draw_text(&mut pm, x - 4.0 * s.len() as f32, TOP + ph + 8.0, &s, 1.0, [40, 40, 40]);
        }
        for &t in &ya.ticks {
            let (_, y) = map(xa.lo, t);
            line(&mut pm, (LEFT, y), (LEFT + pw, y), [225, 225, 225], &grid);
            let s = tick_label(t);
            draw_text(&mut pm, LEFT - 8.0 - 8.0 * s.len() as f32, y - 4.0, &s, 1.0, [40, 40, 40]);
        }
        let axis = Stroke { width: 1.5, ..Stroke::default() };
        line(&mut pm, (LEFT, TOP), (LEFT, TOP + ph), [0, 0, 0], &axis);
        line(&mut pm, (LEFT, TOP + ph), (LEFT + pw, TOP + ph), [0, 0, 0], &axis);
        draw_text(&mut pm, LEFT, 6.0, &self.title, 2.0, [10, 10, 20]);
        let xl = &self.x_label;
        draw_text(&mut pm, LEFT + pw / 2.0 - 4.0 * xl.len() as f32, TOP + ph + 28.0, xl, 1.0, [10, 10, 20]);
        draw_text(&mut pm, 8.0, TOP - 13.0, &self.y_label, 1.0, [10, 10, 20]);

        // The front: a grey staircase under the points, ringed.
        let mut front: Vec<(f64, f64)> = self.front.iter().copied().filter(ok).collect();
        front.sort_by(|a, b| a.0.total_cmp(&b.0));
        if front.len() > 1 {
            let mut pb = PathBuilder::new();
            let (x0, y0) = map(front[0].0, front[0].1);
            pb.move_to(x0, y0);
            for w in front.windows(2) {
                let (x1, _) = map(w[1].0, w[1].1);
                let (_, y_prev) = map(w[0].0, w[0].1);
                let (_, y1) = map(w[1].0, w[1].1);
                pb.line_to(x1, y_prev);
                pb.line_to(x1, y1);
            }
            if let Some(p) = pb.finish() {
                let s = Stroke { width: 7.0, ..Stroke::default() };
                pm.stroke_path(&p, &paint([215, 215, 215]), &s, Transform::identity(), None);
            }
        }
        // Reference slopes, dashed, across the plot's x range.
        for (k, r) in self.refs.iter().enumerate() {
            let (x0, x1) = (xa.lo, xa.hi);
            let y = |x: f64| r.anchor.1 * (x / r.anchor.0).powf(r.slope);
            let (ylo, yhi) = (ya.lo, ya.hi);
            // The part of the line inside the y range: y(x) ∈ [ylo, yhi] between these two x.
            let clip_x = |yv: f64| r.anchor.0 * (yv / r.anchor.1).powf(1.0 / r.slope);
            let (c0, c1) = (clip_x(ylo), clip_x(yhi));
            let (a, b) = (x0.max(c0.min(c1)), x1.min(c0.max(c1)));
            if !(a < b) {
                continue;
            }
            let grey = [[120, 120, 120], [150, 150, 150], [90, 90, 90]][k % 3];
            let dash =
                Stroke { width: 1.2, dash: StrokeDash::new(vec![6.0, 4.0 + 2.0 * k as f32], 0.0), ..Stroke::default() };
            line(&mut pm, map(a, y(a)), map(b, y(b)), grey, &dash);
            let (lx, ly) = map(b, y(b));
            draw_text(&mut pm, (lx - 8.0 * r.label.len() as f32).max(LEFT + 2.0), ly - 12.0, &r.label, 1.0, grey);
        }
        // Series.
        let mut dropped = 0;
        for s in &self.series {
            let good: Vec<(f64, f64)> = s.points.iter().copied().filter(ok).collect();
            dropped += s.points.len() - good.len();
            if good.len() > 1 {
                let mut pb = PathBuilder::new();
                let (x, y) = map(good[0].0, good[0].1);
                pb.move_to(x, y);
                for p in &good[1..] {
                    let (x, y) = map(p.0, p.1);
                    pb.line_to(x, y);
                }
                if let Some(p) = pb.finish() {
                    pm.stroke_path(
                        &p,
                        &paint(s.rgb),
                        &Stroke { width: 1.8, ..Stroke::default() },
                        Transform::identity(),
                        None,
                    );
                }
            }
            for p in &good {
                let (x, y) = map(p.0, p.1);
                if let Some(c) = PathBuilder::from_circle(x, y, 3.6) {
                    pm.fill_path(&c, &paint(s.rgb), FillRule::Winding, Transform::identity(), None);
                }
            }
        }
        for p in &front {
            let (x, y) = map(p.0, p.1);
            ring(&mut pm, x, y, 7.0);
        }
        // Legend.
        let lx = W as f32 - RIGHT + 16.0;
        let mut ly = TOP + 4.0;
        for s in &self.series {
            if let Some(c) = PathBuilder::from_circle(lx + 5.0, ly + 4.0, 4.0) {
                pm.fill_path(&c, &paint(s.rgb), FillRule::Winding, Transform::identity(), None);
            }
            for (i, chunk) in wrap(&s.name, 32).iter().enumerate() {
                draw_text(&mut pm, lx + 16.0, ly + 12.0 * i as f32, chunk, 1.0, [20, 20, 20]);
                if i > 0 {
                    ly += 12.0;
                }
            }
            ly += 18.0;
        }
        if !front.is_empty() {
            ring(&mut pm, lx + 5.0, ly + 4.0, 6.0);
            draw_text(&mut pm, lx + 16.0, ly, "Pareto front", 1.0, [20, 20, 20]);
            ly += 18.0;
        }
        if dropped > 0 {
            draw_text(&mut pm, lx, ly, &format!("{dropped} point(s) <= 0 not drawn"), 1.0, [120, 0, 0]);
        }
        image::RgbaImage::from_raw(W, H, pm.data().to_vec()).ok_or_else(|| "plot buffer".to_string())
    }
}

fn wrap(s: &str, width: usize) -> Vec<String> {
    let mut out = vec![String::new()];
    for word in s.split(' ') {
        let cur = out.last_mut().expect("non-empty");
        if !cur.is_empty() && cur.chars().count() + 1 + word.chars().count() > width {
            out.push(word.to_string());
        } else {
            if !cur.is_empty() {
                cur.push(' ');
            }
            cur.push_str(word);
        }
    }
    out
}

/// The black ring that marks a point of the front.
fn ring(pm: &mut Pixmap, x: f32, y: f32, r: f32) {
    if let Some(c) = PathBuilder::from_circle(x, y, r) {
        pm.stroke_path(&c, &paint([0, 0, 0]), &Stroke { width: 1.6, ..Stroke::default() }, Transform::identity(), None);
    }
}

fn line(pm: &mut Pixmap, a: (f32, f32), b: (f32, f32), rgb: [u8; 3], stroke: &Stroke) {
    let mut pb = PathBuilder::new();
    pb.move_to(a.0, a.1);
    pb.line_to(b.0, b.1);
    if let Some(p) = pb.finish() {
        pm.stroke_path(&p, &paint(rgb), stroke, Transform::identity(), None);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axes_cover_the_points() {
        let a = axis([0.003, 0.2].into_iter());
        assert_eq!((a.lo, a.hi, a.ticks.len()), (1e-3, 1.0, 4));
        let a = axis([-1.0, f64::NAN].into_iter());
        assert_eq!((a.lo, a.hi), (1.0, 10.0));
        // Less than a decade: nice ends around the data, ticks between.
        let a = axis([10.5, 11.3].into_iter());
        assert_eq!((a.lo, a.hi), (10.0, 12.0));
        assert_eq!(a.ticks, vec![10.0, 12.0]);
        let a = axis([1.0].into_iter());
        assert!(a.lo <= 1.0 && a.hi > 1.0, "{a:?}");
        assert_eq!(tick_label(0.0025), "2.5e-3");
        assert_eq!(tick_label(12.0), "12");
        assert_eq!(tick_label(1e-5), "1e-5");
        assert_eq!(tick_label(1.5e-5), "1.5e-5");
    }

    #[test]
    fn a_plot_draws_its_points() {
        let p = Plot {
            title: "t".into(),
            x_label: "x".into(),
            y_label: "y".into(),
            series: vec![Series { name: "s".into(), rgb: [255, 0, 0], points: vec![(1.0, 1.0), (100.0, 0.01)] }],
            front: vec![(1.0, 1.0)],
            refs: vec![RefSlope { label: "N^-1".into(), slope: -1.0, anchor: (1.0, 1.0) }],
        };
        let img = p.draw().unwrap();
        let red = img.pixels().filter(|px| px.0[0] > 200 && px.0[1] < 60 && px.0[2] < 60).count();
        assert!(red > 50, "series drawn: {red} red pixels");
        assert_eq!(p.draw().unwrap(), img, "same numbers, same bytes");
    }
}
