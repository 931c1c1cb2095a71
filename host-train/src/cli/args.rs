//! What several `veer-train` commands parse or set up the same way: the CR action grid, the
//! worker threads and the stop flag of a long job.

use anyhow::{Context, Result};
use signal_hook::consts::SIGINT;
use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};
use std::sync::Arc;
use veer_core::risk::Grid;
use veer_host::cli::check_workers;
use veer_host::output::{signal_name, STOP_SIGNALS};

/// Parses an action grid `N_UxN_R`, e.g. `11x11`.
pub fn parse_grid(s: &str) -> Result<Grid, String> {
    let (a, b) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("grid `{s}` is not N_UxN_R (e.g. 11x11)"))?;
    let n_u: u16 = a
        .trim()
        .parse()
        .map_err(|_| format!("bad grid size `{a}`"))?;
    let n_r: u16 = b
        .trim()
        .parse()
        .map_err(|_| format!("bad grid size `{b}`"))?;
    let grid = Grid::new(n_u, n_r).map_err(|e| e.to_string())?;
    if grid.cells() > u32::from(u16::MAX) {
        return Err(format!("grid {s} has more than {} cells", u16::MAX));
    }
    Ok(grid)
}

/// `--threads`, checked ([`check_workers`]); `None` is one per core.
pub fn check_threads(threads: Option<usize>) -> Result<()> {
    match threads {
        Some(t) => check_workers("--threads", t).map_err(anyhow::Error::msg),
        None => Ok(()),
    }
}

/// Checks `--threads` and sizes rayon's global pool with it (once per process).
pub fn set_threads(threads: Option<usize>) -> Result<()> {
    check_threads(threads)?;
    if let Some(t) = threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build_global()
            .context("starting the thread pool")?;
    }
    Ok(())
}

/// The first signal that asked this process to stop (0 before any).
static STOP_SIGNAL: AtomicI32 = AtomicI32::new(0);

/// A flag that becomes true on SIGINT, SIGTERM (Slurm's preemption, `scancel`) or SIGHUP, after
/// `message` is printed; the job then finishes its episode, checkpoints and returns [`Stopped`].
pub fn stop_flag(message: &'static str) -> Result<Arc<AtomicBool>> {
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    let mut signals = signal_hook::iterator::Signals::new(STOP_SIGNALS)
        .context("installing the signal handler")?;
    std::thread::spawn(move || {
        for signal in signals.forever() {
            let _ = STOP_SIGNAL.compare_exchange(0, signal, Ordering::SeqCst, Ordering::SeqCst);
            eprintln!("\n{message}");
            flag.store(true, Ordering::SeqCst);
        }
    });
    Ok(stop)
}

/// A long job stopped by a signal with its checkpoint written: the exit status is the shell's
/// 128 + the signal (130 for Ctrl-C, 143 for SIGTERM, 129 for SIGHUP), so that a script or a
/// scheduler can tell it from a finished job (0) and a failed one (1).
#[derive(Debug, thiserror::Error)]
#[error("stopped by {}: {next}", signal_name(*.signal))]
pub struct Stopped {
    /// The signal.
    pub signal: i32,
    /// What to do to continue.
    pub next: String,
}

impl Stopped {
    /// Stopped by the signal [`stop_flag`] saw (SIGINT if a caller set the flag itself).
    pub fn new(next: String) -> Self {
        let s = STOP_SIGNAL.load(Ordering::SeqCst);
        Stopped {
            signal: if s == 0 { SIGINT } else { s },
            next,
        }
    }

    /// The exit status, 128 + the signal.
    pub fn exit(&self) -> u8 {
        u8::try_from(128 + self.signal).unwrap_or(1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_parses() {
        assert_eq!(parse_grid("11x11").unwrap(), Grid::default());
        assert_eq!(parse_grid("3X5").unwrap().cells(), 15);
        assert!(parse_grid("0x3").is_err());
        assert!(parse_grid("11").is_err());
        assert!(parse_grid("300x300").is_err());
    }
}
