//! What several `veer-train` commands parse or set up the same way: the CR action grid, the
//! worker threads and the stop flag of a long job.

use anyhow::{Context, Result};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use veer_core::risk::Grid;
use veer_host::cli::check_workers;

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

/// A flag that SIGINT and SIGTERM (Ctrl-C, Slurm's preemption, `scancel`) raise after printing
/// `message`: a long job finishes its episode, writes its checkpoint and stops.
pub fn stop_flag(message: &'static str) -> Result<Arc<AtomicBool>> {
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    ctrlc::set_handler(move || {
        eprintln!("\n{message}");
        flag.store(true, Ordering::SeqCst);
    })
    .context("installing the signal handler")?;
    Ok(stop)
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
