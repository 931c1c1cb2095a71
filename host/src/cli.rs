//! The command-line arguments both CLIs (`veer-train`, `veer-sim`) take, defined once so that
//! their help and their rules cannot drift apart.

use crate::model::parse_profile;
use crate::scenario::format::ReadRules;
use veer_core::preset::RiskProfile;

/// `--profile`, flattened into every command that builds or reads scenarios.
#[derive(clap::Args, Debug, Clone, Copy)]
pub struct ProfileArg {
    /// Risk profile (SPEC §4–6): collision distance, CR roll-outs and obstacle placement.
    /// `authors` reproduces the authors' published scenario files; `paper-text` reads the paper
    /// literally (2·R_coll, fixed t_lim). A file made under another profile is refused.
    #[arg(long, default_value = "authors", value_parser = parse_profile)]
    pub profile: RiskProfile,
}

/// `--profile` and `--accept-file-preset`: what a command that reads a scenario file, but does
/// not train, holds it to (training always holds its files to the preset in force).
#[derive(clap::Args, Debug, Clone, Copy)]
pub struct ReadArgs {
    #[command(flatten)]
    pub profile: ProfileArg,
    /// Read a scenario file whose Δt, t_lim, R_coll or ranges differ from the model's preset in
    /// force (its CR values were computed under those other values); refused without this flag.
    #[arg(long)]
    pub accept_file_preset: bool,
}

impl ReadArgs {
    /// The risk profile in force.
    pub fn profile(&self) -> RiskProfile {
        self.profile.profile
    }

    /// The rules the command's scenario files are held to.
    pub fn rules(&self) -> ReadRules {
        ReadRules {
            profile: self.profile.profile,
            accept_file_preset: self.accept_file_preset,
        }
    }
}

/// Checks a worker count given as `flag` (`--threads`, `--jobs`): 1 up to 4 per core, as more
/// only thrashes (issue 13 saw a load of 300).
pub fn check_workers(flag: &str, n: usize) -> Result<(), String> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    if n == 0 {
        Err(format!("{flag} must be at least 1"))
    } else if n > 4 * cores {
        Err(format!(
            "{flag} {n} is more than 4 per core (this machine has {cores}; at most {})",
            4 * cores
        ))
    } else {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn worker_counts_are_bounded_by_the_cores() {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        assert!(check_workers("--jobs", 0)
            .unwrap_err()
            .contains("--jobs must be at least 1"));
        assert!(check_workers("--threads", 1).is_ok());
        assert!(check_workers("--threads", 4 * cores).is_ok());
        let e = check_workers("--threads", 4 * cores + 1).unwrap_err();
        assert!(
            e.starts_with("--threads") && e.contains("4 per core"),
            "{e}"
        );
    }
}
