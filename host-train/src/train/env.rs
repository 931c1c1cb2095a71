//! The training environment: veer-host's [`Env`] over the source a [`TrainConfig`] names — the
//! paper's CR scenarios from `--pool` or the random baseline box.

use crate::config::{EnvKind, TrainConfig};
use anyhow::{Context, Result};
use std::sync::Arc;
use veer_core::dynamics::Dynamics;
use veer_host::env::{Env, Source};
use veer_host::scenario::format::Identity;
use veer_host::scenario::sampler::{CrDistribution, ObstacleRatio, SamplerError};
use veer_host::scenario::source::PoolSampler;

/// A run's pool, shared with its environment, and the identity of the records it draws from.
pub(super) type Pool = (Arc<PoolSampler>, Identity);

/// The environment `cfg` asks for, and the pool it draws from with the identity of its records
/// (none in the box); its episodes draw from streams of `seed`.
pub(super) fn open<D: Dynamics + Clone>(
    model: D,
    cfg: &TrainConfig,
    seed: u64,
) -> Result<(Env<D>, Option<Pool>)> {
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
            .map_err(|e| match e {
                // Reading errors name the pool (and record) already.
                SamplerError::Format(_) => anyhow::Error::new(e),
                e => anyhow::Error::new(e).context(format!("pool {}", pool.display())),
            })?;
            let identity = source.identity();
            let source = Arc::new(source);
            let env = Env::new(model, Source::Scenarios(Arc::clone(&source)), seed);
            (env, Some((source, identity)))
        }
        EnvKind::Baseline => (Env::baseline(model, seed), None),
    })
}
