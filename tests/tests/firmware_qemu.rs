//! veer-firmware's `crosscheck` under QEMU against veer-core on the host, bit for bit.
//!
//! Builds `firmware-sim/firmware` (release, thumbv7em-none-eabihf), runs the `crosscheck` binary
//! on QEMU's mps2-an386 (under `timeout 120`) and compares its 1002 lines with
//! [`veer_tests::firmware::crosscheck_lines`] for the same actor files: the int8 actor's and the
//! f32 actor's outputs on 1000 observations, as f32 bits.
//!
//! The second test does the same for the `closedloop` binary: veer-sim's no_std closed loop
//! with the int8 actor over the first [`veer_sim::lines::SCENARIOS`] scenarios of the embedded
//! validation set under four sensors, against [`veer_sim::lines::write_lines`] on the host.
//!
//! Without `qemu-system-arm` or the thumbv7em target the test prints a note and passes, unless
//! `VEER_REQUIRE_QEMU` is set (CI sets it), when it fails. Without `data/point-mass.actor.*` (and
//! no `VEER_ACTOR_Q8`/`VEER_ACTOR_F32`) it uses stand-in actors written to a temporary directory.

use std::path::{Path, PathBuf};
use std::process::Command;
use veer_tests::firmware;

fn available(cmd: &str, arg: &str) -> bool {
    Command::new(cmd)
        .arg(arg)
        .output()
        .is_ok_and(|o| o.status.success())
}

fn skip(why: &str) {
    assert!(
        std::env::var_os("VEER_REQUIRE_QEMU").is_none(),
        "VEER_REQUIRE_QEMU is set but {why}"
    );
    eprintln!(
        "note: firmware cross-check skipped: {why} (set VEER_REQUIRE_QEMU=1 to make this an error)"
    );
}

/// Whether QEMU and the target are there (else the test is skipped, see [`skip`]).
fn prerequisites() -> bool {
    if !available("qemu-system-arm", "--version") {
        skip("qemu-system-arm is not installed (apt-get install qemu-system-arm)");
        return false;
    }
    let targets = Command::new("rustup")
        .args(["target", "list", "--installed"])
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).into_owned())
        .unwrap_or_default();
    if !targets.contains("thumbv7em-none-eabihf") {
        skip("the thumbv7em-none-eabihf target is not installed");
        return false;
    }
    true
}

/// The actor files: the trained ones, or stand-ins written to a temporary directory.
fn actors() -> (PathBuf, PathBuf) {
    let (mut q8, mut f32_path) = firmware::actor_paths();
    if !q8.exists() || !f32_path.exists() {
        let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("fw-standins");
        let (a, b) = firmware::standin_actors(1);
        std::fs::create_dir_all(&dir).unwrap();
        q8 = dir.join("point-mass.actor.q8");
        f32_path = dir.join("point-mass.actor.veer");
        std::fs::write(&q8, a).unwrap();
        std::fs::write(&f32_path, b).unwrap();
        eprintln!(
            "note: no data/point-mass.actor.*: using stand-ins in {}",
            dir.display()
        );
    }
    (q8, f32_path)
}

/// Builds the firmware binary `bin` (release) for these actors and returns QEMU's stdout.
fn build_and_run(bin: &str, q8: &Path, f32_path: &Path) -> String {
    let fw_dir = firmware::repo_root().join("firmware-sim/firmware");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let status = Command::new(&cargo)
        .args(["build", "--release", "--bin", bin])
        .current_dir(&fw_dir)
        .env("VEER_ACTOR_Q8", q8)
        .env("VEER_ACTOR_F32", f32_path)
        .env_remove("CARGO_TARGET_DIR")
        .status()
        .expect("cargo runs");
    assert!(status.success(), "building veer-firmware failed");
    qemu(
        &fw_dir
            .join("target/thumbv7em-none-eabihf/release")
            .join(bin),
    )
}

#[test]
fn qemu_crosscheck_equals_the_host_bit_for_bit() {
    if !prerequisites() {
        return;
    }
    let (q8, f32_path) = actors();
    let out = build_and_run("crosscheck", &q8, &f32_path);
    let host = firmware::crosscheck_lines(
        &std::fs::read(&q8).unwrap(),
        &std::fs::read(&f32_path).unwrap(),
    )
    .expect("the actors parse on the host");
    let (fw_lines, host_lines): (Vec<&str>, Vec<&str>) =
        (out.lines().collect(), host.lines().collect());
    for (k, (a, b)) in fw_lines.iter().zip(&host_lines).enumerate() {
        assert_eq!(a, b, "line {k} differs (QEMU left, host right)");
    }
    assert_eq!(fw_lines.len(), host_lines.len(), "line counts differ");
    assert_eq!(fw_lines.len(), firmware::N + 2);
}

#[test]
fn qemu_closed_loop_equals_the_host_bit_for_bit() {
    if !prerequisites() {
        return;
    }
    let (q8, f32_path) = actors();
    let out = build_and_run("closedloop", &q8, &f32_path);
    let mut host = String::new();
    veer_sim::lines::write_lines(
        &std::fs::read(&q8).unwrap(),
        veer_sim::embedded::VALIDATION,
        veer_sim::lines::SCENARIOS,
        &mut host,
        |_| {},
    )
    .expect("the host runs the closed loop");
    // The firmware's lines up to `# end`; its per-step figures follow.
    let fw_lines: Vec<&str> = out.lines().take_while(|l| *l != "# end").collect();
    let host_lines: Vec<&str> = host.lines().collect();
    for (k, (a, b)) in fw_lines.iter().zip(&host_lines).enumerate() {
        assert_eq!(a, b, "line {k} differs (QEMU left, host right)");
    }
    assert_eq!(fw_lines.len() + 1, host_lines.len(), "line counts differ");
    assert_eq!(host_lines.len(), 4 * veer_sim::lines::SCENARIOS + 2);
}

/// QEMU's stdout for `elf`, asserting exit status 0.
fn qemu(elf: &Path) -> String {
    let o = Command::new("timeout")
        .arg("120")
        .arg("qemu-system-arm")
        .args([
            "-machine",
            "mps2-an386",
            "-cpu",
            "cortex-m4",
            "-nographic",
            "-monitor",
            "none",
        ])
        .args([
            "-serial",
            "none",
            "-semihosting-config",
            "enable=on,target=native",
        ])
        .args(["-icount", "shift=0", "-kernel"])
        .arg(elf)
        .output()
        .expect("timeout and qemu-system-arm run");
    assert!(
        o.status.success(),
        "QEMU exited with {:?}: {}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout).expect("ASCII lines")
}
