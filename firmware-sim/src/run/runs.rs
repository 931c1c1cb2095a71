//! Batches of closed-loop runs: the noise model a run varies, a whole set on threads, one
//! scenario's trajectory.

use super::*;

/// The noise model a CLI run or sweep varies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, clap::ValueEnum)]
pub enum NoiseKind {
    /// The paper's N(1, σ) on every observed state variable.
    Multiplicative,
    /// N(0, σ·d_scale) on obstacle positions, N(0, σ·u_scale) on their velocity components.
    Additive,
    /// Measurements lost with probability p, the last one held.
    Dropout,
}

impl NoiseKind {
    /// All three, in the order of the README.
    pub const ALL: [NoiseKind; 3] = [
        NoiseKind::Multiplicative,
        NoiseKind::Additive,
        NoiseKind::Dropout,
    ];

    /// The CLI name.
    pub fn name(self) -> &'static str {
        match self {
            NoiseKind::Multiplicative => "multiplicative",
            NoiseKind::Additive => "additive",
            NoiseKind::Dropout => "dropout",
        }
    }

    /// The sensor with this model alone at `value` (σ, or p for dropout).
    pub fn noise(self, preset: &Preset, value: f32) -> Result<SensorNoise, NoiseError> {
        match self {
            NoiseKind::Multiplicative => SensorNoise::multiplicative(value),
            NoiseKind::Additive => SensorNoise::additive_scaled(preset, value),
            NoiseKind::Dropout => SensorNoise::dropout(value),
        }
    }
}

/// Runs every scenario of `set` under `actor` with `noise` and `seed`, on rayon's threads. The
/// result is in scenario order and independent of the number of threads (scenario i uses random
/// stream (seed, i)). With `trace`, also returns each scenario's control steps, formatted.
pub fn run_set(
    actor: &ActorFile,
    set: &ScenarioSet,
    noise: &SensorNoise,
    seed: u64,
    trace: Option<TraceFormat>,
) -> Result<(Vec<RunResult>, Vec<String>), SimError> {
    check_pair(actor, set)?;
    let policy = actor.actor();
    with_model!(set.model(), set.profile(), |m| run_model(
        policy,
        m,
        set.scenarios(),
        noise,
        seed,
        trace
    ))
}

fn run_model<P: Policy + Sync + Copy, D: Dynamics + Clone + Sync>(
    policy: P,
    model: D,
    scenarios: &[Scenario],
    noise: &SensorNoise,
    seed: u64,
    trace: Option<TraceFormat>,
) -> Result<(Vec<RunResult>, Vec<String>), SimError> {
    let controller =
        Controller::new(policy, model).map_err(|error| SimError::Episode { index: 0, error })?;
    let runs = batch::run_all(&controller, scenarios, noise, seed, |i, step, text| {
        if let Some(f) = trace {
            f.row(text, i, step);
        }
    })?;
    Ok(runs.into_iter().unzip())
}

/// One scenario's true trajectory (one row per control step and the end), for the plots.
pub fn trajectory(
    actor: &ActorFile,
    set: &ScenarioSet,
    index: usize,
    noise: &SensorNoise,
    seed: u64,
) -> Result<(RunResult, Vec<veer_host::eval::TraceRow>), SimError> {
    check_pair(actor, set)?;
    let policy = actor.actor();
    let scenario = set
        .scenarios()
        .get(index)
        .ok_or_else(|| SimError::Usage(format!("no scenario {index}")))?;
    with_model!(set.model(), set.profile(), |m| {
        let c = Controller::new(policy, m).map_err(|error| SimError::Episode { index, error })?;
        Ok(batch::trace(&c, scenario, noise, seed, index)?)
    })
}

/// The noiseless evaluation of `actor` on `set`: [`batch::evaluate`], the evaluator of
/// training's validation, of `veer-train eval` and of a study's final score.
pub fn evaluate(actor: &ActorFile, set: &ScenarioSet) -> Result<Summary, SimError> {
    check_pair(actor, set)?;
    let policy = actor.actor();
    with_model!(set.model(), set.profile(), |m| {
        let c =
            Controller::new(policy, m).map_err(|error| SimError::Episode { index: 0, error })?;
        Ok(batch::evaluate(
            &c,
            set.records(),
            set.scenarios(),
            set.cells(),
        )?)
    })
}
