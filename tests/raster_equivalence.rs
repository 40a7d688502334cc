//! The oracle: the fast engine draws exactly what the specification engine draws.
//!
//! Every case is a random draw (or two in a row) — random GL state, geometry and fragment
//! shader — drawn once by `Engine::Spec` and then by `Engine::Fast` with every instruction set
//! the CPU has, on 1, 2 and 8 threads and serially; the colour, depth and stencil bytes and
//! the draw's statistics must be the same every time. The fixed tests below add what random
//! small cases cannot reach: draws large enough to be cut into chunks of every size, shaded
//! small triangles with colour writes on the small-triangle quad loop, and meshes of shared
//! vertices.

mod common;

use std::sync::OnceLock;

use common::TestRng;
use proptest::prelude::*;
use prtref::raster::isa::Isa;
use prtref::raster::texture::{Filter, Sampler, Texture};
use prtref::raster::*;

/// A vertex: its clip position and three varyings, passed through.
type Vert = ([f32; 4], [f32; 3]);

/// The pass-through vertex shader; bit k of `FLAT` makes varying k flat.
struct Vs<const FLAT: u64>;

impl<const FLAT: u64> VertexShader<3> for Vs<FLAT> {
    type Vertex = Vert;
    const FLAT: u64 = FLAT;
    fn shade(&self, v: &Vert) -> VsOut<3> {
        VsOut { position: v.0, varyings: v.1 }
    }
}

/// What a fragment shader of the cases computes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    /// The varyings as a colour.
    Plain,
    /// Quad derivatives of varyings and of a function of them.
    Derivatives,
    /// A mipmapped texture, its LOD from the derivatives (trilinear, REPEAT).
    Texture,
    /// A depth compare of a shadow map, NEAREST.
    ShadowNearest,
    /// A depth compare of a shadow map, LINEAR (PCF).
    ShadowLinear,
    /// A depth compare, LINEAR, of a power-of-two shadow map that is a depth attachment
    /// (tiled storage, one tile still holding its clear value), with a quad form
    /// (`shade_quad`) that samples the four lanes at once (`Texture::shadow_proj4`), as the
    /// Fig. 9 shader does; the spec engine runs `shade`.
    ShadowQuad,
    /// gl_FragCoord and gl_FrontFacing.
    FragCoord,
    /// Declares varyings 0 and 2 only, and reads all three (varying 1 then reads 0).
    Partial,
}

const KINDS: [Kind; 8] = [
    Kind::Plain,
    Kind::Derivatives,
    Kind::Texture,
    Kind::ShadowNearest,
    Kind::ShadowLinear,
    Kind::ShadowQuad,
    Kind::FragCoord,
    Kind::Partial,
];

/// The textures the shaders sample.
struct Textures {
    color: Texture,
    shadow: Texture,
    /// 128 × 64, drawn by the spec engine into a depth attachment: random triangles over
    /// its left tile, the right tile left at its clear value.
    shadow_map: Texture,
}

fn textures() -> &'static Textures {
    static T: OnceLock<Textures> = OnceLock::new();
    T.get_or_init(|| {
        let mut rng = TestRng(99);
        let texels: Vec<[u8; 4]> = (0..32 * 16).map(|_| [0, 1, 2, 3].map(|_| (rng.next() & 0xff) as u8)).collect();
        let color = Texture::rgba8(32, 16, &texels, true).unwrap();
        let depths: Vec<f32> = (0..24 * 20).map(|_| rng.f()).collect();
        let mut fb = Framebuffer::new(128, 64, Attachments::DEPTH).unwrap();
        fb.clear_depth(0.625);
        let vertices: Vec<Vert> =
            (0..24).map(|_| ([rng.f() - 1.0, rng.f() * 2.0 - 1.0, rng.f() * 2.0 - 1.0, 1.0], [0.0; 3])).collect();
        let indices: Vec<u32> = (0..24).collect();
        let state = RasterState::new(128, 64).with_depth(CompareFunc::Less, true);
        draw_with(
            Engine::Spec,
            &mut fb,
            &state,
            &Vs::<0>,
            &NoColor,
            &vertices,
            &indices,
            Topology::Triangles,
            Exec::Serial,
        )
        .unwrap();
        let shadow_map = Texture::from_depth_attachment(fb).unwrap();
        Textures { color, shadow: Texture::r32f(24, 20, &depths, false).unwrap(), shadow_map }
    })
}

