//! The kit's cases, one per rule (docs/conformance.md lists them with their tolerances).
//!
//! Each case keeps every other rule out of its way: vertices on quarter-pixel positions unless
//! sub-pixel precision is the rule, no edge through a pixel centre unless the tie rule is,
//! depth values in [0.5, 1] wherever the depth test is on, no vertex outside the view volume
//! unless clipping is the rule, colours in [0, 1] unless the unclamped colour is. So a backend
//! that breaks one rule fails that rule's case alone (`tests/conformance.rs` proves it for
//! every emulated mistake).

use super::{Case, Clear, Draw, KitFile, Shader, State, TextureDesc, TextureFormat, Tolerance, Vertex};
use crate::raster::texture::{Filter, Wrap};
use crate::raster::{CompareFunc, PolygonOffset, StencilFace, StencilOp};

/// Every case is 64×64: a power of two, so that window coordinates on a 1/256 grid are exact
/// in f32 clip coordinates.
const N: usize = 64;

/// A clip-space position (w = 1) for window coordinates (x, y) and NDC depth z.
fn win(x: f64, y: f64, z: f64) -> [f32; 4] {
    [(2.0 * x / N as f64 - 1.0) as f32, (2.0 * y / N as f64 - 1.0) as f32, z as f32, 1.0]
}

/// A clip position moved to the nearest window position k/2 + 1/4 (same w and z): on the
/// quarter-pixel grid, so that a projected vertex asks nothing of sub-pixel precision, and a
/// quarter pixel off every pixel centre's row and column.
fn on_grid(c: glam::DVec4) -> [f32; 4] {
    let grid = |ndc: f64| (((ndc + 1.0) * N as f64 / 2.0 - 0.25) * 2.0).round() / 2.0 + 0.25;
    let grid = |ndc: f64| grid(ndc) * 2.0 / N as f64 - 1.0;
    [(grid(c.x / c.w) * c.w) as f32, (grid(c.y / c.w) * c.w) as f32, c.z as f32, c.w as f32]
}

fn vert(position: [f32; 4], attributes: &[f32]) -> Vertex {
    Vertex { position, attributes: attributes.to_vec() }
}

/// The rectangle [x0, x1] × [y0, y1] (window) at NDC depth z(x, y), with attributes per
/// corner (bottom-left, bottom-right, top-right, top-left), as two CCW triangles.
fn rect(
    x0: f64,
    y0: f64,
    x1: f64,
    y1: f64,
    z: impl Fn(f64, f64) -> f64,
    attrs: [&[f32]; 4],
) -> (Vec<Vertex>, Vec<u32>) {
    let corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)];
    let vertices = corners.iter().zip(attrs).map(|(&(x, y), a)| vert(win(x, y, z(x, y)), a)).collect();
    (vertices, vec![0, 1, 2, 0, 2, 3])
}

fn flat(x0: f64, y0: f64, x1: f64, y1: f64, z: f64) -> (Vec<Vertex>, Vec<u32>) {
    rect(x0, y0, x1, y1, |_, _| z, [&[]; 4])
}

fn draw(state: State, shader: Shader, (vertices, indices): (Vec<Vertex>, Vec<u32>)) -> Draw {
    Draw { state, shader, vertices, indices }
}

fn constant(c: [f32; 3]) -> Shader {
    Shader::Constant { color: [c[0], c[1], c[2], 1.0] }
}

fn depth_state(func: CompareFunc) -> State {
    State { depth_test: true, depth_func: func, ..State::default() }
}

fn stencil_state(face: StencilFace) -> State {
    State { stencil: Some([face, face]), ..State::default() }
}

const BLACK: Clear = Clear { color: [0.0, 0.0, 0.0, 1.0], depth: 1.0, stencil: 0 };

struct Meta {
    rule: &'static str,
    title: &'static str,
    section: &'static str,
    doc: &'static str,
    expect: &'static str,
    tolerance: (f64, usize),
    reason: &'static str,
}

