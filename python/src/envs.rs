//! `Env` and `VecEnv`: veer-host's [`Env`] for Python, one at a time or N in one call.
//!
//! Episode numbering (python/README.md): `reset(seed=s)` starts episode 0 of seed s; a reset
//! without a seed starts the next episode of the same seed. Episode e of seed s is a pure
//! function of (s, e), so a seeded `reset` is deterministic and N environments of seeds
//! s, s+1, …, s+N−1 are N independent streams. `VecEnv` copy i is exactly `Env` with seed
//! `seed + i`.

use crate::{data, err};
use numpy::ndarray::{Array1, Array2};
use numpy::{AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArrayLike1, PyArrayLike2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;
use std::path::PathBuf;
use std::sync::Arc;
use veer_core::dynamics::{Bicycle, Dynamics, Kvlcc2, PointMass};
use veer_core::episode::Outcome;
use veer_core::observation::Observation;
use veer_core::preset::RiskProfile;
use veer_host::env::{self, EnvError, Info, Source};
use veer_host::model::ModelKind;
use veer_host::scenario::sampler::{CrDistribution, ObstacleRatio};
use veer_host::scenario::source::PoolSampler;
use veer_host::with_model;

/// An environment of any of the three models. The ship's MMG model makes its variant twice the
/// robot's (≈ 800 bytes); a vector env holds one per copy in a `Vec`, so boxing would buy nothing
/// but an indirection per step.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
enum AnyEnv {
    PointMass(env::Env<PointMass>),
    Robot(env::Env<Bicycle>),
    Kvlcc2(env::Env<Kvlcc2>),
}

macro_rules! impl_from {
    ($($variant:ident($model:ty)),*) => {$(
        impl From<env::Env<$model>> for AnyEnv {
            fn from(e: env::Env<$model>) -> Self {
                AnyEnv::$variant(e)
            }
        }
    )*};
}
impl_from!(PointMass(PointMass), Robot(Bicycle), Kvlcc2(Kvlcc2));

/// `$body` on the model-typed environment inside an [`AnyEnv`].
macro_rules! each {
    ($env:expr, |$e:ident| $body:expr) => {
        match $env {
            AnyEnv::PointMass($e) => $body,
            AnyEnv::Robot($e) => $body,
            AnyEnv::Kvlcc2($e) => $body,
        }
    };
}

/// What one reset or step of one copy gives back.
#[derive(Debug, Clone, Copy)]
struct Out {
    observation: Observation,
    reward: f32,
    terminated: bool,
    truncated: bool,
    info: Info,
    episode: u64,
}

impl AnyEnv {
    fn reset(&mut self, e: u64) -> Result<Out, EnvError> {
        let observation = each!(self, |env| env.reset(e))?;
        Ok(Out {
            observation,
            reward: 0.0,
            terminated: false,
            truncated: false,
            info: *self.info(),
            episode: e,
        })
    }

    fn step(&mut self, a: [f32; 2], e: u64) -> Result<Out, EnvError> {
        let s = each!(self, |env| env.step(a))?;
        Ok(Out {
            observation: s.observation,
            reward: s.reward,
            terminated: s.terminal,
            truncated: s.truncated(),
            info: s.info,
            episode: e,
        })
    }

    fn info(&self) -> &Info {
        each!(self, |env| env.info())
    }

    fn reseed(&mut self, seed: u64) {
        each!(self, |env| env.reseed(seed))
    }

    fn seed(&self) -> u64 {
        each!(self, |env| env.seed())
    }

    fn observation_len(&self) -> usize {
        each!(self, |env| env.observation_len())
    }

    fn state(&self) -> Option<[f32; 6]> {
        each!(self, |env| env.agent().map(|a| [
            a.pose.x, a.pose.y, a.pose.psi, a.twist.u, a.twist.v, a.twist.r
        ]))
    }
}

/// How the environments' episodes are made (the keyword arguments of both classes): veer-host's
/// `Source`, shared by every copy.
struct Spec {
    kind: ModelKind,
    profile: RiskProfile,
    source: Source,
}

impl Spec {
    #[allow(clippy::too_many_arguments)]
    fn new(
        model: &str,
        source: &str,
        pool: Option<PathBuf>,
        scenarios: Option<PathBuf>,
        cr_dist: &str,
        obstacles: &str,
        profile: &str,
        pool_records: Option<u64>,
    ) -> PyResult<Self> {
        let kind = data::model(model)?;
        let profile = data::profile(profile)?;
        let source = match source {
            "scenarios" => {
                let pool = pool.ok_or_else(|| {
                    err("source `scenarios` needs pool=PATH (veer.default_pool builds one)")
                })?;
                let cr = CrDistribution::parse(cr_dist).map_err(err)?;
                let ratio = ObstacleRatio::parse(obstacles).map_err(err)?;
                // The sampler's own seed only seeds draws this crate does not make: every
                // episode's draw takes the environment's seed (PoolSampler::scenario_at).
                let sampler =
                    PoolSampler::open(&pool, kind, profile, (&cr, &ratio), pool_records, 0)
                        .map_err(|e| err(format!("pool {}: {e}", pool.display())))?;
                Source::Scenarios(Arc::new(sampler))
            }
            "set" => Source::Set(Arc::new(data::scenario_set(
                kind,
                scenarios.as_deref(),
                profile,
            )?)),
            "box" => Source::Box(with_model!(kind, profile, |m| {
                veer_core::baseline::BoxRules::for_preset(m.preset())
            })),
            other => {
                return Err(err(format!(
                    "unknown source `{other}` (expected scenarios, box or set)"
                )))
            }
        };
        Ok(Spec {
            kind,
            profile,
            source,
        })
    }

    fn env(&self, seed: u64) -> AnyEnv {
        let source = self.source.clone();
        with_model!(self.kind, self.profile, |m| AnyEnv::from(env::Env::new(
            m, source, seed
        )))
    }
}

fn outcome_name(o: Option<Outcome>) -> Option<&'static str> {
    o.map(veer_sim::run::outcome_name)
}