/// The cases' fragment shader; `DISCARDS` also makes it discard about a third of its
/// fragments.
struct Fs<const DISCARDS: bool> {
    kind: Kind,
}

impl<const DISCARDS: bool> FragmentShader<3> for Fs<DISCARDS> {
    const DISCARDS: bool = DISCARDS;

    fn varyings_read(&self) -> u64 {
        if self.kind == Kind::Partial { 0b101 } else { u64::MAX }
    }

    fn shade(&self, f: &Fragment<3>) -> Option<[f32; 4]> {
        let v = f.varyings;
        if DISCARDS && (v[0] * 7.0 - (v[0] * 7.0).floor()) > 0.6 {
            return None;
        }
        let t = textures();
        Some(match self.kind {
            Kind::Plain | Kind::Partial => [v[0], v[1], v[2], 1.0],
            Kind::Derivatives => [f.dfdx(0) * 16.0, f.dfdy(1) * 16.0, f.dfdx_of(|v| v[0] * v[2]) - f.dfdy(2), 1.0],
            Kind::Texture => {
                let (dx, dy) = ([f.dfdx(0), f.dfdx(1)], [f.dfdy(0), f.dfdy(1)]);
                t.color.sample(&Sampler::LINEAR_REPEAT, [v[0] * 3.0, v[1] * 2.0], dx, dy)
            }
            Kind::ShadowNearest | Kind::ShadowLinear | Kind::ShadowQuad => {
                let filter = if self.kind == Kind::ShadowNearest { Filter::Nearest } else { Filter::Linear };
                let map = if self.kind == Kind::ShadowQuad { &t.shadow_map } else { &t.shadow };
                let s = map.shadow_proj(&Sampler::shadow(filter), [v[0], v[1], v[2], 1.0]);
                [s, v[2], 0.0, 1.0]
            }
            Kind::FragCoord => {
                let c = f.frag_coord;
                [c[0] / 256.0, c[1] / 256.0, c[2], if f.front_facing { c[3] } else { -c[3] }]
            }
        })
    }

    fn shade_quad(&self, q: &Quad<3>, alive: [bool; 4]) -> [Option<[f32; 4]>; 4] {
        if self.kind != Kind::ShadowQuad || DISCARDS {
            return shader::shade_lanes(self, q, alive);
        }
        let (s, t, r) = (q.varying(0), q.varying(1), q.varying(2));
        let stpq = [s, t, r, [1.0; 4]];
        let lit = textures().shadow_map.shadow_proj4(&Sampler::shadow(Filter::Linear), stpq, alive);
        std::array::from_fn(|l| alive[l].then_some([lit[l], r[l], 0.0, 1.0]))
    }
}

/// One draw of a case.
#[derive(Clone, Debug)]
struct Draw {
    state: RasterState,
    vertices: Vec<Vert>,
    indices: Vec<u32>,
    topology: Topology,
    kind: Kind,
    discards: bool,
    /// NoColor instead of `kind` (a shader that is never run unless it discards).
    no_color: bool,
    flat: bool,
}

/// A case: a target, its clear values, and draws in order.
#[derive(Clone, Debug)]
struct Case {
    size: (usize, usize),
    attachments: Attachments,
    clear: ([f32; 4], f32, u8),
    draws: Vec<Draw>,
}

/// What a drawing left: colour, depth and stencil bits, and each draw's statistics.
type Result = (Vec<[u32; 4]>, Vec<u32>, Vec<u8>, Vec<DrawStats>);