fn case(m: Meta, clear: Clear, textures: Vec<TextureDesc>, draws: Vec<Draw>) -> Case {
    Case {
        rule: m.rule.into(),
        title: m.title.into(),
        section: m.section.into(),
        doc: m.doc.into(),
        expect: m.expect.into(),
        tolerance: Tolerance { levels: m.tolerance.0, max_bad_pixels: m.tolerance.1 },
        reason: m.reason.into(),
        width: N,
        height: N,
        clear,
        textures,
        draws,
    }
}

/// Every case with the files it needs, in the kit's order.
pub fn all() -> Vec<(Case, Vec<KitFile>)> {
    let plain = |c: Case| (c, vec![]);
    vec![
        plain(shared_edges()),
        plain(subpixel_precision()),
        plain(near_far()),
        plain(w_negative()),
        plain(guard_band()),
        plain(window_mapping()),
        plain(polygon_offset()),
        plain(stencil_operations()),
        plain(perspective()),
        texture_lod(),
        texture_trilinear(),
        shadow_pcf(),
        shadow_reference(),
        plain(unclamped_vertex_color()),
        fig9_specular_test(),
    ]
}

/// A stencil-counted fan, shown as colours: grey where drawn once, red where twice or more.
fn shared_edges() -> Case {
    // A fan about the pixel centre (32.5, 32.5) to 16 points on the square [8.25, 56.75]²:
    // each spoke runs along an integer direction, so it passes through pixel centres; the
    // square's sides pass through none (a quarter pixel off), so the union's coverage is the
    // same under any tie rule and only the shared spokes are asked.
    let c = (32.5, 32.5);
    let dirs: [(f64, f64); 16] = [
        (1.0, 0.0),
        (2.0, 1.0),
        (1.0, 1.0),
        (1.0, 2.0),
        (0.0, 1.0),
        (-1.0, 2.0),
        (-1.0, 1.0),
        (-2.0, 1.0),
        (-1.0, 0.0),
        (-2.0, -1.0),
        (-1.0, -1.0),
        (-1.0, -2.0),
        (0.0, -1.0),
        (1.0, -2.0),
        (1.0, -1.0),
        (2.0, -1.0),
    ];
    let half = 24.25;
    let mut vertices = vec![vert(win(c.0, c.1, 0.0), &[])];
    for (dx, dy) in dirs {
        let t = half / f64::max(dx.abs(), dy.abs());
        vertices.push(vert(win(c.0 + t * dx, c.1 + t * dy, 0.0), &[]));
    }
    let indices = (0..16u32).flat_map(|i| [0, 1 + i, 1 + (i + 1) % 16]).collect();
    let count = StencilFace { dppass: StencilOp::Incr, ..StencilFace::default() };
    let show = |func, reference| StencilFace { func, reference, ..StencilFace::default() };
    case(
        Meta {
            rule: "coverage.shared_edges",
            title: "triangles sharing an edge draw each pixel centre on it exactly once",
            section: "GL 4.6 §14.6.1",
            doc: "docs/raster.md §Coverage (tie rule)",
            expect: "a grey square: every pixel of the fan drawn once (stencil 1); red marks a pixel drawn twice, black inside the square one drawn by none",
            tolerance: (0.0, 0),
            reason: "GL leaves the tie rule open but requires that a centre on an edge shared by two triangles is drawn by exactly one of them; the square's outline avoids pixel centres, so any consistent rule gives this image",
        },
        BLACK,
        vec![],
        vec![
            draw(State { color_mask: [false; 4], ..stencil_state(count) }, constant([1.0; 3]), (vertices, indices)),
            draw(stencil_state(show(CompareFunc::Equal, 1)), constant([0.5; 3]), flat(0.0, 0.0, 64.0, 64.0, 0.0)),
            draw(stencil_state(show(CompareFunc::Less, 1)), constant([1.0, 0.0, 0.0]), flat(0.0, 0.0, 64.0, 64.0, 0.0)),
        ],
    )
}

