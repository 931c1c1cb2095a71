//! The shipped validation and test sets (data/README.md): what each file is said to be.
//! `MODEL.val` guides training and the choices around it; `MODEL.test` (issue 28) is held out:
//! built from a seed used nowhere else and evaluated once per shipped actor.

use std::collections::HashSet;
use std::path::PathBuf;
use veer_host::model::ModelKind;
use veer_host::scenario::pool::ScenarioFile;

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../data")
        .join(name)
}

/// 2000 scenarios, N_obst 667/667/666, every CR level 1…120 for every N_obst.
fn check_composition(file: &ScenarioFile) -> Vec<veer_core::scenario_file::Record> {
    let records = file.read_all().unwrap();
    assert_eq!(records.len(), 2000, "{}", file.path().display());
    let mut per_n = [0usize; 3];
    let mut levels: [HashSet<u16>; 3] = Default::default();
    for r in &records {
        per_n[usize::from(r.n_obst) - 1] += 1;
        levels[usize::from(r.n_obst) - 1].insert(r.hits);
    }
    assert_eq!(per_n, [667, 667, 666], "{}", file.path().display());
    for (n, l) in levels.iter().enumerate() {
        let want: HashSet<u16> = (1..=120).collect();
        assert_eq!(l, &want, "{} N_obst {}", file.path().display(), n + 1);
    }
    records
}

#[test]
fn validation_and_test_sets_are_balanced_disjoint_and_of_their_own_seeds() {
    for model in ModelKind::ALL {
        let val = ScenarioFile::open(&data(&format!("{model}.val"))).unwrap();
        let test = ScenarioFile::open(&data(&format!("{model}.test"))).unwrap();
        assert_eq!(val.header().model, model);
        assert_eq!(test.header().model, model);
        // The test set's seed is neither the validation set's nor a training pool's (1).
        assert_eq!(test.header().seed, 101, "{model}");
        assert_ne!(val.header().seed, test.header().seed);
        let v = check_composition(&val);
        let t = check_composition(&test);
        let bits = |r: &veer_core::scenario_file::Record| {
            (
                r.u0.to_bits(),
                r.r0.to_bits(),
                r.n_obst,
                r.obstacles.map(|o| o.x.to_bits()),
            )
        };
        let seen: HashSet<_> = v.iter().map(bits).collect();
        assert!(
            t.iter().all(|r| !seen.contains(&bits(r))),
            "{model}: a test scenario is also a validation scenario"
        );
    }
}
