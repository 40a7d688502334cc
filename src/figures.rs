//! The paper's figures as labelled PNG sheets (Fig. 6, 10, 11, 12, and Fig. 9's branches), laid out with tiny-skia and
//! lettered by `text::draw_text`.

use crate::io::FramebufferImages;
use std::path::Path;

use tiny_skia::{Color, IntSize, Pixmap, PixmapPaint, Transform};

use crate::render::frame::{Mode, Renderer};
use crate::scene::Scene;
use crate::text::draw_text;

const PAD: u32 = 12;
const LABEL_H: u32 = 28;
const TITLE_H: u32 = 36;

fn to_pixmap(img: &image::RgbaImage) -> Option<Pixmap> {
    // Opaque images: premultiplied and straight alpha are the same bytes.
    Pixmap::from_vec(img.as_raw().clone(), IntSize::from_wh(img.width(), img.height())?)
}

/// A sheet: a title and the panels side by side, each with its label above it.
pub fn sheet(title: &str, panels: &[(String, image::RgbaImage)]) -> Result<image::RgbaImage, String> {
    let pw = panels.iter().map(|p| p.1.width()).max().unwrap_or(1);
    let ph = panels.iter().map(|p| p.1.height()).max().unwrap_or(1);
    let n = panels.len() as u32;
    let title_w = 2 * PAD + 16 * title.chars().count() as u32;
    let (w, h) = ((PAD + n * (pw + PAD)).max(title_w), TITLE_H + LABEL_H + ph + PAD);
    let mut pm = Pixmap::new(w, h).ok_or("figure sheet too large")?;
    pm.fill(Color::from_rgba8(250, 250, 248, 255));
    draw_text(&mut pm, PAD as f32, 10.0, title, 2.0, [20, 20, 30]);
    for (k, (label, img)) in panels.iter().enumerate() {
        let x = PAD + k as u32 * (pw + PAD);
        draw_text(&mut pm, x as f32, (TITLE_H + 6) as f32, label, 2.0, [60, 60, 70]);
        let src = to_pixmap(img).ok_or("panel image")?;
        pm.draw_pixmap(
            x as i32,
            (TITLE_H + LABEL_H) as i32,
            src.as_ref(),
            &PixmapPaint::default(),
            Transform::identity(),
            None,
        );
    }
    image::RgbaImage::from_raw(w, h, pm.data().to_vec()).ok_or_else(|| "sheet buffer".to_string())
}

/// Renders one frame of `renderer` in each mode and lays them out.
pub fn mode_sheet(title: &str, renderer: &Renderer, panels: &[(&str, Mode)]) -> Result<image::RgbaImage, String> {
    let imgs: Vec<(String, image::RgbaImage)> =
        panels.iter().map(|(l, m)| (l.to_string(), renderer.render_mode(0, *m).0.to_image())).collect();
    sheet(title, &imgs)
}

/// Which of the paper's figures a scene file serves.
pub struct FigureSpec {
    pub file: &'static str,
    pub scene: &'static str,
    pub title: &'static str,
    pub panels: &'static [(&'static str, Mode)],
    pub size: (usize, usize),
}

pub const FIGURES: &[FigureSpec] = &[
    FigureSpec {
        file: "fig06_gouraud_vs_phong.png",
        scene: "boxes.toml",
        title: "Fig. 6  Gouraud vs Phong shading",
        panels: &[("Gouraud (per vertex)", Mode::FixedFunction), ("Phong (per pixel)", Mode::FixedFunctionPhong)],
        size: (480, 270),
    },
    FigureSpec {
        file: "fig09_branches.png",
        scene: "branches.toml",
        title: "Fig. 9's branches: SHL, + specular, + shadow map",
        panels: &[
            ("SHL only", Mode::ShlOnly),
            ("SHL + specular", Mode::ShlSpecular),
            ("hybrid (Fig. 9)", Mode::Hybrid),
        ],
        size: (480, 270),
    },
    FigureSpec {
        file: "fig10_car.png",
        scene: "car.toml",
        title: "Fig. 10  Car: wireframe, SHL, + specular, + shadow map",
        panels: &[
            ("wireframe", Mode::Wireframe),
            ("SHL only", Mode::ShlOnly),
            ("SHL + specular", Mode::ShlSpecular),
            ("+ shadow map", Mode::Hybrid),
        ],
        size: (480, 270),
    },
    FigureSpec {
        file: "fig11_head.png",
        scene: "head.toml",
        title: "Fig. 11  Head: without and with SHL, without and with specular",
        panels: &[
            ("no SHL, Gouraud", Mode::FixedFunction),
            ("no SHL, Phong", Mode::FixedFunctionPhong),
            ("SHL", Mode::ShlOnly),
            ("SHL + specular", Mode::ShlSpecular),
        ],
        size: (360, 360),
    },
    FigureSpec {
        file: "fig12_bookshelf.png",
        scene: "bookshelf.toml",
        title: "Fig. 12  Bookshelf: fixed function vs SHL, without and with shadow map",
        panels: &[("fixed function", Mode::FixedFunction), ("SHL", Mode::ShlOnly), ("SHL + shadow map", Mode::Hybrid)],
        size: (360, 360),
    },
];

/// Renders every figure whose scene loads (a missing mesh skips it with a message). Returns
/// what was written and what was skipped.
pub fn render_figures(models: &Path, out: &Path, only_generated: bool) -> (Vec<String>, Vec<String>) {
    let (mut done, mut skipped) = (vec![], vec![]);
    for f in FIGURES {
        let path = models.join(f.scene);
        let scene = match Scene::load(&path) {
            Ok(s) => s,
            Err(e) => {
                skipped.push(format!("{}: skipped ({e})", f.file));
                continue;
            }
        };
        if only_generated && scene.objects.iter().any(|o| o.source != "procedural") {
            skipped.push(format!("{}: skipped (needs an external mesh)", f.file));
            continue;
        }
        let cache = Path::new("out/prt").join(path.file_stem().unwrap_or_default());
        let result = crate::render::load_or_precompute(&scene, &cache)
            .and_then(|(t, _)| Renderer::new(&scene, &t, f.size.0, f.size.1))
            .and_then(|r| mode_sheet(f.title, &r, f.panels))
            .and_then(|img| crate::io::write_png_atomic(&img, &out.join(f.file)));
        match result {
            Ok(()) => done.push(out.join(f.file).display().to_string()),
            Err(e) => skipped.push(format!("{}: failed ({e})", f.file)),
        }
    }
    (done, skipped)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_and_layout() {
        let a = image::RgbaImage::from_pixel(20, 10, image::Rgba([255, 0, 0, 255]));
        let s = sheet("AB", &[("x".into(), a.clone()), ("y".into(), a)]).unwrap();
        assert_eq!(s.width(), PAD + 2 * (20 + PAD));
        // The panel's pixels are where the layout puts them.
        assert_eq!(s.get_pixel(PAD + 1, TITLE_H + LABEL_H + 1).0, [255, 0, 0, 255]);
        // The title's 'A' leaves dark pixels in its box.
        let dark = (0..16)
            .flat_map(|x| (10..26).map(move |y| (x, y)))
            .filter(|&(x, y)| s.get_pixel(PAD + x, y).0[0] < 100)
            .count();
        assert!(dark > 10, "{dark}");
    }
}