/// Rectangles whose edges lie 3/64 to 7/64 of a pixel from pixel centres, inside or outside.
fn subpixel_precision() -> Case {
    let mut draws = vec![];
    for i in 0..5 {
        let d = (3 + i) as f64 / 64.0;
        // Column i: a rectangle whose left and bottom edges sit d inside the centres of
        // column 4 + 12i and row 8 (covered), whose right and top edges sit d short of the
        // next centres (not covered), and a second one with every edge d outside.
        let x = 4.0 + 12.0 * i as f64;
        draws.push(draw(
            State::default(),
            constant([0.2, 0.9, 0.3]),
            flat(x + 0.5 - d, 8.5 - d, x + 4.5 - d, 30.5 - d, 0.0),
        ));
        draws.push(draw(
            State::default(),
            constant([0.9, 0.5, 0.1]),
            flat(x + 0.5 + d, 34.5 + d, x + 4.5 + d, 56.5 + d, 0.0),
        ));
    }
    case(
        Meta {
            rule: "coverage.subpixel_precision",
            title: "vertices keep at least 4 sub-pixel bits",
            section: "GL 4.6 §14.6 (sub-pixel precision), §14.6.1",
            doc: "docs/raster.md §Primitives (snapping)",
            expect: "ten rectangles whose edges lie 3/64–7/64 px beside pixel centres: each covers exactly the centres strictly inside it",
            tolerance: (0.0, 0),
            reason: "GL requires sub-pixel precision but leaves it open; with 4 bits or more (prtref: 8) a vertex moves by at most 1/32 px, less than any edge's distance to a centre here, so coverage is exact",
        },
        BLACK,
        vec![],
        draws,
    )
}

/// A rectangle whose depth runs from −1.72 to 1.72 (NDC) bottom to top: clipped to the band
/// −1 ≤ z ≤ 1, whose edges (y = 15.75 and 48.25) lie between pixel rows.
fn near_far() -> Case {
    let z = |_: f64, y: f64| (y - 32.0) / 16.25;
    let sloped = |x: f64, y: f64| (x - 32.0) / 16.25 * 0.5 + (y - 32.0) / 16.25 * 0.5;
    case(
        Meta {
            rule: "clip.near_far",
            title: "primitives are clipped against the near and far planes",
            section: "GL 4.6 §13.7",
            doc: "docs/raster.md §Primitives (clipping)",
            expect: "a band of the left rectangle between y = 15.75 and 48.25, and of the right one the part where (x + y − 64)/32.5 ∈ [−1, 1]: the rest lies beyond the near or far plane",
            tolerance: (0.0, 2),
            reason: "GL leaves the precision of the clipped vertices open: up to 2 pixels whose centres lie within rounding of the clipped edges may differ",
        },
        BLACK,
        vec![],
        vec![
            draw(State::default(), constant([0.3, 0.6, 1.0]), rect(4.0, 4.0, 28.0, 60.0, z, [&[]; 4])),
            draw(State::default(), constant([1.0, 0.8, 0.2]), rect(36.25, 4.25, 60.25, 60.25, sloped, [&[]; 4])),
        ],
    )
}

/// A ground triangle that passes under and behind the eye (one vertex with w < 0).
fn w_negative() -> Case {
    let proj = crate::math::perspective(70f64.to_radians(), 1.0, 0.5, 20.0);
    let p = |x: f64, y: f64, z: f64| {
        let c = proj * glam::DVec4::new(x, y, z, 1.0);
        vert(if c.w > 0.0 { on_grid(c) } else { [c.x as f32, c.y as f32, c.z as f32, c.w as f32] }, &[])
    };
    case(
        Meta {
            rule: "clip.w_negative",
            title: "a primitive with a vertex behind the eye is clipped, not divided",
            section: "GL 4.6 §13.7",
            doc: "docs/raster.md §Primitives (clipping, divide)",
            expect: "the part of the ground triangle in front of the near plane: a wedge rising from the bottom edge",
            tolerance: (0.0, 2),
            reason: "the edges through the viewport come from vertices the clipper makes; GL leaves their precision open, so up to 2 pixels along them may differ",
        },
        BLACK,
        vec![],
        vec![draw(
            State::default(),
            constant([0.4, 0.9, 0.4]),
            (vec![p(-3.0, -1.0, -2.5), p(2.0, -1.0, -6.0), p(0.75, -1.0, 3.0)], vec![0, 1, 2]),
        )],
    )
}

