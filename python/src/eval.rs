//! Actors and evaluation: veer-sim's actor reader and closed loop, veer-host's summary.
//!
//! - `evaluate_actor` plays an actor file on a scenario set through veer-sim's
//!   `run::run_set` (the evaluator of `veer-sim run`, with its sensor-noise models), so its
//!   `Summary.table()` is the table `veer-sim run` prints.
//! - `evaluate_policy` plays every scenario of a set in lock-step under a Python callable:
//!   one call per control step with the observations of the episodes still running, shape
//!   (k, len), returning actions (k, 2). The episodes are veer-core's, stepped in Rust; an
//!   action goes through `Action::new` (clamped into [−1, 1]²) as in the closed loop, after
//!   NaN and ±inf are refused, and the summary is veer-sim's.

use crate::{data, err};
use numpy::ndarray::{Array2, ArrayD, IxDyn};
use numpy::{AllowTypeChange, IntoPyArray, PyArrayDyn, PyArrayLike2, PyArrayLikeDyn};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use veer_core::dynamics::Dynamics;
use veer_core::episode::Episode;
use veer_core::policy::Policy;
use veer_core::preset::RiskProfile;
use veer_core::state::Action;
use veer_host::eval::{Group, CR_BINS};
use veer_host::model::ModelKind;
use veer_host::scenario::set::ScenarioSet;
use veer_host::with_model;
use veer_sim::closed_loop::RunResult;
use veer_sim::run::{self, ActorFile, NoiseKind};
use veer_sim::sensor::SensorNoise;

/// An actor file (`.veer`: f32, `.q8`: int8), checked when read.
#[pyclass(module = "veer._veer", frozen)]
pub struct Actor {
    file: ActorFile,
}

#[pymethods]
impl Actor {
    /// Reads a VEERACTR (`.veer`) or VEERQACT (`.q8`) file. An ONNX actor is converted first
    /// with `veer-train convert` (python/README.md).
    #[new]
    fn new(path: PathBuf) -> PyResult<Self> {
        Ok(Actor {
            file: read_actor(&path)?,
        })
    }

    /// The actor the repository ships for `model`: `int8` (`data/MODEL.actor.q8`, what the
    /// firmware runs) or `f32` (`data/MODEL.actor.veer`).
    #[staticmethod]
    #[pyo3(signature = (model = "point-mass", precision = "int8"))]
    fn shipped(model: &str, precision: &str) -> PyResult<Self> {
        Ok(Actor {
            file: data::shipped_actor(data::model(model)?, precision)?,
        })
    }

    /// `f32` or `int8`.
    #[getter]
    fn precision(&self) -> &'static str {
        self.file.actor().kind()
    }

    /// The model the actor was trained for (empty if the file does not say).
    #[getter]
    fn model(&self) -> String {
        self.file.actor().model().to_string()
    }

    /// Observation length it takes.
    #[getter]
    fn input_len(&self) -> usize {
        self.file.actor().input_len()
    }

    /// Where it came from.
    #[getter]
    fn source(&self) -> String {
        self.file.source.path().display().to_string()
    }

    /// The actions (a_u, a_r) for one observation (len,) or a batch (B, len), clamped into
    /// [−1, 1]² as the closed loop applies them.
    fn act<'py>(
        &self,
        py: Python<'py>,
        obs: PyArrayLikeDyn<'py, f32, AllowTypeChange>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
        let view = obs.as_array();
        let len = self.input_len();
        let (rows, one) = match view.shape() {
            [n] if *n == len => (1, true),
            [b, n] if *n == len => (*b, false),
            shape => {
                return Err(err(format!(
                    "observations must have shape ({len},) or (B, {len}), not {shape:?}"
                )))
            }
        };
        let flat: Vec<f32> = view.iter().copied().collect();
        let actor = self.file.actor();
        let mut out = Vec::with_capacity(rows * 2);
        for (i, row) in flat.chunks(len).enumerate() {
            let a = actor
                .act(row)
                .map_err(|e| err(format!("observation {i}: {e}")))?;
            out.extend([a.au(), a.ar()]);
        }
        let shape = if one { vec![2] } else { vec![rows, 2] };
        let arr = ArrayD::from_shape_vec(IxDyn(&shape), out).map_err(err)?;
        Ok(arr.into_pyarray(py))
    }

    fn __call__<'py>(
        &self,
        py: Python<'py>,
        obs: PyArrayLikeDyn<'py, f32, AllowTypeChange>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
        self.act(py, obs)
    }

    fn __repr__(&self) -> String {
        format!(
            "Actor({}, {}, model {})",
            self.source(),
            self.precision(),
            self.model()
        )
    }
}

