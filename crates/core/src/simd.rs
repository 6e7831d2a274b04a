//! Run-time choice of the SIMD instruction set of the hot loops.
//!
//! The workspace is compiled for plain x86-64 (SSE2), so one binary runs on any x86-64
//! machine. The hot loops (the DEM bond kernel, its per-particle sums, the integration
//! passes, the GPD pair passes) are compiled three times, for the [`Level`]s below, and the
//! best level the CPU supports is chosen once per process ([`selected`]). The environment
//! variable `SAXUM_SIMD` (`baseline`, `avx2`, `avx512`) forces a level for testing; a level
//! the CPU lacks is refused ([`requested`]; the command line exits with the message).
//!
//! The levels compute the same numbers bit for bit: Rust never contracts `a·b + c` into a
//! fused multiply–add, the explicit `f64::mul_add` of the DEM law is correctly rounded on
//! every level (a hardware FMA with AVX2, a library call without), and the vector helpers
//! only move values. Only the speed differs.
//!
//! A hot loop runs at the selected level in one of two ways:
//! * [`run`]`(|| ...)` compiles a closure (marked `#[inline(always)]`) into one function per
//!   level with that level's target features, and calls the selected one; the helpers the
//!   closure calls are compiled with those features when they are inlined into it
//!   (`#[inline(always)]`);
//! * code that picks different intrinsics per level takes a [`Path`] token ([`select`]):
//!   a value of [`Avx2`] or [`Avx512`] exists only when the CPU has those features, so the
//!   intrinsics behind it are sound, and [`Path::vectorize`] enters the level's target
//!   features.
//!
//! The `unsafe` here is the call of the target-feature functions, allowed for this module
//! only: each is called through a token whose constructor checked the features.
#![allow(unsafe_code)]

use std::sync::OnceLock;

/// Instruction-set level of the hot loops.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Level {
    /// x86-64 baseline (SSE2), or any other architecture: no detection needed.
    Baseline,
    /// AVX2 and FMA (x86-64-v3: also BMI1/2, LZCNT, MOVBE, F16C), e.g. Intel Haswell and
    /// later, AMD Zen.
    Avx2,
    /// AVX-512 F, VL, BW, DQ and CD on top of [`Level::Avx2`] (x86-64-v4), e.g. Intel
    /// Skylake-SP and later, AMD Zen 4.
    Avx512,
}

/// The CPU features each level needs, as `is_x86_feature_detected!` names them (kept equal
/// to the `target_feature` lists of [`Avx2::vectorize`] and [`Avx512::vectorize`]).
macro_rules! has_features {
    ($($f:tt),*) => { true $(&& std::arch::is_x86_feature_detected!($f))* };
}

impl Level {
    /// All levels, lowest first.
    pub const ALL: [Level; 3] = [Level::Baseline, Level::Avx2, Level::Avx512];

    /// The `SAXUM_SIMD` name of the level.
    pub fn name(self) -> &'static str {
        match self {
            Level::Baseline => "baseline",
            Level::Avx2 => "avx2",
            Level::Avx512 => "avx512",
        }
    }

    /// A human-readable description (for `saxum info` and the run summary).
    pub fn describe(self) -> &'static str {
        match self {
            Level::Baseline => "x86-64 baseline (SSE2)",
            Level::Avx2 => "avx2+fma",
            Level::Avx512 => "avx512f+vl+bw+dq+cd, avx2+fma",
        }
    }

    /// The level named `s` (a `SAXUM_SIMD` value).
    pub fn parse(s: &str) -> Option<Level> {
        Level::ALL.into_iter().find(|l| l.name() == s)
    }

    /// True when this CPU can run the level.
    pub fn supported(self) -> bool {
        match self {
            Level::Baseline => true,
            #[cfg(target_arch = "x86_64")]
            Level::Avx2 => {
                has_features!("avx", "avx2", "fma", "bmi1", "bmi2", "lzcnt", "movbe", "f16c")
            }
            #[cfg(target_arch = "x86_64")]
            Level::Avx512 => {
                Level::Avx2.supported()
                    && has_features!("avx512f", "avx512vl", "avx512bw", "avx512dq", "avx512cd")
            }
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// The levels this CPU supports, lowest first.
    pub fn all_supported() -> Vec<Level> {
        Level::ALL.into_iter().filter(|l| l.supported()).collect()
    }

    /// The best level this CPU supports.
    pub fn best() -> Level {
        Level::ALL
            .into_iter()
            .rev()
            .find(|l| l.supported())
            .unwrap_or(Level::Baseline)
    }
}

impl std::fmt::Display for Level {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.describe())
    }
}

/// Name of the environment variable that forces a level.
pub const ENV: &str = "SAXUM_SIMD";