/// A sliver triangle whose vertices lie 20,000 NDC units (640,000 px) outside.
fn guard_band() -> Case {
    let v = |x: f32, y: f32| vert([x, y, 0.0, 1.0], &[]);
    case(
        Meta {
            rule: "clip.guard_band",
            title: "coordinates far outside the viewport are clipped, not wrapped or saturated",
            section: "GL 4.6 §13.7, §13.8.1",
            doc: "docs/raster.md §Primitives (clipping)",
            expect: "a band between y ≈ 0.3x − 0.5 and y ≈ 0.3x + 0.1 (NDC) across the whole viewport",
            tolerance: (0.0, 2),
            reason: "guard-band rasterization is allowed and gives the same coverage up to the precision of the edge setup: up to 2 pixels along the band's edges",
        },
        BLACK,
        vec![],
        vec![draw(
            State::default(),
            constant([0.9, 0.3, 0.8]),
            (vec![v(-20000.0, -6000.5), v(20000.0, 5999.5), v(20000.0, 6000.7)], vec![0, 1, 2]),
        )],
    )
}

/// A depth ramp drawn with LESS against glClearDepth(0.75).
fn window_mapping() -> Case {
    let z = |x: f64, _: f64| (x - 8.0) / 48.0;
    case(
        Meta {
            rule: "depth.window_mapping",
            title: "window depth is z/w · ½ + ½ with glDepthRange(0, 1)",
            section: "GL 4.6 §13.8.1",
            doc: "docs/raster.md §Primitives (divide and viewport), §Targets",
            expect: "the ramp (NDC z from 0 at x = 8 to 1 at x = 56) drawn where its window depth is below the cleared 0.75: x < 32",
            tolerance: (0.0, 0),
            reason: "no latitude: the viewport transform of depth is exact arithmetic, and no pixel centre lies near the boundary (z_w = 0.7396 and 0.7604 on either side)",
        },
        Clear { depth: 0.75, ..BLACK },
        vec![],
        vec![draw(depth_state(CompareFunc::Less), constant([0.2, 0.7, 1.0]), rect(8.0, 8.0, 56.0, 56.0, z, [&[]; 4]))],
    )
}

/// A steep plane drawn three times: plain, with a slope offset and with a units offset.
fn polygon_offset() -> Case {
    let z = |x: f64, _: f64| x / 64.0;
    let plane = |x0, x1| rect(x0, 4.0, x1, 60.0, z, [&[]; 4]);
    let offset = |factor, units| State {
        polygon_offset: Some(PolygonOffset { factor, units }),
        ..depth_state(CompareFunc::Less)
    };
    case(
        Meta {
            rule: "depth.polygon_offset",
            title: "polygon offset moves a coplanar primitive by m·factor + r·units",
            section: "GL 4.6 §14.6.5",
            doc: "docs/raster.md §Attributes (polygon offset)",
            expect: "a steep plane drawn red, then again with glPolygonOffset(−1, 0) on the left half (green wins) and (0, −2) on the right half (blue wins): no red",
            tolerance: (0.0, 0),
            reason: "GL lets m be approximated and r be any resolvable difference, but any m·factor > 0 and any r > 0 make the coplanar copy win a LESS test",
        },
        BLACK,
        vec![],
        vec![
            draw(depth_state(CompareFunc::Less), constant([1.0, 0.0, 0.0]), plane(4.0, 60.0)),
            draw(offset(-1.0, 0.0), constant([0.0, 1.0, 0.0]), plane(4.0, 32.0)),
            draw(offset(0.0, -2.0), constant([0.0, 0.3, 1.0]), plane(32.0, 60.0)),
        ],
    )
}

