//! `veer-train study` end to end on a small grid: runs two at a time give the bits of runs one
//! by one, a stopped run resumes to the same bits, `plan` sees every state, `report` computes
//! the seeds' means and intervals, and the Slurm script covers the unfinished runs.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use veer_core::preset::RiskProfile;
use veer_core::risk::Grid;
use veer_host::model::ModelKind;
use veer_host::scenario::pool::{build_pool, BuildOptions, ScenarioFile};
use veer_host::scenario::validation;
use veer_train::run_dir::{MetricsRow, RunDir};
use veer_train::study::local::run_all;
use veer_train::study::runner::{execute, Ended};
use veer_train::study::{report, slurm, Outcome, Run, RunStatus, Score, Study};
use veer_train::train::Show;

/// A pool, a validation set and a study file of 2 CR distributions × 2 seeds + one baseline run
/// per seed, 1500 steps each.
fn fixture(dir: &Path) -> PathBuf {
    let pool = dir.join("pm.pool");
    let mut opts = BuildOptions::new(ModelKind::PointMass, 6_000, 3);
    opts.progress = false;
    build_pool(&pool, &opts).unwrap();
    let records = validation::from_pool(&ScenarioFile::open(&pool).unwrap(), 24, 4).unwrap();
    validation::write(
        &dir.join("pm.val"),
        ModelKind::PointMass,
        RiskProfile::default(),
        Grid::default(),
        4,
        &records,
    )
    .unwrap();
    let file = dir.join("study.toml");
    std::fs::write(
        &file,
        r#"name = "t"
dir = "out"
[base]
model = "point-mass"
steps = 1500
validate_every = 500
checkpoint_every = 400
[base.td3]
warmup_steps = 300
[axes]
env = ["scenarios", "baseline"]
cr_dist = ["uniform", "mu1-s0.2"]
seed = [1, 2]
[inputs.point-mass]
validation = "pm.val"
pool = "pm.pool"
[[eval]]
noise = "multiplicative"
sigma = "0,0.2"
"#,
    )
    .unwrap();
    file
}

const FILES: [&str; 4] = ["checkpoint.bin", "actor.veer", "metrics.csv", "done.json"];

/// The run's files, each as (name, CRC-32) so that a difference names the file.
fn bytes(study: &Study, id: &str) -> Vec<(&'static str, u32)> {
    let dir = study.run_dir(study.run(id).unwrap());
    FILES
        .iter()
        .map(|f| {
            let b = std::fs::read(dir.file(f)).unwrap_or_else(|e| panic!("{id}/{f}: {e}"));
            (*f, crc32fast::hash(&b))
        })
        .collect()
}

#[test]
fn parallel_sequential_and_resumed_runs_give_the_same_bits() {
    let tmp = tempfile::tempdir().unwrap();
    let file = fixture(tmp.path());
    let parallel = Study::load(&file, None).unwrap();
    assert_eq!(parallel.runs.len(), 2 * 2 + 2);
    assert!(parallel
        .runs
        .iter()
        .all(|r| parallel.state(r) == RunStatus::Missing));
    let all: Vec<_> = parallel.runs.iter().collect();
    let r = run_all(&parallel, &all, 2, &AtomicBool::new(false), false).unwrap();
    assert_eq!(r.finished.len(), 6, "{r:?}");
    assert!(r.failed.is_empty() && r.interrupted.is_empty());
    assert!(parallel
        .runs
        .iter()
        .all(|r| parallel.state(r) == RunStatus::Done));

    // The same study one run at a time, in another directory; the first run stopped at its first
    // episode boundary and resumed.
    let seq = Study::load(&file, Some(&tmp.path().join("seq"))).unwrap();
    let first = &seq.runs[0];
    let stopped = execute(&seq, first, &AtomicBool::new(true), Show::Quiet, 1).unwrap();
    assert_eq!(stopped, Ended::Interrupted);
    assert!(matches!(seq.state(first), RunStatus::Partial { .. }));
    for run in &seq.runs {
        let e = execute(&seq, run, &AtomicBool::new(false), Show::Quiet, 1).unwrap();
        assert_eq!(e, Ended::Finished);
    }
    for run in &seq.runs {
        assert_eq!(
            bytes(&seq, &run.id),
            bytes(&parallel, &run.id),
            "{}",
            run.id
        );
    }

    // done.json agrees with the run's own last validation (the same evaluator, no noise).
    let dir = parallel.run_dir(&parallel.runs[0]);
    let o: Outcome =
        serde_json::from_slice(&std::fs::read(dir.file(RunDir::DONE)).unwrap()).unwrap();
    let last = dir.curve().unwrap().last().copied().unwrap();
    assert_eq!(last.0, 1500);
    assert!(
        (o.final_eval.success - last.1).abs() < 1e-6,
        "{o:?} vs {last:?}"
    );
    assert_eq!(o.noise.len(), 2);
    assert_eq!(
        o.noise[0].score, o.final_eval,
        "σ = 0 is the noiseless loop"
    );

    // Half done: a deleted done.json is "trained" (evaluation left), a deleted run "missing";
    // finishing them rewrites the same bytes.
    let (a, b) = (&seq.runs[1], &seq.runs[2]);
    let before = bytes(&seq, &a.id);
    std::fs::remove_file(seq.run_dir(a).file(RunDir::DONE)).unwrap();
    std::fs::remove_dir_all(seq.run_dir(b).path()).unwrap();
    assert_eq!(seq.state(a), RunStatus::Trained);
    assert_eq!(seq.state(b), RunStatus::Missing);
    assert_eq!(seq.state(&seq.runs[3]), RunStatus::Done);
    let w = report::write(&seq).unwrap();
    assert_eq!(w.missing, vec![a.id.clone(), b.id.clone()]);
    let rows = std::fs::read_to_string(seq.dir.join("report/runs.csv")).unwrap();
    assert_eq!(rows.lines().count(), 1 + seq.runs.len(), "{rows}");
    let r = run_all(
        &seq,
        &seq.runs.iter().collect::<Vec<_>>(),
        2,
        &AtomicBool::new(false),
        false,
    )
    .unwrap();
    assert_eq!(r.finished.len(), 2);
    assert_eq!(bytes(&seq, &a.id), before);
    assert_eq!(bytes(&seq, &b.id), bytes(&parallel, &b.id));

    // A bigger budget makes done runs partial again (same ids), and they resume.
    let text = std::fs::read_to_string(&file).unwrap();
    std::fs::write(&file, text.replace("steps = 1500", "steps = 2000")).unwrap();
    let longer = Study::load(&file, None).unwrap();
    assert_eq!(
        longer.runs.iter().map(|r| &r.id).collect::<Vec<_>>(),
        parallel.runs.iter().map(|r| &r.id).collect::<Vec<_>>()
    );
    assert!(matches!(
        longer.state(&longer.runs[0]),
        RunStatus::Partial { validated: 1500 }
    ));
    let e = execute(
        &longer,
        &longer.runs[0],
        &AtomicBool::new(false),
        Show::Quiet,
        1,
    )
    .unwrap();
    assert_eq!(e, Ended::Finished);
    assert_eq!(longer.run_dir(&longer.runs[0]).curve().unwrap().len(), 4);

    // The Slurm array covers exactly the unfinished runs, one id per task.
    let o = slurm::Options {
        cpus_per_task: 1,
        array_max: Some(3),
        veer_train: PathBuf::from("/opt/veer/veer-train"),
        ..Default::default()
    };
    let s = slurm::write(&longer, &o).unwrap();
    assert_eq!(s.tasks, longer.runs.len() - 1);
    assert!(s.prepare.is_none(), "every input is there");
    let script = std::fs::read_to_string(s.array.unwrap()).unwrap();
    assert!(
        script.contains(&format!("#SBATCH --array=0-{}%3\n", s.tasks - 1)),
        "{script}"
    );
    assert!(script.contains("#SBATCH --requeue") && script.contains("scontrol requeue"));
    let ids = longer.dir.join("slurm/array.ids");
    for i in 0..s.tasks {
        let run = slurm::task_run(&longer, Some(&ids), i).unwrap();
        assert_ne!(longer.state(run), RunStatus::Done);
    }
    assert!(slurm::task_run(&longer, Some(&ids), s.tasks).is_err());
}

