//! The CLI end to end: exit codes and messages for bad input, and every subcommand's happy path.

use std::path::Path;
use std::process::{Command, Output};

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_veer-train"))
        .args(args)
        .output()
        .unwrap()
}

fn ok(args: &[&str]) -> String {
    let out = run(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn fails(args: &[&str], needle: &str) {
    let out = run(args);
    assert!(!out.status.success(), "{args:?} should fail");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains(needle), "{args:?}: `{needle}` not in: {err}");
}

fn is_png(p: &Path) -> bool {
    std::fs::read(p).is_ok_and(|b| b.starts_with(b"\x89PNG\r\n\x1a\n") && b.len() > 5000)
}

#[test]
fn cli_happy_paths_and_errors() {
    let dir = tempfile::tempdir().unwrap();
    let d = |name: &str| dir.path().join(name).to_string_lossy().into_owned();
    let (pool, val, js, png) = (d("r.pool"), d("r.val"), d("r.jsonl"), d("r.png"));

    ok(&[
        "pool", "build", "--model", "robot", "--size", "20000", "--seed", "1", "--out", &pool,
        "--quiet",
    ]);
    let stats = ok(&["pool", "stats", &pool, "--png", &png]);
    assert!(
        stats.contains("N_obst") && stats.contains("CR=1 %"),
        "{stats}"
    );
    assert!(is_png(Path::new(&png)));

    ok(&[
        "validation",
        "build",
        "--model",
        "robot",
        "--pool",
        &pool,
        "--out",
        &val,
        "--seed",
        "2",
        "--size",
        "300",
    ]);
    ok(&["scenarios", "export", &val, "--out", &js]);
    let back = d("back.val");
    ok(&["scenarios", "import", &js, "--out", &back]);
    let sample = ok(&[
        "scenarios",
        "sample",
        "--pool",
        &pool,
        "--model",
        "robot",
        "--cr",
        "mu1-s0.3",
        "--ratio",
        "1/2/4",
        "--count",
        "20000",
        "--seed",
        "3",
        "--out",
        &d("s.jsonl"),
    ]);
    assert!(sample.contains("chi2"), "{sample}");
    assert_eq!(
        std::fs::read_to_string(d("s.jsonl"))
            .unwrap()
            .lines()
            .count(),
        20000
    );
    let bpng = d("box.png");
    let table = ok(&[
        "baseline-stats",
        "--samples",
        "400",
        "--seed",
        "1",
        "--png",
        &bpng,
    ]);
    assert!(
        table.contains("CR = 0") && table.contains("threat"),
        "{table}"
    );
    assert!(is_png(Path::new(&bpng)));

    fails(
        &[
            "pool",
            "build",
            "--model",
            "tanker",
            "--size",
            "1",
            "--seed",
            "1",
            "--out",
            &d("x"),
        ],
        "invalid value 'tanker'",
    );
    fails(
        &[
            "pool",
            "build",
            "--model",
            "robot",
            "--size",
            "1",
            "--out",
            &d("x"),
        ],
        "--seed",
    );
    fails(&["pool", "stats", &d("missing.pool")], "No such file");
    fails(&["pool", "stats", &js], "not a veer scenario file");
    fails(
        &[
            "pool", "build", "--model", "robot", "--size", "20000", "--seed", "9", "--out", &pool,
        ],
        "seed",
    );
    fails(
        &[
            "validation",
            "build",
            "--model",
            "point-mass",
            "--pool",
            &pool,
            "--out",
            &d("y.val"),
            "--seed",
            "1",
        ],
        "model mismatch",
    );
    fails(
        &[
            "scenarios",
            "sample",
            "--pool",
            &pool,
            "--model",
            "robot",
            "--cr",
            "gauss",
            "--seed",
            "1",
        ],
        "bad CR distribution",
    );
    fails(
        &[
            "scenarios",
            "sample",
            "--pool",
            &pool,
            "--model",
            "robot",
            "--cr",
            "uniform",
            "--ratio",
            "1/2",
            "--seed",
            "1",
        ],
        "bad obstacle ratio",
    );
    fails(
        &[
            "baseline-stats",
            "--seed",
            "1",
            "--edge",
            "4",
            "--samples",
            "10",
        ],
        "cannot place",
    );
    fails(
        &[
            "pool",
            "build",
            "--model",
            "robot",
            "--size",
            "1",
            "--seed",
            "1",
            "--out",
            &d("z"),
            "--grid",
            "0x4",
        ],
        "grid",
    );
    assert!(!Path::new(&d("y.val")).exists(), "nothing half-written");
    let leftovers: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp-"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

#[test]
fn a_file_made_under_other_preset_values_is_refused_unless_accepted() {
    let dir = tempfile::tempdir().unwrap();
    let stale = dir.path().join("stale.val");
    veer_testkit::scenarios::stale_validation_set(&stale, |p| p.r_coll = 2.5);
    let s = stale.to_str().unwrap();
    fails(&["pool", "stats", s], "r_coll is 2.5 in the file but 3.0");
    fails(
        &["scenarios", "export", s, "--out", "x.jsonl"],
        "--accept-file-preset",
    );
    ok(&["pool", "stats", s, "--accept-file-preset"]);
    let actor = concat!(env!("CARGO_MANIFEST_DIR"), "/../data/point-mass.actor.veer");
    fails(&["eval", actor, "--scenarios", s], "r_coll");
    ok(&["eval", actor, "--scenarios", s, "--accept-file-preset"]);
}

/// Issue 13, defect 2: outputs never replace a device or a symlink, nor an input.
#[cfg(unix)]
#[test]
fn outputs_keep_devices_links_and_inputs() {
    use std::os::unix::fs::FileTypeExt;
    let val = concat!(env!("CARGO_MANIFEST_DIR"), "/../data/point-mass.val");
    let actor = concat!(env!("CARGO_MANIFEST_DIR"), "/../data/point-mass.actor.veer");
    ok(&["scenarios", "export", val, "--out", "/dev/null"]);
    assert!(std::fs::metadata("/dev/null")
        .unwrap()
        .file_type()
        .is_char_device());
    if Path::new("/dev/full").exists() {
        fails(
            &["scenarios", "export", val, "--out", "/dev/full"],
            "No space left",
        );
        fails(&["convert", actor, "--out", "/dev/full"], "No space left");
        assert!(std::fs::metadata("/dev/full")
            .unwrap()
            .file_type()
            .is_char_device());
    }
    let dir = tempfile::tempdir().unwrap();
    let copy = dir.path().join("a.val");
    std::fs::copy(val, &copy).unwrap();
    let before = std::fs::read(&copy).unwrap();
    let c = copy.to_str().unwrap();
    fails(&["scenarios", "export", c, "--out", c], "is the input");
    fails(&["pool", "stats", c, "--png", c], "is the input");
    assert_eq!(std::fs::read(&copy).unwrap(), before);
    // Through a symlink the target is written and the link kept.
    let target = dir.path().join("t.jsonl");
    std::fs::write(&target, b"old").unwrap();
    let link = dir.path().join("l.jsonl");
    std::os::unix::fs::symlink(&target, &link).unwrap();
    ok(&["scenarios", "export", val, "--out", link.to_str().unwrap()]);
    assert!(std::fs::symlink_metadata(&link)
        .unwrap()
        .file_type()
        .is_symlink());
    assert!(std::fs::read_to_string(&target).unwrap().starts_with('{'));
}

/// Issue 13, defect 3: a full disk on stdout is a clear error, not a panic.
#[cfg(unix)]
#[test]
fn stdout_on_a_full_disk_is_an_error() {
    if !Path::new("/dev/full").exists() {
        return;
    }
    let val = concat!(env!("CARGO_MANIFEST_DIR"), "/../data/point-mass.val");
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_veer-train"))
        .args(["pool", "stats", val])
        .stdout(full)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert_eq!(
        err.trim(),
        "error: writing to standard output: No space left on device (os error 28)"
    );
}

/// Issue 13, defect 8: an absurd thread count is refused, nothing is written.
#[test]
fn absurd_thread_counts_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("p.pool");
    let o = out.to_str().unwrap();
    let base = [
        "--model",
        "point-mass",
        "--size",
        "100",
        "--seed",
        "1",
        "--out",
        o,
    ];
    for t in ["0", "100000"] {
        let mut args = vec!["pool", "build", "--threads", t];
        args.extend(base);
        fails(&args, "--threads");
    }
    assert!(!out.exists());
}

/// Issue 13, defect 10: negative numbers reach the value checks (not read as flags), and the
/// help names what it should.
#[test]
fn negative_numbers_are_values_and_help_is_complete() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("v.val");
    let o = out.to_str().unwrap();
    let args = [
        "validation",
        "build",
        "--model",
        "point-mass",
        "--size",
        "30",
        "--seed",
        "1",
    ];
    let mut a = args.to_vec();
    a.extend(["--oversample", "-1", "--out", o]);
    fails(&a, "--oversample -1 must be a finite number >= 1");
    fails(
        &[
            "baseline-stats",
            "--model",
            "point-mass",
            "--samples",
            "10",
            "--seed",
            "1",
            "--edge",
            "-1",
        ],
        "--edge must be a positive",
    );
    assert!(!out.exists());
    assert!(ok(&["eval", "--help"]).contains("VEERQACT"));
    let train = ok(&["train", "--help"]);
    for d in [
        "[default: scenarios]",
        "[default: mu1-s0.2]",
        "[default: 1/2/4]",
    ] {
        assert!(train.contains(d), "train --help lacks {d}");
    }
}