/// Four strips, each taking the stencil buffer through a different sequence of operations,
/// then shown by EQUAL tests.
fn stencil_operations() -> Case {
    use StencilOp::*;
    let face = |func, reference, mask, write_mask, sfail, dpfail, dppass| StencilFace {
        func,
        reference,
        mask,
        write_mask,
        sfail,
        dpfail,
        dppass,
    };
    let keep = StencilFace::default();
    // Depth tested, not written: each strip's draws meet the same depth buffer.
    let with = |front: StencilFace, back: StencilFace| State {
        stencil: Some([front, back]),
        color_mask: [false; 4],
        depth_write: false,
        ..depth_state(CompareFunc::Less)
    };
    let strip = |i: usize, z: f64| flat(16.0 * i as f64, 0.0, 16.0 * (i + 1) as f64, 64.0, z);
    // A strip's quad turned clockwise (a back face).
    let back = |i: usize, z: f64| {
        let (v, _) = strip(i, z);
        (v, vec![0, 2, 1, 0, 3, 2])
    };
    let mut draws = vec![
        // The depth buffer at window z 0.75 everywhere, stencil untouched.
        draw(
            State { color_mask: [false; 4], ..depth_state(CompareFunc::Less) },
            constant([0.0; 3]),
            flat(0.0, 0.0, 64.0, 64.0, 0.5),
        ),
        // Strip 0: depth passes, REPLACE with 0x5a.
        draw(
            with(face(CompareFunc::Always, 0x5a, 0xff, 0xff, Keep, Keep, Replace), keep),
            constant([0.0; 3]),
            strip(0, 0.25),
        ),
    ];
    // Strip 1: the stencil test fails twice: INCR twice.
    for _ in 0..2 {
        draws.push(draw(
            with(face(CompareFunc::Never, 0, 0xff, 0xff, Incr, Zero, Zero), keep),
            constant([0.0; 3]),
            strip(1, 0.25),
        ));
    }
    // Strip 2: back faces behind the depth buffer: the back state's dpfail INVERT (0 → 0xff),
    // then DECR_WRAP through write mask 0x0f (→ 0xfe); the front state would zero it.
    let front_zero = face(CompareFunc::Always, 0, 0xff, 0xff, Zero, Zero, Zero);
    draws.push(draw(
        with(front_zero, face(CompareFunc::Always, 0, 0xff, 0xff, Keep, Invert, Keep)),
        constant([0.0; 3]),
        back(2, 0.75),
    ));
    draws.push(draw(
        with(front_zero, face(CompareFunc::Always, 0, 0xff, 0x0f, Keep, DecrWrap, Keep)),
        constant([0.0; 3]),
        back(2, 0.75),
    ));
    // Strip 3: EQUAL 0 under mask 0x0f passes: DECR_WRAP (0 → 0xff); then EQUAL 0x0f passes:
    // INCR saturates (0xff).
    draws.push(draw(
        with(face(CompareFunc::Equal, 0, 0x0f, 0xff, Zero, Zero, DecrWrap), keep),
        constant([0.0; 3]),
        strip(3, 0.25),
    ));
    draws.push(draw(
        with(face(CompareFunc::Equal, 0x0f, 0x0f, 0xff, Zero, Zero, Incr), keep),
        constant([0.0; 3]),
        strip(3, 0.25),
    ));
    for (value, colour) in
        [(0x5a, [1.0, 0.0, 0.0]), (2, [0.0, 1.0, 0.0]), (0xfe, [0.0, 0.4, 1.0]), (0xff, [1.0, 1.0, 1.0])]
    {
        let show = StencilFace { func: CompareFunc::Equal, reference: value, ..StencilFace::default() };
        draws.push(draw(stencil_state(show), constant(colour), flat(0.0, 0.0, 64.0, 64.0, 0.0)));
    }
    case(
        Meta {
            rule: "stencil.operations",
            title: "stencil tests, sfail/dpfail/dppass operations, masks and two-sided state",
            section: "GL 4.6 §17.3.3",
            doc: "docs/raster.md §State, §Per-fragment operations",
            expect: "four strips, left to right: red (0x5a, REPLACE), green (2, INCR on stencil fail twice), blue (0xfe: back faces' INVERT then DECR_WRAP through write mask 0x0f), white (0xff: DECR_WRAP of 0 under value mask 0x0f, then INCR saturating)",
            tolerance: (0.0, 0),
            reason: "no latitude: stencil arithmetic is exact",
        },
        BLACK,
        vec![],
        draws,
    )
}