fn run_draw(engine: Engine, fb: &mut Framebuffer, d: &Draw, exec: Exec) -> DrawStats {
    macro_rules! go {
        ($vs:expr, $fs:expr) => {
            draw_with(engine, fb, &d.state, &$vs, &$fs, &d.vertices, &d.indices, d.topology, exec).unwrap()
        };
    }
    macro_rules! vs {
        ($fs:expr) => {
            if d.flat { go!(Vs::<0b010>, $fs) } else { go!(Vs::<0>, $fs) }
        };
    }
    match (d.no_color, d.discards) {
        (true, _) => vs!(NoColor),
        (false, true) => vs!(Fs::<true> { kind: d.kind }),
        (false, false) => vs!(Fs::<false> { kind: d.kind }),
    }
}

fn render(case: &Case, engine: Engine, exec: Exec) -> Result {
    let (w, h) = case.size;
    let mut fb = Framebuffer::new(w, h, case.attachments).unwrap();
    fb.clear_color(case.clear.0);
    fb.clear_depth(case.clear.1);
    fb.clear_stencil(case.clear.2);
    let stats = case.draws.iter().map(|d| run_draw(engine, &mut fb, d, exec)).collect();
    let color =
        if case.attachments.color { fb.read_color().iter().map(|c| c.map(f32::to_bits)).collect() } else { vec![] };
    let depth = if case.attachments.depth { fb.read_depth().iter().map(|d| d.to_bits()).collect() } else { vec![] };
    let stencil = if case.attachments.stencil { fb.read_stencil() } else { vec![] };
    (color, depth, stencil, stats)
}

fn pools() -> &'static [rayon::ThreadPool] {
    static P: OnceLock<[rayon::ThreadPool; 3]> = OnceLock::new();
    P.get_or_init(|| [1, 2, 8].map(|t| rayon::ThreadPoolBuilder::new().num_threads(t).build().unwrap()))
}

/// Draws the case with the spec engine, then with the fast one in every instruction set and
/// thread count; panics with the first difference. Returns the spec engine's result.
fn check(case: &Case) -> Result {
    let want = render(case, Engine::Spec, Exec::Serial);
    for isa in Isa::available() {
        for pool in pools() {
            let got = pool.install(|| isa.with(|| render(case, Engine::Fast, Exec::Parallel)));
            if got != want {
                panic!("{} on {} threads: {}", isa.name(), pool.current_num_threads(), difference(&want, &got, case));
            }
        }
        let got = isa.with(|| render(case, Engine::Fast, Exec::Serial));
        assert!(got == want, "{} serially: {}", isa.name(), difference(&want, &got, case));
    }
    want
}

/// Where two results first differ, for the failure message.
fn difference(want: &Result, got: &Result, case: &Case) -> String {
    let w = case.size.0;
    let at = |i: usize| format!("pixel ({}, {})", i % w, i / w);
    if want.3 != got.3 {
        return format!("statistics {:?} (spec) against {:?}", want.3, got.3);
    }
    if let Some(i) = (0..want.0.len()).find(|&i| want.0[i] != got.0[i]) {
        let f = |c: [u32; 4]| c.map(f32::from_bits);
        return format!("colour at {}: {:?} (spec) against {:?}", at(i), f(want.0[i]), f(got.0[i]));
    }
    if let Some(i) = (0..want.1.len()).find(|&i| want.1[i] != got.1[i]) {
        return format!(
            "depth at {}: {} (spec) against {}",
            at(i),
            f32::from_bits(want.1[i]),
            f32::from_bits(got.1[i])
        );
    }
    if let Some(i) = (0..want.2.len()).find(|&i| want.2[i] != got.2[i]) {
        return format!("stencil at {}: {} (spec) against {}", at(i), want.2[i], got.2[i]);
    }
    "no difference found".into()
}

const FUNCS: [CompareFunc; 8] = [
    CompareFunc::Never,
    CompareFunc::Less,
    CompareFunc::Equal,
    CompareFunc::LessEqual,
    CompareFunc::Greater,
    CompareFunc::NotEqual,
    CompareFunc::GreaterEqual,
    CompareFunc::Always,
];

