//! Tells the tests whether the machine that builds them has every AVX-512 feature the
//! engine's vector paths use (`engine::isa::AVX512_FEATURES`): where it lacks one, the tests
//! of those paths are marked ignored, with the reason, so the test output shows them as
//! skipped instead of passing without comparing anything. The tests run where they are
//! built (here and in CI); each one also checks at run time and fails if it is run,
//! unignored, on a processor without the features.

fn main() {
    println!("cargo::rustc-check-cfg=cfg(no_avx512_host)");
    println!("cargo::rerun-if-changed=build.rs");
    #[cfg(target_arch = "x86_64")]
    {
        use std::is_x86_feature_detected as has;
        let all = has!("avx512f")
            && has!("avx512vl")
            && has!("avx512dq")
            && has!("avx512bw")
            && has!("avx512cd")
            && has!("avx2")
            && has!("fma")
            && has!("bmi1")
            && has!("bmi2")
            && has!("lzcnt")
            && has!("popcnt");
        if !all {
            println!("cargo::rustc-cfg=no_avx512_host");
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    println!("cargo::rustc-cfg=no_avx512_host");
}
