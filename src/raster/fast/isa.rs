//! The instruction set the rasterizer's inner loops run in, chosen once per process: AVX-512
//! (x86-64-v4's F, VL, BW, DQ and CD, over the AVX2 set: `avx512_detected`) where the CPU has
//! it, else AVX2 (with BMI1, BMI2, LZCNT and POPCNT: `avx2_detected`), else x86-64's baseline
//! SSE2 (and elsewhere the target's own).
//!
//! All give the same bits (docs/engine.md §Instruction sets): AVX2 here is only wider registers
//! and three-operand forms of the same IEEE operations, lane by lane, and the AVX-512 copies
//! are the AVX2 source compiled again, where LLVM may also use EVEX forms — mask registers,
//! `vpternlog`, broadcasts folded into operands, wider lanes — of the same exact integer and
//! IEEE operations. Nothing fuses a·b + c: Rust never lets LLVM contract, even where the
//! AVX-512 feature set brings FMA with it, and the source calls no `mul_add`. Reductions are
//! never reordered (no fast-math), and every path's code is the same Rust source compiled per
//! set. Tests draw with each and compare bytes; CI runs the golden images again with
//! `PRTREF_ISA=baseline`.

use std::cell::Cell;
use std::sync::OnceLock;

thread_local! {
    static OVERRIDE: Cell<Option<Isa>> = const { Cell::new(None) };
}

/// A proof that the inner loops may use AVX2 or AVX-512 (or neither): `Isa::avx2` and
/// `Isa::avx512` are only made where the CPU reports those features, which is what makes
/// calling their compilations sound.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Isa(Kind);

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Baseline,
    #[cfg(target_arch = "x86_64")]
    Avx2,
    #[cfg(target_arch = "x86_64")]
    Avx512,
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

    /// The AVX2 forms compiled with AVX-512 as well, if this CPU has it (`avx512_detected`:
    /// the AVX2 set and x86-64-v4's AVX-512 F, VL, BW, DQ and CD).
    pub fn avx512() -> Option<Isa> {
        #[cfg(target_arch = "x86_64")]
        if avx512_detected() {
            return Some(Isa(Kind::Avx512));
        }
        None
    }

    /// The widest this CPU runs: AVX-512, else AVX2, else the baseline.
    pub fn best() -> Isa {
        Isa::avx512().or_else(Isa::avx2).unwrap_or(Isa::BASELINE)
    }

    /// Every instruction set this CPU runs, the baseline first.
    pub fn available() -> Vec<Isa> {
        [Some(Isa::BASELINE), Isa::avx2(), Isa::avx512()].into_iter().flatten().collect()
    }

    /// What a draw called on this thread uses: the `with` in force, else the process default —
    /// the best the CPU has (`best`), or what the environment variable `PRTREF_ISA` asks for
    /// (`baseline`, `avx2` or `avx512`; read once, and a value it cannot honour is said on
    /// stderr).
    pub fn current() -> Isa {
        static DEFAULT: OnceLock<Isa> = OnceLock::new();
        OVERRIDE.with(Cell::get).unwrap_or_else(|| *DEFAULT.get_or_init(Isa::from_env))
    }

    fn from_env() -> Isa {
        let best = Isa::best();
        let asked = |name: &str, isa: Option<Isa>| {
            isa.unwrap_or_else(|| {
                eprintln!("prtref: PRTREF_ISA={name}, but this CPU lacks it: using {}", best.name());
                best
            })
        };
        match std::env::var("PRTREF_ISA") {
            Err(_) => best,
            Ok(v) if v.is_empty() => best,
            Ok(v) if v == "baseline" => Isa::BASELINE,
            Ok(v) if v == "avx2" => asked("avx2", Isa::avx2()),
            Ok(v) if v == "avx512" => asked("avx512", Isa::avx512()),
            Ok(v) => {
                eprintln!("prtref: PRTREF_ISA={v:?} is not baseline, avx2 or avx512: using {}", best.name());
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

    /// Whether the AVX2 source forms run: compiled for AVX2, or for AVX-512 (`is_avx512`).
    pub fn is_avx2(self) -> bool {
        #[cfg(target_arch = "x86_64")]
        if matches!(self.0, Kind::Avx2 | Kind::Avx512) {
            return true;
        }
        false
    }

    /// Whether the AVX-512 compilations (of the AVX2 source forms) run.
    pub fn is_avx512(self) -> bool {
        #[cfg(target_arch = "x86_64")]
        if self.0 == Kind::Avx512 {
            return true;
        }
        false
    }

    /// "avx512", "avx2" or "baseline", as `prtref render` reports it and `PRTREF_ISA` takes it.
    pub fn name(self) -> &'static str {
        if self.is_avx512() {
            "avx512"
        } else if self.is_avx2() {
            "avx2"
        } else {
            "baseline"
        }
    }
}

/// The features of the AVX2 forms' `#[target_feature]`s: AVX2, and x86-64-v3's integer
/// extensions beside it — BMI1 and BMI2 (three-operand shifts and bit fields, `andn`,
/// `blsr`), LZCNT and POPCNT. They are integer instructions only, exact like the ones they
/// replace, so they change no bit of any image. (FMA, also in v3, is never enabled:
/// docs/engine.md.)
#[cfg(target_arch = "x86_64")]
pub(crate) fn avx2_detected() -> bool {
    use std::arch::is_x86_feature_detected as has;
    has!("avx2") && has!("bmi1") && has!("bmi2") && has!("lzcnt") && has!("popcnt")
}

/// The features of the AVX-512 copies' `#[target_feature]`s: the AVX2 set (`avx2_detected`)
/// and x86-64-v4's AVX-512 F, VL, BW, DQ and CD. Exact integer instructions and the same IEEE
/// operations in EVEX forms, so no bit of any image changes (module comment).
#[cfg(target_arch = "x86_64")]
pub(crate) fn avx512_detected() -> bool {
    use std::arch::is_x86_feature_detected as has;
    avx2_detected() && has!("avx512f") && has!("avx512vl") && has!("avx512bw") && has!("avx512dq") && has!("avx512cd")
}