/// A receding floor with a colour ramp along its depth.
fn perspective() -> Case {
    let proj = crate::math::perspective(60f64.to_radians(), 1.0, 0.5, 20.0);
    let p = |x: f64, z: f64, c: [f32; 4]| vert(on_grid(proj * glam::DVec4::new(x, -1.0, z, 1.0)), &c);
    let (near, far) = (-1.8, -12.0);
    let vertices = vec![
        p(-1.0, near, [0.0, 0.0, 0.2, 1.0]),
        p(1.0, near, [0.0, 1.0, 0.2, 1.0]),
        p(1.0, far, [1.0, 1.0, 0.2, 1.0]),
        p(-1.0, far, [1.0, 0.0, 0.2, 1.0]),
    ];
    case(
        Meta {
            rule: "varying.perspective",
            title: "varyings are interpolated perspective-correctly",
            section: "GL 4.6 §14.6.5 (eq. 14.9)",
            doc: "docs/raster.md §Attributes",
            expect: "a floor receding from z = −1.8 to −12: red rises with distance (half red at z = −6.9, a third of the way up the floor on screen), green across",
            tolerance: (1.0, 0),
            reason: "interpolation in f32 by another ordering moves a varying by a few ulps: at most 1 level after the unorm write",
        },
        BLACK,
        vec![],
        vec![draw(State::default(), Shader::Color { scale: 1.0 }, (vertices, vec![0, 1, 2, 0, 2, 3]))],
    )
}

/// A 64×64 texture whose levels are flat colours given level by level.
fn level_texture(name: &str, colours: &[[u8; 4]]) -> (TextureDesc, Vec<KitFile>) {
    let mut files = vec![];
    let mut size = N as u32;
    for (k, c) in colours.iter().enumerate() {
        files.push(KitFile::Png(
            format!("{name}.level{k}.png"),
            image::RgbaImage::from_pixel(size, size, image::Rgba(*c)),
        ));
        size = (size / 2).max(1);
    }
    let names = files
        .iter()
        .map(|f| match f {
            KitFile::Png(n, _) | KitFile::Npy(n, ..) => n.clone(),
        })
        .collect();
    (TextureDesc { format: TextureFormat::Rgba8, files: names }, files)
}

/// Columns of screen-aligned quads whose uv derivatives are 2^λ texels per pixel.
fn lod_columns(lambdas: &[f64]) -> Vec<Draw> {
    let mut draws = vec![];
    for (i, lambda) in lambdas.iter().enumerate() {
        let x0 = 4.0 + 12.0 * i as f64;
        let texels = lambda.exp2() / N as f64; // uv per pixel
        let (w, h) = (8.0, 48.0);
        let (du, dv) = ((w * texels) as f32, (h * texels) as f32);
        let shader = Shader::Texture {
            texture: 0,
            min_filter: Filter::LinearMipmapLinear,
            mag_filter: Filter::Linear,
            wrap: Wrap::Repeat,
        };
        draws.push(draw(
            State::default(),
            shader,
            rect(x0, 8.0, x0 + w, 8.0 + h, |_, _| 0.0, [&[0.0, 0.0], &[du, 0.0], &[du, dv], &[0.0, dv]]),
        ));
    }
    draws
}

