//! Batches of closed-loop runs on threads, and their summary: veer's one evaluator.
//!
//! `veer-train eval`, the validation during training, `veer-sim run` and `veer-sim sweep` all play
//! their scenarios through [`run_all`] (the [`closed_loop`] with the given
//! sensor noise, none for validation) and summarise them with [`summary`] (veer-host's
//! [`Summary`]: overall, per N_obst, per CR bin). Scenario i draws its sensor noise from random
//! stream (seed, i), so the results do not depend on the number of threads.

use crate::closed_loop::{self, ControlStep, RunResult};
use crate::sensor::SensorNoise;
use rayon::prelude::*;
use veer_core::controller::Controller;
use veer_core::dynamics::Dynamics;
use veer_core::policy::Policy;
use veer_core::scenario::Scenario;
use veer_host::eval::{EpisodeResult, Summary, TraceRow};
use veer_host::scenario::format::Record;

/// A run that failed: the scenario's index and veer-core's reason (a policy or observation
/// error, or a plant that diverged).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("scenario {index}: {error}")]
pub struct RunError {
    /// Index of the scenario in its set.
    pub index: usize,
    /// veer-core's reason.
    #[source]
    pub error: veer_core::Error,
}

/// Plays every scenario to its end under `controller` with `noise` and random stream
/// (seed, i), on rayon's threads; `visit(i, step, state)` sees every control step of scenario i
/// with a per-scenario `state` (a trace, recorded observations) that is returned beside its
/// result. Results are in scenario order.
pub fn run_all<P, D, T>(
    controller: &Controller<P, D>,
    scenarios: &[Scenario],
    noise: &SensorNoise,
    seed: u64,
    visit: impl Fn(usize, &ControlStep<'_>, &mut T) + Sync,
) -> Result<Vec<(RunResult, T)>, RunError>
where
    P: Policy + Sync,
    D: Dynamics + Clone + Sync,
    T: Default + Send,
{
    scenarios
        .par_iter()
        .enumerate()
        .map(|(index, s)| {
            let mut state = T::default();
            let r = closed_loop::run(controller, s, noise, seed, index as u64, |step| {
                visit(index, step, &mut state)
            })
            .map_err(|error| RunError { index, error })?;
            Ok((r, state))
        })
        .collect()
}

/// Scenario `index` (random stream (seed, index)) played alone, with its true trajectory: one
/// row per control step and one at the end, for the plots.
pub fn trace<P: Policy, D: Dynamics + Clone>(
    controller: &Controller<P, D>,
    scenario: &Scenario,
    noise: &SensorNoise,
    seed: u64,
    index: usize,
) -> Result<(RunResult, Vec<TraceRow>), RunError> {
    let mut rows = Vec::new();
    let r = closed_loop::run(controller, scenario, noise, seed, index as u64, |s| {
        rows.push(TraceRow {
            t: s.time,
            agent: *s.agent,
            obstacles: s.obstacles.to_vec(),
        })
    })
    .map_err(|error| RunError { index, error })?;
    Ok((r, rows))
}

/// The summary of `results` of `records` (same order), CR bins on a grid of `cells`.
pub fn summary(records: &[Record], results: &[RunResult], cells: u32) -> Summary {
    let per = records
        .iter()
        .zip(results)
        .map(|(rec, r)| EpisodeResult::of(rec, r.outcome, r.min_distance, r.time))
        .collect();
    Summary::new(per, cells)
}

/// [`run_all`] without noise or visitor, summarised: the evaluation of a policy on a set.
pub fn evaluate<P, D>(
    controller: &Controller<P, D>,
    records: &[Record],
    scenarios: &[Scenario],
    cells: u32,
) -> Result<Summary, RunError>
where
    P: Policy + Sync,
    D: Dynamics + Clone + Sync,
{
    let runs = run_all(
        controller,
        scenarios,
        &SensorNoise::NONE,
        0,
        |_, _, _: &mut ()| {},
    )?;
    let results: Vec<RunResult> = runs.into_iter().map(|(r, ())| r).collect();
    Ok(summary(records, &results, cells))
}
