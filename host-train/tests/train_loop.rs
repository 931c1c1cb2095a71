//! The training loop end to end on a small pool: finite losses, a valid export, and resume that
//! continues bit-identically.

use std::path::Path;
use std::sync::atomic::AtomicBool;
use veer_core::preset::RiskProfile;
use veer_core::risk::Grid;
use veer_host::model::ModelKind;
use veer_host::scenario::curriculum::CurriculumConfig;
use veer_host::scenario::pool::{build_pool, BuildOptions, ScenarioFile};
use veer_host::scenario::validation;
use veer_train::config::{EnvKind, TrainConfig};
use veer_train::export::ActorParams;
use veer_train::run_dir::RunDir;
use veer_train::td3::Hyperparameters;
use veer_train::train::{train, Show, TrainReport};

fn fixtures(dir: &Path) -> (std::path::PathBuf, std::path::PathBuf) {
    let pool = dir.join("pm.pool");
    let mut opts = BuildOptions::new(ModelKind::PointMass, 50_000, 3);
    opts.progress = false;
    build_pool(&pool, &opts).unwrap();
    let file = ScenarioFile::open(&pool).unwrap();
    let val = dir.join("pm.val");
    let records = validation::from_pool(&file, 30, 4).unwrap();
    let profile = RiskProfile::default();
    validation::write(
        &val,
        ModelKind::PointMass,
        profile,
        Grid::default(),
        4,
        &records,
    )
    .unwrap();
    (pool, val)
}

/// One training run of `cfg` in `dir` on one thread, quietly, stopped at its first episode
/// boundary when `stop`.
fn run(
    cfg: &TrainConfig,
    dir: impl AsRef<Path>,
    resume: bool,
    stop: bool,
) -> anyhow::Result<TrainReport> {
    let dir = RunDir::new(dir.as_ref());
    train(cfg, &dir, resume, &AtomicBool::new(stop), Show::Quiet, 1)
}

fn config(pool: &Path, val: &Path, env: EnvKind, steps: u64) -> TrainConfig {
    TrainConfig {
        model: ModelKind::PointMass,
        profile: RiskProfile::default(),
        env,
        cr_dist: "uniform".into(),
        obstacles: "1/1/1".into(),
        pool: (env == EnvKind::Scenarios).then(|| pool.to_path_buf()),
        pool_records: None,
        validation: val.to_path_buf(),
        steps,
        seed: 9,
        validate_every: 1000,
        checkpoint_every: 700,
        qat_from: None,
        anneal_from: None,
        curriculum: None,
        td3: Hyperparameters {
            warmup_steps: 300,
            ..Default::default()
        },
    }
}

#[test]
fn smoke_training_gives_finite_losses_and_a_valid_export() {
    let tmp = tempfile::tempdir().unwrap();
    let (pool, val) = fixtures(tmp.path());
    for env in [EnvKind::Scenarios, EnvKind::Baseline] {
        let dir = tmp.path().join(format!("{env:?}"));
        let r = run(&config(&pool, &val, env, 3000), &dir, false, false).unwrap();
        assert_eq!(r.steps, 3000);
        assert!(r.episodes > 0 && !r.interrupted);
        let csv = std::fs::read_to_string(dir.join("metrics.csv")).unwrap();
        let rows: Vec<&str> = csv.lines().skip(1).collect();
        assert_eq!(rows.len(), 3, "{csv}");
        for row in rows {
            let cols: Vec<f64> = row.split(',').map(|c| c.parse().unwrap()).collect();
            assert!((0.0..=1.0).contains(&cols[2]), "success {row}");
            let (critic, actor) = (cols[cols.len() - 2], cols[cols.len() - 1]);
            assert!(critic.is_finite() && actor.is_finite(), "losses {row}");
        }
        // The exported actor parses in veer-core and runs; the ONNX twin imports to the same.
        let veer = std::fs::read(dir.join("actor.veer")).unwrap();
        let actor = veer_core::policy::actor::Actor::from_bytes(&veer).unwrap();
        let mut y = [0.0f32; 2];
        actor.forward(&[0.1; 20], &mut y).unwrap();
        assert!(y.iter().all(|v| v.is_finite() && v.abs() <= 1.0));
        #[cfg(feature = "onnx")]
        {
            let onnx = std::fs::read(dir.join("actor.onnx")).unwrap();
            let from_onnx = veer_train::export::onnx::import(&onnx, "point-mass").unwrap();
            assert_eq!(from_onnx, ActorParams::from_weights_file(&veer).unwrap());
        }
        #[cfg(not(feature = "onnx"))]
        assert!(!dir.join("actor.onnx").exists());
        assert!(dir.join("learning_curve.png").exists() && dir.join("config.toml").exists());
    }
}

