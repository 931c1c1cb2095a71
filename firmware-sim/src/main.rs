//! `veer-sim`: command-line front end of veer-sim (see the crate README).

use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};
use veer_core::preset::RiskProfile;
use veer_host::input::{self, Limit};
use veer_host::model::ModelKind;
use veer_host::output::StdoutError;
use veer_host::{out, outln};
use veer_sim::run::{self, ActorFile, NoiseKind, ScenarioSet, SimError, TraceFormat};
use veer_sim::sensor::SensorNoise;
use veer_sim::test_bench::{self, Inputs, Mode, Request, TurnSpec, ZigZagSpec};

/// veer's simulator: the closed loop of a trained actor with sensor noise, noise sweeps, and
/// open-loop maneuvers. Without a subcommand: the shipped point-mass actor on the shipped
/// validation set (the same as `veer-sim run`).
#[derive(Parser, Debug)]
#[command(name = "veer-sim", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Closed loop: an actor on a scenario file, with an optional sensor-noise model.
    Run(RunArgs),
    /// Success ratio against the noise level for each noise model (table, CSV, PNG).
    Sweep(SweepArgs),
    /// Run a model open loop (fixed inputs, turning circle or zig-zag); CSV t,x,y,psi,u,v,r.
    Maneuver(ManeuverArgs),
    /// What the firmware's `closedloop` binary must print: the first scenarios of the embedded
    /// validation set, noiseless and under each noise model, one line each (veer_sim::lines).
    FirmwareLines(FirmwareLinesArgs),
}

#[derive(Args, Debug)]
struct FirmwareLinesArgs {
    /// Actor file (the firmware's VEER_ACTOR_Q8) [default: the embedded actor].
    #[arg(long, value_name = "FILE")]
    actor: Option<PathBuf>,
    /// Scenarios (the first N records of data/point-mass.val).
    #[arg(long, value_name = "N", default_value_t = veer_sim::lines::SCENARIOS)]
    limit: usize,
}

/// The actor and scenarios of `run` and `sweep`.
#[derive(Args, Debug)]
struct Files {
    /// The shipped actor and validation set of this model, where --actor / --scenarios are not
    /// given: point-mass (embedded in the binary), or robot and kvlcc2 (data/MODEL.actor.q8 and
    /// data/MODEL.val of the source checkout this binary was built from).
    #[arg(long, value_enum, default_value = "point-mass")]
    model: ModelKind,
    /// Actor file: VEERACTR (f32) or VEERQACT (int8), told apart by the magic bytes
    /// [default: the shipped actor of --model].
    #[arg(long, value_name = "FILE")]
    actor: Option<PathBuf>,
    /// Scenario file: a VEERSCEN validation set or pool, or JSON Lines
    /// [default: the shipped validation set of --model].
    #[arg(long, value_name = "FILE")]
    scenarios: Option<PathBuf>,
    /// Only the first N scenarios.
    #[arg(long, value_name = "N")]
    limit: Option<usize>,
    #[command(flatten)]
    read: veer_host::cli::ReadArgs,
    /// Seed of the sensor noise (scenario i draws from ChaCha8 stream (seed, i)).
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

#[derive(Args, Debug)]
struct RunArgs {
    #[command(flatten)]
    inputs: Files,
    /// Sensor-noise model (default: none).
    #[arg(long, value_enum)]
    noise: Option<NoiseKind>,
    /// σ of the multiplicative model (N(1, σ)) or of the additive model (in units of d_scale for
    /// positions and u_scale for velocities), in [0, 1].
    #[arg(long, allow_negative_numbers = true)]
    sigma: Option<f32>,
    /// Dropout probability p in [0, 1].
    #[arg(long, allow_negative_numbers = true)]
    drop_prob: Option<f32>,
    /// Write every control step of every scenario to FILE (.csv or .jsonl).
    #[arg(long, value_name = "FILE")]
    trace: Option<PathBuf>,
    /// Draw the trajectories of the first N scenarios as PNGs into --out-dir.
    #[arg(long, value_name = "N", default_value_t = 0)]
    plot: usize,
    /// Directory for scenarios.csv and the trajectory PNGs.
    #[arg(long, value_name = "DIR")]
    out_dir: Option<PathBuf>,
    /// Also print the per-scenario table.
    #[arg(long)]
    per_scenario: bool,
}

#[derive(Args, Debug)]
struct SweepArgs {
    #[command(flatten)]
    inputs: Files,
    /// Noise levels: LO:HI:STEP, a comma list or one value, each in [0, 1] (σ; p for dropout).
    #[arg(
        long,
        value_name = "GRID",
        default_value = "0:0.3:0.05",
        allow_hyphen_values = true
    )]
    sigma: String,
    /// Noise models to sweep, comma-separated.
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "multiplicative,additive,dropout"
    )]
    models: Vec<NoiseKind>,
    /// Directory for noise-sweep.csv and noise-sweep.png.
    #[arg(long, value_name = "DIR", default_value = ".")]
    out_dir: PathBuf,
}

