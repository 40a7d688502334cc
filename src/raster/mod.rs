//! The rasterizer: OpenGL's pipeline for indexed triangles and lines, drawn by one of two
//! engines behind one `draw`.
//!
//! - `spec`: the specification engine. Each GL rule is one function named as GL names it,
//!   applied one primitive and one fragment at a time in API order (docs/raster.md).
//! - `fast`: the same rules, drawn by a binned, tiled, multi-threaded pipeline with SIMD
//!   inner loops (docs/engine.md). The default.
//!
//! The two give the same colour, depth and stencil bytes for every draw, on any thread count
//! and instruction set (`tests/raster_equivalence.rs`). What they share is plain already:
//! GL state (`state`), targets (`target`), the shader interface (`shader`, `lanes`),
//! clipping (`clip`), the line rule (`line`),
//! texture sampling (`texture`) and the window-space data (`window`).

mod arena;
pub mod clip;
pub mod fast;
pub mod lanes;
pub mod line;
pub mod shader;
pub mod spec;
pub mod state;
pub mod target;
pub mod texture;
pub mod window;

pub use fast::isa;
pub use shader::{Fragment, FragmentShader, NoColor, Quad, VertexShader, VsOut};
pub use state::{
    CompareFunc, CullFace, FrontFace, PolygonMode, PolygonOffset, RasterState, Rect, StencilFace, StencilOp, Viewport,
};
pub use target::{Attachments, Framebuffer, TILE};

use std::cell::Cell;
use std::sync::OnceLock;
use std::sync::atomic::{AtomicU8, Ordering};

/// glDrawElements' primitive types.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Topology {
    Triangles,
    Lines,
}

impl Topology {
    /// Indices a primitive takes: 3 for a triangle, 2 for a line.
    pub fn indices_per_primitive(self) -> usize {
        match self {
            Topology::Triangles => 3,
            Topology::Lines => 2,
        }
    }
}

/// How a draw may use threads. Both give identical bytes; `Serial` is for callers that are
/// already parallel (the hemi-cube runs one small target per vertex on each thread). The
/// specification engine always runs on the calling thread.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Exec {
    Parallel,
    Serial,
}

/// Which engine draws: both give the same bytes (`tests/raster_equivalence.rs`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Engine {
    /// The binned, tiled, parallel engine (docs/engine.md).
    Fast,
    /// The specification engine: scalar, one fragment at a time (docs/raster.md).
    Spec,
}

/// `Engine::set_default`'s choice: 0 none, else 1 + the engine's number.
static CHOSEN: AtomicU8 = AtomicU8::new(0);

thread_local! {
    /// `Engine::with`'s choice on this thread.
    static OVERRIDE: Cell<Option<Engine>> = const { Cell::new(None) };
}

impl Engine {
    /// Its name, as `--raster` and `PRTREF_RASTER` take it.
    pub fn name(self) -> &'static str {
        match self {
            Engine::Fast => "fast",
            Engine::Spec => "spec",
        }
    }

    /// The engine named `s` ("fast" or "spec").
    pub fn parse(s: &str) -> Result<Engine, String> {
        match s {
            "fast" => Ok(Engine::Fast),
            "spec" => Ok(Engine::Spec),
            _ => Err(format!("unknown rasterizer engine {s:?} (expected fast or spec)")),
        }
    }

    /// What `draw` uses: the `with` in force on this thread, else the engine `set_default`
    /// chose, else the one the environment variable `PRTREF_RASTER` names (read once; a name
    /// it does not know is said on stderr and ignored), else `Fast`.
    pub fn current() -> Engine {
        if let Some(e) = OVERRIDE.with(Cell::get) {
            return e;
        }
        match CHOSEN.load(Ordering::Relaxed) {
            1 => Engine::Fast,
            2 => Engine::Spec,
            _ => {
                static FROM_ENV: OnceLock<Engine> = OnceLock::new();
                *FROM_ENV.get_or_init(|| match std::env::var("PRTREF_RASTER") {
                    Ok(s) => Engine::parse(&s).unwrap_or_else(|e| {
                        eprintln!("prtref: PRTREF_RASTER: {e}; drawing with fast");
                        Engine::Fast
                    }),
                    Err(_) => Engine::Fast,
                })
            }
        }
    }

    /// Makes `e` the engine of every later `draw` in this process (the command line's
    /// `--raster`).
    pub fn set_default(e: Engine) {
        CHOSEN.store(1 + e as u8, Ordering::Relaxed);
    }

    /// Runs `f` with the draws it calls on this thread drawn by `self` (draws on other
    /// threads, such as the hemi-cube's on rayon's workers, keep the default).
    pub fn with<R>(self, f: impl FnOnce() -> R) -> R {
        struct Restore(Option<Engine>);
        impl Drop for Restore {
            fn drop(&mut self) {
                OVERRIDE.with(|o| o.set(self.0));
            }
        }
        let _restore = Restore(OVERRIDE.with(|o| o.replace(Some(self))));
        f()
    }
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub enum DrawError {
    IndexOutOfRange { position: usize, index: u32, vertices: usize },
    IndexCount { count: usize, topology: Topology },
    InvalidViewport(String),
}