/// Writes a synthetic finished run: final success `s` (N_obst 1 and 3: `s` and 1; none with 2)
/// and the learning curve s/2 at step 50, s at step 100.
fn finish(study: &Study, run: &Run, s: f64) {
    let dir = study.run_dir(run);
    dir.create().unwrap();
    let o = Outcome {
        id: run.id.clone(),
        steps: run.config.steps,
        final_eval: Score {
            scenarios: 10,
            success: s,
            success_n: [Some(s), None, Some(1.0)],
        },
        noise: vec![],
    };
    dir.write(RunDir::DONE, &serde_json::to_vec(&o).unwrap())
        .unwrap();
    let row = |step: u64, success: f64| MetricsRow {
        step,
        episodes: step / 50,
        success,
        success_n: [success, f64::NAN, 1.0],
        success_cr: [success; 5],
        critic_loss: 0.0,
        actor_loss: 0.0,
    };
    dir.write_metrics(&[row(50, s / 2.0), row(100, s)]).unwrap();
}

#[test]
fn report_gives_the_seeds_mean_and_interval() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("s.toml");
    std::fs::write(
        &file,
        "name = \"syn\"\n[base]\nmodel = \"point-mass\"\nsteps = 100\nvalidate_every = 50\n\
         [axes]\ncr_dist = [\"uniform\", \"mu1-s0.2\"]\nseed = \"1..=3\"\n\
         [inputs.point-mass]\nvalidation = \"v.val\"\npool = \"p.pool\"\n\
         [[claim]]\ntext = \"mu1 beats uniform\"\na = { cr_dist = \"mu1-s0.2\" }\n\
         b = { cr_dist = \"uniform\" }\n\
         [[claim]]\ntext = \"uniform above 0.4\"\na = { cr_dist = \"uniform\" }\nabove = 0.4\n\
         secondary = true\n\
         [[claim]]\ntext = \"uniform above 0.5\"\na = { cr_dist = \"uniform\" }\nabove = 0.5\n\
         secondary = true\n\
         [[claim]]\ntext = \"uniform above 0.95\"\na = { cr_dist = \"uniform\" }\nabove = 0.95\n\
         secondary = true\n\
         [[claim]]\ntext = \"success grows with CR\"\na = {}\ntrend = \"cr_dist\"\n",
    )
    .unwrap();
    let study = Study::load(&file, None).unwrap();
    // Synthetic results: uniform seeds 0.6, 0.7, 0.8; mu1-s0.2 seeds 0.9, 0.9 and one missing.
    let finals = [Some(0.6), Some(0.7), Some(0.8), Some(0.9), Some(0.9), None];
    for (run, fin) in study.runs.iter().zip(finals) {
        if let Some(s) = fin {
            finish(&study, run, s);
        }
    }
    let w = report::write(&study).unwrap();
    assert_eq!(w.done, 5);
    assert_eq!(w.missing, vec![study.runs[5].id.clone()]);
    let (u, m) = (&w.configs[0], &w.configs[1]);
    assert_eq!(u.labels, vec!["uniform"]);
    assert!((u.success.mean - 0.7).abs() < 1e-12);
    // mean ± t(0.975, 2)·s/√n with s = 0.1, t = 4.303 (a t table).
    assert!((u.success.ci95 - 4.302_653 * 0.1 / 3f64.sqrt()).abs() < 1e-5);
    assert!(u.success_n[1].mean.is_nan() && u.success_n[2].mean == 1.0);
    assert_eq!((m.success.n, m.success.mean, m.success.ci95), (2, 0.9, 0.0));
    let md = std::fs::read_to_string(study.dir.join("report/configs.md")).unwrap();
    assert!(
        md.contains("| uniform | 3 | 0.700 ± 0.248 | 0.700 ± 0.248 | – | 1.000 ± 0.000 |"),
        "{md}"
    );
    for f in [
        "learning-curves.png",
        "final-success.png",
        "by-cr_dist.csv",
        "README.md",
    ] {
        assert!(study.dir.join("report").join(f).is_file(), "{f}");
    }
    let index = std::fs::read_to_string(study.dir.join("report/README.md")).unwrap();
    assert!(index.contains("5 of 6 runs finished") && index.contains(&study.runs[5].id));
    // Two configurations: one figure, banded; uniform at step 100 is 0.7 ± 0.248.
    assert_eq!(w.learning.len(), 1);
    let (_, mean, lo, hi) = w.learning[0].bands[0].points[1];
    assert!((mean - 0.7).abs() < 1e-12 && (hi - lo - 2.0 * u.success.ci95).abs() < 1e-12);

    // The claims. mu1 − uniform: 0.2, Welch's se² = 0.01/3 + 0 and df = 2, so 0.2 ± 4.303·√(0.01/3)
    // = [−0.048, +0.448]: spans 0. Uniform's mean 0.7 ± 0.248 (secondary readings, unadjusted):
    // above 0.4, not above 0.95, and 0.5 inside the interval. The trend over two distributions
    // is the difference of their means over that of their mean CRs.
    let claims = std::fs::read_to_string(study.dir.join("report/claims.csv")).unwrap();
    let rows: Vec<Vec<&str>> = claims
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    let verdicts: Vec<&str> = rows.iter().map(|r| r[15]).collect();
    let against: Vec<&str> = rows.iter().map(|r| r[3]).collect();
    assert_eq!(
        against,
        [
            "group",
            "above 0.4",
            "above 0.5",
            "above 0.95",
            "trend cr_dist"
        ]
    );
    assert_eq!(
        verdicts,
        [
            "inconclusive",
            "reproduced",
            "inconclusive",
            "not reproduced",
            "inconclusive"
        ],
        "{claims}"
    );
    let secondary: Vec<&str> = rows.iter().map(|r| r[1]).collect();
    assert_eq!(secondary, ["false", "true", "true", "true", "false"]);
    let num = |s: &str| s.parse::<f64>().unwrap();
    let half = 4.302_653 * (0.01f64 / 3.0).sqrt();
    assert!((num(rows[0][9]) - (0.2 - half)).abs() < 1e-5, "{claims}");
    assert!((num(rows[0][10]) - (0.2 + half)).abs() < 1e-5, "{claims}");
    assert!((num(rows[0][11]) - 2.0).abs() < 1e-9, "{claims}");
    assert_eq!((rows[0][4], rows[0][6]), ("2", "3"));
    // R: t.test(c(0.9, 0.9), c(0.6, 0.7, 0.8)) gives t = 3.4641, df = 2, p-value = 0.07418.
    assert!((num(rows[0][12]) - 0.074_18).abs() < 1e-5, "{claims}");
    let m = veer_train::study::claims::mean_cr("mu1-s0.2").unwrap();
    assert!((num(rows[4][8]) - 0.2 / (m - 0.5)).abs() < 2e-6, "{claims}");
    // Holm over the two primary claims: the smaller p doubled, the larger no lower than that;
    // the secondary ones are not adjusted.
    let (p0, p4) = (num(rows[0][12]), num(rows[4][12]));
    let first = 2.0 * p0.min(p4);
    for (row, p) in [(0, p0), (4, p4)] {
        let expected = if p == p0.min(p4) { first } else { first.max(p) };
        assert!((num(rows[row][13]) - expected).abs() < 4e-6, "{claims}");
    }
    assert!(rows[1][13].is_empty(), "{claims}");
    // Outside a git checkout the report says it cannot tell when a claim was fixed.
    assert!(
        rows.iter().all(|r| r[14] == "unknown (no git history)"),
        "{claims}"
    );
    assert!(index.contains("| mu1 beats uniform |"), "{index}");

    // A claim naming a value the grid lacks is refused when the file loads.
    let text = std::fs::read_to_string(&file).unwrap();
    std::fs::write(
        &file,
        text.replace("b = { cr_dist = \"uniform\" }", "b = { cr_dist = \"mu2\" }"),
    )
    .unwrap();
    let err = format!("{:#}", Study::load(&file, None).unwrap_err());
    assert!(err.contains("has no value \"mu2\""), "{err}");
}