#[derive(Args, Debug)]
struct ManeuverArgs {
    /// Dynamics model.
    #[arg(long, value_enum)]
    model: ModelKind,

    /// Duration of a fixed-input run, s [default: 4·t_lim: 40 s, ship 3360 s]; time limit of a
    /// turning circle or zig-zag [default: 10000 s ship, 1000 s robot].
    #[arg(long, allow_negative_numbers = true)]
    duration: Option<f64>,

    /// Step and output interval, s [default: the model's preset Δt (0.1 s, ship 7 s); in the
    /// turning-circle and zig-zag tests 1 s for the ship].
    #[arg(long, allow_negative_numbers = true)]
    dt: Option<f64>,

    /// Initial surge speed, m/s [default: ship 7.97 (15.5 kn), otherwise the middle of the
    /// preset's u0 range: 1.5 point mass, 3 robot].
    #[arg(long, allow_negative_numbers = true)]
    u0: Option<f64>,

    /// Initial yaw rate, rad/s (ignored by the robot, whose r follows from the steering).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    r0: f64,

    /// Normalised action AU,AR in [-1,1] held for the whole run (any model; SPEC §2 mapping).
    #[arg(long, value_name = "AU,AR", value_parser = parse_pair, allow_hyphen_values = true,
          conflicts_with_all = ["rudder_deg", "rps", "steer_deg", "force", "torque", "turning_circle", "zigzag"])]
    action: Option<(f64, f64)>,

    /// Ship rudder angle, degrees (positive: starboard, ψ increases) [fixed: 0; turning circle: 35].
    #[arg(long, allow_negative_numbers = true)]
    rudder_deg: Option<f64>,

    /// Ship propeller revolutions, 1/s [default: 1.75].
    #[arg(long, allow_negative_numbers = true)]
    rps: Option<f64>,

    /// Robot steering angle, degrees (positive: ψ increases) [fixed: 0; turning circle: 5].
    #[arg(long, allow_negative_numbers = true)]
    steer_deg: Option<f64>,

    /// Surge force, N (point mass, robot) [default: 0].
    #[arg(long, allow_negative_numbers = true)]
    force: Option<f64>,

    /// Point-mass yaw torque, N m [default: 0].
    #[arg(long, allow_negative_numbers = true)]
    torque: Option<f64>,

    /// Rudder (steering) rate in the tests, deg/s [default: ship 2.32, robot instantaneous].
    #[arg(long, allow_negative_numbers = true)]
    rudder_rate: Option<f64>,

    /// Turning-circle test: rudder to --rudder-deg (--steer-deg) at t = 0, held until the
    /// heading has changed by 720°.
    #[arg(long, conflicts_with = "zigzag")]
    turning_circle: bool,

    /// Zig-zag test A[/C]: rudder ±A degrees, reversed at heading change ±C (default C = A);
    /// negative A starts to port. `--zigzag 10` is the 10/10 test.
    #[arg(long, value_name = "A[/C]", value_parser = parse_zigzag, allow_hyphen_values = true)]
    zigzag: Option<(f64, f64)>,

    /// Write the CSV to FILE (atomically: a temporary file renamed on success) instead of
    /// stdout; the summary then goes to stdout instead of stderr.
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
}