fn info_dict<'py>(py: Python<'py>, out: &Out) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("collision", out.info.collision)?;
    d.set_item("min_distance", out.info.min_distance)?;
    // The box has no CR: None (NaN would make two equal infos compare unequal).
    d.set_item("cr", (!out.info.cr.is_nan()).then_some(out.info.cr))?;
    d.set_item("n_obst", out.info.n_obst)?;
    d.set_item("outcome", outcome_name(out.info.outcome))?;
    d.set_item("episode_index", out.episode)?;
    Ok(d)
}

/// An action from Python: two finite numbers. veer-core clamps ±inf into [−1, 1] as an
/// actuator saturates; from a Python policy an infinite action is a bug worth a clear error.
pub(crate) fn action_of(a: &[f32]) -> PyResult<[f32; 2]> {
    match a {
        [au, ar] if au.is_finite() && ar.is_finite() => Ok([*au, *ar]),
        [au, ar] => Err(err(format!(
            "action (a_u, a_r) = ({au}, {ar}) is not finite"
        ))),
        _ => Err(err(format!(
            "an action is 2 numbers (a_u, a_r), not {}",
            a.len()
        ))),
    }
}

/// One environment of a model (python/README.md). The Gymnasium class `veer.envs.VeerEnv`
/// wraps it.
#[pyclass(module = "veer._veer")]
pub struct Env {
    env: AnyEnv,
    /// The running (or last) episode's number; `None` before the first reset.
    episode: Option<u64>,
}