const OPS: [StencilOp; 8] = [
    StencilOp::Keep,
    StencilOp::Zero,
    StencilOp::Replace,
    StencilOp::Incr,
    StencilOp::IncrWrap,
    StencilOp::Decr,
    StencilOp::DecrWrap,
    StencilOp::Invert,
];

fn pick<T: Copy>(rng: &mut TestRng, from: &[T]) -> T {
    from[(rng.next() % from.len() as u64) as usize]
}

fn chance(rng: &mut TestRng, p: f32) -> bool {
    rng.f() < p
}

fn stencil_face(rng: &mut TestRng) -> StencilFace {
    let mut byte = || (rng.next() & 0xff) as u8;
    let (reference, mask, write_mask) = (byte(), byte() | 0x0f, byte() | 0x03);
    StencilFace {
        func: pick(rng, &FUNCS),
        reference,
        mask,
        write_mask,
        sfail: pick(rng, &OPS),
        dpfail: pick(rng, &OPS),
        dppass: pick(rng, &OPS),
    }
}

/// Random GL state for a w × h target: every depth and stencil function and operation, masks,
/// culling, polygon offset, scissor, viewport and polygon mode.
fn random_state(rng: &mut TestRng, w: usize, h: usize) -> RasterState {
    let mut s = RasterState::new(w, h);
    s.depth_test = chance(rng, 0.75);
    s.depth_func = pick(rng, &FUNCS);
    s.depth_write = chance(rng, 0.8);
    s.stencil_test = chance(rng, 0.4);
    s.stencil_front = stencil_face(rng);
    s.stencil_back = if chance(rng, 0.5) { stencil_face(rng) } else { s.stencil_front };
    s.cull = pick(rng, &[CullFace::None, CullFace::None, CullFace::Back, CullFace::Front, CullFace::FrontAndBack]);
    s.front_face = pick(rng, &[FrontFace::Ccw, FrontFace::Cw]);
    if chance(rng, 0.3) {
        s.polygon_offset = Some(PolygonOffset { factor: rng.f() * 4.0 - 2.0, units: rng.f() * 8.0 - 4.0 });
    }
    if chance(rng, 0.3) {
        let (x, y) = ((rng.f() * w as f32) as i64 - 4, (rng.f() * h as f32) as i64 - 4);
        s.scissor =
            Some(Rect { x, y, width: (rng.f() * w as f32) as i64 + 1, height: (rng.f() * h as f32) as i64 + 1 });
    }
    if chance(rng, 0.3) {
        let side = |rng: &mut TestRng, n: usize| (rng.f() as f64 * 1.5 + 0.2) * n as f64;
        let (vw, vh) = (side(rng, w), side(rng, h));
        let (x, y) = ((rng.f() as f64 - 0.3) * w as f64, (rng.f() as f64 - 0.3) * h as f64);
        s.viewport = Viewport { x, y, width: vw, height: vh };
    }
    if chance(rng, 0.15) {
        s.polygon_mode = PolygonMode::Line;
    }
    if chance(rng, 0.2) {
        s.color_mask = [0; 4].map(|_| chance(rng, 0.6));
    }
    s
}

