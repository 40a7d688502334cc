//! The instruction set the rasterizer's inner loops run in, chosen once per process: AVX2
//! (with BMI1, BMI2, LZCNT and POPCNT: `avx2_detected`) where the CPU has it, else x86-64's
//! baseline SSE2 (and elsewhere the target's own).
//!
//! Both give the same bits (docs/raster.md §Determinism): AVX2 here is only wider registers
//! and three-operand forms of the same IEEE operations, lane by lane. FMA is a separate feature
//! and is never enabled (Rust never fuses a·b + c by itself), reductions are never reordered
//! (no fast-math), and every path's code is the same Rust source compiled twice. Tests draw
//! with both and compare bytes; CI runs the golden images again with `PRTREF_ISA=baseline`.

use std::cell::Cell;
use std::sync::OnceLock;

thread_local! {
    static OVERRIDE: Cell<Option<Isa>> = const { Cell::new(None) };
}

/// A proof that the inner loops may use AVX2 (or not): `Isa::avx2` is only made where the
/// CPU reports AVX2, which is what makes calling the AVX2 forms sound.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Isa(Kind);

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Baseline,
    #[cfg(target_arch = "x86_64")]
    Avx2,
}

impl Isa {
    /// The target's baseline (SSE2 on x86-64).
    pub const BASELINE: Isa = Isa(Kind::Baseline);

    /// AVX2 if this CPU has it, with the integer extensions the AVX2 forms are compiled with
    /// as well (`avx2_detected`: BMI1, BMI2, LZCNT and POPCNT, which every CPU with AVX2
    /// that this project knows of has).
    pub fn avx2() -> Option<Isa> {
        #[cfg(target_arch = "x86_64")]
        if avx2_detected() {
            return Some(Isa(Kind::Avx2));
        }
        None
    }

    /// What a draw called on this thread uses: the `with` in force, else the process default —
    /// AVX2 where available, or what the environment variable `PRTREF_ISA` asks for
    /// (`baseline` or `avx2`; read once, and a value it cannot honour is said on stderr).
    pub fn current() -> Isa {
        static DEFAULT: OnceLock<Isa> = OnceLock::new();
        OVERRIDE.with(Cell::get).unwrap_or_else(|| *DEFAULT.get_or_init(Isa::from_env))
    }

    fn from_env() -> Isa {
        let best = Isa::avx2().unwrap_or(Isa::BASELINE);
        match std::env::var("PRTREF_ISA") {
            Err(_) => best,
            Ok(v) if v.is_empty() => best,
            Ok(v) if v == "baseline" => Isa::BASELINE,
            Ok(v) if v == "avx2" => Isa::avx2().unwrap_or_else(|| {
                eprintln!("prtref: PRTREF_ISA=avx2, but this CPU has no AVX2: using the baseline");
                Isa::BASELINE
            }),
            Ok(v) => {
                eprintln!("prtref: PRTREF_ISA={v:?} is neither baseline nor avx2: using {}", best.name());
                best
            }
        }
    }

    /// Runs `f` with the draws it calls on this thread in `self` (draws on other threads, such
    /// as the hemi-cube's per-vertex ones on rayon's workers, keep the default).
    pub fn with<R>(self, f: impl FnOnce() -> R) -> R {
        struct Restore(Option<Isa>);
        impl Drop for Restore {
            fn drop(&mut self) {
                OVERRIDE.with(|o| o.set(self.0));
            }
        }
        let _restore = Restore(OVERRIDE.with(|o| o.replace(Some(self))));
        f()
    }

    /// Whether the AVX2 compilations run.
    pub fn is_avx2(self) -> bool {
        #[cfg(target_arch = "x86_64")]
        if self.0 == Kind::Avx2 {
            return true;
        }
        false
    }

    /// "avx2" or "baseline", as `prtref render` reports it.
    pub fn name(self) -> &'static str {
        if self.is_avx2() { "avx2" } else { "baseline" }
    }
}

/// The features of the AVX2 forms' `#[target_feature]`s: AVX2, and x86-64-v3's integer
/// extensions beside it — BMI1 and BMI2 (three-operand shifts and bit fields, `andn`,
/// `blsr`), LZCNT and POPCNT. They are integer instructions only, exact like the ones they
/// replace, so they change no bit of any image; they cut (a)'s instructions a draw from
/// 112.71 to 111.12 M. (FMA, also in v3, is never enabled: docs/raster.md §Determinism.)
#[cfg(target_arch = "x86_64")]
pub(crate) fn avx2_detected() -> bool {
    use std::arch::is_x86_feature_detected as has;
    has!("avx2") && has!("bmi1") && has!("bmi2") && has!("lzcnt") && has!("popcnt")
}
