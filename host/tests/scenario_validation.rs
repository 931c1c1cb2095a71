//! Validation sets: balanced N, CR inside (0, 1), recomputable, reproducible, typed load errors.

use std::collections::HashSet;
use veer_core::dynamics::Bicycle;
use veer_core::preset::RiskProfile;
use veer_core::risk::{collision_risk, Grid};

const AUTHORS: RiskProfile = RiskProfile::Authors;
use veer_host::model::ModelKind;
use veer_host::scenario::format::FormatError;
use veer_host::scenario::pool::{build_pool, BuildOptions, ScenarioFile};
use veer_host::scenario::set::{Expect, ScenarioSet};
use veer_host::scenario::validation;

#[test]
fn generated_set_is_balanced_valid_and_reproducible() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.val"), dir.path().join("b.val"));
    let grid = Grid::default();
    let make =
        || validation::generated(ModelKind::Robot, AUTHORS, grid, 300, 4, 1.5, 2_000_000).unwrap();
    let records = make();
    validation::write(&a, ModelKind::Robot, AUTHORS, grid, 4, &records).unwrap();
    validation::write(&b, ModelKind::Robot, AUTHORS, grid, 4, &make()).unwrap();
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());

    let set = ScenarioSet::open(&a, Expect::validation(ModelKind::Robot), AUTHORS.into()).unwrap();
    assert_eq!(set.len(), 300);
    assert_eq!(set.header().map(|h| h.count), Some(300));
    let mut per_n = [0; 3];
    let mut levels = HashSet::new();
    for (r, s) in set.records().iter().zip(set.scenarios()) {
        per_n[usize::from(r.n_obst) - 1] += 1;
        assert!(r.hits > 0 && r.hits < 121, "0 < CR < 1");
        assert_eq!(
            collision_risk(&Bicycle::default(), s, &grid).hits,
            u32::from(r.hits)
        );
        levels.insert((r.n_obst, r.hits));
    }
    assert_eq!(per_n, [100, 100, 100]);
    assert!(
        levels.len() > 150,
        "spread over many (N, level) cells: {}",
        levels.len()
    );

    let e = ScenarioSet::open(&a, Expect::validation(ModelKind::PointMass), AUTHORS.into())
        .unwrap_err();
    assert!(
        matches!(e.unnamed(), FormatError::ModelMismatch { .. }),
        "{e}"
    );
    let pool = dir.path().join("p.pool");
    build_pool(&pool, &BuildOptions::new(ModelKind::Robot, 100, 1)).unwrap();
    let e =
        ScenarioSet::open(&pool, Expect::validation(ModelKind::Robot), AUTHORS.into()).unwrap_err();
    assert!(matches!(e.unnamed(), FormatError::WrongKind { .. }), "{e}");
}

#[test]
fn set_from_a_pool_holds_distinct_pool_records() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("r.pool");
    build_pool(&p, &BuildOptions::new(ModelKind::Robot, 20_000, 8)).unwrap();
    let pool = ScenarioFile::open(&p).unwrap();
    let all: Vec<[u8; veer_host::scenario::format::RECORD_LEN]> = pool
        .read_all()
        .unwrap()
        .iter()
        .map(|r| r.to_bytes())
        .collect();
    let set = validation::from_pool(&pool, 600, 3).unwrap();
    assert_eq!(set.len(), 600);
    let mut seen = HashSet::new();
    for r in &set {
        assert!(all.contains(&r.to_bytes()));
        assert!(seen.insert(r.to_bytes()), "drawn without replacement");
    }
    let e = validation::from_pool(&pool, 100_000, 3).unwrap_err();
    assert!(e.to_string().contains("needed"), "{e}");
}
