//! Pools: veer-host's builder (the one behind `veer-train pool build`) and a pool's header.

use crate::{data, err};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use veer_host::scenario::pool::{self, BuildOptions, ScenarioFile};

/// Builds (or resumes) the pool at `path`: `size` scenarios of `model` with `seed`, the 11 × 11
/// CR grid, on `threads` threads (None: every core), a progress bar on stderr if `progress`.
/// The same file as `veer-train pool build --model M --size N --seed S --out PATH`; an
/// interrupted build resumes where it stopped. Returns the build report.
#[pyfunction]
#[pyo3(signature = (path, *, model = "point-mass", size, seed, profile = "authors",
    threads = None, progress = true))]
#[allow(clippy::too_many_arguments)]
pub fn build_pool<'py>(
    py: Python<'py>,
    path: PathBuf,
    model: &str,
    size: u64,
    seed: u64,
    profile: &str,
    threads: Option<usize>,
    progress: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let mut opts = BuildOptions::new(data::model(model)?, size, seed);
    opts.profile = data::profile(profile)?;
    opts.threads = threads;
    opts.progress = progress;
    let report = py.detach(|| pool::build_pool(&path, &opts)).map_err(err)?;
    let d = PyDict::new(py);
    d.set_item("resumed_from", report.resumed_from)?;
    d.set_item("written", report.written)?;
    d.set_item("total", report.total)?;
    d.set_item("seconds", report.seconds)?;
    Ok(d)
}

/// A pool's (or validation set's) header: kind, model, profile, seed, records.
#[pyfunction]
pub fn pool_info(py: Python<'_>, path: PathBuf) -> PyResult<Bound<'_, PyDict>> {
    let f = ScenarioFile::open(&path).map_err(err)?;
    let h = f.header();
    let d = PyDict::new(py);
    d.set_item("kind", format!("{:?}", h.kind).to_lowercase())?;
    d.set_item("model", h.model.name())?;
    d.set_item("profile", h.profile.name())?;
    d.set_item("seed", h.seed)?;
    d.set_item("records", f.len())?;
    Ok(d)
}
