//! Which compilation of the force passes and the integration runs (the SIMD path), and how a
//! user or a test forces one. Three types for the three stages of that choice: [`Simd`], the
//! lanes asked for (`auto` or one path, a world's setting); [`SimdPath`], the path a world runs
//! (lanes and gathers, as reports print it); and the crate's `SimdKernel`, the same path as the
//! passes dispatch on it.
//!
//! Every path gives the same bits (see [`super::lanes`]): the choice is about speed only. By
//! default the widest the processor has runs, with the hardware gathers if they measure faster.
//! [`WorldConfig::simd`](super::WorldConfig::simd) and
//! [`WorldConfig::hardware_gathers`](super::WorldConfig::hardware_gathers) pick one explicitly;
//! when they are left at `Auto` / `None`, the environment variables `GRAINLAB_SIMD`
//! (`auto`, `baseline`, `avx2`, `avx512vl`) and `GRAINLAB_GATHERS` (`auto`, `on`, `off`), read
//! once per process, do. So a whole test suite, a CLI run or the app can be run on any one path,
//! as if on a processor without AVX2 or AVX-512. A path the processor lacks is an error that
//! names it and lists the paths it has.

use crate::error::{Error, Result};

/// The vector lanes of the passes, as configured.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Simd {
    /// The widest lanes the processor has, unless `GRAINLAB_SIMD` names others. The default.
    #[default]
    Auto,
    /// The target's own vectors: four `f64` lanes as two SSE2 or wasm simd128 registers, or
    /// NEON on aarch64, or plain scalar code (every target has it).
    Baseline,
    /// Four lanes in AVX2's 256-bit registers (x86-64 with AVX2).
    Avx2,
    /// Four lanes in 256-bit registers with AVX-512VL's 32 of them (x86-64 with AVX-512F and VL).
    Avx512vl,
}

impl Simd {
    /// The names [`Simd::parse`] takes.
    pub const NAMES: [&'static str; 4] = ["auto", "baseline", "avx2", "avx512vl"];

    /// Parses a name of [`Simd::NAMES`]; `what` names the setting in the error.
    pub fn parse(what: &str, s: &str) -> Result<Simd> {
        match s.trim() {
            "auto" => Ok(Simd::Auto),
            "baseline" => Ok(Simd::Baseline),
            "avx2" => Ok(Simd::Avx2),
            "avx512vl" => Ok(Simd::Avx512vl),
            other => Err(Error::InvalidParameter {
                name: what.into(),
                value: format!("\"{other}\""),
                valid: format!("one of {}", Simd::NAMES.join(", ")),
            }),
        }
    }

    /// The name ("baseline", …).
    pub fn name(self) -> &'static str {
        match self {
            Simd::Auto => "auto",
            Simd::Baseline => "baseline",
            Simd::Avx2 => "avx2",
            Simd::Avx512vl => "avx512vl",
        }
    }
}

/// One path the passes can run, as chosen (see [`SimdKernel`]), in public terms.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SimdPath {
    /// The lanes (never [`Simd::Auto`]).
    pub lanes: Simd,
    /// Whether grain data are loaded by hardware gathers (`vgatherdpd`) or one load per lane.
    pub gathers: bool,
}

impl std::fmt::Display for SimdPath {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}{}", self.lanes.name(), if self.gathers { "+gathers" } else { "" })
    }
}

/// Every path this processor runs: the baseline, then (x86-64) AVX2 and AVX-512VL each with
/// loads and with gathers, as far as the processor has them.
pub fn available() -> Vec<SimdPath> {
    SimdKernel::all().into_iter().map(SimdKernel::path).collect()
}

/// The lanes this processor has, in the order of [`Simd::NAMES`] (without `auto`).
pub fn available_lanes() -> Vec<Simd> {
    let mut v: Vec<Simd> = Vec::new();
    for p in available() {
        if !v.contains(&p.lanes) {
            v.push(p.lanes);
        }
    }
    v
}