#[test]
fn interrupted_runs_resume_bit_identically() {
    let tmp = tempfile::tempdir().unwrap();
    let (pool, val) = fixtures(tmp.path());
    let cfg = config(&pool, &val, EnvKind::Scenarios, 2500);
    let straight = tmp.path().join("straight");
    run(&cfg, &straight, false, false).unwrap();

    // Interrupted twice (a stop request ends each invocation at its first episode boundary),
    // then resumed to the end, the last piece with the updates on two threads.
    let pieces = tmp.path().join("pieces");
    let r = run(&cfg, &pieces, false, true).unwrap();
    assert!(r.interrupted && r.steps < 2500);
    let r = run(&cfg, &pieces, true, true).unwrap();
    assert!(r.interrupted && r.steps < 2500);
    let r = train(
        &cfg,
        &RunDir::new(&pieces),
        true,
        &AtomicBool::new(false),
        Show::Quiet,
        2,
    )
    .unwrap();
    assert_eq!(r.steps, 2500);
    for f in ["actor.veer", "metrics.csv", "checkpoint.bin"] {
        assert_eq!(
            std::fs::read(straight.join(f)).unwrap(),
            std::fs::read(pieces.join(f)).unwrap(),
            "{f} differs"
        );
    }
    // A fresh run refuses to overwrite, and a resume with another config is refused.
    assert!(run(&cfg, &pieces, false, false).is_err());
    let other = TrainConfig { seed: 10, ..cfg };
    assert!(run(&other, &pieces, true, false).is_err());
}

/// The loop state of a run's checkpoint (its JSON record, `checkpoint.rs`).
fn checkpoint_progress(dir: &Path) -> serde_json::Value {
    let bytes = std::fs::read(dir.join("checkpoint.bin")).unwrap();
    let len = u64::from_le_bytes(bytes[8..16].try_into().unwrap()) as usize;
    let saved: serde_json::Value = serde_json::from_slice(&bytes[16..16 + len]).unwrap();
    saved["progress"].clone()
}

#[test]
fn a_curriculum_run_counts_its_episodes_and_resumes_bit_identically() {
    let tmp = tempfile::tempdir().unwrap();
    let (pool, val) = fixtures(tmp.path());
    let plain = config(&pool, &val, EnvKind::Scenarios, 2500);
    let cfg = TrainConfig {
        curriculum: Some(CurriculumConfig {
            mix: 0.25,
            rate: 0.1,
        }),
        ..plain.clone()
    };
    let straight = tmp.path().join("straight");
    let r = run(&cfg, &straight, false, false).unwrap();
    // Every finished episode is counted in one cell; an episode cut by the budget is not.
    let progress = checkpoint_progress(&straight);
    let counted: u64 = progress["curriculum"]["episodes"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|row| row.as_array().unwrap().iter().map(|c| c.as_u64().unwrap()))
        .sum();
    assert_eq!(counted, r.episodes);
    let failure = &progress["curriculum"]["failure"];
    let rates: Vec<f64> = (0..3)
        .flat_map(|n| (0..5).map(move |b| failure[n][b].as_f64().unwrap()))
        .collect();
    assert!(rates.iter().all(|f| (0.0..=1.0).contains(f)));
    assert!(rates.iter().any(|&f| f < 1.0), "no rate moved: {rates:?}");
    // The draws are the curriculum's: other episodes than the plain run's.
    let other = tmp.path().join("plain");
    run(&plain, &other, false, false).unwrap();
    assert_ne!(
        std::fs::read(straight.join("actor.veer")).unwrap(),
        std::fs::read(other.join("actor.veer")).unwrap()
    );
    // Interrupted, then resumed: the same bits as the straight run.
    let pieces = tmp.path().join("pieces");
    let r = run(&cfg, &pieces, false, true).unwrap();
    assert!(r.interrupted && r.steps < 2500);
    run(&cfg, &pieces, true, false).unwrap();
    for f in ["actor.veer", "metrics.csv", "checkpoint.bin"] {
        assert_eq!(
            std::fs::read(straight.join(f)).unwrap(),
            std::fs::read(pieces.join(f)).unwrap(),
            "{f} differs"
        );
    }
    // A resume without the curriculum, and a curriculum in the box, are refused.
    let err = run(&plain, &pieces, true, false).unwrap_err();
    assert!(err.to_string().contains("curriculum"), "{err}");
    let boxed = TrainConfig {
        curriculum: cfg.curriculum,
        ..config(&pool, &val, EnvKind::Baseline, 100)
    };
    let err = run(&boxed, tmp.path().join("box"), false, false).unwrap_err();
    assert!(err.to_string().contains("curriculum"), "{err}");
    assert!(!tmp.path().join("box").exists());
}

