//! A signal during a write (feature `signals`, unix): the check behind every command's
//! "a Ctrl-C leaves no temporary" test, defined once.

extern crate std;

use std::format;
use std::path::Path;
use std::process::{Command, Stdio};
use std::string::{String, ToString};
use std::time::{Duration, Instant};

/// Starts `cmd` (which writes `out`), waits until the temporary `.NAME.tmp-PID` of `out` appears
/// beside it, sends `kill -SIGNAL` (`"INT"`, `"TERM"`, …), and checks that the command exited
/// with `code`, saying `stopped by SIGSIGNAL`, with neither the temporary nor `out` left. Returns
/// false, having checked nothing, when the command finished before the signal came (its output
/// is then removed, so that the next round starts alike); a caller that gets false every time
/// must give the command more to write.
pub fn signal_during_write(mut cmd: Command, out: &Path, signal: &str, code: i32) -> bool {
    let dir = out.parent().expect("an output path with a directory");
    let prefix = format!(".{}.tmp-", out.file_name().unwrap().to_string_lossy());
    let temps = || {
        std::fs::read_dir(dir)
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().starts_with(&prefix))
            .count()
    };
    let child = cmd
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while temps() == 0 {
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "no temporary {prefix}* appeared"
        );
        std::thread::sleep(Duration::from_millis(1));
    }
    let kill = Command::new("kill")
        .args([&format!("-{signal}"), &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let done = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&done.stderr);
    if done.status.success() {
        std::eprintln!("{} was written before SIG{signal}", out.display());
        std::fs::remove_file(out).unwrap();
        return false;
    }
    assert_eq!(done.status.code(), Some(code), "SIG{signal}: {err}");
    assert!(err.contains(&format!("stopped by SIG{signal}")), "{err}");
    assert_eq!(temps(), 0, "SIG{signal} left a temporary");
    assert!(!out.exists(), "SIG{signal}: a partial output");
    true
}
