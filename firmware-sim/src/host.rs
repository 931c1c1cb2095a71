//! Host side of the closed loop (std): files, batches on threads, summaries, traces, sweeps and
//! plots. The `veer-sim` CLI is a thin layer over this module.
//!
//! Scenario files are read with veer-host's readers (the binary VEERSCEN pool / validation
//! format and the JSON Lines interchange), plots are veer-host's; nothing of those formats is
//! re-implemented here. Every output is written atomically (a temporary file beside the target,
//! renamed when complete), and every input is checked before the first output is written.

use crate::batch;
use crate::closed_loop::{self, AnyActor, ControlStep, RunResult};
use crate::embedded;
use crate::sensor::{NoiseError, SensorNoise};
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use veer_core::controller::Controller;
use veer_core::dynamics::Dynamics;
use veer_core::episode::Outcome;
use veer_core::policy::Policy;
use veer_core::preset::{Preset, RiskProfile};
use veer_core::risk::Grid;
use veer_core::scenario::{Scenario, MAX_OBSTACLES};
use veer_host::eval::Summary;
use veer_host::model::ModelKind;
#[cfg(feature = "plot")]
use veer_host::plot::PlotError;
use veer_host::scenario::format::{FormatError, ReadRules, Record, MAGIC as SCENARIO_MAGIC};
use veer_host::scenario::jsonl::{self, JsonlError};
use veer_host::scenario::pool;
use veer_host::with_model;

/// Everything that can go wrong on the host side; every variant names its file where it has one.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A file could not be read or written.
    #[error("{path}: {error}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        error: std::io::Error,
    },
    /// The actor file is not a valid VEERACTR / VEERQACT file.
    #[error("{path}: not a valid veer actor file (VEERACTR f32 or VEERQACT int8): {error}")]
    Actor {
        /// The file.
        path: PathBuf,
        /// veer-core's reason (bad magic, truncated, checksum, shape, quantization …).
        error: veer_core::Error,
    },
    /// The actor does not fit the scenarios' model.
    #[error("{path}: the actor is for `{actor}`, the scenarios ({scenarios_path}) are for `{scenarios}`")]
    ModelMismatch {
        /// The actor file.
        path: PathBuf,
        /// The actor's model name.
        actor: String,
        /// The scenario file.
        scenarios_path: PathBuf,
        /// The scenarios' model.
        scenarios: ModelKind,
    },
    /// The actor's input length is not the model's observation length.
    #[error("{path}: the actor takes {given} inputs, `{model}` observations have {expected}")]
    InputLen {
        /// The actor file.
        path: PathBuf,
        /// The model.
        model: ModelKind,
        /// The observation length.
        expected: usize,
        /// The actor's input length.
        given: usize,
    },
    /// A binary scenario file that does not parse.
    #[error("{path}: {error}")]
    Scenarios {
        /// The file.
        path: PathBuf,
        /// veer-train's reason.
        error: FormatError,
    },
    /// A JSON Lines scenario file that does not parse (the message names file and line).
    #[error(transparent)]
    Jsonl(#[from] JsonlError),
    /// Neither a VEERSCEN file nor JSON Lines.
    #[error("{0}: not a scenario file (neither a VEERSCEN pool / validation set nor JSON Lines)")]
    UnknownScenarioFormat(PathBuf),
    /// A file with no scenario.
    #[error("{0}: no scenarios")]
    NoScenarios(PathBuf),
    /// A noise parameter out of range.
    #[error(transparent)]
    Noise(#[from] NoiseError),
    /// A scenario whose episode failed (non-finite state or policy output).
    #[error("scenario {index}: {error}")]
    Episode {
        /// The scenario's index in its file.
        index: usize,
        /// veer-core's reason.
        error: veer_core::Error,
    },
    /// A plot could not be drawn.
    #[cfg(feature = "plot")]
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// A bad combination of arguments.
    #[error("{0}")]
    Usage(String),
}

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> SimError + '_ {
    move |error| SimError::Io {
        path: path.to_path_buf(),
        error,
    }
}

/// Where a file came from: a path, or the bytes embedded in the binary.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Source {
    /// A file on disk.
    File(PathBuf),
    /// Embedded at build time (the name of the data file).
    Embedded(&'static str),
}

impl Source {
    /// The path shown in messages.
    pub fn path(&self) -> PathBuf {
        match self {
            Source::File(p) => p.clone(),
            Source::Embedded(name) => PathBuf::from(format!("{name} (embedded)")),
        }
    }
}

