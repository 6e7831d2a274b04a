//! Selects the vector helpers of `bonds::lanes` and `incidence`: sets the `saxum_avx512` cfg
//! when the target has AVX-512 (x86-64 with AVX2, AVX-512F and AVX-512VL), else the
//! `saxum_avx2` cfg when it has AVX2 and FMA (x86-64-v3, e.g. AMD Zen 2/3); without either
//! their plain-code twins are compiled. One place for the conditions instead of a copy per
//! helper; at most one of the two cfgs is set.
fn main() {
    println!("cargo::rustc-check-cfg=cfg(saxum_avx512)");
    println!("cargo::rustc-check-cfg=cfg(saxum_avx2)");
    let arch = std::env::var("CARGO_CFG_TARGET_ARCH").unwrap_or_default();
    let features = std::env::var("CARGO_CFG_TARGET_FEATURE").unwrap_or_default();
    let has = |f: &str| features.split(',').any(|x| x == f);
    if arch == "x86_64" && has("avx2") && has("avx512f") && has("avx512vl") {
        println!("cargo::rustc-cfg=saxum_avx512");
    } else if arch == "x86_64" && has("avx2") && has("fma") {
        println!("cargo::rustc-cfg=saxum_avx2");
    }
}