/// `actor-best.veer` is the actor of the first best validation after `qat_from`: the same
/// bytes as the `actor.veer` of the same run stopped at that validation's step (training is
/// deterministic), on the int8 grid, and never one from before QAT.
#[test]
fn the_best_actor_is_the_one_of_the_best_validation_after_the_qat_start() {
    let tmp = tempfile::tempdir().unwrap();
    let (pool, val) = fixtures(tmp.path());
    let cfg = TrainConfig {
        validate_every: 250,
        qat_from: Some(2250),
        ..config(&pool, &val, EnvKind::Scenarios, 4000)
    };
    let long = tmp.path().join("long");
    run(&cfg, &long, false, false).unwrap();
    let rows: Vec<(u64, f64)> = std::fs::read_to_string(long.join("metrics.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            (c[0].parse().unwrap(), c[2].parse().unwrap())
        })
        .collect();
    assert_eq!(rows.len(), 16);
    // The first maximum among the validations after 2250, by hand. (On the CPUs here the
    // best validation of all, 0.433, comes before QAT, at 2000, and is equalled at 3750 and
    // 4000: the rule must skip the first and take the second.)
    let mut best = (0, f64::NEG_INFINITY);
    for &(step, success) in rows.iter().filter(|r| r.0 > 2250) {
        if success > best.1 {
            best = (step, success);
        }
    }
    let short = tmp.path().join("short");
    run(
        &TrainConfig {
            steps: best.0,
            ..cfg
        },
        &short,
        false,
        false,
    )
    .unwrap();
    let chosen = std::fs::read(long.join("actor-best.veer")).unwrap();
    assert!(chosen == std::fs::read(short.join("actor.veer")).unwrap());
    assert!(veer_train::quantize::on_int8_grid(
        &ActorParams::from_weights_file(&chosen).unwrap()
    ));
}

#[test]
fn quantization_aware_fine_tuning_resumes_a_finished_run() {
    let tmp = tempfile::tempdir().unwrap();
    let (pool, val) = fixtures(tmp.path());
    let base = config(&pool, &val, EnvKind::Scenarios, 1500);
    let qat = TrainConfig {
        steps: 2500,
        qat_from: Some(1500),
        ..base.clone()
    };
    // A plain run to 1500 steps, then continued quantization-aware to 2500, twice: same bits.
    let mut outputs = Vec::new();
    for name in ["a", "b"] {
        let dir = tmp.path().join(name);
        let r = run(&base, &dir, false, false).unwrap();
        assert_eq!(r.steps, 1500);
        let plain = std::fs::read_to_string(dir.join("metrics.csv")).unwrap();
        let r = run(&qat, &dir, true, false).unwrap();
        assert_eq!(r.steps, 2500);
        let tuned = std::fs::read_to_string(dir.join("metrics.csv")).unwrap();
        // The plain part of the history is kept as it was.
        assert!(tuned.starts_with(&plain), "{plain}\n---\n{tuned}");
        let actor = std::fs::read(dir.join("actor.veer")).unwrap();
        assert!(veer_train::quantize::on_int8_grid(
            &ActorParams::from_weights_file(&actor).unwrap()
        ));
        let config = std::fs::read_to_string(dir.join("config.toml")).unwrap();
        assert!(config.contains("qat_from = 1500"), "{config}");
        outputs.push((actor, std::fs::read(dir.join("checkpoint.bin")).unwrap()));
    }
    assert!(outputs[0] == outputs[1]);
    // Moving the QAT start into steps already trained is refused.
    let rewrite = TrainConfig {
        steps: 3000,
        qat_from: Some(1000),
        ..base
    };
    let err = run(&rewrite, tmp.path().join("a"), true, false).unwrap_err();
    assert!(err.to_string().contains("not yet trained"), "{err}");
}

