//! Reading input files within bounds: the one rule every command that reads a file follows
//! (configurations, studies, scenario files, CR lists, actors, checkpoints, run records).
//!
//! - An input must be a **regular file**, or a symlink to one. A FIFO would block the command
//!   until some writer appears and a device such as `/dev/zero` never ends, so anything else is
//!   refused by name **before it is opened** (opening a FIFO for reading blocks by itself).
//! - An input is read only up to the largest size its format allows, its [`Limit`]: a larger
//!   file is refused with both sizes, and the read stops one byte past the limit, so a file that
//!   grows while it is read cannot exhaust memory either.
//!
//! The errors are [`std::io::Error`]s of kind `InvalidInput` whose message does not repeat the
//! path: every caller already reports an input error as `PATH: message`.

use std::io::{Error, ErrorKind, Read};
use std::path::Path;

/// The largest input of one kind, and what the error calls it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limit {
    /// What the file is, as the message says it ("a TOML configuration").
    pub what: &'static str,
    /// Its largest size in bytes.
    pub bytes: u64,
}

const MIB: u64 = 1 << 20;
const GIB: u64 = 1 << 30;

impl Limit {
    /// A run's or a study's TOML configuration (today's are under 4 KiB).
    pub const CONFIG: Limit = Limit {
        what: "a TOML configuration",
        bytes: MIB,
    };
    /// A small record a command wrote itself (`done.json`, a report's Markdown part).
    pub const RECORD: Limit = Limit {
        what: "a run record",
        bytes: 16 * MIB,
    };
    /// A CR list (`--cr file:PATH`, one value a line: 10⁶ values fit in 16 MiB).
    pub const CR_LIST: Limit = Limit {
        what: "a CR list",
        bytes: 16 * MIB,
    };
    /// An actor's weights (veer's file or ONNX; the paper's 2 × 128 actor is 80 KiB).
    pub const ACTOR: Limit = Limit {
        what: "an actor file",
        bytes: 256 * MIB,
    };
    /// A scenario file read whole, or a text layout of scenarios (JSON Lines, the authors'
    /// files): 4 GiB holds ≥ 10⁷ scenarios in any of them.
    pub const SCENARIOS: Limit = Limit {
        what: "a scenario file",
        bytes: 4 * GIB,
    };
    /// A training checkpoint (networks, optimiser state and a replay buffer of up to 10⁷
    /// transitions: < 2 GiB at the paper's sizes).
    pub const CHECKPOINT: Limit = Limit {
        what: "a checkpoint",
        bytes: 16 * GIB,
    };
}

fn refuse(message: String) -> Error {
    Error::new(ErrorKind::InvalidInput, message)
}

/// What a path that is not a regular file is, for a message ("a FIFO", "a character device" …).
pub fn kind_of(meta: &std::fs::Metadata) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    let t = meta.file_type();
    if t.is_dir() {
        "a directory"
    } else if t.is_fifo() {
        "a FIFO"
    } else if t.is_char_device() {
        "a character device"
    } else if t.is_block_device() {
        "a block device"
    } else if t.is_socket() {
        "a socket"
    } else {
        "not a regular file"
    }
}

/// Checks that `path` is a regular file (symlinks followed) of at most `limit` bytes, without
/// opening it; returns its size.
pub fn check(path: &Path, limit: Limit) -> std::io::Result<u64> {
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        return Err(refuse(format!(
            "is {}, not a regular file ({} is read from a regular file)",
            kind_of(&meta),
            limit.what
        )));
    }
    too_large(meta.len(), limit)?;
    Ok(meta.len())
}

fn too_large(len: u64, limit: Limit) -> std::io::Result<()> {
    if len > limit.bytes {
        return Err(refuse(format!(
            "is {len} bytes, more than the {} bytes {} may hold",
            limit.bytes, limit.what
        )));
    }
    Ok(())
}

/// Reads `path` whole by the module's rule.
pub fn read(path: &Path, limit: Limit) -> std::io::Result<Vec<u8>> {
    let len = check(path, limit)?;
    let file = std::fs::File::open(path)?;
    let mut bytes = Vec::with_capacity(len as usize);
    file.take(limit.bytes + 1).read_to_end(&mut bytes)?;
    too_large(bytes.len() as u64, limit)?;
    Ok(bytes)
}

/// Reads `path` whole as UTF-8 text by the module's rule.
pub fn read_to_string(path: &Path, limit: Limit) -> std::io::Result<String> {
    String::from_utf8(read(path, limit)?)
        .map_err(|e| Error::new(ErrorKind::InvalidData, format!("is not UTF-8 text: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    const TINY: Limit = Limit {
        what: "a test file",
        bytes: 8,
    };

    #[test]
    fn regular_files_within_the_limit_are_read() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a");
        std::fs::write(&p, b"12345678").unwrap();
        assert_eq!(read(&p, TINY).unwrap(), b"12345678");
        let link = dir.path().join("l");
        std::os::unix::fs::symlink(&p, &link).unwrap();
        assert_eq!(read_to_string(&link, TINY).unwrap(), "12345678");
        std::fs::write(&p, b"123456789").unwrap();
        let e = read(&p, TINY).unwrap_err().to_string();
        assert_eq!(e, "is 9 bytes, more than the 8 bytes a test file may hold");
        std::fs::write(&p, b"\xff").unwrap();
        assert!(read_to_string(&p, TINY)
            .unwrap_err()
            .to_string()
            .contains("UTF-8"));
    }

    #[test]
    fn fifos_devices_and_directories_are_refused_without_blocking() {
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("f");
        let made = std::process::Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap();
        assert!(made.success());
        // No writer ever opens it: a read that opened it would block here.
        let e = read(&fifo, TINY).unwrap_err().to_string();
        assert!(e.starts_with("is a FIFO, not a regular file"), "{e}");
        for dev in ["/dev/zero", "/dev/null"] {
            let e = read(Path::new(dev), Limit::CONFIG).unwrap_err().to_string();
            assert_eq!(
                e,
                "is a character device, not a regular file (a TOML configuration is read from \
                 a regular file)"
            );
        }
        let e = read(dir.path(), TINY).unwrap_err().to_string();
        assert!(e.starts_with("is a directory"), "{e}");
        let missing = read(&dir.path().join("none"), TINY).unwrap_err();
        assert_eq!(missing.kind(), ErrorKind::NotFound);
    }
}