fn texture_lod() -> (Case, Vec<KitFile>) {
    let colours = [
        [230, 25, 75, 255],
        [60, 180, 75, 255],
        [255, 225, 25, 255],
        [0, 130, 200, 255],
        [245, 130, 48, 255],
        [145, 30, 180, 255],
        [70, 240, 240, 255],
    ];
    let (t, files) = level_texture("levels", &colours);
    let c = case(
        Meta {
            rule: "texture.lod",
            title: "the level of detail λ = log2 ρ selects the mip level",
            section: "GL 4.6 §8.14.1",
            doc: "docs/raster.md §Textures",
            expect: "five columns with 1, 2, 4, 8, 16 texels per pixel, each the flat colour of level 0, 1, 2, 3, 4 (the levels are given one colour each)",
            tolerance: (1.0, 0),
            reason: "with axis-aligned derivatives every approximation GL allows for ρ is exact; f32 derivatives leave λ within a few ulps of an integer, and blending in the neighbouring level at that weight moves a colour by under 1 level",
        },
        BLACK,
        vec![t],
        lod_columns(&[0.0, 1.0, 2.0, 3.0, 4.0]),
    );
    (c, files)
}

fn texture_trilinear() -> (Case, Vec<KitFile>) {
    let (a, b) = ([0, 40, 200, 255], [200, 120, 0, 255]);
    let (t, files) = level_texture("alternate", &[a, b, a, b, a, b, a]);
    let c = case(
        Meta {
            rule: "texture.trilinear",
            title: "LINEAR_MIPMAP_LINEAR blends the two nearest levels by λ's fraction",
            section: "GL 4.6 §8.14.3",
            doc: "docs/raster.md §Textures",
            expect: "four columns at λ = 0.5, 1.5, 2.5, 3.5 on a texture whose levels alternate two colours: each the even mix (100, 80, 100)",
            tolerance: (3.0, 0),
            reason: "GL leaves the precision of λ and of the blend weight open: an approximate log2 or a 6-bit fraction moves the mix by up to 3 levels",
        },
        BLACK,
        vec![t],
        lod_columns(&[0.5, 1.5, 2.5, 3.5]),
    );
    (c, files)
}

/// A receiver over a depth texture whose left half is 0.25 and right half 1.0.
fn shadow_pcf() -> (Case, Vec<KitFile>) {
    let depth: Vec<f32> = (0..64).map(|i| if i % 8 < 4 { 0.25 } else { 1.0 }).collect();
    let files = vec![KitFile::Npy("depth.npy".into(), [8, 8], depth)];
    let t = TextureDesc { format: TextureFormat::R32f, files: vec!["depth.npy".into()] };
    let c = case(
        Meta {
            rule: "shadow.pcf",
            title: "LINEAR depth comparison compares each texel, then filters the results (PCF)",
            section: "GL 4.6 §8.23.1",
            doc: "docs/raster.md §Textures (depth compare)",
            expect: "black on the left (reference 0.5 > 0.25), white on the right, and between them an 8-pixel ramp: the bilinear blend of the four comparisons",
            tolerance: (4.0, 0),
            reason: "GL lets LINEAR weight the four comparisons in any way; prtref uses 8-bit bilinear weights like GPUs, and a unit with 6-bit weights differs by up to 4 levels",
        },
        BLACK,
        vec![t],
        vec![draw(
            State::default(),
            Shader::Shadow { texture: 0, filter: Filter::Linear },
            rect(
                0.0,
                0.0,
                64.0,
                64.0,
                |_, _| 0.0,
                [&[0.0, 0.0, 0.5, 1.0], &[1.0, 0.0, 0.5, 1.0], &[1.0, 1.0, 0.5, 1.0], &[0.0, 1.0, 0.5, 1.0]],
            ),
        )],
    );
    (c, files)
}

/// A reference running from −0.5 to 1.5 across a depth texture of 1.0 (a cleared map).
fn shadow_reference() -> (Case, Vec<KitFile>) {
    let files = vec![KitFile::Npy("cleared.npy".into(), [4, 4], vec![1.0; 16])];
    let t = TextureDesc { format: TextureFormat::R32f, files: vec!["cleared.npy".into()] };
    let c = case(
        Meta {
            rule: "shadow.reference_unclamped",
            title: "the depth-compare reference is not clamped for a floating-point depth texture",
            section: "GL 4.6 §8.23.1",
            doc: "docs/backends.md §State (shadow sampler)",
            expect: "white where the reference r/q ≤ 1 (x < 48), black beyond: a reference past the light's far plane fails LEQUAL even against 1.0",
            tolerance: (0.0, 0),
            reason: "no latitude for GL_DEPTH_COMPONENT32F: GL clamps the reference only for fixed-point depth formats",
        },
        BLACK,
        vec![t],
        vec![draw(
            State::default(),
            Shader::Shadow { texture: 0, filter: Filter::Nearest },
            rect(
                0.0,
                0.0,
                64.0,
                64.0,
                |_, _| 0.0,
                [&[0.5, 0.5, -0.5, 1.0], &[0.5, 0.5, 1.5, 1.0], &[0.5, 0.5, 1.5, 1.0], &[0.5, 0.5, -0.5, 1.0]],
            ),
        )],
    );
    (c, files)
}