#[test]
fn annealing_continues_a_finished_run_and_its_schedule_stays_put() {
    let tmp = tempfile::tempdir().unwrap();
    let (pool, val) = fixtures(tmp.path());
    let base = config(&pool, &val, EnvKind::Scenarios, 1500);
    let annealed = TrainConfig {
        steps: 2500,
        anneal_from: Some(1500),
        ..base.clone()
    };
    let plain = TrainConfig {
        steps: 2500,
        ..base.clone()
    };
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    for dir in [&a, &b] {
        run(&base, dir, false, false).unwrap();
    }
    run(&annealed, &a, true, false).unwrap();
    run(&plain, &b, true, false).unwrap();
    // The same first 1500 steps, then other updates.
    let (ca, cb) = (
        std::fs::read_to_string(a.join("metrics.csv")).unwrap(),
        std::fs::read_to_string(b.join("metrics.csv")).unwrap(),
    );
    assert_eq!(ca.lines().nth(1), cb.lines().nth(1));
    assert_ne!(
        std::fs::read(a.join("actor.veer")).unwrap(),
        std::fs::read(b.join("actor.veer")).unwrap()
    );
    let config = std::fs::read_to_string(a.join("config.toml")).unwrap();
    assert!(config.contains("anneal_from = 1500"), "{config}");
    // Once annealing has begun neither its start nor the budget may move.
    for moved in [
        TrainConfig {
            steps: 3000,
            ..annealed.clone()
        },
        TrainConfig {
            anneal_from: Some(2000),
            steps: 3000,
            ..annealed.clone()
        },
    ] {
        let err = run(&moved, &a, true, false).unwrap_err().to_string();
        assert!(err.contains("--anneal-from"), "{err}");
    }
    // An annealing that could never start is refused before anything is written.
    let never = TrainConfig {
        anneal_from: Some(1500),
        ..base
    };
    let err = run(&never, tmp.path().join("c"), false, false).unwrap_err();
    assert!(err.to_string().contains("not below --steps"), "{err}");
    assert!(!tmp.path().join("c").exists());
}

/// Issue 13, defect 1: a run validated before its first update (NaN losses, `null` in JSON)
/// resumes.
#[test]
fn a_run_validated_during_warm_up_resumes() {
    let tmp = tempfile::tempdir().unwrap();
    let (pool, val) = fixtures(tmp.path());
    let cfg = TrainConfig {
        validate_every: 200,
        ..config(&pool, &val, EnvKind::Scenarios, 250)
    };
    let dir = tmp.path().join("warm");
    run(&cfg, &dir, false, false).unwrap();
    let csv = std::fs::read_to_string(dir.join("metrics.csv")).unwrap();
    assert!(csv.lines().nth(1).unwrap().ends_with("NaN,NaN"), "{csv}");
    let more = TrainConfig { steps: 600, ..cfg };
    let r = run(&more, &dir, true, false).unwrap();
    assert_eq!(r.steps, 600);
}