/// `git -C dir ARGS` with a throwaway identity, asserting success; its output.
fn git(dir: &Path, args: &[&str]) -> String {
    let out = std::process::Command::new("git")
        .arg("-C")
        .arg(dir)
        .args([
            "-c",
            "user.name=t",
            "-c",
            "user.email=t@t",
            "-c",
            "commit.gpgsign=false",
        ])
        .args(args)
        .output()
        .expect("git runs");
    assert!(out.status.success(), "git {args:?}: {out:?}");
    String::from_utf8(out.stdout).unwrap()
}

#[test]
fn the_report_says_from_git_whether_a_claim_came_before_its_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path();
    git(root, &["init", "-q"]);
    let file = root.join("s.toml");
    let grid = "name = \"git\"\n[base]\nmodel = \"point-mass\"\nsteps = 100\nvalidate_every = 50\n\
                [axes]\ncr_dist = [\"uniform\", \"mu1-s0.2\"]\nseed = \"1..=2\"\n\
                [inputs.point-mass]\nvalidation = \"v.val\"\npool = \"p.pool\"\n";
    let early = "[[claim]]\ntext = \"mu1 beats uniform\"\na = { cr_dist = \"mu1-s0.2\" }\n\
                 b = { cr_dist = \"uniform\" }\n";
    std::fs::write(&file, format!("{grid}{early}")).unwrap();
    git(root, &["add", "."]);
    git(root, &["commit", "-qm", "the claim"]);
    let c1 = git(root, &["rev-parse", "--short=7", "HEAD"])
        .trim()
        .to_string();
    let study = Study::load(&file, None).unwrap();
    for (run, s) in study.runs.iter().zip([0.6, 0.7, 0.9, 0.95]) {
        finish(&study, run, s);
    }
    git(root, &["add", "."]);
    git(root, &["commit", "-qm", "the runs"]);
    // A claim added once the results are in, then the first one reworded (its groups kept).
    let late =
        "[[claim]]\ntext = \"uniform above 0.5\"\na = { cr_dist = \"uniform\" }\nabove = 0.5\n";
    let reworded = early.replace("mu1 beats uniform", "mu1-s0.2 beats uniform");
    std::fs::write(&file, format!("{grid}{reworded}{late}")).unwrap();
    git(root, &["commit", "-qam", "a late claim, a rewording"]);
    let c3 = git(root, &["rev-parse", "--short=7", "HEAD"])
        .trim()
        .to_string();
    // And one not committed at all.
    let loose =
        "[[claim]]\ntext = \"uniform above 0.1\"\na = { cr_dist = \"uniform\" }\nabove = 0.1\n";
    std::fs::write(&file, format!("{grid}{reworded}{late}{loose}")).unwrap();
    let study = Study::load(&file, None).unwrap();
    report::write(&study).unwrap();
    let claims = std::fs::read_to_string(study.dir.join("report/claims.csv")).unwrap();
    let fixed: Vec<&str> = claims
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(14).unwrap())
        .collect();
    assert_eq!(
        fixed,
        [
            format!("before its runs ({c1})"),
            format!("after 2 of 2 runs ({c3})"),
            "not committed".to_string()
        ],
        "{claims}"
    );
}

