//! The KVLCC2 collision risk in lane form (`Kvlcc2::rollout_lanes`) against the default
//! roll-out, which steps every lane with the scalar `Kvlcc2::step`: the lane form is
//! bit-identical, so every generated record (placements and CR) is the same byte for byte, and
//! the shipped `data/kvlcc2.val` keeps every stored CR.
//!
//! The scalar path costs about 35 ms of CPU per ship scenario (the lanes about 11 ms), so the
//! default test takes a sample of [`SAMPLE`] scenarios; the full check over 10⁴ scenarios on
//! every core is `cargo test --release -p veer-host --test ship_cr_lanes -- --ignored`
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

/// Records `from..to` of seed `seed` generated with the lanes and with the scalar default;
/// returns how many differ (placements or CR), after printing the first few.
fn disagreements(seed: u64, from: u64, to: u64) -> usize {
    let lanes = Generator::new(Kvlcc2::default(), Grid::default(), seed);
    let scalar = Generator::new(ScalarShip::default(), Grid::default(), seed);
    let bad: Vec<u64> = (from..to)
        .into_par_iter()
        .filter(|&i| lanes.record(i).to_bytes() != scalar.record(i).to_bytes())
        .collect();
    for &i in bad.iter().take(5) {
        eprintln!(
            "record {i}: lanes {:?} scalar {:?}",
            lanes.record(i),
            scalar.record(i)
        );
    }
    bad.len()
}

#[test]
fn ship_lane_cr_equals_scalar_cr_on_generated_scenarios() {
    assert_eq!(Kvlcc2::default().preset.profile, RiskProfile::Authors);
    assert_eq!(disagreements(2025, 0, SAMPLE), 0);
}

/// The same over 10⁴ scenarios (about 4 min on 2 cores): run with `--ignored`.
#[test]
#[ignore]
fn ship_lane_cr_equals_scalar_cr_on_10k_generated_scenarios() {
    let n = 10_000;
    let t = std::time::Instant::now();
    let bad = disagreements(7, 0, n);
    eprintln!(
        "{n} ship scenarios, {bad} disagreements, {:.1?}",
        t.elapsed()
    );
    assert_eq!(bad, 0);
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
    assert_eq!(set.len(), 600);
    assert_eq!(bad, 0, "{bad} of {} stored CRs differ", set.len());
}
