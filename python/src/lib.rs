//! `veer._veer`: the Rust half of the Python package (python/README.md).
//!
//! Everything here is glue. The episodes are veer-host's [`veer_host::env::Env`] (veer-core's
//! dynamics, observation, reward and end rules), evaluation is veer-sim's closed loop and
//! summary, pools are veer-host's builder. So a Python user steps the same MDP that veer-train
//! trains on and scores agents with the same table `veer-sim run` prints.
//!
//! - [`envs`]: `Env` (one environment) and `VecEnv` (N copies stepped in one call, the GIL
//!   released, on rayon's threads).
//! - [`eval`]: `Actor` (`.veer` / `.q8` files), `evaluate_actor`, `evaluate_policy` (a Python
//!   callable on batches of observations) and their `Summary`.
//! - [`data`]: the validation sets and actors shipped in `data/`, embedded at build time, and
//!   `load_scenarios` (a set as numpy arrays).
//! - [`pools`]: `build_pool`, veer-host's pool builder.

use pyo3::prelude::*;

mod data;
mod envs;
mod eval;
mod pools;

pyo3::create_exception!(
    _veer,
    VeerError,
    pyo3::exceptions::PyValueError,
    "A veer input was refused (a bad file, a value out of range, a non-finite action)."
);

/// A veer error as a Python `VeerError` carrying veer's message.
pub(crate) fn err(e: impl std::fmt::Display) -> PyErr {
    VeerError::new_err(e.to_string())
}

#[pymodule]
fn _veer(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("VeerError", m.py().get_type::<VeerError>())?;
    m.add("MODELS", data::model_names())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<envs::Env>()?;
    m.add_class::<envs::VecEnv>()?;
    m.add_class::<eval::Actor>()?;
    m.add_class::<eval::Summary>()?;
    m.add_function(wrap_pyfunction!(envs::observation_len, m)?)?;
    m.add_function(wrap_pyfunction!(eval::evaluate_actor, m)?)?;
    m.add_function(wrap_pyfunction!(eval::evaluate_policy, m)?)?;
    m.add_function(wrap_pyfunction!(pools::build_pool, m)?)?;
    m.add_function(wrap_pyfunction!(pools::pool_info, m)?)?;
    m.add_function(wrap_pyfunction!(data::load_scenarios, m)?)?;
    Ok(())
}