/// The processor's model name, for benchmark records ("Intel(R) Xeon(R) …"), or the target
/// architecture where the system does not say.
pub fn cpu_model() -> String {
    #[cfg(not(target_arch = "wasm32"))]
    if let Ok(s) = std::fs::read_to_string("/proc/cpuinfo") {
        for line in s.lines() {
            let (k, v) = line.split_once(':').unwrap_or(("", ""));
            if matches!(k.trim(), "model name" | "Model" | "Hardware") && !v.trim().is_empty() {
                return v.trim().to_string();
            }
        }
    }
    std::env::consts::ARCH.to_string()
}

/// The environment's choices (`GRAINLAB_SIMD`, `GRAINLAB_GATHERS`), read once per process.
fn environment() -> &'static Result<(Simd, Option<bool>)> {
    static ENV: std::sync::OnceLock<Result<(Simd, Option<bool>)>> = std::sync::OnceLock::new();
    ENV.get_or_init(|| {
        let simd = match std::env::var("GRAINLAB_SIMD") {
            Ok(s) => Simd::parse("GRAINLAB_SIMD", &s)?,
            Err(_) => Simd::Auto,
        };
        let gathers = match std::env::var("GRAINLAB_GATHERS").as_deref().map(str::trim) {
            Err(_) | Ok("auto") => None,
            Ok("on") => Some(true),
            Ok("off") => Some(false),
            Ok(other) => {
                return Err(Error::InvalidParameter {
                    name: "GRAINLAB_GATHERS".into(),
                    value: format!("\"{other}\""),
                    valid: "one of auto, on, off".into(),
                });
            }
        };
        Ok((simd, gathers))
    })
}

/// Which compilation of the pair pass, the wall pass and the integration runs, resolved once per
/// world from its configuration, the environment and the processor (the feature checks are
/// cached by the standard library, the gathers' measurement by
/// [`gathers_pay`](super::lanes::gathers_pay)). Every kernel gives the same bits.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum SimdKernel {
    /// Four lanes in 256-bit registers, of which AVX-512VL gives 32 instead of 16, so fewer of
    /// the pair law's inputs wait on the stack. `gathers`: whether grain data are loaded by
    /// [`HwGathers`](super::lanes::HwGathers) or by [`Loads`](super::lanes::Loads).
    #[cfg(target_arch = "x86_64")]
    Avx512vl { gathers: bool },
    /// Four lanes in AVX2's 16 registers.
    #[cfg(target_arch = "x86_64")]
    Avx2 { gathers: bool },
    /// The target's own vectors: [`F4`](super::lanes::F4), loading by
    /// [`Loads`](super::lanes::Loads).
    Baseline,
}

