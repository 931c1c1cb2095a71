//! `veer-train`: the host CLI for scenario pools, validation sets, the baseline box statistics,
//! TD3 training, evaluation and export. `veer-train --help` lists the subcommands; the commands
//! themselves are [`veer_train::cli`].

use clap::Parser;
use std::process::ExitCode;
use veer_train::cli::{self, args::Stopped, study::Interrupted};

fn main() -> ExitCode {
    match cli::run(cli::Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        // The reader of our output went away (`| head`): nothing more is wanted.
        Err(e) if veer_host::output::is_closed_stdout(e.as_ref()) => ExitCode::SUCCESS,
        // A study task stopped by a signal, its checkpoint written: the batch script requeues it.
        Err(e) if e.downcast_ref::<Interrupted>().is_some() => {
            eprintln!("{e}");
            ExitCode::from(Interrupted::EXIT)
        }
        // `train` or `study run` stopped by a signal, checkpoints written: 128 + the signal.
        Err(e) if e.downcast_ref::<Stopped>().is_some() => {
            eprintln!("{e}");
            ExitCode::from(e.downcast_ref::<Stopped>().map_or(1, Stopped::exit))
        }
        Err(e) => {
            eprintln!("error: {}", veer_host::output::printable(&format!("{e:#}")));
            ExitCode::FAILURE
        }
    }
}