fn parse_number(s: &str) -> Result<f64, String> {
    s.trim()
        .parse::<f64>()
        .map_err(|_| format!("'{s}' is not a number"))
}

fn parse_pair(s: &str) -> Result<(f64, f64), String> {
    let (a, b) = s
        .split_once(',')
        .ok_or_else(|| format!("expected AU,AR (two numbers separated by a comma), got '{s}'"))?;
    Ok((parse_number(a)?, parse_number(b)?))
}

fn parse_zigzag(s: &str) -> Result<(f64, f64), String> {
    match s.split_once('/') {
        Some((a, c)) => Ok((parse_number(a)?, parse_number(c)?)),
        None => {
            let a = parse_number(s)?;
            Ok((a, a.abs()))
        }
    }
}

/// Rejects flags that do not belong to the model, then builds the request.
fn request(a: &ManeuverArgs) -> Result<Request, String> {
    let model = a.model;
    let name = model.name();
    let reject = |given: bool, flag: &str, models: &str| -> Result<(), String> {
        if given {
            Err(format!(
                "{flag} does not apply to --model {name} (only {models})"
            ))
        } else {
            Ok(())
        }
    };
    let ship = model == ModelKind::Kvlcc2;
    reject(
        !ship && a.rudder_deg.is_some(),
        "--rudder-deg",
        "kvlcc2; the robot takes --steer-deg",
    )?;
    reject(!ship && a.rps.is_some(), "--rps", "kvlcc2")?;
    reject(
        model != ModelKind::Robot && a.steer_deg.is_some(),
        "--steer-deg",
        "robot",
    )?;
    reject(ship && a.force.is_some(), "--force", "point-mass and robot")?;
    reject(
        model != ModelKind::PointMass && a.torque.is_some(),
        "--torque",
        "point-mass",
    )?;
    let maneuver = a.turning_circle || a.zigzag.is_some();
    if !maneuver && a.rudder_rate.is_some() {
        return Err("--rudder-rate only applies to the --turning-circle and --zigzag tests".into());
    }

    let angle = if ship { a.rudder_deg } else { a.steer_deg };
    let propulsion = if ship { a.rps } else { a.force };
    let mode = if a.turning_circle {
        Mode::TurningCircle(TurnSpec {
            angle_deg: angle.unwrap_or(if ship { 35.0 } else { 5.0 }),
            propulsion,
            rate_deg_s: a.rudder_rate,
            total_deg: test_bench::TURN_TOTAL_DEG,
            max_duration: a.duration,
        })
    } else if let Some((amp, check)) = a.zigzag {
        if angle.is_some() {
            return Err(
                "--zigzag A[/C] sets the rudder angle; drop --rudder-deg/--steer-deg".into(),
            );
        }
        Mode::ZigZag(ZigZagSpec {
            angle_deg: amp,
            check_deg: check,
            propulsion,
            rate_deg_s: a.rudder_rate,
            checks: test_bench::ZIGZAG_CHECKS,
            max_duration: a.duration,
        })
    } else {
        let inputs = match (a.action, model) {
            (Some((au, ar)), _) => Inputs::Action { au, ar },
            (None, ModelKind::Kvlcc2) => Inputs::Ship {
                rps: a.rps.unwrap_or(1.75),
                rudder_deg: a.rudder_deg.unwrap_or(0.0),
            },
            (None, ModelKind::Robot) => Inputs::Robot {
                force: a.force.unwrap_or(0.0),
                steer_deg: a.steer_deg.unwrap_or(0.0),
            },
            (None, ModelKind::PointMass) => Inputs::PointMass {
                force: a.force.unwrap_or(0.0),
                torque: a.torque.unwrap_or(0.0),
            },
        };
        let duration = a.duration.unwrap_or(if ship { 3360.0 } else { 40.0 });
        Mode::Fixed { inputs, duration }
    };
    Ok(Request {
        model,
        mode,
        u0: a.u0,
        r0: a.r0,
        dt: a.dt,
    })
}