/// Reads an actor file; an ONNX file gets the command that converts it.
fn read_actor(path: &std::path::Path) -> PyResult<ActorFile> {
    if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("onnx"))
    {
        return Err(err(format!(
            "{}: ONNX actors are read by veer-train: `veer-train convert {} --model MODEL --out \
             actor.veer`, then veer.Actor(\"actor.veer\")",
            path.display(),
            path.display()
        )));
    }
    ActorFile::read(path).map_err(err)
}

/// An evaluation: overall, per N_obst and per CR bin (veer-host's `eval::Summary`).
#[pyclass(module = "veer._veer", frozen)]
pub struct Summary {
    inner: veer_host::eval::Summary,
}

fn group<'py>(py: Python<'py>, g: &Group) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("count", g.count)?;
    d.set_item("successes", g.successes)?;
    d.set_item("ratio", g.ratio())?;
    Ok(d)
}

#[pymethods]
impl Summary {
    /// Overall success ratio (anything but a collision).
    #[getter]
    fn success(&self) -> f64 {
        self.inner.overall.ratio()
    }

    /// Scenarios played.
    #[getter]
    fn count(&self) -> usize {
        self.inner.overall.count
    }

    /// Successful scenarios.
    #[getter]
    fn successes(&self) -> usize {
        self.inner.overall.successes
    }

    /// {N_obst: {count, successes, ratio}} for N_obst 1–3 (present groups only).
    #[getter]
    fn per_obstacles<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (n, g) in self.inner.per_n.iter().enumerate() {
            if g.count > 0 {
                d.set_item(n + 1, group(py, g)?)?;
            }
        }
        Ok(d)
    }

    /// {"(0,0.2]": {count, successes, ratio}, …} per CR bin (present bins only).
    #[getter]
    fn per_cr_bin<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (b, g) in self.inner.per_bin.iter().enumerate() {
            if g.count > 0 {
                d.set_item(CR_BINS[b], group(py, g)?)?;
            }
        }
        Ok(d)
    }

    /// Per scenario, in set order: `passed`, `time cap` or `collision`.
    #[getter]
    fn outcomes(&self) -> Vec<&'static str> {
        self.inner
            .results
            .iter()
            .map(|r| run::outcome_name(r.outcome))
            .collect()
    }

    /// Per scenario, in set order: the least centre distance to an obstacle, m.
    #[getter]
    fn min_distances(&self) -> Vec<f32> {
        self.inner.results.iter().map(|r| r.min_distance).collect()
    }

    /// The table `veer-sim run` prints.
    fn table(&self) -> String {
        self.inner.table()
    }

    /// The table and the overall ratio, as the main job (`cargo run --release -p veer-sim`)
    /// prints them.
    fn __str__(&self) -> String {
        format!(
            "{}success ratio: {:.4}",
            self.inner.table(),
            self.inner.overall.ratio()
        )
    }

    fn __repr__(&self) -> String {
        format!(
            "Summary(success={:.4}, count={})",
            self.success(),
            self.count()
        )
    }
}

/// The actor `actor` names: an `Actor`, a path, or (None) the shipped int8 actor of `model`.
fn actor_of(actor: Option<&Bound<'_, PyAny>>, model: Option<ModelKind>) -> PyResult<ActorFile> {
    match actor {
        None => data::shipped_actor(model.unwrap_or(ModelKind::PointMass), "int8"),
        Some(a) => {
            if let Ok(a) = a.cast::<Actor>() {
                return Ok(a.get().file.clone());
            }
            let path: PathBuf = a.extract().map_err(|_| {
                err("actor must be a veer.Actor, a path to a .veer or .q8 file, or None")
            })?;
            read_actor(&path)
        }
    }
}

/// The sensor noise `noise` names at `level` (σ, or p for dropout) on `set`'s preset.
fn noise_of(noise: Option<&str>, level: f32, set: &ScenarioSet) -> PyResult<SensorNoise> {
    let Some(name) = noise else {
        return Ok(SensorNoise::NONE);
    };
    let kind = NoiseKind::ALL
        .into_iter()
        .find(|k| k.name() == name)
        .ok_or_else(|| {
            err(format!(
                "unknown noise `{name}` (expected one of: multiplicative, additive, dropout)"
            ))
        })?;
    kind.noise(&set.preset(), level).map_err(err)
}

/// Scores an actor on a scenario set (python/README.md). `actor`: a `veer.Actor`, a path or
/// None (the shipped int8 actor); `model`: inferred from the actor when not given;
/// `scenarios`: a file, or None for the model's shipped validation set; `noise`
/// (`multiplicative`, `additive`, `dropout`) at `level`, drawn from random streams of `seed`.
#[pyfunction]
#[pyo3(signature = (actor = None, *, model = None, scenarios = None, profile = "authors",
    noise = None, level = 0.0, seed = 0))]
