//! The closed loop: plant → sensor → [`Controller`] → held command → plant.
//!
//! One call of [`run`] plays one scenario to its end:
//!
//! - **Plant**: a veer-core [`Episode`] over the controller's dynamics model and the scenario's
//!   linear obstacles, stepped at the preset's Δt. `Episode::step(action)` holds the action for
//!   `preset.sim_steps_per_action` plant steps (the control period) and applies veer-core's episode
//!   rules after every plant step: collision first, then passed, then the 4·t_lim time cap. The
//!   rules are not re-implemented here.
//! - **Sensor** ([`Sensor`]): the true obstacles become measurements (dropout, additive noise);
//!   the observation built from them may get the paper's multiplicative noise. The agent's own
//!   state reaches the controller exactly except for that multiplicative stage.
//! - **Controller**: veer-core's [`Controller`] with any [`Policy`] (the f32 `Actor`, the int8
//!   `QuantizedActor`, or [`AnyActor`]), called through [`Controller::sensed_action`] with the
//!   [`Sensor`] as its [`Sensing`](veer_core::controller::Sensing): the sensor measures, the
//!   controller builds the observation, the sensor's multiplicative stage perturbs it, the
//!   policy acts.
//! - **Actuator saturation**: the policy's output becomes an [`Action`] through `Action::new`,
//!   which clamps it into [−1, 1]² (and rejects NaN), and `Dynamics::input` maps that to the
//!   model's physical command, so the command is always within the model's limits (point mass
//!   |τ_u| ≤ 1 N, |τ_r| ≤ 1 N m; robot |τ_u| ≤ 1 N, |δ| ≤ 5°; ship n_P ∈ [0, 2] s⁻¹, |δ| ≤ 20°).
//!
//! No allocation and no std: this is the loop the Cortex-M4F firmware runs.

use crate::sensor::{Sensor, SensorNoise};
use heapless::Vec;
use veer_core::controller::Controller;
use veer_core::dynamics::Dynamics;
use veer_core::episode::{Episode, Outcome};
use veer_core::obstacle::Obstacle;
use veer_core::policy::actor::Actor;
use veer_core::policy::quantized::{self, QuantizedActor};
use veer_core::policy::{weights, Policy};
use veer_core::scenario::{Scenario, MAX_OBSTACLES};
use veer_core::state::{Action, State};
use veer_core::Error;

/// What the loop saw and did at one control step, for traces and plots.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlStep<'a> {
    /// Control steps taken before this one.
    pub step: u32,
    /// Simulated time, s.
    pub time: f32,
    /// The agent's true state.
    pub agent: &'a State,
    /// The true obstacles.
    pub obstacles: &'a [Obstacle],
    /// What the controller received of them (after dropout and additive noise).
    pub measured: &'a [Obstacle],
    /// The observation the policy acted on (after the multiplicative noise); empty on the final
    /// call after the end.
    pub input: &'a [f32],
    /// The action held for the next control period; `None` on the final call after the end.
    pub action: Option<Action>,
}

/// How one scenario went.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunResult {
    /// The outcome (veer-core's episode rules).
    pub outcome: Outcome,
    /// Least true centre distance to any obstacle, m (including t = 0).
    pub min_distance: f32,
    /// Episode length, s.
    pub time: f32,
    /// Control steps taken.
    pub actions_taken: u32,
}

/// Plays `scenario` (index `index` of its set) to its end under `controller` with the sensor
/// `noise` (validated) and random stream `(seed, index)`. `visit` sees every control step and,
/// with `action: None`, the final state.
///
/// Errors: a policy or observation error (non-finite values), or a plant that diverged.
pub fn run<P: Policy, D: Dynamics + Clone>(
    controller: &Controller<P, D>,
    scenario: &Scenario,
    noise: &SensorNoise,
    seed: u64,
    index: u64,
    mut visit: impl FnMut(&ControlStep<'_>),
) -> Result<RunResult, Error> {
    let mut episode = Episode::new(controller.model().clone(), scenario);
    let mut sensor = Sensor::new(*noise, seed, index);
    let mut step = 0u32;
    loop {
        let agent = *episode.agent();
        let truth = episode.obstacles();
        let sensed = controller.sensed_action(&agent, &truth, &mut sensor)?;
        let action = sensed.action;
        visit(&ControlStep {
            step,
            time: episode.time(),
            agent: &agent,
            obstacles: &truth,
            measured: &sensed.measured,
            input: sensed.input(),
            action: Some(action),
        });
        let transition = episode.step(action)?;
        step = step.saturating_add(1);
        if let Some(outcome) = transition.outcome {
            let end: Vec<Obstacle, MAX_OBSTACLES> = episode.obstacles();
            visit(&ControlStep {
                step,
                time: transition.time,
                agent: episode.agent(),
                obstacles: &end,
                measured: &end,
                input: &[],
                action: None,
            });
            return Ok(RunResult {
                outcome,
                min_distance: transition.min_distance,
                time: transition.time,
                actions_taken: step,
            });
        }
    }
}

/// [`run`] without a visitor.
pub fn run_quiet<P: Policy, D: Dynamics + Clone>(
    controller: &Controller<P, D>,
    scenario: &Scenario,
    noise: &SensorNoise,
    seed: u64,
    index: u64,
) -> Result<RunResult, Error> {
    run(controller, scenario, noise, seed, index, |_| {})
}

/// Either actor format, chosen by the file's magic bytes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AnyActor<'a> {
    /// `VEERACTR`: the f32 actor.
    F32(Actor<'a>),
    /// `VEERQACT`: the int8 actor.
    Int8(QuantizedActor<'a>),
}

impl<'a> AnyActor<'a> {
    /// Parses `bytes` as a `VEERACTR` or `VEERQACT` file (by its first 8 bytes); anything else is
    /// [`Error::BadMagic`] (a file shorter than 8 bytes: [`Error::Truncated`]).
    pub fn from_bytes(bytes: &'a [u8]) -> Result<Self, Error> {
        match bytes.get(..8) {
            Some(m) if m == weights::MAGIC => Ok(AnyActor::F32(Actor::from_bytes(bytes)?)),
            Some(m) if m == quantized::MAGIC => {
                Ok(AnyActor::Int8(QuantizedActor::from_bytes(bytes)?))
            }
            Some(_) => Err(Error::BadMagic),
            None => Err(Error::Truncated),
        }
    }

    /// The model name stored in the file (`point-mass`, `robot`, `kvlcc2`).
    pub fn model(&self) -> &str {
        match self {
            AnyActor::F32(a) => a.weights().model(),
            AnyActor::Int8(a) => a.weights().model(),
        }
    }

    /// `f32` or `int8`.
    pub fn kind(&self) -> &'static str {
        match self {
            AnyActor::F32(_) => "f32",
            AnyActor::Int8(_) => "int8",
        }
    }
}

impl Policy for AnyActor<'_> {
    fn input_len(&self) -> usize {
        match self {
            AnyActor::F32(a) => a.input_len(),
            AnyActor::Int8(a) => a.input_len(),
        }
    }

    fn act(&self, obs: &[f32]) -> Result<Action, Error> {
        match self {
            AnyActor::F32(a) => a.act(obs),
            AnyActor::Int8(a) => a.act(obs),
        }
    }
}
