//! Sets the `saxum_avx512` cfg when the target has the AVX-512 features the vector helpers
//! of `bonds::lanes` and `incidence` use (x86-64 with AVX2, AVX-512F and AVX-512VL); without
//! it their plain-code twins are compiled. One place for the condition instead of a copy per
//! helper.
fn main() {
    println!("cargo::rustc-check-cfg=cfg(saxum_avx512)");
    let arch = std::env::var("CARGO_CFG_TARGET_ARCH").unwrap_or_default();
    let features = std::env::var("CARGO_CFG_TARGET_FEATURE").unwrap_or_default();
    let has = |f: &str| features.split(',').any(|x| x == f);
    if arch == "x86_64" && has("avx2") && has("avx512f") && has("avx512vl") {
        println!("cargo::rustc-cfg=saxum_avx512");
    }
}