#[test]
fn report_gives_the_steps_each_configuration_took_to_reach_a_level() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("s.toml");
    std::fs::write(
        &file,
        "name = \"m\"\n[base]\nmodel = \"point-mass\"\nsteps = 3000000\n\
         [axes]\nseed = \"1..=3\"\n[inputs.point-mass]\nvalidation = \"v.val\"\n\
         pool = \"p.pool\"\n",
    )
    .unwrap();
    let study = Study::load(&file, None).unwrap();
    // Seed 1 crosses 0.90 at 2·10⁶, seed 2 at 10⁶ (and dips below after), seed 3 never; only
    // seed 1 reaches 0.95, at 3·10⁶.
    let curves: [[f64; 3]; 3] = [[0.86, 0.91, 0.95], [0.90, 0.88, 0.93], [0.80, 0.84, 0.89]];
    for run in &study.runs {
        let c = curves[run.config.seed as usize - 1];
        finish(&study, run, c[2]);
        let rows: Vec<MetricsRow> = c
            .iter()
            .enumerate()
            .map(|(i, &success)| MetricsRow {
                step: (i as u64 + 1) * 1_000_000,
                episodes: 1,
                success,
                success_n: [success; 3],
                success_cr: [success; 5],
                critic_loss: 0.0,
                actor_loss: 0.0,
            })
            .collect();
        study.run_dir(run).write_metrics(&rows).unwrap();
    }
    report::write(&study).unwrap();
    let csv = std::fs::read_to_string(study.dir.join("report/milestones.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    // 0.85: seeds 1 and 2 at 10⁶, seed 3 at 3·10⁶ (0.89): 3 of 3, median 10⁶; 0.90: 2 of 3,
    // median 1.5·10⁶; 0.95: 1 of 3, at 3·10⁶.
    assert_eq!(
        rows[0].split(',').skip(2).collect::<Vec<_>>(),
        ["3", "3", "1000000", "1000000", "3000000"],
        "{csv}"
    );
    assert_eq!(
        rows[1].split(',').skip(2).collect::<Vec<_>>(),
        ["3", "2", "1500000", "1000000", "2000000"],
        "{csv}"
    );
    assert_eq!(
        rows[2].split(',').skip(2).collect::<Vec<_>>(),
        ["3", "1", "3000000", "3000000", "3000000"],
        "{csv}"
    );
    let index = std::fs::read_to_string(study.dir.join("report/README.md")).unwrap();
    assert!(
        index.contains("2/3: 1.50·10⁶ [1.00·10⁶, 2.00·10⁶]"),
        "{index}"
    );
    // Plateaus: every curve ends at 3·10⁶, so the windows are (0, 10⁶], (10⁶, 2·10⁶] and the
    // last 10⁶, (2·10⁶, 3·10⁶]; one validation each here, so the means are the columns'.
    let csv = std::fs::read_to_string(study.dir.join("report/plateaus.csv")).unwrap();
    let rows: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    let windows: Vec<(&str, &str)> = rows.iter().map(|r| (r[1], r[2])).collect();
    assert_eq!(
        windows,
        [
            ("0", "1000000"),
            ("1000000", "2000000"),
            ("2000000", "3000000")
        ]
    );
    for (row, column) in rows.iter().zip(0..) {
        let mean = curves.iter().map(|c| c[column]).sum::<f64>() / 3.0;
        let got: f64 = row[4].parse().unwrap();
        assert!((got - mean).abs() < 1e-6, "{row:?} vs {mean}"); // 6 decimals in the CSV
        assert_eq!(row[3], "3");
    }
    assert!(index.contains("| (2·10⁶, 3·10⁶] |"), "{index}");
    // With the seed its only axis, the study is one configuration: a well-formed table of one
    // row (a header and a separator of as many cells).
    let configs = std::fs::read_to_string(study.dir.join("report/configs.md")).unwrap();
    let cells: Vec<usize> = configs.lines().map(|l| l.matches('|').count()).collect();
    assert_eq!(cells, [7, 7, 7], "{configs}");
    assert!(
        configs
            .lines()
            .nth(2)
            .unwrap()
            .starts_with("| all runs | 3 |"),
        "{configs}"
    );
}

#[test]
fn report_ranks_configurations_per_budget_and_splits_the_two_factors() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("s.toml");
    std::fs::write(
        &file,
        "name = \"two\"\n[base]\nmodel = \"point-mass\"\nsteps = 2000000\nvalidate_every = 1000000\n\
         [axes]\ncr_dist = [\"uniform\", \"mu1-s0.2\"]\nobstacles = [\"1/1/1\", \"1/2/4\"]\n\
         seed = \"1..=2\"\n[inputs.point-mass]\nvalidation = \"v.val\"\npool = \"p.pool\"\n",
    )
    .unwrap();
    let study = Study::load(&file, None).unwrap();
    // Final success y = 0.7 + α(cr) + β(obstacles) ± 0.01 over the two seeds, α = ∓0.05,
    // β = ∓0.02: no interaction. At 10⁶ steps mu1-s0.2 trails uniform by 0.2 (ranks swap).
    for run in &study.runs {
        let l = |axis: &str| run.labels[study.axes.iter().position(|a| a == axis).unwrap()].clone();
        let a = if l("cr_dist") == "uniform" {
            -0.05
        } else {
            0.05
        };
        let b = if l("obstacles") == "1/1/1" {
            -0.02
        } else {
            0.02
        };
        let e = if run.config.seed == 1 { 0.01 } else { -0.01 };
        let y = 0.7 + a + b + e;
        finish(&study, run, y);
        let early = if a < 0.0 { y } else { y - 0.2 };
        let row = |step: u64, success: f64| MetricsRow {
            step,
            episodes: step / 50,
            success,
            success_n: [success; 3],
            success_cr: [success; 5],
            critic_loss: 0.0,
            actor_loss: 0.0,
        };
        study
            .run_dir(run)
            .write_metrics(&[row(1_000_000, early), row(2_000_000, y)])
            .unwrap();
    }
    report::write(&study).unwrap();
    let ranking = std::fs::read_to_string(study.dir.join("report/ranking.csv")).unwrap();
    let ranks: Vec<(String, String, String)> = ranking
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f[0].to_string(), f[1].to_string(), f[5].to_string())
        })
        .collect();
    let rank = |config: &str, steps: &str| {
        ranks
            .iter()
            .find(|r| r.0 == config && r.1 == steps)
            .unwrap_or_else(|| panic!("{config} {steps}: {ranking}"))
            .2
            .clone()
    };
    // At 10⁶: uniform 0.63/0.67 above mu1-s0.2 0.55/0.59; at 2·10⁶ mu1-s0.2 1/2/4 is first.
    assert_eq!(rank("uniform 1/2/4", "1000000"), "1", "{ranking}");
    assert_eq!(rank("mu1-s0.2 1/1/1", "1000000"), "4", "{ranking}");
    assert_eq!(rank("mu1-s0.2 1/2/4", "2000000"), "1", "{ranking}");
    assert_eq!(rank("uniform 1/1/1", "2000000"), "4", "{ranking}");
    // The two-way layout: SS_cr = b·n·Σα² = 2·2·0.005 = 0.02, SS_obst = 2·2·0.0008 = 0.0032,
    // SS_E = 8 · 0.01² = 0.0008 on 4 df, no interaction.
    let layout = std::fs::read_to_string(study.dir.join("report/two-way.csv")).unwrap();
    let ss = |term: &str| -> f64 {
        layout
            .lines()
            .find(|l| l.split(',').nth(1) == Some(term))
            .unwrap_or_else(|| panic!("{term}: {layout}"))
            .split(',')
            .nth(6)
            .unwrap()
            .parse()
            .unwrap()
    };
    assert!((ss("cr_dist") - 0.02).abs() < 1e-6, "{layout}");
    assert!((ss("obstacles") - 0.0032).abs() < 1e-6, "{layout}");
    assert!(ss("cr_dist × obstacles").abs() < 1e-6, "{layout}");
    assert!((ss("residual") - 0.0008).abs() < 1e-6, "{layout}");
}