/// Writes `samples` to `path` by veer-host's output rule (a regular file atomically; a device
/// or a symlink's target in place).
fn write_file(path: &Path, samples: &[test_bench::Sample]) -> io::Result<()> {
    veer_host::output::write_atomically(path, |w| test_bench::write_csv(w, samples))
        .map_err(|e| io::Error::new(e.error.kind(), e.to_string()))
}

fn maneuver_cmd(a: &ManeuverArgs) -> Result<(), Box<dyn std::error::Error>> {
    let req = request(a)?;
    let run = test_bench::run(&req).map_err(|e| e.to_string())?;
    match &a.out {
        Some(path) => {
            write_file(path, &run.samples)
                .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
            out!("{}", run.summary);
        }
        None => {
            let stdout = io::stdout();
            let mut w = BufWriter::new(stdout.lock());
            test_bench::write_csv(&mut w, &run.samples)
                .and_then(|_| w.flush())
                .map_err(StdoutError)?;
            eprint!("{}", run.summary);
        }
    }
    Ok(())
}

/// No subcommand: the embedded actor on the embedded validation set, no noise.
fn default_cmd() -> Result<(), SimError> {
    let actor = ActorFile::embedded()?;
    let set = run::embedded_set()?;
    run::check_pair(&actor, &set)?;
    let (results, _) = run::run_set(&actor, &set, &SensorNoise::NONE, 0, None)?;
    let summary = run::summary(&set, &results);
    outln!("{}; no noise", describe(&actor, &set));
    out!("{}", summary.table());
    outln!("success ratio: {:.4}", summary.overall.ratio());
    Ok(())
}

/// `data/NAME` of the source checkout this binary was built from (the checkout's own path, so
/// messages do not show `firmware-sim/../data`).
fn shipped(name: &str) -> PathBuf {
    let crate_dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    crate_dir
        .parent()
        .unwrap_or(crate_dir)
        .join("data")
        .join(name)
}

fn load(i: &Files) -> Result<(ActorFile, ScenarioSet), SimError> {
    let actor = match (&i.actor, i.model) {
        (Some(p), _) => ActorFile::read(p)?,
        (None, ModelKind::PointMass) => ActorFile::embedded()?,
        (None, m) => ActorFile::read(&shipped(&format!("{m}.actor.q8")))?,
    };
    if i.scenarios.is_none() && i.read.profile() != RiskProfile::default() {
        return Err(SimError::Usage(format!(
            "the shipped validation sets are made under `{}`: --profile {} needs --scenarios",
            RiskProfile::default().name(),
            i.read.profile().name()
        )));
    }
    let rules = i.read.rules();
    let mut set = match (&i.scenarios, i.model) {
        (Some(p), _) => ScenarioSet::read(p, rules)?,
        (None, ModelKind::PointMass) => run::embedded_set()?,
        (None, m) => ScenarioSet::read(&shipped(&format!("{m}.val")), rules)?,
    };
    if let Some(n) = i.limit {
        if n == 0 {
            return Err(SimError::Usage("--limit must be at least 1".into()));
        }
        set.truncate(n);
    }
    run::check_pair(&actor, &set)?;
    for w in set.warnings() {
        eprintln!("warning: {w}");
    }
    Ok((actor, set))
}

