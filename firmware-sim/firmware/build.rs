//! Build script of veer-firmware: the linker search path (memory.x lives in this directory, the
//! one place), defmt's linker script with `--features defmt`, and the actor files.
//!
//! The actors are `include_bytes!`-ed from OUT_DIR copies of
//! - `VEER_ACTOR_Q8` (default: `<repo>/data/point-mass.actor.q8`, format VEERQACT) and
//! - `VEER_ACTOR_F32` (default: `<repo>/data/point-mass.actor.veer`, format VEERACTR),
//!
//! so another actor is one environment variable away (`VEER_ACTOR_Q8=... cargo bench-fw`).

use std::path::PathBuf;

fn main() {
    let dir = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets it"));
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets it"));
    println!("cargo:rustc-link-search={}", dir.display());
    println!("cargo:rerun-if-changed=memory.x");
    println!("cargo:rerun-if-changed=build.rs");
    if std::env::var_os("CARGO_FEATURE_DEFMT").is_some() {
        println!("cargo:rustc-link-arg=-Tdefmt.x");
    }
    let data = dir.join("../../data");
    for (var, default, name) in [
        ("VEER_ACTOR_Q8", "point-mass.actor.q8", "actor.q8"),
        ("VEER_ACTOR_F32", "point-mass.actor.veer", "actor.veer"),
    ] {
        println!("cargo:rerun-if-env-changed={var}");
        let src = std::env::var_os(var).map_or_else(|| data.join(default), PathBuf::from);
        println!("cargo:rerun-if-changed={}", src.display());
        if let Err(e) = std::fs::copy(&src, out.join(name)) {
            panic!(
                "veer-firmware: cannot read the actor {} ({e}). Set {var}, or write stand-ins with \
                 `cargo run -p veer-tests --bin fw-lines -- standins DIR` from the repo root",
                src.display()
            );
        }
    }
}