#[test]
fn report_draws_a_banded_figure_per_axis_beyond_eight_configurations() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("s.toml");
    std::fs::write(
        &file,
        "name = \"nine\"\n[base]\nmodel = \"point-mass\"\nsteps = 100\nvalidate_every = 50\n\
         [axes]\ncr_dist = [\"uniform\", \"mu1-s0.2\", \"mu0-s0.2\"]\n\
         obstacles = [\"1/1/1\", \"1/2/4\", \"4/2/1\"]\nseed = \"1..=2\"\n\
         [inputs.point-mass]\nvalidation = \"v.val\"\npool = \"p.pool\"\n",
    )
    .unwrap();
    let study = Study::load(&file, None).unwrap();
    assert_eq!(study.runs.len(), 18);
    // Run k's final success 0.5 + k/100: no two runs alike, so every mean is a new number.
    let finals: Vec<f64> = (0..18).map(|k| 0.5 + k as f64 / 100.0).collect();
    for (run, &s) in study.runs.iter().zip(&finals) {
        finish(&study, run, s);
    }
    let w = report::write(&study).unwrap();
    // Nine configurations: their figure has a panel per obstacle ratio with a banded line per
    // distribution, then one banded figure per axis with 2 to 8 values (cr_dist, obstacles; not
    // seed).
    let names: Vec<String> = w
        .learning
        .iter()
        .map(|c| c.path.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names,
        [
            "learning-curves.png",
            "learning-curves-by-cr_dist.png",
            "learning-curves-by-obstacles.png"
        ]
    );
    assert!(w.learning.iter().all(|c| c.path.is_file()));
    assert_eq!(w.learning[0].bands.len(), 9);
    // Two seeds per configuration, no two alike: every band has width at the final step.
    assert!(w.learning[0].bands.iter().all(|b| {
        let p = b.points[1];
        p.2 < p.1 && p.1 < p.3
    }));
    // Each axis value's curve: the mean of its 6 runs, ± t(0.975, 5) = 2.5706 (a t table) · s/√6,
    // against the values recomputed here from the runs' labels.
    let cr = study.axes.iter().position(|a| a == "cr_dist").unwrap();
    for (band, value) in w.learning[1]
        .bands
        .iter()
        .zip(["uniform", "mu1-s0.2", "mu0-s0.2"])
    {
        let v: Vec<f64> = study
            .runs
            .iter()
            .zip(&finals)
            .filter(|(r, _)| r.labels[cr] == value)
            .map(|(_, &s)| s)
            .collect();
        assert_eq!(v.len(), 6);
        let mean = v.iter().sum::<f64>() / 6.0;
        let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / 5.0).sqrt();
        let half = 2.570_582 * sd / 6f64.sqrt();
        assert_eq!(band.label, format!("{value} (n=6)"));
        let (step, m, lo, hi) = band.points[1];
        assert_eq!(step, 100);
        assert!((m - mean).abs() < 1e-12, "{m} {mean}");
        assert!((lo - (mean - half)).abs() < 1e-5 && (hi - (mean + half)).abs() < 1e-5);
        // At step 50 every curve is at half its final value.
        assert!((band.points[0].1 - mean / 2.0).abs() < 1e-12);
    }
}