/// Issue 13, defects 6 and 10: resume is held to the checkpoint's own configuration and loop
/// state; inconsistent flags are refused before anything is written.
#[test]
fn resume_refuses_edited_files_and_bad_flags_leave_nothing_behind() {
    let tmp = tempfile::tempdir().unwrap();
    let (pool, val) = fixtures(tmp.path());
    let cfg = config(&pool, &val, EnvKind::Baseline, 400);
    let dir = tmp.path().join("run");
    run(&cfg, &dir, false, false).unwrap();
    let more = TrainConfig {
        steps: 800,
        ..cfg.clone()
    };

    // An edited seed or network width (in config.toml, hence in force) is named.
    for (edited, key) in [
        (
            TrainConfig {
                seed: 10,
                ..more.clone()
            },
            "seed",
        ),
        (
            TrainConfig {
                td3: Hyperparameters {
                    hidden_neurons: 64,
                    ..more.td3.clone()
                },
                ..more.clone()
            },
            "td3.hidden_neurons",
        ),
    ] {
        let err = run(&edited, &dir, true, false).unwrap_err();
        assert!(
            err.to_string().contains(&format!("trained with {key} =")),
            "{err}"
        );
    }
    // An edited byte of the loop state (its step count, say) fails the checksum.
    let ck = dir.join("checkpoint.bin");
    let good = std::fs::read(&ck).unwrap();
    let text = String::from_utf8_lossy(&good).into_owned();
    let at = text.find("\"step\":400").expect("the loop state's step") + 8;
    let mut bad = good.clone();
    bad[at] = b'9';
    std::fs::write(&ck, &bad).unwrap();
    let err = run(&more, &dir, true, false).unwrap_err();
    assert!(format!("{err:#}").contains("checksum mismatch"), "{err:#}");
    std::fs::write(&ck, &good).unwrap();
    run(&more, &dir, true, false).unwrap();

    // Bad flag combinations: refused, and the new run directory is not created.
    let fresh = tmp.path().join("fresh");
    let with_pool = TrainConfig {
        pool: Some(pool.clone()),
        ..cfg.clone()
    };
    let late_qat = TrainConfig {
        qat_from: Some(400),
        ..cfg.clone()
    };
    let no_val = TrainConfig {
        validation: tmp.path().join("missing.val"),
        ..cfg.clone()
    };
    let box_prefix = TrainConfig {
        pool_records: Some(100),
        ..cfg.clone()
    };
    let long_prefix = TrainConfig {
        env: EnvKind::Scenarios,
        pool: Some(pool.clone()),
        pool_records: Some(50_001),
        ..cfg.clone()
    };
    for (bad, msg) in [
        (with_pool, "is for --env scenarios"),
        (box_prefix, "--pool-records 100 is for --env scenarios"),
        (long_prefix, "the first 50001 records of a pool of 50000"),
        (late_qat, "would never start"),
        (no_val, "missing.val"),
    ] {
        let err = run(&bad, &fresh, false, false).unwrap_err();
        assert!(format!("{err:#}").contains(msg), "{err:#}");
        assert!(!fresh.exists(), "{msg}: left {}", fresh.display());
    }
}

/// `veer-train train` of a fresh point-mass run on the fixtures, into `dir`, with `seed`.
fn train_cli(pool: &Path, val: &Path, dir: &Path, seed: &str) -> std::process::Command {
    let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_veer-train"));
    c.args(["train", "--model", "point-mass", "--pool"])
        .arg(pool)
        .arg("--validation")
        .arg(val)
        .arg("--out")
        .arg(dir)
        .args(["--seed", seed]);
    c
}