fn describe(actor: &ActorFile, set: &ScenarioSet) -> String {
    format!(
        "actor {} ({}), {} scenarios of {} ({})",
        actor.source.path().display(),
        actor.actor().kind(),
        set.len(),
        set.path().display(),
        set.model()
    )
}

fn noise_of(a: &RunArgs, set: &ScenarioSet) -> Result<(SensorNoise, String), SimError> {
    let usage = |m: &str| Err(SimError::Usage(m.into()));
    match (a.noise, a.sigma, a.drop_prob) {
        (None, None, None) => Ok((SensorNoise::NONE, "no noise".into())),
        (None, _, _) => usage("--sigma and --drop-prob need --noise"),
        (Some(NoiseKind::Dropout), Some(_), _) => {
            usage("--noise dropout takes --drop-prob P, not --sigma")
        }
        (Some(NoiseKind::Dropout), None, p) => {
            let p = p.unwrap_or(0.0);
            Ok((SensorNoise::dropout(p)?, format!("dropout p = {p}")))
        }
        (Some(_), _, Some(_)) => usage("--drop-prob only applies to --noise dropout"),
        (Some(k), s, None) => {
            let s = s.unwrap_or(0.0);
            Ok((
                k.noise(&set.preset(), s)?,
                format!("{} sigma = {s}", k.name()),
            ))
        }
    }
}

fn run_cmd(a: &RunArgs) -> Result<(), SimError> {
    if let Some(trace) = &a.trace {
        let inputs = [&a.inputs.actor, &a.inputs.scenarios];
        veer_host::output::refuse_same_file(
            trace,
            inputs.into_iter().flatten().map(|p| p.as_path()),
        )
        .map_err(|e| SimError::Io {
            path: e.path,
            error: e.error,
        })?;
    }
    let (actor, set) = load(&a.inputs)?;
    let (noise, label) = noise_of(a, &set)?;
    let trace = a.trace.as_deref().map(TraceFormat::of).transpose()?;
    if a.plot > 0 && a.out_dir.is_none() {
        return Err(SimError::Usage("--plot N needs --out-dir DIR".into()));
    }
    if a.plot > 0 && !cfg!(feature = "plot") {
        return Err(SimError::Usage(NO_PLOT.into()));
    }
    let seed = a.inputs.seed;
    let (results, traces) = run::run_set(&actor, &set, &noise, seed, trace)?;
    let summary = run::summary(&set, &results);
    outln!("{}; {label}, seed {seed}", describe(&actor, &set));
    if a.per_scenario {
        out!("{}", run::scenarios_table(&set, &results));
    }
    out!("{}", summary.table());
    if let (Some(path), Some(f)) = (&a.trace, trace) {
        let header = f.header();
        let mut parts: Vec<&str> = vec![&header];
        parts.extend(traces.iter().map(String::as_str));
        run::write_text(path, &parts)?;
        veer_host::output::wrote(path, "")?;
    }
    if let Some(dir) = &a.out_dir {
        veer_host::output::create_dir(dir).map_err(|e| SimError::Io {
            path: e.path,
            error: e.error,
        })?;
        let csv = dir.join("scenarios.csv");
        run::write_text(&csv, &[&run::scenarios_csv(&set, &results)])?;
        outln!("wrote {}", csv.display());
        #[cfg(feature = "plot")]
        for i in 0..a.plot.min(set.len()) {
            let (r, rows) = run::trajectory(&actor, &set, i, &noise, seed)?;
            let rec = &set.records()[i];
            let title = format!(
                "scenario {i}: N_obst {}, CR {}/{}, {label}: {} at {:.1} s, dmin {:.2} m",
                rec.n_obst,
                rec.hits,
                set.cells(),
                run::outcome_name(r.outcome),
                r.time,
                r.min_distance
            );
            let path = dir.join(format!("trajectory-{i:04}.png"));
            veer_host::plot::trajectories(
                &path,
                &veer_host::plot::TrajectoryPlot {
                    title,
                    collision_distance: set.preset().collision_distance(),
                    trace: &rows,
                },
            )?;
            outln!("wrote {}", path.display());
        }
    }
    outln!("success ratio: {:.4}", summary.overall.ratio());
    Ok(())
}

