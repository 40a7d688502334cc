//! Lettering for the generated images (the figure sheets, the report's plots): the
//! public-domain 8×8 bitmap font of the `font8x8` crate, each font pixel drawn as a filled
//! square with tiny-skia, so the images are the same bytes everywhere.

use tiny_skia::{Paint, Pixmap, Rect, Transform};

/// Draws `text` with its top-left at (x, y), each font pixel `scale` pixels wide.
pub fn draw_text(pm: &mut Pixmap, x: f32, y: f32, text: &str, scale: f32, rgb: [u8; 3]) {
    let mut paint = Paint::default();
    paint.set_color_rgba8(rgb[0], rgb[1], rgb[2], 255);
    for (k, ch) in text.chars().enumerate() {
        let code = ch as usize;
        let glyph =
            if code < 128 { font8x8::legacy::BASIC_LEGACY[code] } else { font8x8::legacy::BASIC_LEGACY[b'?' as usize] };
        for (row, bits) in glyph.iter().enumerate() {
            for col in 0..8 {
                if bits & (1 << col) != 0 {
                    let r = Rect::from_xywh(
                        x + (k as f32 * 8.0 + col as f32) * scale,
                        y + row as f32 * scale,
                        scale,
                        scale,
                    );
                    if let Some(r) = r {
                        pm.fill_rect(r, &paint, Transform::identity(), None);
                    }
                }
            }
        }
    }
}