/// A clip-space vertex: near the view volume (so some cross each plane), with w from 0.1 to 3
/// (w = 1 a quarter of the time: the affine path), sometimes w < 0, sometimes not finite;
/// `centres` puts x and y on a pixel centre of a w × h viewport (edges through centres).
fn random_vertex(rng: &mut TestRng, around: [f32; 2], extent: f32, size: (usize, usize), centres: bool) -> Vert {
    let mut x = around[0] + (rng.f() * 2.0 - 1.0) * extent;
    let mut y = around[1] + (rng.f() * 2.0 - 1.0) * extent;
    if centres {
        let snap = |c: f32, n: usize| (((c + 1.0) * 0.5 * n as f32).floor() + 0.5) / n as f32 * 2.0 - 1.0;
        (x, y) = (snap(x, size.0), snap(y, size.1));
    }
    let z = rng.f() * 2.4 - 1.2;
    let w = match rng.next() % 8 {
        0 | 1 => 1.0,
        2 if !centres && chance(rng, 0.3) => -(0.1 + rng.f()),
        _ => 0.1 + rng.f() * 2.9,
    };
    let w = if centres { 1.0 } else { w };
    let mut p = [x * w, y * w, z * w, w];
    if chance(rng, 0.01) {
        p[(rng.next() % 4) as usize] = pick(rng, &[f32::NAN, f32::INFINITY, f32::NEG_INFINITY]);
    }
    (p, [rng.f(), rng.f() * 2.0 - 0.5, rng.f()])
}

/// Random geometry: a soup (each vertex used once), a grid of shared vertices (each used
/// about six times), or random indices into a pool; triangles of every size from a pixel to
/// the whole view, thin and near-degenerate ones, and lines.
fn random_geometry(rng: &mut TestRng, size: (usize, usize)) -> (Vec<Vert>, Vec<u32>, Topology) {
    let topology = if chance(rng, 0.12) { Topology::Lines } else { Topology::Triangles };
    let per = if topology == Topology::Lines { 2 } else { 3 };
    let centres = chance(rng, 0.25);
    let pixel = 2.0 / size.0.max(size.1) as f32;
    let extent = |rng: &mut TestRng| match rng.next() % 4 {
        0 => pixel * (0.5 + rng.f() * 3.0),
        1 => pixel * (2.0 + rng.f() * 12.0),
        2 => 0.3 + rng.f() * 0.6,
        _ => 1.0 + rng.f() * 2.0,
    };
    match rng.next() % 3 {
        0 => {
            let n = 1 + (rng.next() % 50) as usize;
            let mut v = vec![];
            for _ in 0..n {
                let around = [rng.f() * 2.4 - 1.2, rng.f() * 2.4 - 1.2];
                let e = extent(rng);
                let mut prim: Vec<Vert> = (0..per).map(|_| random_vertex(rng, around, e, size, centres)).collect();
                if chance(rng, 0.1) {
                    // Thin: the last vertex next to the first.
                    let (a, last) = (prim[0].0, per - 1);
                    prim[last].0 = [a[0] + pixel * 0.01, a[1] - pixel * 0.02, a[2], a[3]];
                }
                v.extend(prim);
            }
            let idx = (0..v.len() as u32).collect();
            (v, idx, topology)
        }
        1 => {
            // A grid of (n + 1)² shared vertices over a random rectangle, jittered.
            let n = 2 + (rng.next() % 12) as usize;
            let (x0, y0) = (rng.f() * 1.6 - 1.3, rng.f() * 1.6 - 1.3);
            let (sx, sy) = (extent(rng) * 1.5, extent(rng) * 1.5);
            let mut v = vec![];
            for j in 0..=n {
                for i in 0..=n {
                    let c = [x0 + sx * i as f32 / n as f32, y0 + sy * j as f32 / n as f32];
                    v.push(random_vertex(rng, c, sx.min(sy) * 0.2 / n as f32, size, centres));
                }
            }
            let mut idx = vec![];
            let at = |i: usize, j: usize| (j * (n + 1) + i) as u32;
            for j in 0..n {
                for i in 0..n {
                    if topology == Topology::Lines {
                        idx.extend([at(i, j), at(i + 1, j), at(i, j), at(i, j + 1)]);
                    } else {
                        idx.extend([
                            at(i, j),
                            at(i + 1, j),
                            at(i + 1, j + 1),
                            at(i, j),
                            at(i + 1, j + 1),
                            at(i, j + 1),
                        ]);
                    }
                }
            }
            (v, idx, topology)
        }
        _ => {
            let around = [rng.f() - 0.5, rng.f() - 0.5];
            let e = extent(rng);
            let pool: Vec<Vert> =
                (0..4 + rng.next() % 20).map(|_| random_vertex(rng, around, e, size, centres)).collect();
            let n = per * (1 + (rng.next() % 40) as usize);
            let idx = (0..n).map(|_| (rng.next() % pool.len() as u64) as u32).collect();
            (pool, idx, topology)
        }
    }
}