#[pymethods]
impl Env {
    #[new]
    #[pyo3(signature = (model = "point-mass", source = "scenarios", *, pool = None,
        scenarios = None, cr_dist = "mu1-s0.2", obstacles = "1/2/4", profile = "authors",
        pool_records = None, seed = 0))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        model: &str,
        source: &str,
        pool: Option<PathBuf>,
        scenarios: Option<PathBuf>,
        cr_dist: &str,
        obstacles: &str,
        profile: &str,
        pool_records: Option<u64>,
        seed: u64,
    ) -> PyResult<Self> {
        let spec = Spec::new(
            model,
            source,
            pool,
            scenarios,
            cr_dist,
            obstacles,
            profile,
            pool_records,
        )?;
        Ok(Env {
            env: spec.env(seed),
            episode: None,
        })
    }

    /// Observation length (20; 21 for the ship).
    #[getter]
    fn observation_len(&self) -> usize {
        self.env.observation_len()
    }

    /// The seed of the episodes' stream.
    #[getter]
    fn seed(&self) -> u64 {
        self.env.seed()
    }

    /// The running (or last) episode's number, `None` before the first reset.
    #[getter]
    fn episode(&self) -> Option<u64> {
        self.episode
    }

    /// Starts an episode: episode 0 of `seed` if given, else episode `episode` if given, else
    /// the next one. Returns (observation, info).
    #[pyo3(signature = (seed = None, episode = None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<u64>,
        episode: Option<u64>,
    ) -> PyResult<(Bound<'py, PyArray1<f32>>, Bound<'py, PyDict>)> {
        if let Some(s) = seed {
            self.env.reseed(s);
        }
        let e = match (seed, episode, self.episode) {
            (_, Some(e), _) => e,
            (Some(_), None, _) | (None, None, None) => 0,
            (None, None, Some(prev)) => prev.wrapping_add(1),
        };
        let out = self.env.reset(e).map_err(err)?;
        self.episode = Some(e);
        Ok((
            PyArray1::from_slice(py, out.observation.as_slice()),
            info_dict(py, &out)?,
        ))
    }

    /// One control step: `action` (a_u, a_r) is clamped into [−1, 1]². Returns
    /// (observation, reward, terminated, truncated, info).
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: PyArrayLike1<'py, f32, AllowTypeChange>,
    ) -> PyResult<(
        Bound<'py, PyArray1<f32>>,
        f64,
        bool,
        bool,
        Bound<'py, PyDict>,
    )> {
        let a = action_of(action.as_slice()?)?;
        let e = self.episode.unwrap_or(0);
        let out = self.env.step(a, e).map_err(err)?;
        Ok((
            PyArray1::from_slice(py, out.observation.as_slice()),
            f64::from(out.reward),
            out.terminated,
            out.truncated,
            info_dict(py, &out)?,
        ))
    }

    /// The agent's true state (x, y, ψ, u, v, r): the running episode's, the final one once it
    /// ended, `None` before the first reset.
    fn state(&self) -> Option<[f32; 6]> {
        self.env.state()
    }
}

/// N environments stepped together (python/README.md: autoreset). Copy i has seed
/// `seed + i`; `step` runs every copy in one call, the GIL released, on rayon's threads.
#[pyclass(module = "veer._veer")]
pub struct VecEnv {
    envs: Vec<AnyEnv>,
    episodes: Vec<u64>,
    /// Copy i's episode ended at the last step: the next step resets it (NEXT_STEP autoreset).
    ended: Vec<bool>,
    obs_len: usize,
    /// A reset has been made (the first reset without seeds starts episode 0).
    started: bool,
    threads: Option<rayon::ThreadPool>,
}