impl std::fmt::Display for DrawError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DrawError::IndexOutOfRange { position, index, vertices } => {
                write!(f, "index {index} at position {position} is out of range for {vertices} vertices")
            }
            DrawError::IndexCount { count, topology } => {
                write!(f, "{count} indices do not form whole {topology:?}")
            }
            DrawError::InvalidViewport(s) => write!(f, "invalid viewport: {s}"),
        }
    }
}

impl std::error::Error for DrawError {}

/// What a draw did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DrawStats {
    pub primitives: usize,
    /// Primitives dropped for a NaN or infinite clip position.
    pub non_finite: usize,
    /// Triangles (after clipping and culling) or line segments sent to scan conversion.
    pub rasterized: usize,
}

/// glDrawElements: draws `indices` (three or two per primitive) of `vertices` into `fb`, with
/// the engine `Engine::current` names.
pub fn draw<const V: usize, VS: VertexShader<V>, FS: FragmentShader<V>>(
    fb: &mut Framebuffer,
    state: &RasterState,
    vs: &VS,
    fs: &FS,
    vertices: &[VS::Vertex],
    indices: &[u32],
    topology: Topology,
    exec: Exec,
) -> Result<DrawStats, DrawError> {
    draw_with(Engine::current(), fb, state, vs, fs, vertices, indices, topology, exec)
}

/// `draw` with the engine given.
pub fn draw_with<const V: usize, VS: VertexShader<V>, FS: FragmentShader<V>>(
    engine: Engine,
    fb: &mut Framebuffer,
    state: &RasterState,
    vs: &VS,
    fs: &FS,
    vertices: &[VS::Vertex],
    indices: &[u32],
    topology: Topology,
    exec: Exec,
) -> Result<DrawStats, DrawError> {
    check(state, vertices.len(), indices, topology)?;
    Ok(match engine {
        Engine::Fast => fast::draw(fb, state, vs, fs, vertices, indices, topology, exec),
        Engine::Spec => spec::draw(fb, state, vs, fs, vertices, indices, topology),
    })
}

/// A draw's errors, found before anything is drawn: indices that do not form whole
/// primitives or name no vertex, a viewport that is not finite, not positive or past
/// `window::MAX_VIEWPORT` (GL's GL_MAX_VIEWPORT_DIMS, which keeps the edge functions exact).
fn check(state: &RasterState, vertices: usize, indices: &[u32], topology: Topology) -> Result<(), DrawError> {
    if !indices.len().is_multiple_of(topology.indices_per_primitive()) {
        return Err(DrawError::IndexCount { count: indices.len(), topology });
    }
    // Every index tested without an early exit (a fold the compiler vectorises), and the
    // first bad one found only when there is one.
    let limit = u32::try_from(vertices).unwrap_or(u32::MAX);
    let any_bad = vertices <= u32::MAX as usize && indices.iter().fold(false, |bad, &i| bad | (i >= limit));
    if any_bad && let Some(position) = indices.iter().position(|&i| i as usize >= vertices) {
        return Err(DrawError::IndexOutOfRange { position, index: indices[position], vertices });
    }
    let vp = &state.viewport;
    if ![vp.x, vp.y, vp.width, vp.height].iter().all(|c| c.is_finite() && c.abs() <= window::MAX_VIEWPORT)
        || vp.width <= 0.0
        || vp.height <= 0.0
    {
        return Err(DrawError::InvalidViewport(format!("{vp:?}")));
    }
    Ok(())
}