fn sweep_cmd(a: &SweepArgs) -> Result<(), SimError> {
    let values = run::parse_grid(&a.sigma).map_err(|m| SimError::Usage(format!("--sigma: {m}")))?;
    let (actor, set) = load(&a.inputs)?;
    // The output directory before the sweep, which takes minutes: a bad --out-dir is told at once.
    veer_host::output::create_dir(&a.out_dir).map_err(|e| SimError::Io {
        path: e.path,
        error: e.error,
    })?;
    let mut kinds = a.models.clone();
    kinds.dedup();
    outln!("{}, seed {}", describe(&actor, &set), a.inputs.seed);
    let points = run::sweep(&actor, &set, &kinds, &values, a.inputs.seed, |p| {
        eprintln!(
            "{} {}: success ratio {:.4}",
            p.kind.name(),
            p.value,
            p.summary.overall.ratio()
        )
    })?;
    out!("{}", run::sweep_table(&kinds, &values, &points));
    let csv = a.out_dir.join("noise-sweep.csv");
    let png = a.out_dir.join("noise-sweep.png");
    run::write_text(&csv, &[&run::sweep_csv(&points)])?;
    outln!("wrote {}", csv.display());
    #[cfg(feature = "plot")]
    {
        let title = format!(
            "{} actor, {} scenarios: success vs sensor noise",
            actor.actor().kind(),
            set.len()
        );
        run::sweep_plot(&png, &title, &points)?;
        outln!("wrote {}", png.display());
    }
    #[cfg(not(feature = "plot"))]
    eprintln!("{} not drawn: {NO_PLOT}", png.display());
    Ok(())
}

/// Why a figure is missing: plots are a build feature, off by default (docs/benchmarks.md).
const NO_PLOT: &str = "this veer-sim was built without plots; \
rebuild with `cargo build --release -p veer-sim --features plot`";

fn firmware_lines_cmd(a: &FirmwareLinesArgs) -> Result<(), Box<dyn std::error::Error>> {
    let actor = match &a.actor {
        Some(p) => input::read(p, Limit::ACTOR).map_err(|e| format!("{}: {e}", p.display()))?,
        None => veer_sim::embedded::ACTOR
            .ok_or("this build has no embedded actor; pass --actor FILE")?
            .1
            .to_vec(),
    };
    let mut text = String::new();
    veer_sim::lines::write_lines(
        &actor,
        veer_sim::embedded::VALIDATION,
        a.limit,
        &mut text,
        |_| {},
    )
    .map_err(|e| e.to_string())?;
    out!("{text}");
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // A Ctrl-C during a trace, CSV or PNG write leaves no `.NAME.tmp-PID` behind.
    if let Err(e) = veer_host::output::remove_temps_on_signal() {
        eprintln!("error: installing the signal handler: {e}");
        return ExitCode::FAILURE;
    }
    let result: Result<(), Box<dyn std::error::Error>> = match &cli.command {
        Some(Command::Maneuver(a)) => maneuver_cmd(a),
        Some(Command::FirmwareLines(a)) => firmware_lines_cmd(a),
        Some(Command::Run(a)) => run_cmd(a).map_err(Into::into),
        Some(Command::Sweep(a)) => sweep_cmd(a).map_err(Into::into),
        None => default_cmd().map_err(Into::into),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        // The reader of our output went away (`| head`): nothing more is wanted.
        Err(e) if veer_host::output::is_closed_stdout(e.as_ref()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", veer_host::output::printable(&e.to_string()));
            ExitCode::FAILURE
        }
    }
}