fn random_case(seed: u64) -> Case {
    let mut rng = TestRng(seed);
    let size = (1 + (rng.next() % 150) as usize, 1 + (rng.next() % 140) as usize);
    let attachments = loop {
        let a =
            Attachments { color: chance(&mut rng, 0.8), depth: chance(&mut rng, 0.8), stencil: chance(&mut rng, 0.5) };
        if a.color || a.depth || a.stencil {
            break a;
        }
    };
    let clear = ([rng.f(), rng.f(), rng.f(), rng.f()], rng.f(), (rng.next() & 0xff) as u8);
    let draws = (0..1 + rng.next() % 2)
        .map(|_| {
            let (vertices, indices, topology) = random_geometry(&mut rng, size);
            Draw {
                state: random_state(&mut rng, size.0, size.1),
                vertices,
                indices,
                topology,
                kind: pick(&mut rng, &KINDS),
                discards: chance(&mut rng, 0.3),
                no_color: chance(&mut rng, 0.15),
                flat: chance(&mut rng, 0.3),
            }
        })
        .collect();
    Case { size, attachments, clear, draws }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    /// Random state × geometry × shader: the same bytes from both engines.
    #[test]
    fn random_draws_are_the_spec_engines(seed in any::<u64>()) {
        check(&random_case(seed));
    }
}

/// The random cases reach what they are meant to: drawn pixels, discards, culling, clipping,
/// non-finite vertices and lines (a generator that stopped reaching them would let the
/// property pass on nothing).
#[test]
fn random_cases_reach_every_feature() {
    let (mut drawn, mut lines, mut non_finite, mut offset, mut stencil) = (0, 0, 0, 0, 0);
    let mut shaded = [0usize; KINDS.len()];
    for seed in 0..200 {
        let case = random_case(seed);
        let r = render(&case, Engine::Spec, Exec::Serial);
        drawn += r.3.iter().map(|s| s.rasterized).sum::<usize>();
        non_finite += r.3.iter().map(|s| s.non_finite).sum::<usize>();
        for (d, s) in case.draws.iter().zip(&r.3) {
            if !d.no_color && !d.discards {
                shaded[KINDS.iter().position(|&k| k == d.kind).unwrap()] += s.rasterized;
            }
        }
        for d in &case.draws {
            lines += (d.topology == Topology::Lines || d.state.polygon_mode == PolygonMode::Line) as usize;
            offset += d.state.polygon_offset.is_some() as usize;
            stencil += (d.state.stencil_test && case.attachments.stencil) as usize;
        }
    }
    assert!(
        drawn > 2000 && lines > 20 && non_finite > 10 && offset > 50 && stencil > 30,
        "{drawn} {lines} {non_finite} {offset} {stencil}"
    );
    assert!(shaded.iter().all(|&n| n > 20), "triangles rasterized per shader kind: {shaded:?}");
}

