//! Embeds the shipped actor when the checkout has one (see `src/embedded.rs`).
//!
//! `data/point-mass.actor.q8` (int8) is preferred, `data/point-mass.actor.veer` (f32) is the
//! fallback; with neither, the no-argument run reports that this build has no embedded actor.
use std::path::Path;

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    // A directory is scanned for any change, so adding the actor file later re-runs this script.
    println!("cargo:rerun-if-changed=../data");
    println!("cargo:rustc-check-cfg=cfg(veer_embedded_actor, values(\"q8\", \"f32\"))");
    let manifest = std::env::var("CARGO_MANIFEST_DIR").unwrap_or_else(|_| ".".into());
    let dir = Path::new(&manifest).join("../data");
    if dir.join("point-mass.actor.q8").is_file() {
        println!("cargo:rustc-cfg=veer_embedded_actor=\"q8\"");
    } else if dir.join("point-mass.actor.veer").is_file() {
        println!("cargo:rustc-cfg=veer_embedded_actor=\"f32\"");
    }
}