/// The observations (N, len) and the info dict of a batched reset or step; `outs[i].1` says
/// whether copy i was reset.
fn batch<'py>(
    py: Python<'py>,
    outs: &[(Out, bool)],
    obs_len: usize,
) -> PyResult<(Py<PyArray2<f32>>, Py<PyDict>)> {
    let mut obs = Array2::zeros((outs.len(), obs_len));
    for (mut row, (o, _)) in obs.rows_mut().into_iter().zip(outs) {
        for (dst, src) in row.iter_mut().zip(o.observation.as_slice()) {
            *dst = *src;
        }
    }
    let d = PyDict::new(py);
    let column = |f: fn(&(Out, bool)) -> f64| -> Bound<'py, PyArray1<f64>> {
        outs.iter().map(f).collect::<Array1<f64>>().into_pyarray(py)
    };
    let flags = |f: fn(&(Out, bool)) -> bool| -> Bound<'py, PyArray1<bool>> {
        outs.iter()
            .map(f)
            .collect::<Array1<bool>>()
            .into_pyarray(py)
    };
    d.set_item("collision", flags(|(o, _)| o.info.collision))?;
    d.set_item(
        "min_distance",
        column(|(o, _)| f64::from(o.info.min_distance)),
    )?;
    d.set_item("cr", column(|(o, _)| f64::from(o.info.cr)))?;
    let n_obst: Array1<i64> = outs.iter().map(|(o, _)| i64::from(o.info.n_obst)).collect();
    d.set_item("n_obst", n_obst.into_pyarray(py))?;
    let episode: Array1<u64> = outs.iter().map(|(o, _)| o.episode).collect();
    d.set_item("episode_index", episode.into_pyarray(py))?;
    d.set_item("reset", flags(|(_, r)| *r))?;
    // Gymnasium's vector info convention: `_key` marks the copies a value is for (all here).
    let all = flags(|_| true);
    for key in [
        "collision",
        "min_distance",
        "cr",
        "n_obst",
        "episode_index",
        "reset",
    ] {
        d.set_item(format!("_{key}"), all.clone())?;
    }
    Ok((obs.into_pyarray(py).unbind(), d.unbind()))
}

impl VecEnv {
    /// `f(i, copy)` for every copy on the pool's threads (or rayon's global pool), in copy
    /// order; the first error names its copy.
    fn each<F>(&mut self, py: Python<'_>, f: F) -> PyResult<Vec<(Out, bool)>>
    where
        F: Fn(usize, &mut AnyEnv, &mut u64, &mut bool) -> Result<(Out, bool), EnvError> + Sync,
    {
        let VecEnv {
            envs,
            episodes,
            ended,
            threads,
            ..
        } = self;
        let mut run = || {
            envs.par_iter_mut()
                .zip(episodes.par_iter_mut())
                .zip(ended.par_iter_mut())
                .enumerate()
                .with_min_len(8)
                .map(|(i, ((env, e), end))| {
                    f(i, env, e, end).map_err(|error| format!("copy {i}: {error}"))
                })
                .collect::<Result<Vec<_>, String>>()
        };
        py.detach(|| match threads {
            Some(pool) => pool.install(run),
            None => run(),
        })
        .map_err(err)
    }
}

type StepResult = (
    Py<PyArray2<f32>>,
    Py<PyArray1<f64>>,
    Py<PyArray1<bool>>,
    Py<PyArray1<bool>>,
    Py<PyDict>,
);

#[pymethods]
impl VecEnv {
    #[new]
    #[pyo3(signature = (num_envs, model = "point-mass", source = "scenarios", *, pool = None,
        scenarios = None, cr_dist = "mu1-s0.2", obstacles = "1/2/4", profile = "authors",
        pool_records = None, seed = 0, threads = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        num_envs: usize,
        model: &str,
        source: &str,
        pool: Option<PathBuf>,
        scenarios: Option<PathBuf>,
        cr_dist: &str,
        obstacles: &str,
        profile: &str,
        pool_records: Option<u64>,
        seed: u64,
        threads: Option<usize>,
    ) -> PyResult<Self> {
        if num_envs == 0 {
            return Err(err("num_envs must be at least 1"));
        }
        let spec = Spec::new(
            model,
            source,
            pool,
            scenarios,
            cr_dist,
            obstacles,
            profile,
            pool_records,
        )?;
        let threads = match threads {
            None => None,
            Some(0) => return Err(err("threads must be at least 1")),
            Some(t) => Some(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(t)
                    .build()
                    .map_err(err)?,
            ),
        };
        let envs: Vec<AnyEnv> = (0..num_envs)
            .map(|i| spec.env(seed.wrapping_add(i as u64)))
            .collect();
        let obs_len = envs[0].observation_len();
        Ok(VecEnv {
            envs,
            episodes: vec![0; num_envs],
            ended: vec![true; num_envs],
            obs_len,
            started: false,
            threads,
        })
    }

