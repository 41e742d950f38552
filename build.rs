//! Tells the tests whether the machine that builds them has every AVX2 feature the
//! engine's vector staging uses (`engine::isa::AVX2_FEATURES`): where it lacks one, the
//! tests that compare the vector paths with the one-at-a-time loops are marked ignored,
//! with the reason, so the test output shows them as skipped instead of passing without
//! comparing anything (they compare every path the processor has: AVX2, and AVX-512
//! where it is there too). The tests run where they are
//! built (here and in CI); each one also checks at run time and fails if it is run,
//! unignored, on a processor without the features.

fn main() {
    println!("cargo::rustc-check-cfg=cfg(no_avx2_host)");
    println!("cargo::rerun-if-changed=build.rs");
    #[cfg(target_arch = "x86_64")]
    {
        use std::is_x86_feature_detected as has;
        let avx2 = has!("avx2")
            && has!("fma")
            && has!("bmi1")
            && has!("bmi2")
            && has!("lzcnt")
            && has!("popcnt");
        if !avx2 {
            println!("cargo::rustc-cfg=no_avx2_host");
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    println!("cargo::rustc-cfg=no_avx2_host");
}