/// The level forced by `SAXUM_SIMD` (`None` when unset or empty). Errors name the variable
/// and the value: an unknown name, or a level this CPU lacks.
pub fn requested() -> Result<Option<Level>, String> {
    request_of(std::env::var(ENV))
}

/// [`requested`] for the variable's value `v`.
fn request_of(v: Result<String, std::env::VarError>) -> Result<Option<Level>, String> {
    let v = match v {
        Ok(v) if !v.trim().is_empty() => v,
        Ok(_) | Err(std::env::VarError::NotPresent) => return Ok(None),
        Err(std::env::VarError::NotUnicode(v)) => {
            return Err(format!("{ENV}={v:?}: not valid UTF-8"))
        }
    };
    let name = v.trim();
    let level = Level::parse(name).ok_or_else(|| {
        let names: Vec<&str> = Level::ALL.iter().map(|l| l.name()).collect();
        format!(
            "{ENV}={name:?}: unknown SIMD path, expected one of {}",
            names.join(", ")
        )
    })?;
    if !level.supported() {
        return Err(format!(
            "{ENV}={name}: this CPU lacks {} (supported: {})",
            level.describe(),
            Level::all_supported()
                .iter()
                .map(|l| l.name())
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    Ok(Some(level))
}

/// The level of the hot loops in this process, chosen on the first call: the one
/// `SAXUM_SIMD` forces, else the best this CPU supports. (A `SAXUM_SIMD` that
/// [`requested`] refuses falls back to the best level here; the command line refuses it
/// before any computation.)
pub fn selected() -> Level {
    static SELECTED: OnceLock<Level> = OnceLock::new();
    *SELECTED.get_or_init(|| requested().ok().flatten().unwrap_or_else(Level::best))
}

/// A level whose instructions this CPU has, as a type, so that code can pick its
/// intrinsics at compile time. Only [`Baseline`] can be made without a check.
pub trait Path: Copy + Send + Sync + std::fmt::Debug + 'static {
    /// The level.
    const LEVEL: Level;
    /// Runs `f` compiled with the level's target features: `f` (a closure marked
    /// `#[inline(always)]`, and what it inlines) is compiled into a function with those
    /// features.
    fn vectorize<R>(self, f: impl FnOnce() -> R) -> R;
    /// The [`Avx2`] token when this path includes AVX2 and FMA ([`Avx2`], [`Avx512`]).
    fn avx2(self) -> Option<Avx2>;
    /// The [`Avx512`] token when this path is [`Avx512`].
    fn avx512(self) -> Option<Avx512>;
}

/// The [`Level::Baseline`] path (always available).
#[derive(Debug, Clone, Copy, Default)]
pub struct Baseline;

/// The [`Level::Avx2`] path; a value exists only on a CPU with its features.
#[derive(Debug, Clone, Copy)]
pub struct Avx2 {
    _checked: (),
}

/// The [`Level::Avx512`] path; a value exists only on a CPU with its features.
#[derive(Debug, Clone, Copy)]
pub struct Avx512 {
    _checked: (),
}

impl Avx2 {
    /// The token, when this CPU supports [`Level::Avx2`].
    pub fn new() -> Option<Avx2> {
        Level::Avx2.supported().then_some(Avx2 { _checked: () })
    }
}

impl Avx512 {
    /// The token, when this CPU supports [`Level::Avx512`].
    pub fn new() -> Option<Avx512> {
        Level::Avx512.supported().then_some(Avx512 { _checked: () })
    }
}

impl Path for Baseline {
    const LEVEL: Level = Level::Baseline;
    #[inline(always)]
    fn vectorize<R>(self, f: impl FnOnce() -> R) -> R {
        f()
    }
    #[inline(always)]
    fn avx2(self) -> Option<Avx2> {
        None
    }
    #[inline(always)]
    fn avx512(self) -> Option<Avx512> {
        None
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx,avx2,fma,bmi1,bmi2,lzcnt,movbe,f16c")]
fn with_avx2<R>(f: impl FnOnce() -> R) -> R {
    f()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(
    enable = "avx,avx2,fma,bmi1,bmi2,lzcnt,movbe,f16c,avx512f,avx512vl,avx512bw,avx512dq,avx512cd"
)]
fn with_avx512<R>(f: impl FnOnce() -> R) -> R {
    f()
}

impl Path for Avx2 {
    const LEVEL: Level = Level::Avx2;
    #[inline(always)]
    fn vectorize<R>(self, f: impl FnOnce() -> R) -> R {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: the token exists, so the CPU has every feature of `with_avx2`
        // (`Level::Avx2.supported()`).
        return unsafe { with_avx2(f) };
        #[cfg(not(target_arch = "x86_64"))]
        f()
    }
    #[inline(always)]
    fn avx2(self) -> Option<Avx2> {
        Some(self)
    }
    #[inline(always)]
    fn avx512(self) -> Option<Avx512> {
        None
    }
}

impl Path for Avx512 {
    const LEVEL: Level = Level::Avx512;
    #[inline(always)]
    fn vectorize<R>(self, f: impl FnOnce() -> R) -> R {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: the token exists, so the CPU has every feature of `with_avx512`
        // (`Level::Avx512.supported()`).
        return unsafe { with_avx512(f) };
        #[cfg(not(target_arch = "x86_64"))]
        f()
    }
    #[inline(always)]
    fn avx2(self) -> Option<Avx2> {
        // `Level::Avx512.supported()` includes `Level::Avx2.supported()`.
        Some(Avx2 { _checked: () })
    }
    #[inline(always)]
    fn avx512(self) -> Option<Avx512> {
        Some(self)
    }
}

/// The token of a level, for code that is generic over [`Path`].
#[derive(Debug, Clone, Copy)]
pub enum Selected {
    /// [`Level::Baseline`].
    Baseline(Baseline),
    /// [`Level::Avx2`].
    Avx2(Avx2),
    /// [`Level::Avx512`].
    Avx512(Avx512),
}

impl Selected {
    /// The token of `level`, when this CPU supports it.
    pub fn of(level: Level) -> Option<Selected> {
        Some(match level {
            Level::Baseline => Selected::Baseline(Baseline),
            Level::Avx2 => Selected::Avx2(Avx2::new()?),
            Level::Avx512 => Selected::Avx512(Avx512::new()?),
        })
    }
}

/// The token of the [`selected`] level.
#[inline]
pub fn select() -> Selected {
    static TOKEN: OnceLock<Selected> = OnceLock::new();
    *TOKEN.get_or_init(|| Selected::of(selected()).unwrap_or(Selected::Baseline(Baseline)))
}

/// Runs `f` compiled for the [`selected`] level (see the module docs; mark the closure
/// `#[inline(always)]` so its body is compiled into each level's function).
#[inline(always)]
pub fn run<R>(f: impl FnOnce() -> R) -> R {
    match select() {
        Selected::Baseline(p) => p.vectorize(f),
        Selected::Avx2(p) => p.vectorize(f),
        Selected::Avx512(p) => p.vectorize(f),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Names round-trip, the baseline is always supported, the best level is supported, and
    /// a token exists exactly for the supported levels.
    #[test]
    fn levels_and_tokens_agree_with_detection() {
        for l in Level::ALL {
            assert_eq!(Level::parse(l.name()), Some(l));
            assert_eq!(Selected::of(l).is_some(), l.supported(), "{l:?}");
        }
        assert_eq!(Level::parse("sse9"), None);
        assert!(Level::Baseline.supported());
        assert!(Level::best().supported());
        assert!(Level::all_supported().contains(&Level::best()));
        assert!(selected().supported());
        // AVX-512 needs AVX2.
        assert!(!Level::Avx512.supported() || Level::Avx2.supported());
    }

    /// `SAXUM_SIMD` values: unset or empty selects nothing, a supported name its level,
    /// an unknown name or an unsupported level an error naming the variable and the value.
    #[test]
    fn the_request_names_a_supported_level_or_is_refused() {
        use std::env::VarError;
        assert_eq!(request_of(Err(VarError::NotPresent)), Ok(None));
        assert_eq!(request_of(Ok(" ".into())), Ok(None));
        assert_eq!(request_of(Ok("baseline".into())), Ok(Some(Level::Baseline)));
        let e = request_of(Ok("avx3".into())).unwrap_err();
        assert!(
            e.contains("SAXUM_SIMD") && e.contains("avx3") && e.contains("avx512"),
            "{e}"
        );
        for l in Level::ALL {
            let r = request_of(Ok(format!(" {} ", l.name())));
            match r {
                Ok(Some(got)) => assert!(got == l && l.supported()),
                Err(e) => assert!(!l.supported() && e.contains("lacks"), "{e}"),
                Ok(None) => panic!("{l:?} selected nothing"),
            }
        }
    }

    /// Every supported level computes the same sums and fused products bit for bit.
    #[test]
    fn every_level_gives_the_same_bits() {
        let x: Vec<f64> = (0..1000).map(|k| (k as f64 * 0.37).sin()).collect();
        let calc = || {
            let mut s = [0.0; 4];
            for (k, v) in x.iter().enumerate() {
                s[k % 4] = v.mul_add(1.0 / 3.0, s[k % 4]) + v * v;
            }
            s.map(f64::to_bits)
        };
        let want = Baseline.vectorize(calc);
        for l in Level::all_supported() {
            let got = match Selected::of(l).expect("supported") {
                Selected::Baseline(p) => p.vectorize(calc),
                Selected::Avx2(p) => p.vectorize(calc),
                Selected::Avx512(p) => p.vectorize(calc),
            };
            assert_eq!(got, want, "{l:?}");
        }
    }
}
