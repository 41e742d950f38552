//! Which instruction sets this processor has, and compiling a loop for each.
//!
//! A path compiled with `#[target_feature(enable = …)]` runs only where
//! [`Isa::detect`] found every feature it enables ([`AVX512_FEATURES`],
//! [`AVX2_FEATURES`]); `tests/kernel.rs` checks every such attribute against these
//! lists. The same operations in the same order give the same bits on every
//! instruction set (see [`crate::engine::kernel`]).

/// The instruction sets the engine's loops are compiled for, widest first.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Isa {
    /// 8 lanes of f64 (x86-64 AVX-512F).
    Avx512,
    /// 4 lanes of f64 (x86-64 AVX2).
    Avx2,
    /// What the build targets (2 lanes with x86-64's SSE2).
    Baseline,
}

/// Every feature that a path compiled for [`Isa::Avx512`] may enable (the
/// `#[target_feature(enable = …)]` of `kernel.rs` and of `multiversion!`): [`Isa::detect`]
/// reports AVX-512 only when the processor has every one of them, so no such path runs
/// where one is missing. A test checks each attribute's list against this one.
pub const AVX512_FEATURES: [&str; 11] = [
    "avx512f", "avx512vl", "avx512dq", "avx512bw", "avx512cd", "avx2", "fma", "bmi1", "bmi2",
    "lzcnt", "popcnt",
];

/// Every feature that a path compiled for [`Isa::Avx2`] may enable (every x86-64
/// processor with AVX2 made so far has the other five too).
pub const AVX2_FEATURES: [&str; 6] = ["avx2", "fma", "bmi1", "bmi2", "lzcnt", "popcnt"];

/// Whether this processor has `feature` (one of [`AVX512_FEATURES`] or
/// [`AVX2_FEATURES`]; any other name is false).
pub fn has_feature(feature: &str) -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        use std::is_x86_feature_detected as has;
        match feature {
            "avx512f" => has!("avx512f"),
            "avx512vl" => has!("avx512vl"),
            "avx512dq" => has!("avx512dq"),
            "avx512bw" => has!("avx512bw"),
            "avx512cd" => has!("avx512cd"),
            "avx2" => has!("avx2"),
            "fma" => has!("fma"),
            "bmi1" => has!("bmi1"),
            "bmi2" => has!("bmi2"),
            "lzcnt" => has!("lzcnt"),
            "popcnt" => has!("popcnt"),
            _ => false,
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = feature;
        false
    }
}

impl Isa {
    /// The widest instruction set this processor has all the features of.
    pub fn detect() -> Isa {
        static DETECTED: std::sync::OnceLock<Isa> = std::sync::OnceLock::new();
        *DETECTED.get_or_init(|| {
            if AVX512_FEATURES.iter().all(|f| has_feature(f)) {
                Isa::Avx512
            } else if AVX2_FEATURES.iter().all(|f| has_feature(f)) {
                Isa::Avx2
            } else {
                Isa::Baseline
            }
        })
    }

    /// This instruction set, or the widest this processor has where that is
    /// narrower: what a path chosen by `self` may run.
    pub fn supported(self) -> Isa {
        let rank = |i: Isa| match i {
            Isa::Avx512 => 2,
            Isa::Avx2 => 1,
            Isa::Baseline => 0,
        };
        if rank(self) <= rank(Isa::detect()) {
            self
        } else {
            Isa::detect()
        }
    }

    /// Every instruction set this processor can run, widest first.
    pub fn available() -> Vec<Isa> {
        let all = [Isa::Avx512, Isa::Avx2, Isa::Baseline];
        let top = all.iter().position(|&i| i == Isa::detect()).unwrap_or(2);
        all[top..].to_vec()
    }
}

/// Compiles `$body` three times, for the build's target, for AVX2 and for AVX-512, and
/// picks the widest this processor has at run time. The bits do not change (see
/// [`crate::engine::kernel`]: Rust never fuses a multiply and an add on its own, so
/// enabling `fma` only makes explicit fused operations available, and there are none);
/// the AVX-512 build of the scalar loops is about 15% faster on the machines this was
/// measured on.
macro_rules! multiversion {
    ($(#[$m:meta])* $v:vis fn $name:ident($($a:ident: $t:ty),* $(,)?) $(-> $r:ty)? $body:block) => {
        $(#[$m])*
        #[allow(clippy::too_many_arguments)]
        $v fn $name($($a: $t),*) $(-> $r)? {
            #[inline(always)]
            #[allow(clippy::too_many_arguments)]
            fn imp($($a: $t),*) $(-> $r)? $body
            #[cfg(target_arch = "x86_64")]
            #[target_feature(
                enable = "avx512f,avx512vl,avx512dq,avx512bw,avx512cd,avx2,fma,bmi1,bmi2,lzcnt,popcnt"
            )]
            #[allow(clippy::too_many_arguments)]
            unsafe fn avx512($($a: $t),*) $(-> $r)? { imp($($a),*) }
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2,fma,bmi1,bmi2,lzcnt,popcnt")]
            #[allow(clippy::too_many_arguments)]
            unsafe fn avx2($($a: $t),*) $(-> $r)? { imp($($a),*) }
            #[cfg(target_arch = "x86_64")]
            match $crate::engine::isa::Isa::detect() {
                // SAFETY: the processor has every feature enabled here (all of
                // `isa::AVX512_FEATURES`), checked at run time by `Isa::detect`.
                $crate::engine::isa::Isa::Avx512 => return unsafe { avx512($($a),*) },
                // SAFETY: likewise, all of `isa::AVX2_FEATURES`.
                $crate::engine::isa::Isa::Avx2 => return unsafe { avx2($($a),*) },
                $crate::engine::isa::Isa::Baseline => {}
            }
            imp($($a),*)
        }
    };
}
pub(crate) use multiversion;