impl SimdKernel {
    /// The kernel for the configured `simd` and `gathers` (each filled from the environment when
    /// left automatic); an error naming the setting when the processor lacks the lanes asked for.
    pub(crate) fn resolve(simd: Simd, gathers: Option<bool>) -> Result<SimdKernel> {
        let (env_simd, env_gathers) = environment().clone()?;
        let (simd, what) = if simd == Simd::Auto { (env_simd, "GRAINLAB_SIMD") } else { (simd, "simd") };
        let gathers = gathers.or(env_gathers);
        let lacking = || Error::InvalidParameter {
            name: what.into(),
            value: simd.name().into(),
            valid: format!(
                "auto or a path this processor ({}) has: {}",
                cpu_model(),
                available_lanes().iter().map(|s| s.name()).collect::<Vec<_>>().join(", ")
            ),
        };
        #[cfg(target_arch = "x86_64")]
        {
            let avx2 = std::arch::is_x86_feature_detected!("avx2");
            let avx512 = avx2 && std::arch::is_x86_feature_detected!("avx512f") && std::arch::is_x86_feature_detected!("avx512vl");
            let g = || gathers.unwrap_or_else(super::lanes::gathers_pay);
            match simd {
                Simd::Auto if avx512 => Ok(SimdKernel::Avx512vl { gathers: g() }),
                Simd::Auto if avx2 => Ok(SimdKernel::Avx2 { gathers: g() }),
                Simd::Auto | Simd::Baseline => Ok(SimdKernel::Baseline),
                Simd::Avx2 if avx2 => Ok(SimdKernel::Avx2 { gathers: g() }),
                Simd::Avx512vl if avx512 => Ok(SimdKernel::Avx512vl { gathers: g() }),
                Simd::Avx2 | Simd::Avx512vl => Err(lacking()),
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            let _ = gathers;
            match simd {
                Simd::Auto | Simd::Baseline => Ok(SimdKernel::Baseline),
                Simd::Avx2 | Simd::Avx512vl => Err(lacking()),
            }
        }
    }

    /// Every kernel this processor runs.
    pub(crate) fn all() -> Vec<SimdKernel> {
        #[allow(unused_mut)]
        let mut all = vec![SimdKernel::Baseline];
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                all.extend([SimdKernel::Avx2 { gathers: false }, SimdKernel::Avx2 { gathers: true }]);
                if std::arch::is_x86_feature_detected!("avx512f") && std::arch::is_x86_feature_detected!("avx512vl") {
                    all.extend([SimdKernel::Avx512vl { gathers: false }, SimdKernel::Avx512vl { gathers: true }]);
                }
            }
        }
        all
    }

    /// The kernel in public terms.
    pub(crate) fn path(self) -> SimdPath {
        match self {
            #[cfg(target_arch = "x86_64")]
            SimdKernel::Avx512vl { gathers } => SimdPath { lanes: Simd::Avx512vl, gathers },
            #[cfg(target_arch = "x86_64")]
            SimdKernel::Avx2 { gathers } => SimdPath { lanes: Simd::Avx2, gathers },
            SimdKernel::Baseline => SimdPath { lanes: Simd::Baseline, gathers: false },
        }
    }
}

/// Compiles the function `$body` for AVX2 as `$name` (the caller checks for AVX2 at run time
/// through [`SimdKernel`]): the same operations, no fused multiply–add, so the same bits.
macro_rules! avx2 {
    ($name:ident, $body:ident($($arg:ident: $ty:ty),*) -> $ret:ty) => {
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2")]
        unsafe fn $name($($arg: $ty),*) -> $ret {
            $body($($arg),*)
        }
    };
}
pub(crate) use avx2;

/// Compiles the lane function `$lanes` over [`A4`](super::lanes::A4) as `$name`, with the target
/// features `$features` (the caller checks them at run time through [`SimdKernel`]).
macro_rules! wide {
    ($name:ident, $features:literal, $lanes:ident($($arg:ident: $ty:ty),*) -> $ret:ty) => {
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = $features)]
        #[allow(unused_unsafe)]
        unsafe fn $name($($arg: $ty),*) -> $ret {
            // SAFETY: the caller's contract is that of `$lanes`.
            unsafe { $lanes::<crate::sim::lanes::A4>($($arg),*) }
        }
    };
}
pub(crate) use wide;

#[cfg(test)]
mod tests {
    use super::*;

    /// Each path the processor lists resolves to itself when asked for explicitly; lanes it lacks
    /// are refused with the setting's name and the paths it has.
    #[test]
    fn every_listed_path_resolves_and_missing_lanes_are_refused() {
        let paths = available();
        println!("SIMD paths of this processor ({}): {}", cpu_model(), paths.iter().map(|p| p.to_string()).collect::<Vec<_>>().join(", "));
        assert_eq!(paths[0], SimdPath { lanes: Simd::Baseline, gathers: false });
        for p in &paths {
            assert_eq!(SimdKernel::resolve(p.lanes, Some(p.gathers)).unwrap().path(), *p);
        }
        for lanes in [Simd::Avx2, Simd::Avx512vl] {
            if !available_lanes().contains(&lanes) {
                let e = SimdKernel::resolve(lanes, None).unwrap_err().to_string();
                assert!(e.contains("`simd`") && e.contains(lanes.name()) && e.contains("baseline"), "{e}");
            }
        }
        let e = Simd::parse("GRAINLAB_SIMD", "sse9").unwrap_err().to_string();
        assert!(e.contains("GRAINLAB_SIMD") && e.contains("sse9") && e.contains("avx512vl"), "{e}");
    }
}
