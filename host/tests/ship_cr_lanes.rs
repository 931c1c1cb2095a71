//! The KVLCC2 collision risk in lane form (`Kvlcc2::rollout_lanes`, whose sin/cos, atan2 and
//! exp are f32 polynomials a few ulp from libm: core/src/math/lanes.rs) against the trait's
//! default roll-out, which steps every lane with the scalar `Kvlcc2::step` (what the episode
//! and the firmware run). The two are not bit-identical, so a roll-out that grazes the
//! collision distance can end on the other side of it; the test holds them to the agreement
//! the issue asks for: the CR equal on ≥ 99.9 % of generated scenarios and never more than one
//! hit apart. The shipped `data/kvlcc2.val` (built by the lanes) keeps every stored CR.
//!
//! The scalar path costs ≈ 20 ms of CPU per ship scenario (the lanes ≈ 2 ms), so the default
//! test takes a sample of [`SAMPLE`] scenarios; the full check over 10⁴ scenarios on every
//! core is `cargo test --release -p veer-host --test ship_cr_lanes -- --ignored`
//! (docs/benchmarks.md).

use rayon::prelude::*;
use veer_core::dynamics::{Dynamics, Kvlcc2, Kvlcc2Input};
use veer_core::preset::{Preset, RiskProfile};
use veer_core::risk::{collision_risk, Grid};
use veer_core::state::State;
use veer_host::model::ModelKind;
use veer_host::scenario::generator::Generator;
use veer_host::scenario::set::{Expect, ScenarioSet};

/// KVLCC2 without its `rollout_lanes` override: the trait's default, scalar `step` per lane.
#[derive(Debug, Clone, Default)]
struct ScalarShip(Kvlcc2);

impl Dynamics for ScalarShip {
    type Input = Kvlcc2Input;
    fn preset(&self) -> &Preset {
        self.0.preset()
    }
    fn input_at(&self, au: f32, ar: f32) -> Kvlcc2Input {
        self.0.input_at(au, ar)
    }
    fn step(&self, state: &State, input: &Kvlcc2Input) -> State {
        self.0.step(state, input)
    }
}

/// Scenarios of the default test.
const SAMPLE: u64 = 160;

/// How the lane CR and the scalar CR compare over some scenarios.
#[derive(Debug, Default)]
struct Agreement {
    scenarios: usize,
    /// Scenarios whose two CRs differ.
    differ: usize,
    /// The largest difference in hits.
    worst: u32,
}

impl Agreement {
    /// Whether it meets the bound: equal on ≥ 99.9 %, never more than 1 hit apart.
    fn holds(&self) -> bool {
        self.differ * 1000 <= self.scenarios && self.worst <= 1
    }
}

/// Records `from..to` of seed `seed` (generated with the lanes, as `pool build` does), their
/// CR with the lanes and with the scalar default; prints the first few that differ.
fn agreement(seed: u64, from: u64, to: u64) -> Agreement {
    let lanes = Generator::new(Kvlcc2::default(), Grid::default(), seed);
    let (ship, scalar, grid) = (Kvlcc2::default(), ScalarShip::default(), Grid::default());
    let gaps: Vec<(u64, u32, u32)> = (from..to)
        .into_par_iter()
        .map(|i| {
            let s = lanes.record(i).scenario().unwrap();
            let (a, b) = (
                collision_risk(&ship, &s, &grid).hits,
                collision_risk(&scalar, &s, &grid).hits,
            );
            (i, a, b)
        })
        .filter(|&(_, a, b)| a != b)
        .collect();
    for (i, a, b) in gaps.iter().take(5) {
        eprintln!("record {i}: lanes {a} hits, scalar {b}");
    }
    Agreement {
        scenarios: (to - from) as usize,
        differ: gaps.len(),
        worst: gaps
            .iter()
            .map(|&(_, a, b)| a.abs_diff(b))
            .max()
            .unwrap_or(0),
    }
}

#[test]
fn ship_lane_cr_agrees_with_scalar_cr_on_generated_scenarios() {
    assert_eq!(Kvlcc2::default().preset.profile, RiskProfile::Authors);
    let a = agreement(2025, 0, SAMPLE);
    assert!(a.holds(), "{a:?}");
}

/// The same over 10⁴ scenarios (≈ 2 min on 2 cores in release): run with `--ignored`.
#[test]
#[ignore]
fn ship_lane_cr_agrees_with_scalar_cr_on_10k_generated_scenarios() {
    let t = std::time::Instant::now();
    let a = agreement(7, 0, 10_000);
    eprintln!("{a:?}, {:.1?}", t.elapsed());
    assert!(a.holds(), "{a:?}");
}

/// Every record of the shipped KVLCC2 validation set keeps its stored CR.
#[test]
fn shipped_kvlcc2_validation_set_keeps_its_cr() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/kvlcc2.val");
    let set = ScenarioSet::open(
        &path,
        Expect::validation(ModelKind::Kvlcc2),
        RiskProfile::Authors.into(),
    )
    .unwrap();
    let ship = Kvlcc2::default();
    let grid = Grid::default();
    let bad = set
        .records()
        .par_iter()
        .zip(set.scenarios())
        .filter(|(r, s)| collision_risk(&ship, s, &grid).hits != u32::from(r.hits))
        .count();
    assert_eq!(set.len(), 2000);
    assert_eq!(bad, 0, "{bad} of {} stored CRs differ", set.len());
}