/// Issue 13, defect 9: a directory or a device as a scenario file, and a file as an output
/// directory, are named for what they are.
#[cfg(unix)]
#[test]
fn wrong_kinds_of_paths_are_named() {
    let actor = concat!(env!("CARGO_MANIFEST_DIR"), "/../data/point-mass.actor.veer");
    let val = concat!(env!("CARGO_MANIFEST_DIR"), "/../data/point-mass.val");
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_str().unwrap();
    fails(
        &["eval", actor, "--scenarios", d],
        "is a directory, not a regular file (a scenario file is read from a regular file)",
    );
    fails(
        &["eval", actor, "--scenarios", "/dev/null"],
        "is a character device, not a regular file",
    );
    let file = dir.path().join("f");
    std::fs::write(&file, b"x").unwrap();
    let f = file.to_str().unwrap();
    fails(
        &[
            "train",
            "--model",
            "point-mass",
            "--env",
            "baseline",
            "--validation",
            val,
            "--steps",
            "100",
            "--out",
            f,
        ],
        "exists and is not a directory",
    );
    fails(
        &[
            "eval",
            actor,
            "--scenarios",
            val,
            "--limit",
            "2",
            "--plot",
            "1",
            "--plot-dir",
            f,
        ],
        "exists and is not a directory",
    );
}