/// An actor file's bytes, checked to parse.
#[derive(Debug, Clone)]
pub struct ActorFile {
    /// Where it came from.
    pub source: Source,
    bytes: Vec<u8>,
}

impl ActorFile {
    /// Reads and checks an actor file (VEERACTR or VEERQACT, by its magic).
    pub fn read(path: &Path) -> Result<Self, SimError> {
        let bytes = std::fs::read(path).map_err(io_error(path))?;
        Self::from_bytes(Source::File(path.to_path_buf()), bytes)
    }

    /// The embedded actor (see [`embedded::ACTOR`]).
    pub fn embedded() -> Result<Self, SimError> {
        let (name, bytes) = embedded::ACTOR.ok_or_else(|| {
            SimError::Usage(
                "this build has no embedded actor (neither data/point-mass.actor.q8 nor \
                 data/point-mass.actor.veer was in the checkout when it was built): give --actor FILE"
                    .into(),
            )
        })?;
        Self::from_bytes(Source::Embedded(name), bytes.to_vec())
    }

    fn from_bytes(source: Source, bytes: Vec<u8>) -> Result<Self, SimError> {
        AnyActor::from_bytes(&bytes).map_err(|error| SimError::Actor {
            path: source.path(),
            error,
        })?;
        Ok(ActorFile { source, bytes })
    }

    /// The parsed actor (borrowing the bytes).
    pub fn actor(&self) -> AnyActor<'_> {
        // Checked in `from_bytes`; parsing is deterministic.
        AnyActor::from_bytes(&self.bytes).expect("checked when read")
    }
}

/// A scenario set, validated: records (with their CR) and scenarios, in file order.
#[derive(Debug, Clone)]
pub struct ScenarioSet {
    /// Where it came from.
    pub source: Source,
    /// The dynamics model.
    pub model: ModelKind,
    /// The risk profile the scenarios were made under (and are run under: collision distance).
    pub profile: RiskProfile,
    /// CR grid cells.
    pub cells: u32,
    /// The records.
    pub records: Vec<Record>,
    /// The scenarios.
    pub scenarios: Vec<Scenario>,
    /// Reader warnings (JSON Lines: CR values recomputed by veer-core).
    pub warnings: Vec<String>,
}

impl ScenarioSet {
    /// Reads a VEERSCEN file (pool or validation set) held to `rules` (its profile and preset,
    /// [`Header::check_rules`](veer_host::scenario::format::Header::check_rules)), or a JSON
    /// Lines file (CR recomputed under the rules' profile), told apart by the first bytes.
    pub fn read(path: &Path, rules: ReadRules) -> Result<Self, SimError> {
        let profile = rules.profile;
        let bytes = std::fs::read(path).map_err(io_error(path))?;
        let source = Source::File(path.to_path_buf());
        if bytes.starts_with(&SCENARIO_MAGIC) {
            return Self::from_veerscen(source, &bytes, rules);
        }
        let first = bytes.iter().find(|b| !b.is_ascii_whitespace());
        if first != Some(&b'{') {
            return Err(SimError::UnknownScenarioFormat(path.to_path_buf()));
        }
        let imported = jsonl::import(path, Grid::default(), None, profile)?;
        Self::from_records(
            source,
            imported.model,
            profile,
            Grid::default().cells(),
            imported.records,
            imported.warnings,
        )
    }

    /// The embedded point-mass validation set (made under `authors`, the default profile).
    pub fn embedded() -> Result<Self, SimError> {
        Self::from_veerscen(
            Source::Embedded("data/point-mass.val"),
            embedded::VALIDATION,
            ReadRules::default(),
        )
    }

    fn from_veerscen(source: Source, bytes: &[u8], rules: ReadRules) -> Result<Self, SimError> {
        let bad = |error| SimError::Scenarios {
            path: source.path(),
            error,
        };
        let (header, records) = pool::read_bytes(bytes).map_err(bad)?;
        header.check_rules(rules).map_err(bad)?;
        Self::from_records(
            source,
            header.model,
            rules.profile,
            header.cells(),
            records,
            vec![],
        )
    }

    fn from_records(
        source: Source,
        model: ModelKind,
        profile: RiskProfile,
        cells: u32,
        records: Vec<Record>,
        warnings: Vec<String>,
    ) -> Result<Self, SimError> {
        if records.is_empty() {
            return Err(SimError::NoScenarios(source.path()));
        }
        let scenarios = veer_host::scenario::format::scenarios(&records).map_err(|error| {
            SimError::Scenarios {
                path: source.path(),
                error,
            }
        })?;
        Ok(ScenarioSet {
            source,
            model,
            profile,
            cells,
            records,
            scenarios,
            warnings,
        })
    }

