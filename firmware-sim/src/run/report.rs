//! What a run reports: the summary, the per-scenario table and CSV, traces.

use super::*;
use veer_core::observation::MAX_LEN;
use veer_core::obstacle::Obstacle;

/// The summary of `results` of `set` (same order): overall, per N_obst, per CR bin.
pub fn summary(set: &ScenarioSet, results: &[RunResult]) -> Summary {
    batch::summary(set.records(), results, set.cells())
}

/// The outcome as the tables write it.
pub fn outcome_name(o: Outcome) -> &'static str {
    crate::lines::outcome_name(o)
}

/// The per-scenario table as CSV: `scenario,n_obst,cr_hits,outcome,min_distance_m,time_s,actions`.
pub fn scenarios_csv(set: &ScenarioSet, results: &[RunResult]) -> String {
    let mut out = String::from("scenario,n_obst,cr_hits,outcome,min_distance_m,time_s,actions\n");
    for (i, (r, rec)) in results.iter().zip(set.records()).enumerate() {
        let _ = writeln!(
            out,
            "{i},{},{},{},{},{},{}",
            rec.n_obst,
            rec.hits,
            outcome_name(r.outcome),
            r.min_distance,
            r.time,
            r.actions_taken
        );
    }
    out
}

/// The per-scenario table as aligned text.
pub fn scenarios_table(set: &ScenarioSet, results: &[RunResult]) -> String {
    let mut out = format!(
        "{:>8} {:>6} {:>9} {:<10} {:>10} {:>8}\n",
        "scenario", "N_obst", "CR", "outcome", "dmin, m", "time, s"
    );
    for (i, (r, rec)) in results.iter().zip(set.records()).enumerate() {
        let _ = writeln!(
            out,
            "{i:>8} {:>6} {:>9} {:<10} {:>10.3} {:>8.1}",
            rec.n_obst,
            format!("{}/{}", rec.hits, set.cells()),
            outcome_name(r.outcome),
            r.min_distance,
            r.time
        );
    }
    out
}

/// Trace file formats, chosen by the file's extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TraceFormat {
    /// `.csv`: one row per control step, a fixed header ([`TraceFormat::header`]).
    Csv,
    /// `.jsonl`: one JSON object per control step.
    Jsonl,
}

impl TraceFormat {
    /// The format of `path` by its extension (`.csv` or `.jsonl`).
    pub fn of(path: &Path) -> Result<Self, SimError> {
        match path.extension().and_then(|e| e.to_str()) {
            Some("csv") => Ok(TraceFormat::Csv),
            Some("jsonl") => Ok(TraceFormat::Jsonl),
            _ => Err(SimError::Usage(format!(
                "{}: --trace needs a .csv or .jsonl file name",
                path.display()
            ))),
        }
    }

    /// The file's first line (CSV only).
    pub fn header(self) -> String {
        match self {
            TraceFormat::Jsonl => String::new(),
            TraceFormat::Csv => {
                let mut h = String::from("scenario,step,t,x,y,psi,u,v,r,a_u,a_r");
                for k in 1..=MAX_OBSTACLES {
                    for who in ["o", "m"] {
                        for f in ["x", "y", "psi", "speed"] {
                            let _ = write!(h, ",{who}{k}_{f}");
                        }
                    }
                }
                for k in 1..=MAX_LEN {
                    let _ = write!(h, ",in{k}");
                }
                h.push('\n');
                h
            }
        }
    }

    pub(super) fn row(self, out: &mut String, scenario: usize, s: &ControlStep<'_>) {
        let a = s.agent;
        match self {
            TraceFormat::Csv => {
                let _ = write!(
                    out,
                    "{scenario},{},{},{},{},{},{},{},{}",
                    s.step, s.time, a.pose.x, a.pose.y, a.pose.psi, a.twist.u, a.twist.v, a.twist.r
                );
                match s.action {
                    Some(act) => {
                        let _ = write!(out, ",{},{}", act.au(), act.ar());
                    }
                    None => out.push_str(",,"),
                }
                for k in 0..MAX_OBSTACLES {
                    for list in [s.obstacles, s.measured] {
                        match list.get(k) {
                            Some(o) => {
                                let _ = write!(out, ",{},{},{},{}", o.x, o.y, o.psi, o.speed);
                            }
                            None => out.push_str(",,,,"),
                        }
                    }
                }
                for k in 0..MAX_LEN {
                    match s.input.get(k) {
                        Some(x) => {
                            let _ = write!(out, ",{x}");
                        }
                        None => out.push(','),
                    }
                }
                out.push('\n');
            }
            TraceFormat::Jsonl => {
                let obstacles = |list: &[Obstacle]| -> Vec<TraceObstacle> {
                    list.iter()
                        .map(|o| TraceObstacle {
                            x: o.x,
                            y: o.y,
                            heading: o.psi,
                            speed: o.speed,
                        })
                        .collect()
                };
                let line = TraceLine {
                    scenario,
                    step: s.step,
                    t: s.time,
                    agent: TraceAgent {
                        x: a.pose.x,
                        y: a.pose.y,
                        psi: a.pose.psi,
                        u: a.twist.u,
                        v: a.twist.v,
                        r: a.twist.r,
                    },
                    action: s.action.map(|act| [act.au(), act.ar()]),
                    obstacles: obstacles(s.obstacles),
                    measured: obstacles(s.measured),
                    input: s.action.map(|_| s.input),
                };
                // Plain data of finite f32s: serialising cannot fail.
                if let Ok(json) = serde_json::to_string(&line) {
                    out.push_str(&json);
                }
                out.push('\n');
            }
        }
    }
}

/// One line of a JSON Lines trace (serde_json writes it; field order as declared).
#[derive(serde::Serialize)]
struct TraceLine<'a> {
    scenario: usize,
    step: u32,
    t: f32,
    agent: TraceAgent,
    /// `null` on the final line after the end.
    action: Option<[f32; 2]>,
    obstacles: Vec<TraceObstacle>,
    measured: Vec<TraceObstacle>,
    /// The observation the policy acted on; `null` on the final line.
    input: Option<&'a [f32]>,
}

#[derive(serde::Serialize)]
struct TraceAgent {
    x: f32,
    y: f32,
    psi: f32,
    u: f32,
    v: f32,
    r: f32,
}

#[derive(serde::Serialize)]
struct TraceObstacle {
    x: f32,
    y: f32,
    heading: f32,
    speed: f32,
}
