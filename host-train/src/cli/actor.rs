//! `veer-train eval`, `quantize` and `convert`: an actor on a scenario file, to int8, between
//! formats.

#[cfg(feature = "onnx")]
use crate::export::onnx;
#[cfg(not(feature = "onnx"))]
use crate::export::NO_ONNX;
use crate::export::{actor_file, read_actor};
use anyhow::{bail, Result};
use clap::Args;
use std::path::PathBuf;
use veer_host::cli::ReadArgs;
use veer_host::model::ModelKind;
use veer_host::output::{refuse_same_file, write_bytes};
use veer_host::scenario::set::{Expect, ScenarioSet};
use veer_host::{out, outln};
use veer_sim::run::{ActorFile, Origin};
use veer_sim::sensor::SensorNoise;

#[derive(Args, Debug)]
pub struct EvalArgs {
    #[command(flatten)]
    read: ReadArgs,
    /// The actor: a veer f32 weights file (VEERACTR, .veer), an int8 actor (VEERQACT, .q8; told
    /// apart by the magic bytes) or an ONNX model (.onnx).
    actor: PathBuf,
    /// Scenario file (validation set or pool) to evaluate on.
    #[arg(long)]
    scenarios: PathBuf,
    /// Evaluate only the first N scenarios.
    #[arg(long)]
    limit: Option<usize>,
    /// Draw the trajectories of the first N scenarios as PNGs.
    #[arg(long, default_value_t = 0)]
    plot: usize,
    /// Directory for the PNGs (default: beside the actor).
    #[arg(long)]
    plot_dir: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct ConvertArgs {
    /// Input actor (.veer or .onnx).
    input: PathBuf,
    /// Output actor (.veer or .onnx); written atomically.
    #[arg(long)]
    out: PathBuf,
    /// Model name for an ONNX input (ONNX files carry none): point-mass, robot or kvlcc2.
    #[arg(long, value_enum)]
    model: Option<ModelKind>,
}

#[derive(Args, Debug)]
pub struct QuantizeArgs {
    #[command(flatten)]
    read: ReadArgs,
    /// The f32 actor (.veer or .onnx).
    actor: PathBuf,
    /// Scenario file (e.g. the model's validation set) whose episodes, driven by the f32 actor,
    /// give the calibration observations.
    #[arg(long)]
    calibrate: PathBuf,
    /// Output int8 actor (VEERQACT, e.g. actor.q8); written atomically.
    #[arg(long)]
    out: PathBuf,
    /// Calibrate on the first N scenarios only.
    #[arg(long)]
    limit: Option<usize>,
}

pub(super) fn eval(a: EvalArgs) -> Result<()> {
    let set = ScenarioSet::open(&a.scenarios, Expect::any(a.limit), a.read.rules())?;
    let model = set.model();
    let actor = actor_file(&a.actor, model)?;
    let summary = veer_sim::run::evaluate(&actor, &set)?;
    outln!(
        "{} scenarios of {} ({})",
        set.len(),
        a.scenarios.display(),
        model.name()
    );
    out!("{}", summary.table());
    if a.plot > 0 {
        let dir = a.plot_dir.clone().unwrap_or_else(|| {
            a.actor
                .parent()
                .map(|p| p.to_path_buf())
                .unwrap_or_default()
        });
        veer_host::output::create_dir(&dir)?;
        // The file's own collision distance (its header's preset; with --accept-file-preset it
        // may differ from the one in force).
        let collision_distance = set
            .header()
            .map_or(set.preset(), |h| h.preset())
            .collision_distance();
        for (i, r) in set.records().iter().take(a.plot).enumerate() {
            let (res, trace) = veer_sim::run::trajectory(&actor, &set, i, &SensorNoise::NONE, 0)?;
            let path = dir.join(format!("trajectory-{i:04}.png"));
            let title = format!(
                "scenario {i}: N_obst {}, CR {}/{} — {:?} at {:.1} s, min distance {:.2} m",
                r.n_obst,
                r.hits,
                set.cells(),
                res.outcome,
                res.time,
                res.min_distance
            );
            veer_host::plot::trajectories(
                &path,
                &veer_host::plot::TrajectoryPlot {
                    title,
                    collision_distance,
                    trace: &trace,
                },
            )?;
            outln!("wrote {}", path.display());
        }
    }
    Ok(())
}

pub(super) fn quantize(a: QuantizeArgs) -> Result<()> {
    use crate::quantize;
    refuse_same_file(&a.out, [a.actor.as_path(), a.calibrate.as_path()])?;
    let set = ScenarioSet::open(&a.calibrate, Expect::any(a.limit), a.read.rules())?;
    let (model, profile) = (set.model(), set.profile());
    let mut actor = read_actor(&a.actor, Some(model))?;
    if actor.model.is_empty() {
        actor.model = model.name().into();
    }
    if actor.model != model.name() {
        bail!(
            "{}: the actor is for {:?}, the calibration set {} holds {} scenarios",
            a.actor.display(),
            actor.model,
            a.calibrate.display(),
            model.name()
        );
    }
    let f32_file = ActorFile::from_bytes(Origin::File(a.actor.clone()), actor.to_weights_file()?)?;
    let calibration = veer_host::with_model!(model, profile, |m| quantize::collect_observations(
        &m,
        set.scenarios(),
        &f32_file.actor()
    ))?;
    if quantize::on_int8_grid(&actor) {
        outln!(
            "weights on their int8 grid (quantization-aware training): one scale per layer input"
        );
    }
    let q8 = quantize::quantize(&actor, &calibration)?;
    write_bytes(&a.out, &q8)?;
    let acc = quantize::accuracy(f32_file.bytes(), &q8, &calibration)?;
    outln!(
        "calibrated on {} observations from {} episodes of {}",
        calibration.len(),
        set.len(),
        a.calibrate.display()
    );
    veer_host::output::wrote(&a.out, &format!("{} bytes", q8.len()))?;
    outln!(
        "|a_int8 - a_f32| over the calibration observations: max {:.5}, mean {:.6}",
        acc.max_abs,
        acc.mean_abs
    );
    let q8_file = ActorFile::from_bytes(Origin::File(a.out.clone()), q8)?;
    for (name, actor) in [("f32", &f32_file), ("int8", &q8_file)] {
        let s = veer_sim::run::evaluate(actor, &set)?;
        outln!(
            "success on {}: {name} {:.4}",
            a.calibrate.display(),
            s.overall.ratio()
        );
    }
    Ok(())
}

pub(super) fn convert(a: ConvertArgs) -> Result<()> {
    refuse_same_file(&a.out, [a.input.as_path()])?;
    let mut actor = read_actor(&a.input, a.model)?;
    if let Some(m) = a.model {
        actor.model = m.name().into();
    }
    let bytes = if a.out.extension().is_some_and(|e| e == "onnx") {
        #[cfg(not(feature = "onnx"))]
        bail!("{}: {NO_ONNX}", a.out.display());
        #[cfg(feature = "onnx")]
        onnx::export(&actor)?
    } else {
        if actor.model.is_empty() {
            bail!("an ONNX actor carries no model name: give --model");
        }
        actor.to_weights_file()?
    };
    write_bytes(&a.out, &bytes)?;
    veer_host::output::wrote(
        &a.out,
        &format!("{} bytes, widths {:?}", bytes.len(), actor.widths),
    )?;
    Ok(())
}