/// Vertex colours up to 1.9, halved in the fragment shader.
fn unclamped_vertex_color() -> Case {
    case(
        Meta {
            rule: "fig8.unclamped_vertex_color",
            title: "a user varying keeps values above 1 until the framebuffer write",
            section: "GLSL 1.30+ (user out variables are not clamped); paper Fig. 8's vertexColor",
            doc: "docs/backends.md §State (vertexColor)",
            expect: "corner colours (1.8, 0.2, 1.2), (0.4, 1.9, 0.6), (1.6, 1.6, 0.1), (0.2, 0.8, 1.9) halved: bright where the colour exceeded 1, not flattened at 0.5",
            tolerance: (1.0, 0),
            reason: "interpolation in f32 by another ordering: at most 1 level",
        },
        BLACK,
        vec![],
        vec![draw(
            State::default(),
            Shader::Color { scale: 0.5 },
            rect(
                4.0,
                4.0,
                60.0,
                60.0,
                |_, _| 0.0,
                [&[1.8, 0.2, 1.2, 1.0], &[0.4, 1.9, 0.6, 1.0], &[1.6, 1.6, 0.1, 1.0], &[0.2, 0.8, 1.9, 1.0]],
            ),
        )],
    )
}

/// A highlight straddling a shadow boundary: Fig. 9 suppresses it where shadowed.
fn fig9_specular_test() -> (Case, Vec<KitFile>) {
    let files = vec![KitFile::Npy("half.npy".into(), [1, 2], vec![0.0, 1.0])];
    let t = TextureDesc { format: TextureFormat::R32f, files: vec!["half.npy".into()] };
    // uv, stpq (s across, r = 0.5), vEye = +z, vNormal tilting in x about +z (the highlight
    // at the centre column), vertexColor 0.3.
    let a = |s: f32, t: f32, nx: f32| [0.0, 0.0, s, t, 0.5, 1.0, 0.0, 0.0, 1.0, nx, 0.0, 1.0, 0.3, 0.3, 0.3];
    let c = case(
        Meta {
            rule: "fig9.specular_test",
            title: "Fig. 9 adds specular only where the shadow lookup is exactly 1 (shadow.r == 0.4)",
            section: "paper Fig. 9; GL 4.6 §8.23.1 (a lit texel compares to exactly 1.0)",
            doc: "docs/backends.md §State (shaders)",
            expect: "left half shadowed (0.6 × 0.3), right half lit (0.3 + the highlight): the highlight centred on the boundary shows on the right only",
            tolerance: (2.0, 0),
            reason: "normalize, reflect and pow(x, 64) in other f32 orderings move the highlight by up to 2 levels",
        },
        BLACK,
        vec![t],
        vec![draw(
            State::default(),
            Shader::Fig9 {
                shadow_texture: Some(0),
                shadow_filter: Filter::Nearest,
                calc_specular: true,
                material_specular: [1.0, 0.9, 0.6],
                light_specular: [1.0, 1.0, 1.0],
                light_eye: [0.0, 0.0, 1.0],
            },
            rect(
                0.0,
                0.0,
                64.0,
                64.0,
                |_, _| 0.0,
                [&a(0.0, 0.0, -0.25), &a(1.0, 0.0, 0.25), &a(1.0, 1.0, 0.25), &a(0.0, 1.0, -0.25)],
            ),
        )],
    );
    (c, files)
}
