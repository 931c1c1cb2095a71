//! `fw-lines`: what veer-firmware's `crosscheck` must print, computed on the host.
//!
//! - `fw-lines` prints the lines for the actors in `VEER_ACTOR_Q8` / `VEER_ACTOR_F32` (default
//!   `data/point-mass.actor.{q8,veer}`).
//! - `fw-lines standins DIR` writes stand-in actors (random weights, not trained) as
//!   `DIR/point-mass.actor.q8` and `DIR/point-mass.actor.veer`.

use std::process::ExitCode;
use veer_tests::firmware;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.as_slice() {
        [cmd, dir] if cmd == "standins" => {
            let (q8, f) = firmware::standin_actors(1);
            let dir = std::path::Path::new(dir);
            let res = std::fs::create_dir_all(dir)
                .and_then(|_| std::fs::write(dir.join("point-mass.actor.q8"), q8))
                .and_then(|_| std::fs::write(dir.join("point-mass.actor.veer"), f));
            if let Err(e) = res {
                eprintln!("fw-lines: {e}");
                return ExitCode::FAILURE;
            }
            ExitCode::SUCCESS
        }
        [] => {
            let (q8, f) = firmware::actor_paths();
            let read =
                |p: &std::path::Path| std::fs::read(p).map_err(|e| format!("{}: {e}", p.display()));
            match (read(&q8), read(&f)) {
                (Ok(q8), Ok(f)) => match firmware::crosscheck_lines(&q8, &f) {
                    Ok(s) => {
                        print!("{s}");
                        ExitCode::SUCCESS
                    }
                    Err(e) => {
                        eprintln!("fw-lines: {e}");
                        ExitCode::FAILURE
                    }
                },
                (Err(e), _) | (_, Err(e)) => {
                    eprintln!("fw-lines: {e}");
                    ExitCode::FAILURE
                }
            }
        }
        _ => {
            eprintln!("usage: fw-lines [standins DIR]");
            ExitCode::FAILURE
        }
    }
}