    /// Keeps the first `n` scenarios.
    pub fn truncate(&mut self, n: usize) {
        self.records.truncate(n);
        self.scenarios.truncate(n);
    }

    /// The model's preset under the set's profile.
    pub fn preset(&self) -> Preset {
        self.model.preset().with_profile(self.profile)
    }
}

/// Checks that `actor` fits the scenarios' model (name and observation length).
pub fn check_pair(actor: &ActorFile, set: &ScenarioSet) -> Result<(), SimError> {
    let a = actor.actor();
    if !a.model().is_empty() && a.model() != set.model.name() {
        return Err(SimError::ModelMismatch {
            path: actor.source.path(),
            actor: a.model().into(),
            scenarios_path: set.source.path(),
            scenarios: set.model,
        });
    }
    let expected = veer_core::observation::Observation::len_for(&set.preset());
    if a.input_len() != expected {
        return Err(SimError::InputLen {
            path: actor.source.path(),
            model: set.model,
            expected,
            given: a.input_len(),
        });
    }
    Ok(())
}

/// The noise model a CLI run or sweep varies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, clap::ValueEnum)]
pub enum NoiseKind {
    /// The paper's N(1, σ) on every observed state variable.
    Multiplicative,
    /// N(0, σ·d_scale) on obstacle positions, N(0, σ·u_scale) on their velocity components.
    Additive,
    /// Measurements lost with probability p, the last one held.
    Dropout,
}

impl NoiseKind {
    /// All three, in the order of the README.
    pub const ALL: [NoiseKind; 3] = [
        NoiseKind::Multiplicative,
        NoiseKind::Additive,
        NoiseKind::Dropout,
    ];

    /// The CLI name.
    pub fn name(self) -> &'static str {
        match self {
            NoiseKind::Multiplicative => "multiplicative",
            NoiseKind::Additive => "additive",
            NoiseKind::Dropout => "dropout",
        }
    }

    /// The sensor with this model alone at `value` (σ, or p for dropout).
    pub fn noise(self, preset: &Preset, value: f32) -> Result<SensorNoise, NoiseError> {
        match self {
            NoiseKind::Multiplicative => SensorNoise::multiplicative(value),
            NoiseKind::Additive => SensorNoise::additive_scaled(preset, value),
            NoiseKind::Dropout => SensorNoise::dropout(value),
        }
    }
}

/// Runs every scenario of `set` under `actor` with `noise` and `seed`, on rayon's threads. The
/// result is in scenario order and independent of the number of threads (scenario i uses random
/// stream (seed, i)). With `trace`, also returns each scenario's control steps, formatted.
pub fn run_set(
    actor: &ActorFile,
    set: &ScenarioSet,
    noise: &SensorNoise,
    seed: u64,
    trace: Option<TraceFormat>,
) -> Result<(Vec<RunResult>, Vec<String>), SimError> {
    check_pair(actor, set)?;
    let policy = actor.actor();
    with_model!(set.model, set.profile, |m| run_model(
        policy,
        m,
        &set.scenarios,
        noise,
        seed,
        trace
    ))
}

fn run_model<P: Policy + Sync + Copy, D: Dynamics + Clone + Sync>(
    policy: P,
    model: D,
    scenarios: &[Scenario],
    noise: &SensorNoise,
    seed: u64,
    trace: Option<TraceFormat>,
) -> Result<(Vec<RunResult>, Vec<String>), SimError> {
    let controller =
        Controller::new(policy, model).map_err(|error| SimError::Episode { index: 0, error })?;
    let runs = batch::run_all(&controller, scenarios, noise, seed, |i, step, text| {
        if let Some(f) = trace {
            f.row(text, i, step);
        }
    })
    .map_err(|e| SimError::Episode {
        index: e.index,
        error: e.error,
    })?;
    Ok(runs.into_iter().unzip())
}

/// One scenario's true trajectory (one row per control step and the end), for the plots.
pub fn trajectory(
    actor: &ActorFile,
    set: &ScenarioSet,
    index: usize,
    noise: &SensorNoise,
    seed: u64,
) -> Result<(RunResult, Vec<veer_host::eval::TraceRow>), SimError> {
    check_pair(actor, set)?;
    let policy = actor.actor();
    let scenario = set
        .scenarios
        .get(index)
        .ok_or_else(|| SimError::Usage(format!("no scenario {index}")))?;
    let mut rows = Vec::new();
    let r = with_model!(set.model, set.profile, |m| {
        let c = Controller::new(policy, m).map_err(|error| SimError::Episode { index, error })?;
        closed_loop::run(&c, scenario, noise, seed, index as u64, |s| {
            rows.push(veer_host::eval::TraceRow {
                t: s.time,
                agent: *s.agent,
                obstacles: s.obstacles.to_vec(),
            })
        })
        .map_err(|error| SimError::Episode { index, error })?
    });
    Ok((r, rows))
}

