//! `veer-sim run` and `veer-sim sweep` on bad input: clear errors naming the file, exit codes,
//! and nothing written. And the outputs of good runs.

mod common;

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn veer_sim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_veer-sim"))
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot run veer-sim: {e}"))
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("veer-sim-run-{}-{name}", std::process::id()));
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).unwrap();
    dir
}

fn val() -> String {
    concat!(env!("CARGO_MANIFEST_DIR"), "/../data/point-mass.val").to_string()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Fails with exit code `code`, an `error:` message containing every `needles`, and an empty
/// stdout.
fn fails(out: &Output, code: i32, needles: &[&str]) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(code), "stderr: {err}");
    for n in needles {
        assert!(err.contains(n), "{n:?} not in {err:?}");
    }
    assert!(
        out.stdout.is_empty(),
        "stdout: {}",
        String::from_utf8_lossy(&out.stdout)
    );
}

/// No file in `dir` but `keep`.
fn only(dir: &Path, keep: &[&str]) {
    let mut names: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        keep.iter().map(|k| k.to_string()).collect::<Vec<_>>()
    );
}

const LINE: &str = r#"{"model":"point-mass","agent":{"x":0,"y":0,"psi":0,"u":1.5,"v":0,"r":0},"obstacles":[OBST],"n_obst":COUNT,"cr":0,"cr_hits":0,"cr_cells":121}"#;
const OBST: &str = r#"{"x":12,"y":1,"heading":3.1,"speed":1}"#;

fn jsonl_line(n: usize, obstacle: &str) -> String {
    LINE.replace("OBST", &vec![obstacle; n].join(","))
        .replace("COUNT", &n.to_string())
}

