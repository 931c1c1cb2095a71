//! The `veer-train` command line: one module per command group, each with its arguments beside
//! what it does; [`Cli`] parses and [`run`] dispatches. `main.rs` only maps the result to an
//! exit status.
//!
//! - [`scenarios`]: `pool build|stats`, `validation build`, `scenarios export|import|sample|upgrade`,
//!   `baseline-stats`.
//! - [`train`](mod@train): `train`, `curves`.
//! - [`actor`]: `eval`, `quantize`, `convert`.
//! - [`bench`](mod@bench): `bench` (and `env-server`, the bench's environment for Python peers).
//! - [`study`](mod@study): `study plan|prepare|run|task|slurm|report`.
//! - [`args`]: what several commands share (grid, threads, the stop flag).

pub mod actor;
pub mod args;
pub mod bench;
pub mod scenarios;
pub mod study;
pub mod train;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};

/// `veer-train`.
#[derive(Parser, Debug)]
#[command(
    name = "veer-train",
    version,
    about = "veer's host CLI: scenario pools, validation sets, baseline statistics, TD3 training, evaluation, export"
)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Monte Carlo scenario pools (SPEC §5).
    #[command(subcommand)]
    Pool(scenarios::PoolCmd),
    /// Validation sets: fixed scenarios, N_obst balanced, CR uniform over the levels.
    #[command(subcommand)]
    Validation(scenarios::ValidationCmd),
    /// JSONL interchange and CR-targeted sampling of scenario files.
    #[command(subcommand)]
    Scenarios(scenarios::ScenariosCmd),
    /// CR statistics of the random baseline box's initial situations (SPEC §7).
    BaselineStats(scenarios::BaselineStats),
    /// Train a TD3 agent (paper Algorithm TD3) on CR scenarios or in the baseline box.
    Train(Box<train::TrainArgs>),
    /// Evaluate an actor on a scenario file: success and minimum distances per N_obst and CR bin.
    Eval(actor::EvalArgs),
    /// Convert an actor between veer's weights file (.veer) and ONNX (.onnx), either way.
    Convert(actor::ConvertArgs),
    /// Quantize an f32 actor to int8 (VEERQACT), calibrated on the observations of the episodes
    /// it drives on a scenario file; prints its accuracy and both actors' success.
    Quantize(actor::QuantizeArgs),
    /// Measure TD3 training speed: environment steps per second, one update per step.
    Bench(bench::BenchArgs),
    /// Draw the learning curves of several run directories into one PNG.
    Curves(train::CurvesArgs),
    /// Serve the bench's point-mass environment on stdin/stdout (binary protocol in
    /// `veer_train::bench::serve_env`), for the side-by-side benchmark with Python learners
    /// (bench/peers/run).
    EnvServer,
    /// A grid of training runs as one TOML file: plan, run here or as a Slurm job array, report.
    #[command(subcommand)]
    Study(study::StudyCmd),
}

/// Runs the command `cli` names.
pub fn run(cli: Cli) -> Result<()> {
    use scenarios::{PoolCmd, ScenariosCmd, ValidationCmd};
    let checkpoints = matches!(
        cli.command,
        Command::Train(_) | Command::Study(study::StudyCmd::Run(_) | study::StudyCmd::Task(_))
    );
    if !checkpoints {
        // The commands without a checkpoint: a signal removes the temporaries being written.
        veer_host::output::remove_temps_on_signal().context("installing the signal handler")?;
    }
    match cli.command {
        Command::Pool(PoolCmd::Build(a)) => scenarios::pool_build(a),
        Command::Pool(PoolCmd::Stats(a)) => scenarios::pool_stats(a),
        Command::Validation(ValidationCmd::Build(a)) => scenarios::validation_build(a),
        Command::Scenarios(ScenariosCmd::Export(a)) => scenarios::export(a),
        Command::Scenarios(ScenariosCmd::Import(a)) => scenarios::import(a),
        Command::Scenarios(ScenariosCmd::Sample(a)) => scenarios::sample(a),
        Command::Scenarios(ScenariosCmd::Upgrade(a)) => scenarios::upgrade(a),
        Command::BaselineStats(a) => scenarios::baseline_stats(a),
        Command::Train(a) => train::train(*a),
        Command::Eval(a) => actor::eval(a),
        Command::Convert(a) => actor::convert(a),
        Command::Quantize(a) => actor::quantize(a),
        Command::Bench(a) => bench::bench(a),
        Command::EnvServer => Ok(crate::bench::serve_env(
            std::io::stdin().lock(),
            std::io::BufWriter::new(std::io::stdout().lock()),
        )?),
        Command::Curves(a) => train::curves(a),
        Command::Study(c) => study::run(c),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    fn check(cmd: &clap::Command, path: &str) {
        let path = format!("{path} {}", cmd.get_name());
        if cmd.get_name() != "veer-train" {
            assert!(cmd.get_about().is_some(), "{path}: subcommand without help");
        }
        for arg in cmd.get_arguments() {
            let id = arg.get_id().as_str();
            if id == "help" || id == "version" {
                continue;
            }
            assert!(arg.get_help().is_some(), "{path}: --{id} has no help");
        }
        for sub in cmd.get_subcommands() {
            check(sub, &path);
        }
    }

    #[test]
    fn every_subcommand_and_flag_has_help() {
        Cli::command().debug_assert();
        check(&Cli::command(), "");
    }
}
