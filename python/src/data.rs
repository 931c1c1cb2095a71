//! The data shipped in the repository's `data/` (validation sets and actors of the three
//! models), embedded in the extension at build time, so that an installed wheel needs no
//! checkout; and the model and profile names Python passes.

use crate::err;
use pyo3::prelude::*;
use std::path::Path;
use veer_core::preset::RiskProfile;
use veer_host::model::ModelKind;
use veer_host::scenario::format::ReadRules;
use veer_host::scenario::set::ScenarioSet;
use veer_sim::run::{ActorFile, Origin};

/// A data file: its name in the repository and its bytes.
type File = (&'static str, &'static [u8]);

/// The files the repository ships for one model.
struct Shipped {
    validation: File,
    f32_actor: File,
    int8_actor: File,
}

macro_rules! shipped {
    ($model:literal) => {
        Shipped {
            validation: (
                concat!("data/", $model, ".val"),
                include_bytes!(concat!("../../data/", $model, ".val")),
            ),
            f32_actor: (
                concat!("data/", $model, ".actor.veer"),
                include_bytes!(concat!("../../data/", $model, ".actor.veer")),
            ),
            int8_actor: (
                concat!("data/", $model, ".actor.q8"),
                include_bytes!(concat!("../../data/", $model, ".actor.q8")),
            ),
        }
    };
}

fn shipped(kind: ModelKind) -> Shipped {
    match kind {
        ModelKind::PointMass => shipped!("point-mass"),
        ModelKind::Robot => shipped!("robot"),
        ModelKind::Kvlcc2 => shipped!("kvlcc2"),
    }
}

/// The model names, as veer's CLIs spell them.
pub fn model_names() -> Vec<&'static str> {
    ModelKind::ALL.iter().map(|k| k.name()).collect()
}

/// The model called `name`.
pub fn model(name: &str) -> PyResult<ModelKind> {
    ModelKind::from_name(name).ok_or_else(|| {
        err(format!(
            "unknown model `{name}` (expected one of: {})",
            model_names().join(", ")
        ))
    })
}

/// The risk profile called `name` (`authors`, the default, or `paper-text`).
pub fn profile(name: &str) -> PyResult<RiskProfile> {
    veer_host::model::parse_profile(name).map_err(err)
}

/// A scenario set: the file at `path` (VEERSCEN or JSON Lines) or, without one, the model's
/// shipped validation set (made under the default profile). The set must be of `kind`.
pub fn scenario_set(
    kind: ModelKind,
    path: Option<&Path>,
    profile: RiskProfile,
) -> PyResult<ScenarioSet> {
    let rules = ReadRules::from(profile);
    let set = match path {
        Some(p) => ScenarioSet::read(p, rules).map_err(err)?,
        None => {
            if profile != RiskProfile::default() {
                return Err(err(format!(
                    "the shipped validation sets are made under `{}`: profile `{}` needs scenarios=PATH",
                    RiskProfile::default().name(),
                    profile.name()
                )));
            }
            let (name, bytes) = shipped(kind).validation;
            ScenarioSet::from_bytes(name, bytes, rules).map_err(err)?
        }
    };
    if set.model() != kind {
        return Err(err(format!(
            "{} holds {} scenarios, not {}",
            set.path().display(),
            set.model(),
            kind
        )));
    }
    Ok(set)
}

/// The shipped actor of `kind`: `int8` (`data/MODEL.actor.q8`, what the firmware runs) or `f32`
/// (`data/MODEL.actor.veer`).
pub fn shipped_actor(kind: ModelKind, precision: &str) -> PyResult<ActorFile> {
    let files = shipped(kind);
    let (file, bytes) = match precision {
        "int8" => files.int8_actor,
        "f32" => files.f32_actor,
        other => {
            return Err(err(format!(
                "unknown actor precision `{other}` (expected int8 or f32)"
            )))
        }
    };
    ActorFile::from_bytes(Origin::Embedded(file), bytes.to_vec()).map_err(err)
}

/// The scenarios of a set as numpy arrays: the file at `path` (VEERSCEN or JSON Lines) or, by
/// default, the shipped validation set of `model`. Keys: `u0`, `r0` (the agent's initial surge
/// and yaw rate; it starts at the origin heading 0), `n_obst`, `hits` and `cr` (= hits / cells),
/// and `obstacles` (n, 3, 4): x, y, heading ψ, speed per slot, zero past `n_obst`.
#[pyfunction]
#[pyo3(signature = (model = "point-mass", path = None, profile = "authors"))]
pub fn load_scenarios<'py>(
    py: Python<'py>,
    model: &str,
    path: Option<std::path::PathBuf>,
    profile: &str,
) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
    use numpy::ndarray::{Array1, Array3};
    use numpy::IntoPyArray;
    let set = scenario_set(
        self::model(model)?,
        path.as_deref(),
        self::profile(profile)?,
    )?;
    let records = set.records();
    let cells = set.cells() as f32;
    let d = pyo3::types::PyDict::new(py);
    let col = |f: fn(&veer_core::scenario_file::Record) -> f32| -> Array1<f32> {
        records.iter().map(f).collect()
    };
    d.set_item("u0", col(|r| r.u0).into_pyarray(py))?;
    d.set_item("r0", col(|r| r.r0).into_pyarray(py))?;
    let n_obst: Array1<i64> = records.iter().map(|r| i64::from(r.n_obst)).collect();
    d.set_item("n_obst", n_obst.into_pyarray(py))?;
    let hits: Array1<i64> = records.iter().map(|r| i64::from(r.hits)).collect();
    d.set_item("hits", hits.into_pyarray(py))?;
    let cr: Array1<f32> = records.iter().map(|r| f32::from(r.hits) / cells).collect();
    d.set_item("cr", cr.into_pyarray(py))?;
    let mut obstacles = Array3::<f32>::zeros((records.len(), 3, 4));
    for (i, r) in records.iter().enumerate() {
        for (k, o) in r.obstacles.iter().enumerate().take(usize::from(r.n_obst)) {
            for (j, v) in [o.x, o.y, o.psi, o.speed].into_iter().enumerate() {
                obstacles[[i, k, j]] = v;
            }
        }
    }
    d.set_item("obstacles", obstacles.into_pyarray(py))?;
    d.set_item("model", set.model().name())?;
    d.set_item("source", set.path().display().to_string())?;
    Ok(d)
}