/// Issue 13 item 9: a scenario-file error names the file and what it is to the command, once;
/// and an actor is never calibrated on another model's scenarios.
#[test]
fn scenario_file_errors_name_the_file_and_models_must_match() {
    let data = concat!(env!("CARGO_MANIFEST_DIR"), "/../data");
    let pm_actor = format!("{data}/point-mass.actor.veer");
    let pm_val = format!("{data}/point-mass.val");
    let robot_val = format!("{data}/robot.val");
    let dir = tempfile::tempdir().unwrap();
    let garbage = dir.path().join("garbage.pool");
    std::fs::write(&garbage, b"garbage\n").unwrap();
    let g = garbage.to_str().unwrap();
    let q8 = dir.path().join("a.q8");
    let q8 = q8.to_str().unwrap();

    let out = run(&[
        "quantize",
        &pm_actor,
        "--calibrate",
        &robot_val,
        "--out",
        q8,
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    for needle in ["point-mass", "robot.val", "robot scenarios"] {
        assert!(err.contains(needle), "`{needle}` not in: {err}");
    }
    assert!(!Path::new(q8).exists(), "nothing is written on a refusal");

    let train = |pool: &str| {
        let out = dir.path().join("run");
        let args = [
            "train",
            "--model",
            "point-mass",
            "--pool",
            pool,
            "--validation",
            &pm_val,
            "--steps",
            "100",
            "--out",
            out.to_str().unwrap(),
        ];
        let o = run(&args);
        assert_eq!(o.status.code(), Some(1), "{args:?}");
        assert!(!out.exists(), "a failed train leaves no run directory");
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let err = train(g);
    assert!(
        err.contains(&format!("scenario file {g}: not a veer scenario file")),
        "{err}"
    );
    assert!(err.contains(r#"it starts with "garbage\n""#), "{err}");
    assert_eq!(
        err.matches("not a veer scenario file").count(),
        1,
        "said once: {err}"
    );
    let err = train(&robot_val);
    assert!(
        err.contains(&format!("validation set {robot_val}: model mismatch")),
        "{err}"
    );
    assert_eq!(err.matches("model mismatch").count(), 1, "said once: {err}");
    fails(&["pool", "stats", g], "garbage.pool");
}

/// Issue 13 item 5: records carry a checksum (format version 3); older files read, and upgrade
/// record for record.
#[test]
fn old_scenario_files_upgrade_and_edited_records_are_named() {
    let v1 = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../host/tests/data/paper-text-v1.val"
    );
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| dir.path().join(name).to_str().unwrap().to_owned();
    let (up, old_js, new_js) = (p("up.val"), p("old.jsonl"), p("new.jsonl"));
    let paper = ["--profile", "paper-text"];
    ok(&[&["scenarios", "upgrade", v1, "--out", &up][..], &paper].concat());
    let bytes = std::fs::read(&up).unwrap();
    assert_eq!(
        u16::from_le_bytes([bytes[8], bytes[9]]),
        3,
        "format version"
    );
    assert_eq!(bytes.len(), 96 + 2000 * 64);
    // Record for record the same scenarios and CR.
    ok(&[&["scenarios", "export", v1, "--out", &old_js][..], &paper].concat());
    ok(&[&["scenarios", "export", &up, "--out", &new_js][..], &paper].concat());
    assert_eq!(
        std::fs::read(&old_js).unwrap(),
        std::fs::read(&new_js).unwrap()
    );
    fails(
        &[&["scenarios", "upgrade", &up, "--out", &up][..], &paper].concat(),
        "choose another output path",
    );
    // One flipped bit in record 5's hits field: found, and named with its file and record.
    let mut edited = bytes.clone();
    edited[96 + 5 * 64 + 10] ^= 1;
    let bad = p("edited.val");
    std::fs::write(&bad, &edited).unwrap();
    for cmd in [
        &["pool", "stats", &bad][..],
        &["scenarios", "export", &bad, "--out", &p("x.jsonl")][..],
    ] {
        let out = run(&[cmd, &paper].concat());
        assert_eq!(out.status.code(), Some(1), "{cmd:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(&format!(
                "validation set {bad}: record 5: checksum mismatch"
            )),
            "{cmd:?}: {err}"
        );
    }
}

#[test]
fn sets_without_scenarios_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = |name: &str| dir.path().join(name).to_string_lossy().into_owned();
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../data");
    let (val, actor) = (
        data.join("point-mass.val").to_string_lossy().into_owned(),
        data.join("point-mass.actor.veer")
            .to_string_lossy()
            .into_owned(),
    );
    // A validation set of 0 scenarios is not built (it used to be, and exit 0).
    let pool = d("p.pool");
    ok(&[
        "pool",
        "build",
        "--model",
        "point-mass",
        "--size",
        "3000",
        "--seed",
        "1",
        "--out",
        &pool,
        "--quiet",
    ]);
    fails(
        &[
            "validation",
            "build",
            "--model",
            "point-mass",
            "--pool",
            &pool,
            "--out",
            &d("v.val"),
            "--seed",
            "2",
            "--size",
            "0",
        ],
        "--size 0",
    );
    assert!(!dir.path().join("v.val").exists());
    // An empty set written by an older build: train refuses it before making a run directory
    // (it used to write NaN metrics), eval refuses it and --limit 0 (an empty table before).
    let empty = dir.path().join("empty.val");
    veer_host::scenario::validation::write(
        &empty,
        veer_host::model::ModelKind::PointMass,
        veer_core::preset::RiskProfile::default(),
        veer_core::risk::Grid::default(),
        2,
        &[],
    )
    .unwrap();
    let empty = empty.to_string_lossy().into_owned();
    fails(
        &[
            "train",
            "--model",
            "point-mass",
            "--pool",
            &pool,
            "--validation",
            &empty,
            "--steps",
            "1000",
            "--out",
            &d("run"),
            "--quiet",
        ],
        "holds no scenarios",
    );
    assert!(!dir.path().join("run").exists());
    fails(
        &["eval", &actor, "--scenarios", &empty],
        "holds no scenarios",
    );
    fails(
        &["eval", &actor, "--scenarios", &val, "--limit", "0"],
        "holds no scenarios",
    );
}

#[test]
fn a_pool_has_one_builder_at_a_time() {
    let dir = tempfile::tempdir().unwrap();
    let pool = dir.path().join("p.pool");
    let lock = dir.path().join("p.pool.lock");
    let args = |size: &str| {
        [
            "pool",
            "build",
            "--model",
            "kvlcc2",
            "--size",
            size,
            "--seed",
            "1",
            "--threads",
            "1",
            "--quiet",
            "--out",
        ]
        .map(String::from)
    };
    // A long build of the ship's pool holds the lock (its pid in POOL.lock) …
    let mut first = Command::new(env!("CARGO_BIN_EXE_veer-train"))
        .args(args("100000"))
        .arg(&pool)
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    while std::fs::read_to_string(&lock).map_or(true, |s| s.trim().is_empty()) {
        assert!(t0.elapsed().as_secs() < 60, "the first build never locked");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    // … and a second builder of the same pool is refused with it.
    let second = Command::new(env!("CARGO_BIN_EXE_veer-train"))
        .args(args("100000"))
        .arg(&pool)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&second.stderr);
    first.kill().unwrap();
    first.wait().unwrap();
    assert!(!second.status.success());
    assert!(
        err.contains(&format!("is in use by process {}", first.id())),
        "{err}"
    );
}

/// The subcommands a `--help` text lists under "Commands:" (`help` aside).
fn subcommands(help: &str) -> Vec<String> {
    help.lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .filter_map(|l| l.split_whitespace().next())
        .filter(|c| *c != "help")
        .map(String::from)
        .collect()
}

#[test]
fn help_texts_are_plain_words() {
    // Every command's help, nested ones too, without rustdoc's link syntax ([`PointMass`]).
    let mut queue: Vec<Vec<String>> = vec![vec![]];
    let mut seen = 0;
    while let Some(path) = queue.pop() {
        let mut args: Vec<&str> = path.iter().map(String::as_str).collect();
        args.push("--help");
        let help = ok(&args);
        seen += 1;
        assert!(!help.contains("[`"), "{path:?}:\n{help}");
        for c in subcommands(&help) {
            let mut next = path.clone();
            next.push(c);
            queue.push(next);
        }
    }
    assert!(seen > 20, "only {seen} help texts");
}

#[test]
fn a_bench_of_no_steps_is_refused() {
    // It printed "inf % of peak"; a count of 0 is a usage error naming the flag.
    fails(&["bench", "--steps", "0"], "--steps");
}

#[test]
fn standard_output_is_written_in_place() {
    let dir = tempfile::tempdir().unwrap();
    let d = |name: &str| dir.path().join(name).to_string_lossy().into_owned();
    let val = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../data/robot.val")
        .to_string_lossy()
        .into_owned();
    let exe = env!("CARGO_BIN_EXE_veer-train");
    let lines = |t: &str| t.lines().filter(|l| l.starts_with('{')).count();
    // `--out /dev/stdout >> app.txt` appends: the lines that were there stay.
    let app = d("app.txt");
    std::fs::write(&app, "earlier line\n").unwrap();
    let sh = |cmd: String| {
        let out = Command::new("sh").arg("-c").arg(&cmd).output().unwrap();
        assert!(out.status.success(), "{cmd}: {out:?}");
        String::from_utf8_lossy(&out.stdout).into_owned()
    };
    sh(format!(
        "{exe} scenarios export {val} --out /dev/stdout >> {app}"
    ));
    let text = std::fs::read_to_string(&app).unwrap();
    assert!(text.starts_with("earlier line\n"), "{}", &text[..200]);
    assert_eq!(lines(&text), 2000);
    // Into a pipe, by /dev/stdout or by `-`, with no file named "-" left behind.
    for out in ["/dev/stdout", "-"] {
        let n = sh(format!(
            "cd {} && {exe} scenarios export {val} --out {out} | grep -c '^{{'",
            dir.path().display()
        ));
        assert_eq!(n.trim(), "2000", "{out}");
    }
    assert!(!dir.path().join("-").exists());
}

/// Issue 29 I: an authors-layout import's closing line counts the scenarios whose stored CR
/// differs from veer's, as its agreement line does (it said "0 CR disagreements" after "exact
/// 0.0 %").
#[test]
fn an_authors_import_counts_its_cr_disagreements() {
    let dir = tempfile::tempdir().unwrap();
    let layout = dir.path().join("authors");
    std::fs::create_dir(&layout).unwrap();
    // Two point-mass scenarios with one obstacle 280 m away and receding, so no maneuver
    // collides (CR 0): the files claim CR 0.5 for the first, 0 for the second.
    let files = [
        "1.5\n1.2\n",
        "0\n0\n",
        "200\n200\n",
        "200\n200\n",
        "1\n1\n",
        "1\n1\n",
        "0.5\n0\n",
    ];
    for (name, text) in veer_host::scenario::authors::FILES.iter().zip(files) {
        std::fs::write(layout.join(name), text).unwrap();
    }
    let out_file = dir.path().join("a.val");
    let args = [
        "scenarios",
        "import",
        layout.to_str().unwrap(),
        "--model",
        "point-mass",
        "--out",
        out_file.to_str().unwrap(),
    ];
    let out = run(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stdout.contains("exact 50.0 %"), "{stdout}");
    assert!(stderr.contains("(1 CR disagreements)"), "{stdout}{stderr}");
}

/// Issue 29, class A: FIFOs and devices given where a file is read are refused by name at
/// once, never read to their end (a FIFO without a writer would block, `/dev/zero` never ends);
/// a pool is never built into a device or a FIFO (building extends and resumes a regular file).
#[cfg(unix)]
#[test]
fn fifos_and_devices_are_refused_as_inputs_without_blocking() {
    use std::time::{Duration, Instant};
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("fifo");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    let f = fifo.to_str().unwrap();
    let actor = concat!(env!("CARGO_MANIFEST_DIR"), "/../data/point-mass.actor.veer");
    let val = concat!(env!("CARGO_MANIFEST_DIR"), "/../data/point-mass.val");
    let out = dir.path().join("o");
    let o = out.to_str().unwrap();
    // Each case must fail within the deadline, with the kind of the path in its message.
    let refused = |args: &[&str], needle: &str| {
        let mut child = Command::new(env!("CARGO_BIN_EXE_veer-train"))
            .args(args)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let start = Instant::now();
        while child.try_wait().unwrap().is_none() {
            if start.elapsed() > Duration::from_secs(60) {
                child.kill().unwrap();
                panic!("{args:?} still running after 60 s");
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: `{needle}` not in: {err}");
    };
    let pool = |out: &str| {
        [
            "pool",
            "build",
            "--model",
            "point-mass",
            "--size",
            "100",
            "--seed",
            "1",
            "--out",
            out,
        ]
        .map(str::to_string)
    };
    let small = dir.path().join("small.pool").to_string_lossy().into_owned();
    ok(&pool(&small).iter().map(String::as_str).collect::<Vec<_>>());
    for (input, kind) in [(f, "is a FIFO"), ("/dev/zero", "is a character device")] {
        refused(&["eval", actor, "--scenarios", input], kind);
        refused(&["eval", input, "--scenarios", val], kind);
        refused(&["convert", input, "--out", o], kind);
        refused(&["pool", "stats", input], kind);
        refused(&["scenarios", "export", input, "--out", o], kind);
        refused(&["scenarios", "import", input, "--out", o], kind);
        refused(&["study", "plan", input], kind);
        refused(&["train", "--config", input, "--out", o], kind);
        let cr = format!("file:{input}");
        refused(
            &[
                "train",
                "--model",
                "point-mass",
                "--cr-dist",
                &cr,
                "--validation",
                val,
                "--pool",
                &small,
                "--steps",
                "10",
                "--out",
                o,
            ],
            kind,
        );
        let args = pool(input);
        refused(&args.iter().map(String::as_str).collect::<Vec<_>>(), kind);
    }
    if Path::new("/dev/full").exists() {
        let args = pool("/dev/full");
        refused(
            &args.iter().map(String::as_str).collect::<Vec<_>>(),
            "is a character device",
        );
    }
    // A run directory whose files are FIFOs: resume refuses at once.
    let run = dir.path().join("run");
    std::fs::create_dir(&run).unwrap();
    assert!(Command::new("mkfifo")
        .arg(run.join("config.toml"))
        .status()
        .unwrap()
        .success());
    refused(&["train", "--resume", run.to_str().unwrap()], "is a FIFO");
}

/// The scenario file `file` with bytes `at..` of record `index` replaced by `value` and the
/// record's CRC-32 recomputed to match (header 96 bytes, records 64, the last 4 their CRC).
fn resealed(file: &[u8], index: usize, at: usize, value: &[u8]) -> Vec<u8> {
    let mut b = file.to_vec();
    let r = 96 + index * 64;
    b[r + at..r + at + value.len()].copy_from_slice(value);
    let crc = crc32fast::hash(&b[r..r + 60]);
    b[r + 60..r + 64].copy_from_slice(&crc.to_le_bytes());
    b
}

/// Issue 29, class K: a pool record holding NaN, infinity or a negative speed, or non-zero
/// padding, behind a checksum recomputed to match, is refused by the readers with its file and
/// record; the readers used to check only the checksum (`pool stats` exited 0).
#[test]
fn records_with_valid_checksums_are_still_checked_field_by_field() {
    let dir = tempfile::tempdir().unwrap();
    let pool = dir.path().join("p.pool");
    let p = pool.to_str().unwrap();
    ok(&[
        "pool",
        "build",
        "--model",
        "point-mass",
        "--size",
        "50",
        "--seed",
        "3",
        "--out",
        p,
    ]);
    let good = std::fs::read(&pool).unwrap();
    let edit = |at: usize, v: &[u8]| std::fs::write(&pool, resealed(&good, 7, at, v)).unwrap();
    for (at, value, why) in [
        (0, f32::NAN.to_le_bytes().to_vec(), "not a valid scenario"),
        (
            12,
            f32::INFINITY.to_le_bytes().to_vec(),
            "not a valid scenario",
        ),
        (24, (-1.0f32).to_le_bytes().to_vec(), "not a valid scenario"),
        (9, vec![1], "byte 9 is not 0"),
    ] {
        edit(at, &value);
        let out = run(&["pool", "stats", p]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "byte {at}: {err}");
        assert!(
            err.contains(p) && err.contains("record 7") && err.contains(why),
            "byte {at}: {err}"
        );
    }
}

/// Issue 29, class F: errors name the file, its record and the field. A pool record holding
/// NaN (CRC recomputed) is named as record 7 of that pool by `scenarios export`, `validation
/// build` (it said "record 670", its own output's index) and `train` (it said "pool record
/// 5032 …" mid-run and left a run directory holding only config.toml); a broken config.toml
/// is named with its line.
#[test]
fn errors_name_the_file_the_record_and_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let d = |name: &str| dir.path().join(name).to_string_lossy().into_owned();
    let (pool, val) = (
        d("bad.pool"),
        concat!(env!("CARGO_MANIFEST_DIR"), "/../data/point-mass.val"),
    );
    ok(&[
        "pool",
        "build",
        "--model",
        "point-mass",
        "--size",
        "2000",
        "--seed",
        "3",
        "--out",
        &pool,
    ]);
    let good = std::fs::read(&pool).unwrap();
    std::fs::write(&pool, resealed(&good, 7, 0, &f32::NAN.to_le_bytes())).unwrap();
    let named = |args: &[&str]| {
        let out = run(args);
        let err = String::from_utf8_lossy(&out.stderr).into_owned();
        assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
        let want = format!("pool {pool}: record 7: not a valid scenario: state u is not finite");
        assert!(err.contains(&want), "{args:?}: `{want}` not in: {err}");
        assert_eq!(
            err.matches(&pool).count(),
            1,
            "{args:?}: the path twice: {err}"
        );
    };
    named(&["scenarios", "export", &pool, "--out", &d("x.jsonl")]);
    named(&[
        "validation",
        "build",
        "--model",
        "point-mass",
        "--pool",
        &pool,
        "--size",
        "300",
        "--seed",
        "4",
        "--out",
        &d("v.val"),
    ]);
    let run_dir = d("run");
    named(&[
        "train",
        "--model",
        "point-mass",
        "--pool",
        &pool,
        "--validation",
        val,
        "--steps",
        "3000",
        "--out",
        &run_dir,
    ]);
    assert!(
        !Path::new(&run_dir).exists(),
        "a run that cannot start leaves nothing"
    );
    // A broken config.toml on resume: the file and the line.
    std::fs::create_dir(&run_dir).unwrap();
    std::fs::write(Path::new(&run_dir).join("config.toml"), "steps = = 1\n").unwrap();
    let out = run(&["train", "--resume", &run_dir]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains(&format!(
            "{run_dir}/config.toml is not a valid training config"
        )) && err.contains("line 1"),
        "{err}"
    );
}

/// Issue 29, class G: a signal during a write removes the temporary on its way out. SIGINT (and
/// SIGTERM) while `scenarios export` writes `.big.jsonl.tmp-PID` used to leave it (92 MB in
/// the probe); now the command exits 130 (143) with nothing left beside the output.
#[cfg(unix)]
#[test]
fn a_signal_during_a_write_leaves_no_temporary() {
    let dir = tempfile::tempdir().unwrap();
    let pool = dir.path().join("big.pool");
    let p = pool.to_str().unwrap();
    // paper-text: 2·10⁵ scenarios in about a second, a JSON Lines export of ≈ 60 MB.
    ok(&[
        "pool",
        "build",
        "--model",
        "point-mass",
        "--profile",
        "paper-text",
        "--size",
        "200000",
        "--seed",
        "1",
        "--out",
        p,
    ]);
    let out = dir.path().join("big.jsonl");
    let mut checked = 0;
    for (signal, code) in [("INT", 130), ("TERM", 143)] {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_veer-train"));
        cmd.args(["scenarios", "export", "--profile", "paper-text", p, "--out"])
            .arg(&out);
        checked += usize::from(veer_testkit::signals::signal_during_write(
            cmd, &out, signal, code,
        ));
    }
    assert!(
        checked > 0,
        "every export ended before its signal: make the pool larger"
    );
}

/// Issue 29, class O: a control character in a file name is escaped in the error, not sent to
/// the terminal raw.
#[test]
fn control_characters_in_names_are_escaped() {
    let dir = tempfile::tempdir().unwrap();
    let name = dir.path().join("bad\u{1b}[31mname.val");
    let out = run(&["pool", "stats", name.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        !err.contains('\u{1b}') && err.contains("bad\\u{1b}[31mname.val"),
        "{err:?}"
    );
}
