//! The edge mask of a frame (`frames/frame_NNN.edges.png` in a bundle): the pixels where a
//! conformant backend may legitimately differ from prtref by more than interpolation noise,
//! because which surface a pixel shows is decided by sub-pixel or depth rounding.
//!
//! - **Silhouette** (255): within 1 pixel of a boundary between two objects, or between an
//!   object and the background — the pixel's 3×3 neighbourhood holds more than one object.
//! - **Crease** (128), within one object:
//!   - within 1 pixel of a pixel where a second triangle nearly ties with the visible one in
//!     depth: its depth differs from the visible depth by less than the two depth planes'
//!     slopes differ over one pixel, |z − z₀| ≤ |∂ₓz − ∂ₓz₀| + |∂ᵧz − ∂ᵧz₀| (+ 2⁻²⁰). That is
//!     where one face folds behind another (a contour, the shelf's boards meeting) or two
//!     parts of one mesh cut through each other: a pixel's winner there moves with the
//!     depth's last bits;
//!   - a pixel next to one showing another triangle, whose colour in the frame differs from it
//!     by more than 8 levels: a hard edge (unwelded faces, a texture seam), where a centre a
//!     sub-pixel step from the edge takes the other face's colour.
//! - Everything else (0) is interior, where a difference over the tolerance is a bug.
//!
//! Found by two passes through the rasterizer with the frame's camera: an item buffer (object,
//! triangle, and the depth plane's slopes, with the depth test on), then every fragment again
//! without the depth test, each marking its pixel when it nearly ties with the visible one.

use std::sync::atomic::{AtomicU8, Ordering};

use glam::{DMat4, DVec3};

use super::frame::{DrawObject, FrameInputs, ObjectInputs};
use crate::raster::{
    self, Attachments, CompareFunc, Exec, Fragment, FragmentShader, Framebuffer, RasterState, Topology, VertexShader,
    VsOut,
};

pub const SILHOUETTE: u8 = 255;
pub const CREASE: u8 = 128;

/// Varyings: object id + 1 and triangle id (flat), clip z and clip w (their ratio at a pixel
/// is its NDC depth).
const V: usize = 4;

struct ItemVs {
    mvp: DMat4,
}

impl VertexShader<V> for ItemVs {
    type Vertex = (DVec3, f32, f32);
    const FLAT: u64 = 0b11;
    fn shade(&self, v: &Self::Vertex) -> VsOut<V> {
        let c = self.mvp * v.0.extend(1.0);
        VsOut {
            position: [c.x as f32, c.y as f32, c.z as f32, c.w as f32],
            varyings: [v.1, v.2, c.z as f32, c.w as f32],
        }
    }
}

/// ∂z_window/∂x and ∂y of the fragment's depth plane (½ of NDC's).
fn slopes(f: &Fragment<V>) -> (f32, f32) {
    let z = |v: &[f32; V]| v[2] / v[3];
    (0.5 * f.dfdx_of(z), 0.5 * f.dfdy_of(z))
}

/// Pass 1: (object + 1, triangle, ∂z/∂x, ∂z/∂y) of the visible fragment.
struct ItemFs;

impl FragmentShader<V> for ItemFs {
    fn shade(&self, f: &Fragment<V>) -> Option<[f32; 4]> {
        let (dx, dy) = slopes(f);
        Some([f.varyings[0], f.varyings[1], dx, dy])
    }
}

/// Pass 2: marks the pixel of a fragment of the visible object, from another triangle, that
/// nearly ties with the visible one.
struct TieFs<'a> {
    items: &'a [[f32; 4]],
    depth: &'a [f32],
    width: usize,
    marks: &'a [AtomicU8],
}