#[test]
fn bad_inputs_are_clear_errors_and_write_nothing() {
    let dir = scratch("bad");
    let actor = dir.join("actor.veer");
    fs::write(&actor, common::f32_actor(1)).unwrap();
    let mut bytes = common::f32_actor(1);
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0x40;
    let corrupt = dir.join("corrupt.veer");
    fs::write(&corrupt, &bytes).unwrap();
    let garbage = dir.join("garbage.bin");
    fs::write(&garbage, b"hello, not an actor").unwrap();
    let seven = dir.join("seven.jsonl");
    fs::write(&seven, jsonl_line(7, OBST) + "\n").unwrap();
    let nan = dir.join("nan.jsonl");
    fs::write(
        &nan,
        format!(
            "{}\n{}\n",
            jsonl_line(1, OBST),
            jsonl_line(1, r#"{"x":NaN,"y":1,"heading":3.1,"speed":1}"#)
        ),
    )
    .unwrap();
    let trace = dir.join("trace.csv");
    let out = dir.join("out");
    let keep = [
        "actor.veer",
        "corrupt.veer",
        "garbage.bin",
        "nan.jsonl",
        "seven.jsonl",
    ];
    let common_out = ["--trace", s(&trace), "--out-dir", s(&out), "--plot", "1"];
    let run = |a: &Path, sc: &str, extra: &[&str]| {
        let mut args = vec!["run", "--actor", s(a), "--scenarios", sc];
        args.extend_from_slice(extra);
        args.extend_from_slice(&common_out);
        veer_sim(&args)
    };

    fails(
        &run(&corrupt, &val(), &[]),
        1,
        &["corrupt.veer", "checksum"],
    );
    fails(&run(&garbage, &val(), &[]), 1, &["garbage.bin", "magic"]);
    fails(
        &run(&dir.join("missing.veer"), &val(), &[]),
        1,
        &["missing.veer"],
    );
    fails(&run(&actor, s(&seven), &[]), 1, &["seven.jsonl:1", "7"]);
    fails(&run(&actor, s(&nan), &[]), 1, &["nan.jsonl:2", "NaN"]);
    fails(
        &run(&actor, s(&actor), &[]),
        1,
        &["actor.veer", "not a scenario file"],
    );
    let sig = |v: &str| run(&actor, &val(), &["--noise", "multiplicative", "--sigma", v]);
    fails(&sig("1.5"), 1, &["sigma 1.5 is out of range"]);
    fails(&sig("-0.1"), 1, &["out of range"]);
    fails(&sig("nan"), 1, &["out of range"]);
    fails(
        &run(&actor, &val(), &["--noise", "additive", "--sigma", "3"]),
        1,
        &["additive sigma 3 is out of range"],
    );
    fails(
        &run(&actor, &val(), &["--noise", "dropout", "--drop-prob", "2"]),
        1,
        &["drop probability 2"],
    );
    fails(
        &run(&actor, &val(), &["--noise", "dropout", "--sigma", "0.1"]),
        1,
        &["--drop-prob"],
    );
    fails(&run(&actor, &val(), &["--sigma", "0.1"]), 1, &["--noise"]);
    fails(
        &run(&actor, &val(), &["--noise", "gaussian"]),
        2,
        &["gaussian"],
    );
    fails(
        &run(&actor, &val(), &["--frobnicate"]),
        2,
        &["--frobnicate"],
    );
    fails(
        &veer_sim(&[
            "run",
            "--actor",
            s(&actor),
            "--trace",
            s(&dir.join("t.txt")),
        ]),
        1,
        &["t.txt", ".csv or .jsonl"],
    );
    fails(
        &veer_sim(&[
            "sweep",
            "--actor",
            s(&actor),
            "--sigma",
            "0:2:0.5",
            "--out-dir",
            s(&out),
        ]),
        1,
        &["--sigma", "out of range"],
    );
    fails(
        &veer_sim(&["sweep", "--actor", s(&corrupt), "--out-dir", s(&out)]),
        1,
        &["corrupt.veer"],
    );
    only(&dir, &keep);
}

#[test]
fn run_writes_its_outputs() {
    let dir = scratch("good");
    let actor = dir.join("actor.q8");
    fs::write(&actor, common::int8_actor(2)).unwrap();
    let trace = dir.join("trace.jsonl");
    let out_dir = dir.join("out");
    // PNGs are the `plot` feature; without it `--plot N` is refused with the rebuild command
    // and the rest of this test runs without figures (CI runs it both ways, .ci/run).
    let plots = if cfg!(feature = "plot") { "2" } else { "0" };
    if !cfg!(feature = "plot") {
        let o = veer_sim(&[
            "run",
            "--actor",
            s(&actor),
            "--scenarios",
            &val(),
            "--plot",
            "1",
            "--out-dir",
            s(&out_dir),
        ]);
        fails(&o, 1, &["--features plot"]);
    }
    let args = [
        "run",
        "--actor",
        s(&actor),
        "--scenarios",
        &val(),
        "--limit",
        "6",
        "--noise",
        "additive",
        "--sigma",
        "0.05",
        "--seed",
        "3",
        "--trace",
        s(&trace),
        "--plot",
        plots,
        "--out-dir",
        s(&out_dir),
        "--per-scenario",
    ];
    let o = veer_sim(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("(int8), 6 scenarios"), "{text}");
    assert!(
        text.contains("N_obst = 1") && text.contains("success ratio: "),
        "{text}"
    );
    let lines = fs::read_to_string(&trace).unwrap();
    assert!(lines
        .lines()
        .all(|l| l.starts_with("{\"scenario\":") && l.ends_with('}')));
    let csv = fs::read_to_string(out_dir.join("scenarios.csv")).unwrap();
    assert_eq!(csv.lines().count(), 7);
    assert!(csv.starts_with("scenario,n_obst,cr_hits,outcome,min_distance_m,time_s,actions\n"));
    if cfg!(feature = "plot") {
        only(
            &out_dir,
            &[
                "scenarios.csv",
                "trajectory-0000.png",
                "trajectory-0001.png",
            ],
        );
    } else {
        only(&out_dir, &["scenarios.csv"]);
    }
    // The same command again: the same bytes.
    let first = fs::read(&trace).unwrap();
    assert!(veer_sim(&args).status.success());
    assert_eq!(fs::read(&trace).unwrap(), first);

    let sweep_dir = dir.join("sweep");
    let o = veer_sim(&[
        "sweep",
        "--actor",
        s(&actor),
        "--scenarios",
        &val(),
        "--limit",
        "5",
        "--sigma",
        "0,0.2",
        "--models",
        "multiplicative,dropout",
        "--out-dir",
        s(&sweep_dir),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = fs::read_to_string(sweep_dir.join("noise-sweep.csv")).unwrap();
    assert_eq!(csv.lines().count(), 5, "{csv}");
    if cfg!(feature = "plot") {
        only(&sweep_dir, &["noise-sweep.csv", "noise-sweep.png"]);
    } else {
        assert!(String::from_utf8_lossy(&o.stderr).contains("--features plot"));
        only(&sweep_dir, &["noise-sweep.csv"]);
    }
}

#[test]
fn run_picks_the_shipped_data_of_a_model_and_checks_profiles() {
    // --model robot / kvlcc2: the shipped actor on the shipped validation set of that model.
    for (model, scenarios) in [("robot", 2000), ("kvlcc2", 2000)] {
        let out = veer_sim(&["run", "--model", model]);
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "{model}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(text.contains(&format!("data/{model}.actor.q8")), "{text}");
        assert!(text.contains(&format!("{scenarios} scenarios")), "{text}");
        assert!(text.contains("success ratio"), "{text}");
    }
    // A file made under another profile is refused, naming the flag that reads it.
    fails(
        &veer_sim(&["run", "--scenarios", &val(), "--profile", "paper-text"]),
        1,
        &["authors", "--profile authors"],
    );
    let old = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../host/tests/data/paper-text-v1.val"
    );
    fails(
        &veer_sim(&["run", "--scenarios", old]),
        1,
        &["paper-text", "--profile paper-text"],
    );
    let out = veer_sim(&[
        "run",
        "--scenarios",
        old,
        "--profile",
        "paper-text",
        "--limit",
        "20",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn a_file_made_under_other_preset_values_is_refused_unless_accepted() {
    let dir = tempfile::tempdir().unwrap();
    let stale = dir.path().join("stale.val");
    veer_testkit::scenarios::stale_validation_set(&stale, |p| p.t_lim = 12.0);
    let out = veer_sim(&["run", "--scenarios", s(&stale)]);
    fails(
        &out,
        1,
        &["t_lim is 12.0 in the file but 10.0", "--accept-file-preset"],
    );
    let out = veer_sim(&["run", "--scenarios", s(&stale), "--accept-file-preset"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Issue 13, defect 3: a closed pipe on stdout ends quietly, a full disk is a clear error; neither
/// panics.
#[cfg(unix)]
#[test]
fn stdout_failures_end_cleanly() {
    use std::process::Stdio;
    // 2000 per-scenario lines (> 64 KiB, a pipe's buffer): the writes block until the reader
    // goes away, then fail with EPIPE.
    let mut child = Command::new(env!("CARGO_BIN_EXE_veer-sim"))
        .args(["run", "--per-scenario"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success() && err.is_empty(),
        "{:?}: {err}",
        out.status
    );

    if Path::new("/dev/full").exists() {
        let full = fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .unwrap();
        let out = Command::new(env!("CARGO_BIN_EXE_veer-sim"))
            .stdout(full)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{err}");
        assert!(
            err.contains("writing to standard output: No space left"),
            "{err}"
        );
    }
}

/// Issue 13, defect 10: a negative noise level is a value that the range check refuses, not an
/// unknown flag.
#[test]
fn negative_noise_levels_reach_the_range_check() {
    let out = veer_sim(&["sweep", "--sigma", "-0.1:0.3:0.1"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("-0.1 is out of range"), "{err}");
    let out = veer_sim(&["run", "--noise", "additive", "--sigma", "-1"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("out of range"), "{err}");
}

/// Issue 29, class O: the shipped files of the other models are named by the checkout's own
/// path, not `firmware-sim/../data/…`.
#[test]
fn shipped_files_are_named_without_dot_dot() {
    let out = veer_sim(&["run", "--model", "robot", "--limit", "5"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let first = text.lines().next().unwrap_or_default();
    assert!(
        first.contains("/data/robot.actor.q8") && !first.contains("/../"),
        "{first}"
    );
}

/// Issue 29, class O: `sweep` checks its --out-dir before the sweep (it ran the whole sweep,
/// minutes, and only then said the directory could not be made).
#[test]
fn sweep_checks_its_output_directory_first() {
    let dir = scratch("sweep-out");
    let file = dir.join("a-file");
    fs::write(&file, b"x").unwrap();
    let out = veer_sim(&["sweep", "--limit", "50", "--out-dir", s(&file)]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("exists and is not a directory"), "{err}");
    assert!(!err.contains("success ratio"), "the sweep ran first: {err}");
}

/// A signal while `run` writes its trace removes the temporary on its way out: the command
/// exits 130 (SIGINT) or 143 (SIGTERM) with nothing beside the output, as veer-train's commands
/// do (the shared handler in veer_host::output).
#[cfg(unix)]
#[test]
fn a_signal_during_a_write_leaves_no_temporary() {
    let dir = scratch("signal");
    // The whole validation set's trace: 59 MB, written (and fsynced) at the end.
    let trace = dir.join("trace.jsonl");
    let mut checked = 0;
    for (signal, code) in [("INT", 130), ("TERM", 143)] {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_veer-sim"));
        cmd.args(["run", "--scenarios", &val(), "--trace", s(&trace)]);
        checked += usize::from(veer_testkit::signals::signal_during_write(
            cmd, &trace, signal, code,
        ));
    }
    assert!(
        checked > 0,
        "every trace was written before its signal: make it larger"
    );
}
