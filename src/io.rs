//! Files in and out. Output files are written atomically: to a temporary file beside the
//! target, then renamed, so a crash or a full disk never leaves a half-written output under
//! the final name. Input files are read only when they are regular files within a size bound,
//! so a path to a device, a pipe or a folder is refused with its name, never read forever.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::raster::Framebuffer;

fn temp_path(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
    path.with_file_name(format!(".{name}.{}.tmp", std::process::id()))
}

/// The largest scene or settings text prtref reads (a scene file is a few kilobytes).
pub const MAX_TEXT_BYTES: u64 = 16 << 20;
/// The largest mesh file prtref reads: an OBJ of ~200 M triangles, more than the machines it
/// runs on can draw.
pub const MAX_MESH_BYTES: u64 = 16 << 30;

/// Reads a regular file of at most `max` bytes.
pub fn read_bytes(path: &Path, max: u64) -> Result<Vec<u8>, String> {
    use std::io::Read;
    let p = path.display();
    let meta = std::fs::metadata(path).map_err(|e| format!("{p}: cannot read: {e}"))?;
    if !meta.is_file() {
        let what = if meta.is_dir() { "a folder" } else { "not a regular file" };
        return Err(format!("{p}: cannot read: {what}"));
    }
    if meta.len() > max {
        return Err(format!("{p}: {} bytes, more than the {max} this input may have", meta.len()));
    }
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    let f = std::fs::File::open(path).map_err(|e| format!("{p}: cannot read: {e}"))?;
    // A file that grows while it is read stops at the bound all the same.
    f.take(max + 1).read_to_end(&mut bytes).map_err(|e| format!("{p}: cannot read: {e}"))?;
    if bytes.len() as u64 > max {
        return Err(format!("{p}: more than the {max} bytes this input may have"));
    }
    Ok(bytes)
}

/// Reads a regular UTF-8 text file of at most `max` bytes.
pub fn read_text(path: &Path, max: u64) -> Result<String, String> {
    String::from_utf8(read_bytes(path, max)?).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        format!("{}: not UTF-8 text (byte {at} is not valid UTF-8)", path.display())
    })
}

/// The largest image file prtref reads (a 16384² RGBA32F EXR is 4 GiB uncompressed; PNGs
/// of that size compress far below this).
pub const MAX_IMAGE_BYTES: u64 = 4 << 30;
/// Decoded images are at most this many pixels per side, like every image prtref renders.
pub const MAX_IMAGE_SIDE: u32 = crate::scene::MAX_IMAGE_SIDE as u32;
/// …and the decoder allocates at most this much for one image.
pub const MAX_IMAGE_ALLOC: u64 = 2 << 30;

/// Decodes an image file's bytes (PNG, OpenEXR or Radiance HDR, told by their content, not
/// the name), within [`MAX_IMAGE_SIDE`] and [`MAX_IMAGE_ALLOC`]; the error is the reason.
pub fn decode_image(bytes: &[u8]) -> Result<image::DynamicImage, String> {
    let mut r =
        image::ImageReader::new(std::io::Cursor::new(bytes)).with_guessed_format().map_err(|e| e.to_string())?;
    if r.format().is_none() {
        return Err("not a PNG, OpenEXR or HDR file".into());
    }
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(MAX_IMAGE_SIDE);
    limits.max_image_height = Some(MAX_IMAGE_SIDE);
    limits.max_alloc = Some(MAX_IMAGE_ALLOC);
    r.limits(limits);
    r.decode().map_err(|e| e.to_string())
}

/// Reads and decodes an image file by [`decode_image`]'s rules; `kind` ("image", "texture")
/// says in the message what the file was for.
pub fn read_image(path: &Path, kind: &str) -> Result<image::DynamicImage, String> {
    decode_image(&read_bytes(path, MAX_IMAGE_BYTES)?)
        .map_err(|e| format!("{}: cannot read {kind}: {e}", path.display()))
}

/// Writes `bytes` to `path` atomically, creating parent folders.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), String> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: cannot create folder: {e}", dir.display()))?;
    }
    let tmp = temp_path(path);
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    result.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        format!("{}: cannot write: {e}", path.display())
    })
}