impl FragmentShader<V> for TieFs<'_> {
    fn shade(&self, f: &Fragment<V>) -> Option<[f32; 4]> {
        let i = (f.frag_coord[1] - 0.5) as usize * self.width + (f.frag_coord[0] - 0.5) as usize;
        let seen = self.items[i];
        if seen[0] == f.varyings[0] && seen[1] != f.varyings[1] {
            let (dx, dy) = slopes(f);
            let gap = (f.frag_coord[2] - self.depth[i]).abs();
            if gap <= (dx - seen[2]).abs() + (dy - seen[3]).abs() + 1.0 / 1_048_576.0 {
                self.marks[i].store(1, Ordering::Relaxed);
            }
        }
        None
    }
}

/// The mask of one hybrid frame whose image is `frame` (top row first, as its PNG), rows top
/// first.
pub fn edge_mask(
    inputs: &FrameInputs,
    objects: &[(ObjectInputs, &DrawObject)],
    frame: &image::RgbaImage,
) -> image::GrayImage {
    let (w, h) = (inputs.width, inputs.height);
    let view = DMat4::from_cols_array(&inputs.view) * DMat4::from_cols_array(&inputs.model);
    let vs = ItemVs { mvp: DMat4::from_cols_array(&inputs.projection) * view };
    // One vertex per triangle corner, so that the triangle's id can be a flat varying.
    let soups: Vec<Vec<(DVec3, f32, f32)>> = objects
        .iter()
        .enumerate()
        .map(|(k, (_, d))| {
            d.indices
                .chunks_exact(3)
                .enumerate()
                .flat_map(|(t, tri)| {
                    tri.iter().map(move |&i| (d.vertices[i as usize].position, (k + 1) as f32, t as f32))
                })
                .collect()
        })
        .collect();
    let mut fb = Framebuffer::new(w, h, Attachments::COLOR_DEPTH).expect("the frame's size is valid");
    fb.clear_color([0.0; 4]);
    let st = RasterState::new(w, h).with_depth(CompareFunc::Less, true);
    let indices: Vec<Vec<u32>> = soups.iter().map(|s| (0..s.len() as u32).collect()).collect();
    for (s, idx) in soups.iter().zip(&indices) {
        raster::draw(&mut fb, &st, &vs, &ItemFs, s, idx, Topology::Triangles, Exec::Parallel).expect("valid indices");
    }
    let (items, depth) = (fb.read_color(), fb.read_depth());
    let marks: Vec<AtomicU8> = (0..w * h).map(|_| AtomicU8::new(0)).collect();
    let tie = TieFs { items: &items, depth: &depth, width: w, marks: &marks };
    // No depth test and no colour (every fragment discards): the target is left as it is.
    let all = RasterState::new(w, h);
    for (s, idx) in soups.iter().zip(&indices) {
        raster::draw(&mut fb, &all, &vs, &tie, s, idx, Topology::Triangles, Exec::Parallel).expect("valid indices");
    }
    let object = |x: usize, y: usize| items[y * w + x][0];
    let colour = |x: usize, y: usize| frame.get_pixel(x as u32, (h - 1 - y) as u32).0;
    let jump = |x: usize, y: usize, i: usize, j: usize| {
        let (p, q) = (items[y * w + x], items[j * w + i]);
        let (a, b) = (colour(x, y), colour(i, j));
        p[0] == q[0] && p[1] != q[1] && (0..3).any(|c| a[c].abs_diff(b[c]) > 8)
    };
    let near = |x: usize, y: usize, f: &dyn Fn(usize, usize) -> bool| {
        (y.saturating_sub(1)..(y + 2).min(h)).any(|j| (x.saturating_sub(1)..(x + 2).min(w)).any(|i| f(i, j)))
    };
    image::GrayImage::from_fn(w as u32, h as u32, |x, row| {
        let (x, y) = (x as usize, h - 1 - row as usize);
        let o = object(x, y);
        let v = if near(x, y, &|i, j| object(i, j) != o) {
            SILHOUETTE
        } else if near(x, y, &|i, j| marks[j * w + i].load(Ordering::Relaxed) != 0 || jump(x, y, i, j)) {
            CREASE
        } else {
            0
        };
        image::Luma([v])
    })
}
