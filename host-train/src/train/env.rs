//! The training environment: one model's episodes, from either of veer-host's scenario sources
//! ([`veer_host::scenario::source`]) — the paper's CR scenarios or the random baseline box.

use crate::config::{EnvKind, TrainConfig};
use anyhow::{Context, Result};
use veer_core::baseline::{BoxEpisode, BoxRules};
use veer_core::dynamics::Dynamics;
use veer_core::episode::Episode;
use veer_core::state::Action;
use veer_host::scenario::sampler::{CrDistribution, ObstacleRatio};
use veer_host::scenario::source::{BoxSampler, PoolSampler};

/// What the environment returns per control step.
pub(super) struct EnvStep {
    pub obs: Vec<f32>,
    pub reward: f32,
    /// The episode ended in a terminal state (no bootstrapping from `obs`).
    pub terminal: bool,
    /// The episode is over (terminal or truncated).
    pub done: bool,
}

/// The two training environments over one model: each holds its scenario source and the episode
/// being played. One exists per run, so the size difference of the variants costs nothing.
#[allow(clippy::large_enum_variant)]
pub(super) enum Env<D: Dynamics + Clone> {
    /// The paper's method: episode e plays the pool scenario the CR sampler draws for e.
    Scenarios {
        model: D,
        source: PoolSampler,
        episode: Option<Episode<D>>,
    },
    /// The baseline (SPEC §7): episode e starts from box situation e.
    Baseline {
        model: D,
        source: BoxSampler,
        episode: Option<BoxEpisode<D>>,
    },
}

impl<D: Dynamics + Clone> Env<D> {
    /// The environment `cfg` asks for; its episodes draw from streams of `seed`.
    pub fn new(model: D, cfg: &TrainConfig, seed: u64) -> Result<Self> {
        Ok(match cfg.env {
            EnvKind::Scenarios => {
                let pool = cfg
                    .pool
                    .as_ref()
                    .context("the scenarios environment needs --pool")?;
                let cr = CrDistribution::parse(&cfg.cr_dist)?;
                let ratio = ObstacleRatio::parse(&cfg.obstacles)?;
                let source = PoolSampler::open(
                    pool,
                    cfg.model,
                    cfg.profile,
                    (&cr, &ratio),
                    cfg.pool_records,
                    seed,
                )
                .with_context(|| format!("pool {}", pool.display()))?;
                Env::Scenarios {
                    model,
                    source,
                    episode: None,
                }
            }
            EnvKind::Baseline => {
                let rules = BoxRules::for_preset(model.preset());
                Env::Baseline {
                    source: BoxSampler::new(*model.preset(), rules, seed),
                    model,
                    episode: None,
                }
            }
        })
    }

    /// Starts episode `e` and returns its first observation.
    pub fn reset(&mut self, e: u64) -> Result<Vec<f32>> {
        match self {
            Env::Scenarios {
                model,
                source,
                episode,
            } => {
                let (_, scenario) = source.scenario(e)?;
                let ep = Episode::new(model.clone(), &scenario);
                let obs = ep.observation()?;
                *episode = Some(ep);
                Ok(obs.as_slice().to_vec())
            }
            Env::Baseline {
                model,
                source,
                episode,
            } => {
                let ep = source.episode(model.clone(), e)?;
                let obs = ep.observation()?;
                *episode = Some(ep);
                Ok(obs.as_slice().to_vec())
            }
        }
    }

    /// One control step of the current episode.
    pub fn step(&mut self, a: [f32; 2]) -> Result<EnvStep> {
        let action = Action::new(a[0], a[1])?;
        match self {
            Env::Scenarios { episode, .. } => {
                let ep = episode.as_mut().context("step before reset")?;
                let t = ep.step(action)?;
                Ok(EnvStep {
                    obs: t.observation.as_slice().to_vec(),
                    reward: t.reward,
                    terminal: t.outcome.is_some_and(|o| o.is_terminal()),
                    done: t.outcome.is_some(),
                })
            }
            Env::Baseline { episode, .. } => {
                let ep = episode.as_mut().context("step before reset")?;
                let t = ep.step(action)?;
                Ok(EnvStep {
                    obs: t.observation.as_slice().to_vec(),
                    reward: t.reward,
                    terminal: false,
                    done: t.truncated,
                })
            }
        }
    }
}
