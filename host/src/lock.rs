//! One writer per output: an exclusive advisory lock (`flock`, std's [`File::try_lock`]) on a
//! lock file that holds its holder's process id. `train` locks its run directory
//! (`DIR/run.lock`), `study run` its study directory (`DIR/study.lock`), `pool build` its pool
//! (`POOL.lock` beside it). A second process that would write the same output is refused with
//! the holder's pid instead of mixing its files into the first one's.
//!
//! The lock is the kernel's: it goes with the process, however that ends (a crash or SIGKILL
//! leaves the file, unlocked, and the next writer takes it). The file is left in place when the
//! lock is released: removing it would let a third process lock a fresh file while a second
//! still holds the old one.

use std::fs::{File, OpenOptions, TryLockError};
use std::io::Write;
use std::path::{Path, PathBuf};

/// A held lock; released when dropped.
#[derive(Debug)]
pub struct Lock {
    _file: File,
}

/// Why a lock was not taken.
#[derive(Debug, thiserror::Error)]
pub enum LockError {
    /// Another process holds it.
    #[error("{what} is in use by process {holder} (it holds {}); wait for it to finish or stop it first", path.display())]
    Held {
        /// What the lock guards, in words (`run directory runs/a`).
        what: String,
        /// The lock file.
        path: PathBuf,
        /// The holder's pid as its lock file says (`unknown` when it has not written it yet).
        holder: String,
    },
    /// The lock file could not be opened or written.
    #[error("{}: {error}", path.display())]
    Io {
        /// The lock file.
        path: PathBuf,
        /// The cause.
        error: std::io::Error,
    },
}

impl Lock {
    /// Takes the lock file `path` (created if missing) for `what`, or says who holds it.
    pub fn acquire(path: &Path, what: impl Into<String>) -> Result<Lock, LockError> {
        let io = |error| LockError::Io {
            path: path.to_path_buf(),
            error,
        };
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(path)
            .map_err(io)?;
        match file.try_lock() {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => {
                let pid = std::fs::read_to_string(path).unwrap_or_default();
                let pid = pid.trim();
                return Err(LockError::Held {
                    what: what.into(),
                    path: path.to_path_buf(),
                    holder: if pid.is_empty() {
                        "unknown".into()
                    } else {
                        pid.to_string()
                    },
                });
            }
            Err(TryLockError::Error(e)) => return Err(io(e)),
        }
        file.set_len(0).map_err(io)?;
        write!(file, "{}", std::process::id()).map_err(io)?;
        Ok(Lock { _file: file })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_holder_is_refused_with_the_first_ones_pid_until_it_lets_go() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("x.lock");
        let first = Lock::acquire(&path, "the thing").unwrap();
        // flock locks belong to the open file: a second open in this process is refused too.
        let err = Lock::acquire(&path, "the thing").unwrap_err().to_string();
        let pid = std::process::id().to_string();
        assert!(
            err.contains("the thing is in use by process") && err.contains(&pid),
            "{err}"
        );
        drop(first);
        let _again = Lock::acquire(&path, "the thing").unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), pid);
    }
}