/// The summary of `results` of `set` (same order): overall, per N_obst, per CR bin.
pub fn summary(set: &ScenarioSet, results: &[RunResult]) -> Summary {
    batch::summary(&set.records, results, set.cells)
}

/// The outcome as the tables write it.
pub fn outcome_name(o: Outcome) -> &'static str {
    crate::lines::outcome_name(o)
}

/// The per-scenario table as CSV: `scenario,n_obst,cr_hits,outcome,min_distance_m,time_s,actions`.
pub fn scenarios_csv(set: &ScenarioSet, results: &[RunResult]) -> String {
    let mut out = String::from("scenario,n_obst,cr_hits,outcome,min_distance_m,time_s,actions\n");
    for (i, (r, rec)) in results.iter().zip(&set.records).enumerate() {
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
    for (i, (r, rec)) in results.iter().zip(&set.records).enumerate() {
        let _ = writeln!(
            out,
            "{i:>8} {:>6} {:>9} {:<10} {:>10.3} {:>8.1}",
            rec.n_obst,
            format!("{}/{}", rec.hits, set.cells),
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
                h.push('\n');
                h
            }
        }
    }

    fn row(self, out: &mut String, scenario: usize, s: &ControlStep<'_>) {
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
                out.push('\n');
            }
            TraceFormat::Jsonl => {
                let _ = write!(
                    out,
                    "{{\"scenario\":{scenario},\"step\":{},\"t\":{},\"agent\":{{\"x\":{},\"y\":{},\"psi\":{},\"u\":{},\"v\":{},\"r\":{}}},\"action\":",
                    s.step, s.time, a.pose.x, a.pose.y, a.pose.psi, a.twist.u, a.twist.v, a.twist.r
                );
                match s.action {
                    Some(act) => {
                        let _ = write!(out, "[{},{}]", act.au(), act.ar());
                    }
                    None => out.push_str("null"),
                }
                for (name, list) in [("obstacles", s.obstacles), ("measured", s.measured)] {
                    let _ = write!(out, ",\"{name}\":[");
                    for (k, o) in list.iter().enumerate() {
                        let sep = if k > 0 { "," } else { "" };
                        let _ = write!(
                            out,
                            "{sep}{{\"x\":{},\"y\":{},\"heading\":{},\"speed\":{}}}",
                            o.x, o.y, o.psi, o.speed
                        );
                    }
                    out.push(']');
                }
                out.push_str("}\n");
            }
        }
    }
}

/// Writes `parts` concatenated to `path` atomically (temporary file beside it, then rename).
pub fn write_text(path: &Path, parts: &[&str]) -> Result<(), SimError> {
    pool::write_atomically(path, |w| {
        for p in parts {
            w.write_all(p.as_bytes())?;
        }
        Ok(())
    })
    .map_err(|e| match e {
        FormatError::Io { path, error } => SimError::Io { path, error },
        error => SimError::Scenarios {
            path: path.to_path_buf(),
            error,
        },
    })
}

/// A σ grid `lo:hi:step` (inclusive of `hi` up to rounding), a comma list, or one value; every
/// value in [0, 1].
pub fn parse_grid(s: &str) -> Result<Vec<f32>, String> {
    let num = |t: &str| -> Result<f64, String> {
        let v: f64 = t
            .trim()
            .parse()
            .map_err(|_| format!("'{t}' is not a number"))?;
        if !v.is_finite() {
            return Err(format!("'{t}' is not finite"));
        }
        Ok(v)
    };
    let values: Vec<f64> = if s.contains(':') {
        let p: Vec<&str> = s.split(':').collect();
        let [lo, hi, step] = p[..] else {
            return Err(format!("expected LO:HI:STEP, got '{s}'"));
        };
        let (lo, hi, step) = (num(lo)?, num(hi)?, num(step)?);
        if step <= 0.0 || hi < lo {
            return Err(format!("'{s}': need LO <= HI and STEP > 0"));
        }
        let n = ((hi - lo) / step + 1e-9).floor() as usize + 1;
        if n > 1000 {
            return Err(format!("'{s}' has {n} values, at most 1000"));
        }
        (0..n)
            .map(|i| ((lo + i as f64 * step) * 1e9).round() / 1e9)
            .collect()
    } else {
        s.split(',').map(num).collect::<Result<_, _>>()?
    };
    if let Some(v) = values.iter().find(|v| !(0.0..=1.0).contains(*v)) {
        return Err(format!("value {v} is out of range (must be in [0, 1])"));
    }
    Ok(values.into_iter().map(|v| v as f32).collect())
}