/// Small shaded triangles with colour writes (the small-triangle quad loop, from records and
/// from shared vertices), in draws large enough to be cut into chunks of 4,096, 2,500 and
/// 1,024 triangles on 1, 2 and 8 threads, under the common state and under stencil, late
/// tests and partial colour masks.
#[test]
fn large_draws_of_small_shaded_triangles() {
    let (w, h) = (320, 200);
    let mut rng = TestRng(5);
    let mut soup: Vec<Vert> = vec![];
    for _ in 0..20_000 {
        let around = [rng.f() * 2.0 - 1.0, rng.f() * 2.0 - 1.0];
        let centres = chance(&mut rng, 0.3);
        for _ in 0..3 {
            let mut v = random_vertex(&mut rng, around, 0.04, (w, h), centres);
            v.0 = [v.0[0] / v.0[3], v.0[1] / v.0[3], (v.0[2] / v.0[3]).clamp(-0.9, 0.9), 1.0];
            if !centres && chance(&mut rng, 0.5) {
                v.0 = v.0.map(|c| c * 2.5);
            }
            soup.push(v);
        }
    }
    let soup_idx: Vec<u32> = (0..soup.len() as u32).collect();
    let mut common = RasterState::new(w, h).with_depth(CompareFunc::Less, true);
    common.cull = CullFace::Back;
    let mut stencilled = common.with_stencil(StencilFace { dppass: StencilOp::Incr, ..Default::default() });
    stencilled.stencil_back.dppass = StencilOp::Decr;
    stencilled.cull = CullFace::None;
    let mut masked = common;
    masked.color_mask = [true, false, true, false];
    let mut draws = vec![];
    for (state, kind, discards) in [
        (common, Kind::Plain, false),
        (common, Kind::Texture, false),
        (stencilled, Kind::Derivatives, false),
        (masked, Kind::FragCoord, true),
    ] {
        draws.push(Draw {
            state,
            vertices: soup.clone(),
            indices: soup_idx.clone(),
            topology: Topology::Triangles,
            kind,
            discards,
            no_color: false,
            flat: kind == Kind::Plain,
        });
    }
    let case = Case { size: (w, h), attachments: Attachments::ALL, clear: ([0.0; 4], 1.0, 0), draws };
    let r = check(&case);
    let written = r.1.iter().filter(|&&d| d != 1f32.to_bits()).count();
    assert!(written > w * h / 2, "{written} pixels drawn");
}

/// A mesh of shared vertices (the path that sets small triangles up in the tiles) in a large
/// draw, shaded, with polygon offset and a depth-only pass of it.
#[test]
fn large_meshes_of_shared_vertices() {
    let (w, h) = (300, 220);
    let mut rng = TestRng(11);
    let n = 90;
    let mut v: Vec<Vert> = vec![];
    for j in 0..=n {
        for i in 0..=n {
            let c = [-1.1 + 2.2 * i as f32 / n as f32, -1.1 + 2.2 * j as f32 / n as f32];
            let mut p = random_vertex(&mut rng, c, 0.004, (w, h), false);
            let wv = 0.5 + (i + j) as f32 / (2 * n) as f32;
            p.0 = [c[0] * wv, c[1] * wv, (rng.f() * 1.6 - 0.8) * wv, wv];
            v.push(p);
        }
    }
    let mut idx = vec![];
    let at = |i: usize, j: usize| (j * (n + 1) + i) as u32;
    for j in 0..n {
        for i in 0..n {
            idx.extend([at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
        }
    }
    let mut offset = RasterState::new(w, h).with_depth(CompareFunc::LessEqual, true);
    offset.polygon_offset = Some(PolygonOffset { factor: 1.5, units: 2.0 });
    let plain = RasterState::new(w, h).with_depth(CompareFunc::Less, true);
    let draw = |state, kind, no_color| Draw {
        state,
        vertices: v.clone(),
        indices: idx.clone(),
        topology: Topology::Triangles,
        kind,
        discards: false,
        no_color,
        flat: true,
    };
    let shaded = Case {
        size: (w, h),
        attachments: Attachments::COLOR_DEPTH,
        clear: ([0.0; 4], 1.0, 0),
        draws: vec![draw(plain, Kind::ShadowLinear, false), draw(offset, Kind::Plain, false)],
    };
    check(&shaded);
    let depth_only = Case {
        size: (w, h),
        attachments: Attachments::DEPTH,
        clear: ([0.0; 4], 1.0, 0),
        draws: vec![draw(offset, Kind::Plain, true)],
    };
    let r = check(&depth_only);
    assert!(r.1.iter().filter(|&&d| d != 1f32.to_bits()).count() > w * h / 2);
}