/// Sends `signal` (a `kill` name) to `child` once `ready` holds, and returns its exit status
/// and standard error.
fn stop_when(
    mut child: std::process::Child,
    ready: impl Fn() -> bool,
    signal: &str,
) -> (std::process::ExitStatus, String) {
    let t0 = std::time::Instant::now();
    while !ready() {
        assert!(t0.elapsed().as_secs() < 120, "never ready");
        assert!(
            child.try_wait().unwrap().is_none(),
            "exited before the signal"
        );
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let pid = child.id().to_string();
    let killed = std::process::Command::new("kill")
        .args([&format!("-{signal}"), &pid])
        .status()
        .unwrap();
    assert!(killed.success());
    let out = child.wait_with_output().unwrap();
    (
        out.status,
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn a_signal_stops_train_with_128_plus_its_number_and_the_run_resumes() {
    let tmp = tempfile::tempdir().unwrap();
    let (pool, val) = fixtures(tmp.path());
    let dir = tmp.path().join("run");
    let train = |resume: bool| {
        let mut c = if resume {
            let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_veer-train"));
            c.arg("train").arg("--resume").arg(&dir);
            c
        } else {
            let mut c = train_cli(&pool, &val, &dir, "2");
            c.args(["--validate-every", "500", "--checkpoint-every", "500"]);
            c
        };
        c.args(["--steps", "100000000", "--quiet"])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    let metrics_rows = || {
        std::fs::read_to_string(dir.join("metrics.csv"))
            .map_or(0, |t| t.lines().count().saturating_sub(1))
    };
    // SIGTERM (Slurm's preemption) once a validation is in: 143, a checkpoint, the way on.
    let (status, err) = stop_when(train(false), || metrics_rows() >= 1, "TERM");
    assert_eq!(status.code(), Some(143), "{err}");
    assert!(
        err.contains("stopped by SIGTERM") && err.contains("--resume"),
        "{err}"
    );
    assert!(dir.join("checkpoint.bin").is_file());
    // The run resumes from there, and Ctrl-C (SIGINT) gives 130.
    let before = metrics_rows();
    let (status, err) = stop_when(train(true), || metrics_rows() > before, "INT");
    assert_eq!(status.code(), Some(130), "{err}");
    assert!(err.contains("stopped by SIGINT"), "{err}");
}

#[test]
fn two_trainings_on_one_directory_give_one_run_and_a_clear_refusal() {
    let tmp = tempfile::tempdir().unwrap();
    let (pool, val) = fixtures(tmp.path());
    let dir = tmp.path().join("run");
    let start = |seed: &str| {
        train_cli(&pool, &val, &dir, seed)
            .args(["--steps", "6000", "--validate-every", "2000", "--quiet"])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    // Started together, seeds 1 and 2: one trains, the other is refused and writes nothing.
    let (a, b) = (start("1"), start("2"));
    let pids = [a.id(), b.id()];
    let outs = [a.wait_with_output().unwrap(), b.wait_with_output().unwrap()];
    let ok: Vec<usize> = (0..2).filter(|&i| outs[i].status.success()).collect();
    assert_eq!(ok.len(), 1, "{outs:?}");
    let (won, lost) = (ok[0], 1 - ok[0]);
    let err = String::from_utf8_lossy(&outs[lost].stderr);
    assert!(
        err.contains(&format!("in use by process {}", pids[won]))
            || err.contains("already holds a run"),
        "{err}"
    );
    // The directory is the winner's alone, and it resumes.
    let config = std::fs::read_to_string(dir.join("config.toml")).unwrap();
    assert!(config.contains(&format!("seed = {}", won + 1)), "{config}");
    let more = std::process::Command::new(env!("CARGO_BIN_EXE_veer-train"))
        .args(["train", "--resume"])
        .arg(&dir)
        .args(["--steps", "8000", "--quiet"])
        .output()
        .unwrap();
    assert!(more.status.success(), "{more:?}");
}

#[test]
fn curves_never_writes_over_a_run_it_reads() {
    let tmp = tempfile::tempdir().unwrap();
    let (pool, val) = fixtures(tmp.path());
    let cfg = config(&pool, &val, EnvKind::Scenarios, 600);
    let dir = tmp.path().join("r5");
    run(&cfg, &dir, false, false).unwrap();
    let before: Vec<Vec<u8>> = ["metrics.csv", "checkpoint.bin"]
        .iter()
        .map(|f| std::fs::read(dir.join(f)).unwrap())
        .collect();
    let curves = |out: &Path| {
        std::process::Command::new(env!("CARGO_BIN_EXE_veer-train"))
            .arg("curves")
            .arg("--out")
            .arg(out)
            .arg(&dir)
            .output()
            .unwrap()
    };
    // Its metrics, its checkpoint, and a file the run has not written yet (done.json): refused,
    // nothing changed.
    for name in ["metrics.csv", "checkpoint.bin", "done.json"] {
        let out = curves(&dir.join(name));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{name}");
        assert!(err.contains("choose another output path"), "{name}: {err}");
    }
    for (f, b) in ["metrics.csv", "checkpoint.bin"].iter().zip(&before) {
        assert_eq!(&std::fs::read(dir.join(f)).unwrap(), b, "{f}");
    }
    assert!(!dir.join("done.json").exists());
    // A PNG beside it is fine.
    assert!(curves(&tmp.path().join("c.png")).status.success());
    assert!(curves(&dir.join("compare.png")).status.success());
}

/// Issue 29, class E: the checkpoint records the scenarios by content, and a resume on another
/// pool or validation set under the same path is refused naming the file (it continued
/// silently); the very same files, rebuilt, resume.
#[test]
fn resume_refuses_another_pool_or_validation_set_under_the_same_path() {
    let tmp = tempfile::tempdir().unwrap();
    let (pool, val) = fixtures(tmp.path());
    let cfg = config(&pool, &val, EnvKind::Scenarios, 400);
    let dir = tmp.path().join("run");
    run(&cfg, &dir, false, false).unwrap();
    let more = TrainConfig {
        steps: 800,
        ..cfg.clone()
    };
    let (pool_bytes, val_bytes) = (std::fs::read(&pool).unwrap(), std::fs::read(&val).unwrap());
    // Another seed's pool of the same size at the same path.
    let mut other = BuildOptions::new(ModelKind::PointMass, 50_000, 4);
    other.progress = false;
    std::fs::remove_file(&pool).unwrap();
    build_pool(&pool, &other).unwrap();
    let err = format!("{:#}", run(&more, &dir, true, false).unwrap_err());
    assert!(
        err.contains("trained on another pool than") && err.contains(&*pool.to_string_lossy()),
        "{err}"
    );
    assert!(err.contains("50000 records, CRC-32"), "{err}");
    std::fs::write(&pool, &pool_bytes).unwrap();
    // A validation set with one scenario fewer.
    let file = ScenarioFile::open(&pool).unwrap();
    let records = validation::from_pool(&file, 29, 4).unwrap();
    validation::write(
        &val,
        ModelKind::PointMass,
        RiskProfile::default(),
        Grid::default(),
        4,
        &records,
    )
    .unwrap();
    let err = format!("{:#}", run(&more, &dir, true, false).unwrap_err());
    assert!(
        err.contains("trained on another validation set than"),
        "{err}"
    );
    // The files it was trained on: the resume goes on.
    std::fs::write(&val, &val_bytes).unwrap();
    let r = run(&more, &dir, true, false).unwrap();
    assert_eq!(r.steps, 800);
}

/// Issue 29, class E: a run's `config.toml` holds the relative paths it was given relative to
/// the run directory, so the run resumes from any working directory (it said
/// "../point-mass.val: No such file or directory" from another one); absolute paths stay absolute.
#[test]
fn a_run_resumes_from_another_working_directory() {
    let tmp = tempfile::tempdir().unwrap();
    let work = tmp.path().join("work");
    std::fs::create_dir_all(work.join("data")).unwrap();
    let (pool, val) = fixtures(&work.join("data"));
    let exe = env!("CARGO_BIN_EXE_veer-train");
    let train = |cwd: &Path, args: &[&str]| {
        let out = std::process::Command::new(exe)
            .current_dir(cwd)
            .args(args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr).into_owned();
        assert!(out.status.success(), "{args:?} in {}: {err}", cwd.display());
    };
    let base = [
        "train",
        "--model",
        "point-mass",
        "--steps",
        "400",
        "--quiet",
    ];
    let rel = [
        &base[..],
        &["--pool", "data/pm.pool", "--validation", "data/pm.val"],
    ]
    .concat();
    train(&work, &[&rel[..], &["--out", "runs/r1"]].concat());
    let config = std::fs::read_to_string(work.join("runs/r1/config.toml")).unwrap();
    assert!(
        config.contains("paths = \"relative to this file\""),
        "{config}"
    );
    assert!(config.contains("pool = \"../../data/pm.pool\""), "{config}");
    assert!(
        config.contains("validation = \"../../data/pm.val\""),
        "{config}"
    );
    // Resumed from the run directory itself, and from the file system's root.
    let more = ["train", "--resume", ".", "--steps", "600", "--quiet"];
    train(&work.join("runs/r1"), &more);
    let r1 = work.join("runs/r1");
    let r1 = r1.to_str().unwrap();
    train(
        Path::new("/"),
        &["train", "--resume", r1, "--steps", "800", "--quiet"],
    );
    // Given absolute, written absolute.
    let (p, v) = (pool.to_str().unwrap(), val.to_str().unwrap());
    let abs = [
        &base[..],
        &["--pool", p, "--validation", v, "--out", "runs/r2"],
    ]
    .concat();
    train(&work, &abs);
    let config = std::fs::read_to_string(work.join("runs/r2/config.toml")).unwrap();
    assert!(config.contains(&format!("pool = \"{p}\"")), "{config}");
    // An input gone: the error says which file named it.
    std::fs::rename(work.join("data"), work.join("moved")).unwrap();
    let out = std::process::Command::new(exe)
        .args(["train", "--resume", r1, "--steps", "1000", "--quiet"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("pm.val: no such file (named by") && err.contains("runs/r1/config.toml"),
        "{err}"
    );
}
