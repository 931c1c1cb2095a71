//! Sets `cfg(veer_dsp)` on targets with the Armv7E-M DSP extension (Cortex-M4/M7: the
//! `thumbv7em-*` triples), where `policy::kernel` uses the SMLALD kernel of `policy::dsp`.
//!
//! Why not `cfg(target_feature = "dsp")`: on stable Rust the Arm target features are not exposed
//! to `cfg` (`rustc --print cfg --target thumbv7em-none-eabihf` lists no `target_feature` at all),
//! so that cfg is never set. `thumbv6m` (Cortex-M0, no DSP) and every host keep the portable
//! kernel.

fn main() {
    println!("cargo::rustc-check-cfg=cfg(veer_dsp)");
    println!("cargo::rerun-if-changed=build.rs");
    println!("cargo::rerun-if-env-changed=VEER_NO_DSP");
    let target = std::env::var("TARGET").unwrap_or_default();
    let features = std::env::var("CARGO_CFG_TARGET_FEATURE").unwrap_or_default();
    let arm = std::env::var("CARGO_CFG_TARGET_ARCH").is_ok_and(|a| a == "arm");
    let dsp = target.starts_with("thumbv7em-") || features.split(',').any(|f| f == "dsp");
    // VEER_NO_DSP=1 forces the portable kernel (to measure the difference).
    if arm && dsp && std::env::var_os("VEER_NO_DSP").is_none() {
        println!("cargo::rustc-cfg=veer_dsp");
    }
}