/// Encodes an image (RGBA8, or the 8-bit grey of an edge mask) as PNG and writes it atomically.
pub fn write_png_atomic<P>(img: &image::ImageBuffer<P, Vec<P::Subpixel>>, path: &Path) -> Result<(), String>
where
    P: image::PixelWithColorType,
    [P::Subpixel]: image::EncodableLayout,
{
    let mut bytes = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png)
        .map_err(|e| format!("{}: cannot encode PNG: {e}", path.display()))?;
    write_atomic(path, &bytes)
}

/// Image files of a framebuffer's colour buffer: the application's side of
/// `raster::Framebuffer`, which itself knows nothing of files or formats.
pub trait FramebufferImages {
    /// The colour buffer as an 8-bit image (GL's unorm rule, `Framebuffer::read_rgba8`), top
    /// row first, as PNG stores it (read-back is bottom row first, as glReadPixels).
    fn to_image(&self) -> image::RgbaImage;
    /// Writes the colour buffer as PNG, atomically (temp file + rename).
    fn save_png(&self, path: &Path) -> Result<(), String>;
    /// Writes the colour buffer as a linear float OpenEXR image (top row first), atomically.
    fn save_exr(&self, path: &Path) -> Result<(), String>;
}

impl FramebufferImages for Framebuffer {
    fn to_image(&self) -> image::RgbaImage {
        let (w, h) = (self.width, self.height);
        let px = self.read_rgba8();
        image::RgbaImage::from_fn(w as u32, h as u32, |x, y| image::Rgba(px[(h - 1 - y as usize) * w + x as usize]))
    }

    fn save_png(&self, path: &Path) -> Result<(), String> {
        write_png_atomic(&self.to_image(), path)
    }

    fn save_exr(&self, path: &Path) -> Result<(), String> {
        let (w, h) = (self.width, self.height);
        let px = self.read_color();
        let img = image::Rgba32FImage::from_fn(w as u32, h as u32, |x, y| {
            image::Rgba(px[(h - 1 - y as usize) * w + x as usize])
        });
        let mut bytes = std::io::Cursor::new(Vec::new());
        image::DynamicImage::ImageRgba32F(img)
            .write_to(&mut bytes, image::ImageFormat::OpenExr)
            .map_err(|e| format!("{}: cannot encode EXR: {e}", path.display()))?;
        write_atomic(path, bytes.get_ref())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::raster::*;

    /// Read-back is bottom row first (glReadPixels), the image top row first (PNG).
    #[test]
    fn readback_is_bottom_up_and_png_top_down() {
        let mut fb = Framebuffer::new(70, 3, Attachments { color: true, depth: false, stencil: false }).unwrap();
        fb.clear_color([0.0; 4]);
        let st = RasterState::new(70, 3);
        // One triangle covering the centre of pixel (69, 0) only.
        let v = [[0.975f32, -1.0, 0.0, 1.0], [1.3, -1.0, 0.0, 1.0], [0.975, -0.4, 0.0, 1.0]];
        draw(&mut fb, &st, &Pass, &Red, &v, &[0, 1, 2], Topology::Triangles, Exec::Serial).unwrap();
        assert_eq!(fb.read_rgba8()[69], [255, 0, 0, 255]);
        let img = fb.to_image();
        assert_eq!(img.get_pixel(69, 2).0, [255, 0, 0, 255]);
        assert_eq!(img.get_pixel(69, 0).0, [0, 0, 0, 0]);
    }

    struct Pass;
    impl VertexShader<0> for Pass {
        type Vertex = [f32; 4];
        fn shade(&self, v: &[f32; 4]) -> VsOut<0> {
            VsOut { position: *v, varyings: [] }
        }
    }
    struct Red;
    impl FragmentShader<0> for Red {
        fn shade(&self, _: &Fragment<0>) -> Option<[f32; 4]> {
            Some([1.0, 0.0, 0.0, 1.0])
        }
    }
}