#[test]
fn a_killed_study_run_resumes_to_the_bits_of_an_unbroken_one() {
    let tmp = tempfile::tempdir().unwrap();
    let file = fixture(tmp.path());
    let text = std::fs::read_to_string(&file).unwrap();
    std::fs::write(&file, text.replace("steps = 1500", "steps = 4000")).unwrap();
    let exe = env!("CARGO_BIN_EXE_veer-train");
    let study = Study::load(&file, None).unwrap();
    let first = study.run_dir(&study.runs[0]).file(RunDir::CHECKPOINT);
    let run = [
        "study",
        "run",
        file.to_str().unwrap(),
        "--jobs",
        "2",
        "--quiet",
    ];
    let mut child = std::process::Command::new(exe)
        .args(run)
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // SIGKILL as soon as the first checkpoint is there: no chance to write anything more.
    let t0 = std::time::Instant::now();
    while !first.exists() && t0.elapsed().as_secs() < 120 {
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(
        study.runs.iter().any(|r| study.state(r) != RunStatus::Done),
        "the kill came after the end"
    );
    let left = study
        .runs
        .iter()
        .filter(|r| study.state(r) != RunStatus::Done)
        .count();
    // Without --quiet, into a pipe (no terminal for the bar): a line per finished run.
    let again = std::process::Command::new(exe)
        .args(&run[..5])
        .output()
        .unwrap();
    assert!(
        again.status.success(),
        "{}",
        String::from_utf8_lossy(&again.stderr)
    );
    let log = String::from_utf8_lossy(&again.stdout);
    let finished = log
        .lines()
        .filter(|l| {
            l.starts_with("run ")
                && l.contains(" finished (")
                && l.contains("final validation success ")
        })
        .count();
    assert_eq!(finished, left, "{log}");
    let unbroken = Study::load(&file, Some(&tmp.path().join("unbroken"))).unwrap();
    let all: Vec<_> = unbroken.runs.iter().collect();
    run_all(&unbroken, &all, 2, &AtomicBool::new(false), false).unwrap();
    for run in &study.runs {
        assert_eq!(study.state(run), RunStatus::Done);
        assert_eq!(
            bytes(&study, &run.id),
            bytes(&unbroken, &run.id),
            "{}",
            run.id
        );
    }
}

#[test]
fn the_shipped_study_files_hold_the_papers_grids() {
    let studies = Path::new(env!("CARGO_MANIFEST_DIR")).join("../studies");
    // Main: 7 CR distributions × 3 ratios × 10 seeds, and one baseline run per seed. Bins: 5 × 10.
    // Models: robot and ship, two CR distributions × three ratios and the baseline, 10 seeds.
    // Smoke: 2 × 2.
    // The repro-* files: the same grids with 3 seeds, and the same run ids.
    for (file, runs) in [
        ("paper-main.toml", 7 * 3 * 10 + 10),
        ("paper-bins.toml", 5 * 10),
        ("paper-models.toml", 2 * (2 * 3 + 1) * 10),
        ("smoke.toml", 4),
        ("repro-main.toml", 7 * 3 * 3 + 3),
        ("repro-bins.toml", 5 * 3),
        ("repro-models.toml", 2 * (2 * 3 + 1) * 3),
        ("repro-ship-pool.toml", 3),
        ("repro-main-5m.toml", 4 * 5 + 5),
        ("beyond-curriculum.toml", 3),
        ("beyond-2e7.toml", 3),
        ("beyond-robot.toml", 3),
        ("beyond-anneal.toml", 3),
        ("beyond-plain-6e6.toml", 3),
        ("beyond-anneal-2e7.toml", 3),
        ("beyond-replay-1e6.toml", 3),
    ] {
        let s = Study::load(&studies.join(file), None).unwrap_or_else(|e| panic!("{file}: {e:#}"));
        assert_eq!(s.runs.len(), runs, "{file}");
        // The paper's claims (issue 15's list), checked by the report.
        let claims = [
            ("main", 12),
            ("bins", 6),
            ("models", 10),
            ("ship-pool", 1),
            ("main-5m", 6),
            ("curriculum", 2),
            ("2e7", 3), // beyond-2e7 and beyond-anneal-2e7
            ("robot", 2),
            ("anneal", 2),
            ("replay-1e6", 3),
        ]
        .iter()
        .find(|(k, _)| file.ends_with(&format!("-{k}.toml")))
        .map_or(0, |c| c.1);
        assert_eq!(s.claims.len(), claims, "{file}");
        for r in &s.runs {
            assert!(
                r.config.validation.is_file(),
                "{file}: {}",
                r.config.validation.display()
            );
        }
        // beyond-replay-1e6 is beyond-2e7 with Fujimoto's buffer of 10⁶.
        if file == "beyond-replay-1e6.toml" {
            assert!(s.runs.iter().all(|r| r.config.td3.replay_size == 1_000_000));
        }
        // Issue 28's runs continue the reproduction's: beyond-2e7's, both beyond-anneal's and
        // their control's ids are repro-main-5m's mu1-s0.5 runs', beyond-robot's repro-models' robot
        // mu1-s0.2 1/2/4 runs'; the curriculum's are new.
        let continues = match file {
            "beyond-2e7.toml" => Some(("repro-main-5m.toml", 5_000_000)),
            "beyond-robot.toml" => Some(("repro-models.toml", 1_000_000)),
            "beyond-anneal.toml" | "beyond-plain-6e6.toml" | "beyond-anneal-2e7.toml" => {
                Some(("repro-main-5m.toml", 5_000_000))
            }
            _ => None,
        };
        if let Some((earlier, steps)) = continues {
            let earlier = Study::load(&studies.join(earlier), None).unwrap();
            for r in &s.runs {
                let same = earlier.run(&r.id).unwrap_or_else(|e| panic!("{file}: {e}"));
                assert_eq!(
                    (r.config.seed, same.config.steps),
                    (same.config.seed, steps)
                );
            }
        }
        // The repro-* grids are parts of their paper-* grids (the same run ids; repro-main-5m is
        // part of paper-main; the ship-pool ablation has no paper grid).
        if let Some(paper) = file
            .strip_prefix("repro-")
            .filter(|f| *f != "ship-pool.toml")
            .map(|f| f.replace("-5m", ""))
        {
            let full = Study::load(&studies.join(format!("paper-{paper}")), None).unwrap();
            for r in &s.runs {
                let same = full.run(&r.id).unwrap_or_else(|e| panic!("{file}: {e}"));
                assert_eq!(
                    (r.config.seed, same.config.steps),
                    (same.config.seed, 20_000_000)
                );
            }
        }
    }
}

#[test]
fn select_picks_runs_by_axis_labels_and_names_typos() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("s.toml");
    std::fs::write(
        &file,
        "name = \"sel\"\n[base]\nmodel = \"point-mass\"\nsteps = 100\n\
         [axes]\nenv = [\"scenarios\", \"baseline\"]\ncr_dist = [\"uniform\", \"mu1-s0.2\"]\n\
         seed = \"1..=3\"\n[inputs.point-mass]\nvalidation = \"v.val\"\npool = \"p.pool\"\n",
    )
    .unwrap();
    let study = Study::load(&file, None).unwrap();
    assert_eq!(study.runs.len(), 2 * 3 + 3);
    let pick = |f: &[(&str, &[&str])]| -> Vec<String> {
        let f: Vec<(String, Vec<String>)> = f
            .iter()
            .map(|(k, v)| (k.to_string(), v.iter().map(|s| s.to_string()).collect()))
            .collect();
        study
            .select(&f)
            .unwrap()
            .iter()
            .map(|r| r.id.clone())
            .collect()
    };
    // Seed 1 of every configuration, the baseline's included (its cr_dist label is "-").
    let first = pick(&[("seed", &["1"])]);
    assert_eq!(first.len(), 3);
    assert!(first.iter().all(|id| id.contains("-s1-")), "{first:?}");
    assert_eq!(pick(&[("env", &["baseline"])]).len(), 3);
    let two = pick(&[("cr_dist", &["uniform", "mu1-s0.2"]), ("seed", &["2", "3"])]);
    assert_eq!(two.len(), 4);
    assert_eq!(pick(&[]).len(), study.runs.len());
    // In grid order.
    let all: Vec<String> = study.runs.iter().map(|r| r.id.clone()).collect();
    let pos: Vec<usize> = two
        .iter()
        .map(|id| all.iter().position(|a| a == id).unwrap())
        .collect();
    assert!(pos.windows(2).all(|w| w[0] < w[1]), "{pos:?}");
    for (k, v, says) in [
        ("crdist", "uniform", "is not an axis"),
        ("cr_dist", "mu2", "has no value \"mu2\""),
    ] {
        let e = study
            .select(&[(k.to_string(), vec![v.to_string()])])
            .unwrap_err();
        assert!(format!("{e:#}").contains(says), "{e:#}");
    }
}