    /// Number of copies.
    #[getter]
    fn num_envs(&self) -> usize {
        self.envs.len()
    }

    /// Observation length of every copy.
    #[getter]
    fn observation_len(&self) -> usize {
        self.obs_len
    }

    /// The copies' seeds.
    #[getter]
    fn seeds(&self) -> Vec<u64> {
        self.envs.iter().map(AnyEnv::seed).collect()
    }

    /// Resets every copy: copy i to episode 0 of `seeds[i]` if given, else to its next
    /// episode. Returns (observations (N, len), info).
    #[pyo3(signature = (seeds = None))]
    fn reset(
        &mut self,
        py: Python<'_>,
        seeds: Option<Vec<u64>>,
    ) -> PyResult<(Py<PyArray2<f32>>, Py<PyDict>)> {
        if let Some(s) = &seeds {
            if s.len() != self.envs.len() {
                return Err(err(format!(
                    "{} seeds for {} copies",
                    s.len(),
                    self.envs.len()
                )));
            }
        }
        let started = self.started;
        let outs = self.each(py, |i, env, e, end| {
            match &seeds {
                Some(s) => {
                    env.reseed(s[i]);
                    *e = 0;
                }
                None if started => *e = e.wrapping_add(1),
                None => {}
            }
            *end = false;
            Ok((env.reset(*e)?, true))
        })?;
        self.started = true;
        batch(py, &outs, self.obs_len)
    }

    /// Steps every copy with its row of `actions` (N, 2); a copy whose episode ended at the
    /// previous step is reset instead (its action ignored, reward 0, not terminated or
    /// truncated, `info["reset"]` true): Gymnasium's NEXT_STEP autoreset. Returns
    /// (observations, rewards, terminated, truncated, info).
    fn step(
        &mut self,
        py: Python<'_>,
        actions: PyArrayLike2<'_, f32, AllowTypeChange>,
    ) -> PyResult<StepResult> {
        let view = actions.as_array();
        if view.shape() != [self.envs.len(), 2] {
            return Err(err(format!(
                "actions must have shape ({}, 2), not {:?}",
                self.envs.len(),
                view.shape()
            )));
        }
        let rows = view
            .rows()
            .into_iter()
            .enumerate()
            .map(|(i, r)| action_of(&[r[0], r[1]]).map_err(|e| err(format!("copy {i}: {e}"))))
            .collect::<PyResult<Vec<[f32; 2]>>>()?;
        let outs = self.each(py, |i, env, e, end| {
            if *end {
                *e = e.wrapping_add(1);
                *end = false;
                Ok((env.reset(*e)?, true))
            } else {
                let out = env.step(rows[i], *e)?;
                *end = out.terminated || out.truncated;
                Ok((out, false))
            }
        })?;
        let (obs, info) = batch(py, &outs, self.obs_len)?;
        let rewards: Array1<f64> = outs.iter().map(|(o, _)| f64::from(o.reward)).collect();
        let terminated: Array1<bool> = outs.iter().map(|(o, _)| o.terminated).collect();
        let truncated: Array1<bool> = outs.iter().map(|(o, _)| o.truncated).collect();
        Ok((
            obs,
            rewards.into_pyarray(py).unbind(),
            terminated.into_pyarray(py).unbind(),
            truncated.into_pyarray(py).unbind(),
            info,
        ))
    }

    /// Copy i's true agent state (x, y, ψ, u, v, r), the final one after its episode ended,
    /// `None` before the first reset.
    fn state(&self, i: usize) -> PyResult<Option<[f32; 6]>> {
        self.envs
            .get(i)
            .map(AnyEnv::state)
            .ok_or_else(|| err(format!("copy {i} of {}", self.envs.len())))
    }
}

/// Observation length of `model` (20; 21 for the ship).
#[pyfunction]
pub fn observation_len(model: &str) -> PyResult<usize> {
    let kind = data::model(model)?;
    Ok(with_model!(kind, |m| Observation::len_for(m.preset())))
}