/// One point of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepPoint {
    /// The noise model.
    pub kind: NoiseKind,
    /// σ (p for dropout).
    pub value: f32,
    /// The tallies.
    pub summary: Summary,
}

/// Runs every (model, value) pair. A zero value is the noiseless loop for every model, so it is
/// run once and shared.
pub fn sweep(
    actor: &ActorFile,
    set: &ScenarioSet,
    kinds: &[NoiseKind],
    values: &[f32],
    seed: u64,
    mut progress: impl FnMut(&SweepPoint),
) -> Result<Vec<SweepPoint>, SimError> {
    let preset = set.preset();
    // Check every parameter before the first (long) run.
    for &k in kinds {
        for &v in values {
            k.noise(&preset, v)?;
        }
    }
    check_pair(actor, set)?;
    let mut noiseless: Option<Summary> = None;
    let mut points = Vec::new();
    for &kind in kinds {
        for &value in values {
            let noise = kind.noise(&preset, value)?;
            let summary = match (noise.is_none(), &noiseless) {
                (true, Some(s)) => s.clone(),
                _ => {
                    let (results, _) = run_set(actor, set, &noise, seed, None)?;
                    let s = summary(set, &results);
                    if noise.is_none() {
                        noiseless = Some(s.clone());
                    }
                    s
                }
            };
            let p = SweepPoint {
                kind,
                value,
                summary,
            };
            progress(&p);
            points.push(p);
        }
    }
    Ok(points)
}

/// The sweep as CSV: `noise_model,value,scenarios,successes,success_ratio,ratio_n1,ratio_n2,ratio_n3`.
pub fn sweep_csv(points: &[SweepPoint]) -> String {
    let mut out = String::from(
        "noise_model,value,scenarios,successes,success_ratio,ratio_n1,ratio_n2,ratio_n3\n",
    );
    for p in points {
        let s = &p.summary;
        let _ = write!(
            out,
            "{},{},{},{},{:.4}",
            p.kind.name(),
            p.value,
            s.overall.count,
            s.overall.successes,
            s.overall.ratio()
        );
        for t in &s.per_n {
            if t.count > 0 {
                let _ = write!(out, ",{:.4}", t.ratio());
            } else {
                out.push(',');
            }
        }
        out.push('\n');
    }
    out
}

/// The sweep as a text table: one row per value, one success-ratio column per model.
pub fn sweep_table(kinds: &[NoiseKind], values: &[f32], points: &[SweepPoint]) -> String {
    let mut out = format!("{:>8}", "sigma/p");
    for k in kinds {
        let _ = write!(out, " {:>15}", k.name());
    }
    out.push('\n');
    for &v in values {
        let _ = write!(out, "{v:>8.3}");
        for &k in kinds {
            match points.iter().find(|p| p.kind == k && p.value == v) {
                Some(p) => {
                    let _ = write!(out, " {:>15.4}", p.summary.overall.ratio());
                }
                None => {
                    let _ = write!(out, " {:>15}", "");
                }
            }
        }
        out.push('\n');
    }
    out
}

/// The sweep figure: success ratio against σ (p for dropout), one line per noise model.
#[cfg(feature = "plot")]
pub fn sweep_plot(path: &Path, title: &str, points: &[SweepPoint]) -> Result<(), SimError> {
    let mut series: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    for k in NoiseKind::ALL {
        let pts: Vec<(f64, f64)> = points
            .iter()
            .filter(|p| p.kind == k)
            .map(|p| (f64::from(p.value), p.summary.overall.ratio()))
            .collect();
        if !pts.is_empty() {
            let label = match k {
                NoiseKind::Multiplicative => "multiplicative N(1, σ) (paper)",
                NoiseKind::Additive => "additive N(0, σ·d_s), N(0, σ·u_s)",
                NoiseKind::Dropout => "dropout, p = σ",
            };
            series.push((label.into(), pts));
        }
    }
    veer_host::plot::success_lines(path, title, "σ (dropout: p)", &series)?;
    Ok(())
}