#[allow(clippy::too_many_arguments)]
pub fn evaluate_actor(
    py: Python<'_>,
    actor: Option<&Bound<'_, PyAny>>,
    model: Option<&str>,
    scenarios: Option<PathBuf>,
    profile: &str,
    noise: Option<&str>,
    level: f32,
    seed: u64,
) -> PyResult<Summary> {
    let wanted = model.map(data::model).transpose()?;
    let file = actor_of(actor, wanted)?;
    let kind = match wanted {
        Some(k) => k,
        None => ModelKind::from_name(file.actor().model()).unwrap_or(ModelKind::PointMass),
    };
    let set = data::scenario_set(kind, scenarios.as_deref(), data::profile(profile)?)?;
    let noise = noise_of(noise, level, &set)?;
    let results = py
        .detach(|| run::run_set(&file, &set, &noise, seed, None))
        .map_err(err)?
        .0;
    Ok(Summary {
        inner: run::summary(&set, &results),
    })
}

/// Scores a Python policy on a scenario set: `policy(observations)` gets the observations of
/// every episode still running, shape (k, len), float32, and returns their actions (k, 2).
#[pyfunction]
#[pyo3(signature = (policy, *, model = "point-mass", scenarios = None, profile = "authors"))]
pub fn evaluate_policy(
    py: Python<'_>,
    policy: &Bound<'_, PyAny>,
    model: &str,
    scenarios: Option<PathBuf>,
    profile: &str,
) -> PyResult<Summary> {
    let kind = data::model(model)?;
    let profile: RiskProfile = data::profile(profile)?;
    let set = data::scenario_set(kind, scenarios.as_deref(), profile)?;
    let results = with_model!(set.model(), set.profile(), |m| lockstep(
        py, m, policy, &set
    ))?;
    Ok(Summary {
        inner: run::summary(&set, &results),
    })
}

/// Every scenario of `set` under `policy`, in lock-step (module docs).
fn lockstep<D: Dynamics + Clone>(
    py: Python<'_>,
    model: D,
    policy: &Bound<'_, PyAny>,
    set: &ScenarioSet,
) -> PyResult<Vec<RunResult>> {
    let len = veer_core::observation::Observation::len_for(model.preset());
    let mut episodes: Vec<Episode<D>> = set
        .scenarios()
        .iter()
        .map(|s| Episode::new(model.clone(), s))
        .collect();
    let mut results: Vec<Option<RunResult>> = vec![None; episodes.len()];
    let mut running: Vec<usize> = (0..episodes.len()).collect();
    let mut steps = 0u32;
    while !running.is_empty() {
        let mut obs = Array2::<f32>::zeros((running.len(), len));
        for (mut row, &i) in obs.rows_mut().into_iter().zip(&running) {
            let o = episodes[i]
                .observation()
                .map_err(|e| err(format!("scenario {i}: {e}")))?;
            for (dst, src) in row.iter_mut().zip(o.as_slice()) {
                *dst = *src;
            }
        }
        let returned = policy.call1((obs.into_pyarray(py),))?;
        let actions: PyArrayLike2<'_, f32, AllowTypeChange> = returned
            .extract()
            .map_err(|_| err("the policy must return an array of actions of shape (k, 2)"))?;
        let a = actions.as_array();
        if a.shape() != [running.len(), 2] {
            return Err(err(format!(
                "the policy returned shape {:?} for {} observations; expected ({}, 2)",
                a.shape(),
                running.len(),
                running.len()
            )));
        }
        steps = steps.saturating_add(1);
        let mut still = Vec::with_capacity(running.len());
        for (j, &i) in running.iter().enumerate() {
            let [au, ar] = crate::envs::action_of(&[a[[j, 0]], a[[j, 1]]])
                .map_err(|e| err(format!("scenario {i}: {e}")))?;
            let step = Action::new(au, ar)
                .and_then(|action| episodes[i].step(action))
                .map_err(|e| err(format!("scenario {i}: {e}")))?;
            match step.outcome {
                Some(outcome) => {
                    results[i] = Some(RunResult {
                        outcome,
                        min_distance: step.min_distance,
                        time: step.time,
                        actions_taken: steps,
                    })
                }
                None => still.push(i),
            }
        }
        running = still;
    }
    // Every episode ends (the time cap), so every slot is filled.
    results
        .into_iter()
        .enumerate()
        .map(|(i, r)| r.ok_or_else(|| err(format!("scenario {i} did not end"))))
        .collect()
}