#[test]
fn a_signal_stops_study_run_with_143_and_names_the_way_on() {
    let tmp = tempfile::tempdir().unwrap();
    let file = fixture(tmp.path());
    let text = std::fs::read_to_string(&file).unwrap();
    std::fs::write(&file, text.replace("steps = 1500", "steps = 100000000")).unwrap();
    let dir = tmp.path().join("elsewhere");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_veer-train"))
        .args(["study", "run"])
        .arg(&file)
        .arg("--dir")
        .arg(&dir)
        .args(["--jobs", "1", "--quiet"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Once a run has validated, SIGTERM: the study checkpoints and stops with 128 + 15.
    let t0 = std::time::Instant::now();
    let validated = || {
        std::fs::read_dir(dir.join("runs")).is_ok_and(|runs| {
            runs.flatten()
                .any(|r| r.path().join("metrics.csv").is_file())
        })
    };
    while !validated() {
        assert!(t0.elapsed().as_secs() < 120, "no run validated");
        assert!(child.try_wait().unwrap().is_none(), "exited early");
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let pid = child.id().to_string();
    assert!(std::process::Command::new("kill")
        .args(["-TERM", &pid])
        .status()
        .unwrap()
        .success());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(143), "{err}");
    // The hint to continue names the study directory that was given.
    assert!(
        err.contains("stopped by SIGTERM") && err.contains(&format!("--dir {}", dir.display())),
        "{err}"
    );
}

#[test]
fn study_inputs_are_checked_where_they_are_given() {
    let tmp = tempfile::tempdir().unwrap();
    let file = fixture(tmp.path());
    let text = std::fs::read_to_string(&file).unwrap();
    let load_err = |edited: &str| {
        std::fs::write(&file, edited).unwrap();
        format!("{:#}", Study::load(&file, None).unwrap_err())
    };
    // A seed range too long is called that, not "not a range"; a reversed one is empty.
    let err = load_err(&text.replace("seed = [1, 2]", "seed = \"1..=200000\""));
    assert!(err.contains("holds more than 100000 values"), "{err}");
    let err = load_err(&text.replace("seed = [1, 2]", "seed = \"5..2\""));
    assert!(err.contains("is an empty range"), "{err}");
    // What train would refuse for every run is refused when the study loads.
    let err = load_err(&text.replace("validate_every = 500", "validate_every = 0"));
    assert!(
        err.contains("validate_every and checkpoint_every must be positive"),
        "{err}"
    );
    std::fs::write(&file, &text).unwrap();
    let study = Study::load(&file, None).unwrap();
    // A line break in a value for the batch script would start a command there.
    let o = |partition: &str| slurm::Options {
        cpus_per_task: 1,
        partition: Some(partition.to_string()),
        veer_train: PathBuf::from("/opt/veer/veer-train"),
        ..Default::default()
    };
    let err = slurm::write(&study, &o("gpu\nrm -rf ~"))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("--partition") && err.contains("control character"),
        "{err}"
    );
    assert!(slurm::write(&study, &o("gpu")).is_ok());
    // A report of a directory where nothing ran is an error, not an empty report.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_veer-train"))
        .args(["study", "report"])
        .arg(&file)
        .arg("--dir")
        .arg(tmp.path().join("nowhere"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("does not exist"),
        "{err}"
    );
    assert!(!tmp.path().join("nowhere").exists());
}

#[test]
fn an_edited_done_json_does_not_reach_the_report() {
    let tmp = tempfile::tempdir().unwrap();
    let file = fixture(tmp.path());
    // Without noise evaluations, so that `finish`'s outcomes are whole.
    let text = std::fs::read_to_string(&file).unwrap();
    let cut = text.find("[[eval]]").unwrap();
    std::fs::write(&file, &text[..cut]).unwrap();
    let study = Study::load(&file, None).unwrap();
    for run in &study.runs {
        finish(&study, run, 0.7);
    }
    // One outcome edited to a success no run can have: left out, named as not finished.
    let edited = study.run_dir(&study.runs[0]).file(RunDir::DONE);
    let text = std::fs::read_to_string(&edited).unwrap();
    std::fs::write(
        &edited,
        text.replace("\"success\":0.7", "\"success\":1e308"),
    )
    .unwrap();
    assert_ne!(
        std::fs::read_to_string(&edited).unwrap(),
        text,
        "the edit took"
    );
    assert_ne!(study.state(&study.runs[0]), RunStatus::Done);
    let w = report::write(&study).unwrap();
    assert_eq!(w.missing, vec![study.runs[0].id.clone()]);
    assert!(w.configs.iter().all(|c| c.success.mean <= 1.0));
}
