//! `veer-train`: the host CLI for scenario pools, validation sets, the baseline box statistics,
//! TD3 training, evaluation and export. `veer-train --help` lists the subcommands.

use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;
use veer_core::baseline::BoxRules;
use veer_core::controller::Controller;
use veer_core::preset::RiskProfile;
use veer_core::risk::Grid;
use veer_host::model::{parse_profile, ModelKind};
use veer_host::output::refuse_same_file;
use veer_host::scenario::format::{self as scenario_format, FileKind, Header, ReadRules, Value};
use veer_host::scenario::jsonl;
use veer_host::scenario::pool::{
    build_pool, write_atomically, write_scenario_file, BuildOptions, ScenarioFile,
};
use veer_host::scenario::sampler::{CrDistribution, ObstacleRatio, PoolIndex, Sampler};
use veer_host::scenario::stats::CrHistogram;
use veer_host::scenario::validation;
use veer_host::{out, outln};
use veer_sim::sensor::SensorNoise;
use veer_train::baseline::box_stats;
#[cfg(feature = "onnx")]
use veer_train::export::onnx;
#[cfg(not(feature = "onnx"))]
use veer_train::export::NO_ONNX;
use veer_train::export::{actor_bytes, any_actor, read_actor};
use veer_train::gof::SamplerFit;
use veer_train::train::{train_on, EnvKind, Show, TrainConfig};

#[derive(Parser, Debug)]
#[command(
    name = "veer-train",
    version,
    about = "veer's host CLI: scenario pools, validation sets, baseline statistics, TD3 training, evaluation, export"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Monte Carlo scenario pools (SPEC §5).
    #[command(subcommand)]
    Pool(PoolCmd),
    /// Validation sets: fixed scenarios, N_obst balanced, CR uniform over the levels.
    #[command(subcommand)]
    Validation(ValidationCmd),
    /// JSONL interchange and CR-targeted sampling of scenario files.
    #[command(subcommand)]
    Scenarios(ScenariosCmd),
    /// CR statistics of the random baseline box's initial situations (SPEC §7).
    BaselineStats(BaselineStats),
    /// Train a TD3 agent (paper Algorithm TD3) on CR scenarios or in the baseline box.
    Train(Box<TrainArgs>),
    /// Evaluate an actor on a scenario file: success and minimum distances per N_obst and CR bin.
    Eval(EvalArgs),
    /// Convert an actor between veer's weights file (.veer) and ONNX (.onnx), either way.
    Convert(ConvertArgs),
    /// Quantize an f32 actor to int8 (VEERQACT), calibrated on the observations of the episodes
    /// it drives on a scenario file; prints its accuracy and both actors' success.
    Quantize(QuantizeArgs),
    /// Measure TD3 training speed: environment steps per second, one update per step.
    Bench(BenchArgs),
    /// Draw the learning curves of several run directories into one PNG.
    Curves(CurvesArgs),
    /// Serve the bench's point-mass environment on stdin/stdout (binary protocol in
    /// `veer_train::bench::serve_env`), for the side-by-side benchmark with Python learners
    /// (bench/peers/run).
    EnvServer,
    /// A grid of training runs as one TOML file: plan, run here or as a Slurm job array, report.
    #[command(subcommand)]
    Study(veer_train::study::cli::StudyCmd),
}

/// `--profile`, flattened into every command that builds or reads scenarios.
#[derive(Args, Debug, Clone, Copy)]
struct ProfileArg {
    /// Risk profile (SPEC §4–6): collision distance, CR roll-outs and obstacle placement.
    /// `authors` reproduces the authors' published scenario files; `paper-text` reads the paper
    /// literally (2·R_coll, fixed t_lim). A file made under another profile is refused.
    #[arg(long, default_value = "authors", value_parser = parse_profile)]
    profile: RiskProfile,
}

/// `--accept-file-preset`, flattened into every command that reads a scenario file but does not
/// train (training always holds its files to the preset in force).
#[derive(Args, Debug, Clone, Copy)]
struct FilePresetArg {
    /// Read a scenario file whose Δt, t_lim, R_coll or ranges differ from the model's preset in
    /// force (its CR values were computed under those other values); refused without this flag.
    #[arg(long)]
    accept_file_preset: bool,
}

/// The rules a reading command holds scenario files to.
fn rules(profile: ProfileArg, preset: FilePresetArg) -> ReadRules {
    ReadRules {
        profile: profile.profile,
        accept_file_preset: preset.accept_file_preset,
    }
}

#[derive(Args, Debug)]
struct CurvesArgs {
    /// Run directories (each with metrics.csv); LABEL=DIR names a curve.
    #[arg(required = true)]
    runs: Vec<String>,
    /// Output PNG.
    #[arg(long)]
    out: PathBuf,
}

#[derive(Args, Debug)]
struct TrainArgs {
    /// A TOML config (as written to DIR/config.toml); flags given as well override its values.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Dynamics model.
    #[arg(long, value_enum)]
    model: Option<ModelKind>,
    /// Risk profile of the episodes, pool and validation set: authors (default) or paper-text.
    #[arg(long, value_parser = parse_profile)]
    profile: Option<RiskProfile>,
    /// Training environment: CR scenarios (the paper's method) or the random baseline box
    /// [default: scenarios].
    #[arg(long, value_enum)]
    env: Option<EnvKind>,
    /// CR distribution: mu0-s0.2 … mu1-s0.2, uniform, bin0-0.2 … bin0.8-1, custom:…, file:PATH
    /// [default: mu1-s0.2].
    #[arg(long)]
    cr_dist: Option<String>,
    /// Obstacle ratio 1/2/4, 1/1/1, 4/2/1 or a/b/c [default: 1/2/4].
    #[arg(long)]
    obstacles: Option<String>,
    /// Scenario pool of the model (`veer-train pool build`); needed by --env scenarios.
    #[arg(long)]
    pool: Option<PathBuf>,
    /// Validation set of the model (`veer-train validation build`).
    #[arg(long)]
    validation: Option<PathBuf>,
    /// Environment steps (control periods) to train.
    #[arg(long)]
    steps: Option<u64>,
    /// Seed of TD3 and of the environment.
    #[arg(long)]
    seed: Option<u64>,
    /// Validate every this many steps (default 20000, SPEC §8).
    #[arg(long)]
    validate_every: Option<u64>,
    /// Checkpoint every this many steps, at the next episode boundary (default 50000).
    #[arg(long)]
    checkpoint_every: Option<u64>,
    /// Quantization-aware training from this step on: the actor acts, learns and is exported on
    /// its int8 weight grid (for `quantize`); may be set when resuming a finished run.
    #[arg(long)]
    qat_from: Option<u64>,
    /// Run directory: config.toml, metrics.csv, learning_curve.png, checkpoint.bin, actor.veer.
    #[arg(long, required_unless_present = "resume")]
    out: Option<PathBuf>,
    /// Continue the run in this directory from its checkpoint, bit-identically (--steps may grow).
    #[arg(long, conflicts_with = "out")]
    resume: Option<PathBuf>,
    /// Threads of the TD3 update: 1, or 2 (the twin critics in parallel, ≈ 1.4× the steps/s on
    /// two cores; the same bits, so a run may resume with either).
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

#[derive(Args, Debug)]
struct EvalArgs {
    #[command(flatten)]
    profile: ProfileArg,
    #[command(flatten)]
    file_preset: FilePresetArg,
    /// The actor: a veer f32 weights file (VEERACTR, .veer), an int8 actor (VEERQACT, .q8; told
    /// apart by the magic bytes) or an ONNX model (.onnx).
    actor: PathBuf,
    /// Scenario file (validation set or pool) to evaluate on.
    #[arg(long)]
    scenarios: PathBuf,
    /// Evaluate only the first N scenarios.
    #[arg(long)]
    limit: Option<usize>,
    /// Draw the trajectories of the first N scenarios as PNGs.
    #[arg(long, default_value_t = 0)]
    plot: usize,
    /// Directory for the PNGs (default: beside the actor).
    #[arg(long)]
    plot_dir: Option<PathBuf>,
}

#[derive(Args, Debug)]
struct ConvertArgs {
    /// Input actor (.veer or .onnx).
    input: PathBuf,
    /// Output actor (.veer or .onnx); written atomically.
    #[arg(long)]
    out: PathBuf,
    /// Model name for an ONNX input (ONNX files carry none): point-mass, robot or kvlcc2.
    #[arg(long, value_enum)]
    model: Option<ModelKind>,
}

#[derive(Args, Debug)]
struct QuantizeArgs {
    #[command(flatten)]
    profile: ProfileArg,
    #[command(flatten)]
    file_preset: FilePresetArg,
    /// The f32 actor (.veer or .onnx).
    actor: PathBuf,
    /// Scenario file (e.g. the model's validation set) whose episodes, driven by the f32 actor,
    /// give the calibration observations.
    #[arg(long)]
    calibrate: PathBuf,
    /// Output int8 actor (VEERQACT, e.g. actor.q8); written atomically.
    #[arg(long)]
    out: PathBuf,
    /// Calibrate on the first N scenarios only.
    #[arg(long)]
    limit: Option<usize>,
}

#[derive(Args, Debug)]
struct BenchArgs {
    /// Environment steps to time (after the 5000 warm-up steps).
    #[arg(long, default_value_t = 20_000)]
    steps: u64,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Threads of the update: 1, or 2 (the twin critics in parallel; bit-identical).
    #[arg(long, default_value_t = 1)]
    threads: usize,
}

#[derive(Subcommand, Debug)]
enum ValidationCmd {
    /// Build a validation file, from a pool or from scenarios generated on the fly.
    Build(ValidationBuild),
}

#[derive(Args, Debug)]
struct ValidationBuild {
    #[command(flatten)]
    profile: ProfileArg,
    #[command(flatten)]
    file_preset: FilePresetArg,
    /// Dynamics model (must match the pool's).
    #[arg(long, value_enum)]
    model: ModelKind,
    /// Draw from this pool; without it, generate scenarios on the fly.
    #[arg(long)]
    pool: Option<PathBuf>,
    /// Output validation file (written once: temp file + rename).
    #[arg(long)]
    out: PathBuf,
    /// Seed of the selection (and of the generated candidates).
    #[arg(long)]
    seed: u64,
    /// Number of scenarios.
    #[arg(long, default_value_t = validation::DEFAULT_SIZE)]
    size: usize,
    /// Without --pool: generate until every N_obst has this many times its quota of scenarios
    /// with 0 < CR < 1 to choose from.
    #[arg(long, default_value_t = 3.0, allow_negative_numbers = true)]
    oversample: f64,
    /// Without --pool: give up after generating this many scenarios.
    #[arg(long, default_value_t = 20_000_000)]
    max_candidates: u64,
    /// Without --pool: CR action grid N_U x N_R (a pool's own grid is used otherwise).
    #[arg(long, default_value = "11x11", value_parser = parse_grid)]
    grid: Grid,
    /// Worker threads for generating candidates (default: one per core).
    #[arg(long)]
    threads: Option<usize>,
}

#[derive(Subcommand, Debug)]
enum ScenariosCmd {
    /// Write every scenario of a pool or validation file as JSON Lines.
    Export(Export),
    /// Read JSON Lines, or a directory in the authors' plain-text layout (U0, R0, OBST_X0,
    /// OBST_Y0, OBST_VX0, OBST_VY0, CR), validate with veer-core, recompute the CR under the
    /// profile, write a scenario file.
    Import(Import),
    /// Draw scenarios from a pool by CR distribution and obstacle ratio; report the fit.
    Sample(Sample),
    /// Rewrite a scenario file of an older format version (1 or 2: records without a checksum)
    /// in this build's, record for record; a pool so upgraded resumes with `pool build`.
    Upgrade(Upgrade),
}

#[derive(Args, Debug)]
struct Upgrade {
    #[command(flatten)]
    profile: ProfileArg,
    #[command(flatten)]
    file_preset: FilePresetArg,
    /// A pool or validation file of any supported format version.
    file: PathBuf,
    /// Output scenario file (written atomically; not the input).
    #[arg(long)]
    out: PathBuf,
}

#[derive(Args, Debug)]
struct Export {
    #[command(flatten)]
    profile: ProfileArg,
    #[command(flatten)]
    file_preset: FilePresetArg,
    /// A pool or validation file.
    file: PathBuf,
    /// Output JSONL file.
    #[arg(long)]
    out: PathBuf,
}

#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum KindArg {
    /// A fixed list (validation set).
    Validation,
    /// A pool to sample from (never resumable by `pool build`).
    Pool,
}

#[derive(Args, Debug)]
struct Import {
    #[command(flatten)]
    profile: ProfileArg,
    /// Input JSONL file, or a directory in the authors' layout (then --model is required).
    file: PathBuf,
    /// Output scenario file.
    #[arg(long)]
    out: PathBuf,
    /// Require this model on every line (default: the first line's); the model of an
    /// authors-layout directory.
    #[arg(long, value_enum)]
    model: Option<ModelKind>,
    /// CR action grid N_U x N_R used to recompute the CR.
    #[arg(long, default_value = "11x11", value_parser = parse_grid)]
    grid: Grid,
    /// Kind of the output file.
    #[arg(long, value_enum, default_value = "validation")]
    kind: KindArg,
}

#[derive(Args, Debug)]
struct Sample {
    #[command(flatten)]
    profile: ProfileArg,
    #[command(flatten)]
    file_preset: FilePresetArg,
    /// Pool file to draw from.
    #[arg(long)]
    pool: PathBuf,
    /// Model the pool must hold.
    #[arg(long, value_enum)]
    model: ModelKind,
    /// CR distribution: mu0-s0.2, mu0-s0.3, mu0-s0.5, uniform, mu1-s0.5, mu1-s0.3, mu1-s0.2,
    /// bin0-0.2, bin0.2-0.4, bin0.4-0.6, bin0.6-0.8, bin0.8-1, custom:w1,…,w120 or file:PATH.
    #[arg(long)]
    cr: CrDistribution,
    /// Obstacle ratio N=1/N=2/N=3, e.g. 1/2/4, 1/1/1, 4/2/1.
    #[arg(long, default_value = "1/1/1")]
    ratio: ObstacleRatio,
    /// Number of draws.
    #[arg(long, default_value_t = 200_000)]
    count: u64,
    /// Seed of the draws.
    #[arg(long)]
    seed: u64,
    /// Also write the drawn scenarios as JSONL here.
    #[arg(long)]
    out: Option<PathBuf>,
}

#[derive(Args, Debug)]
struct BaselineStats {
    #[command(flatten)]
    profile: ProfileArg,
    /// Dynamics model.
    #[arg(long, value_enum, default_value = "point-mass")]
    model: ModelKind,
    /// Number of initial situations.
    #[arg(long, default_value_t = 64_000)]
    samples: u64,
    /// Seed; situation i depends on (seed, i) only.
    #[arg(long)]
    seed: u64,
    /// Box edge, m [default: the model's, 35 m · R_coll / 3 m: SPEC §7's 35 m for the point
    /// mass, 70 m for the robot, 3500 m for the ship]
    #[arg(long, allow_negative_numbers = true)]
    edge: Option<f32>,
    /// Obstacles in the box (at most 5).
    #[arg(long, default_value_t = 5)]
    obstacles: usize,
    /// CR action grid N_U x N_R.
    #[arg(long, default_value = "11x11", value_parser = parse_grid)]
    grid: Grid,
    /// Worker threads (default: one per core).
    #[arg(long)]
    threads: Option<usize>,
    /// Also write a PNG histogram coloured by the number of threatening obstacles.
    #[arg(long)]
    png: Option<PathBuf>,
}

#[derive(Subcommand, Debug)]
enum PoolCmd {
    /// Generate (or resume) a pool file: record i is a pure function of (seed, i).
    Build(PoolBuild),
    /// CR histogram per number of obstacles of a pool or validation file.
    Stats(PoolStats),
}

/// Parses an action grid `N_UxN_R`, e.g. `11x11`.
fn parse_grid(s: &str) -> Result<Grid, String> {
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

#[derive(Args, Debug)]
struct PoolBuild {
    #[command(flatten)]
    profile: ProfileArg,
    /// Dynamics model.
    #[arg(long, value_enum)]
    model: ModelKind,
    /// Number of scenarios in the finished pool.
    #[arg(long)]
    size: u64,
    /// Seed; record i depends on (seed, i) only.
    #[arg(long)]
    seed: u64,
    /// Output pool file. An existing file with the same header is resumed.
    #[arg(long)]
    out: PathBuf,
    /// Worker threads (default: one per core).
    #[arg(long)]
    threads: Option<usize>,
    /// CR action grid N_U x N_R.
    #[arg(long, default_value = "11x11", value_parser = parse_grid)]
    grid: Grid,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

#[derive(Args, Debug)]
struct PoolStats {
    #[command(flatten)]
    profile: ProfileArg,
    #[command(flatten)]
    file_preset: FilePresetArg,
    /// A pool or validation file.
    file: PathBuf,
    /// Also write a PNG histogram (stacked by N_obst) here.
    #[arg(long)]
    png: Option<PathBuf>,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        // The reader of our output went away (`| head`): nothing more is wanted.
        Err(e) if veer_host::output::is_closed_stdout(e.as_ref()) => ExitCode::SUCCESS,
        // A study task stopped by a signal, its checkpoint written: the batch script requeues it.
        Err(e)
            if e.downcast_ref::<veer_train::study::cli::Interrupted>()
                .is_some() =>
        {
            eprintln!("{e}");
            ExitCode::from(veer_train::study::cli::Interrupted::EXIT)
        }
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Pool(PoolCmd::Build(a)) => pool_build(a),
        Command::Pool(PoolCmd::Stats(a)) => pool_stats(a),
        Command::Validation(ValidationCmd::Build(a)) => validation_build(a),
        Command::Scenarios(ScenariosCmd::Export(a)) => export(a),
        Command::Scenarios(ScenariosCmd::Import(a)) => import(a),
        Command::Scenarios(ScenariosCmd::Sample(a)) => sample(a),
        Command::Scenarios(ScenariosCmd::Upgrade(a)) => upgrade(a),
        Command::BaselineStats(a) => baseline_stats(a),
        Command::Train(a) => train_cmd(*a),
        Command::Eval(a) => eval_cmd(a),
        Command::Convert(a) => convert_cmd(a),
        Command::Quantize(a) => quantize_cmd(a),
        Command::Bench(a) => bench_cmd(a),
        Command::EnvServer => Ok(veer_train::bench::serve_env(
            std::io::stdin().lock(),
            std::io::BufWriter::new(std::io::stdout().lock()),
        )?),
        Command::Curves(a) => curves_cmd(a),
        Command::Study(c) => veer_train::study::cli::run(c),
    }
}

/// `--threads`, checked: 1 up to 4 per core (more only thrashes; issue 13 saw a load of 300).
fn check_threads(threads: Option<usize>) -> Result<()> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    match threads {
        Some(0) => bail!("--threads must be at least 1"),
        Some(t) if t > 4 * cores => {
            bail!(
                "--threads {t} is more than 4 per core (this machine has {cores}; at most {})",
                4 * cores
            )
        }
        _ => Ok(()),
    }
}

/// Sizes rayon's global pool (once per process).
fn set_threads(threads: Option<usize>) -> Result<()> {
    check_threads(threads)?;
    if let Some(t) = threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build_global()
            .context("starting the thread pool")?;
    }
    Ok(())
}

fn validation_build(a: ValidationBuild) -> Result<()> {
    refuse_same_file(&a.out, a.pool.as_deref())?;
    if !(a.oversample >= 1.0 && a.oversample.is_finite()) {
        bail!(
            "--oversample {} must be a finite number >= 1 (times each N_obst's quota)",
            a.oversample
        );
    }
    set_threads(a.threads)?;
    let (records, grid) = match &a.pool {
        Some(path) => {
            let pool = ScenarioFile::open_expecting(
                path,
                None,
                Some(a.model),
                rules(a.profile, a.file_preset),
            )?;
            let grid = pool.header().grid;
            (validation::from_pool(&pool, a.size, a.seed)?, grid)
        }
        None => {
            let (records, candidates) = validation::generated_counted(
                a.model,
                a.profile.profile,
                a.grid,
                a.size,
                a.seed,
                a.oversample,
                a.max_candidates,
            )?;
            eprintln!("generated {candidates} candidate scenarios");
            (records, a.grid)
        }
    };
    validation::write(&a.out, a.model, a.profile.profile, grid, a.seed, &records)?;
    let mut hist = CrHistogram::new(grid.cells());
    for r in &records {
        hist.add(r.n_obst, r.hits);
    }
    let levels = |n: usize| {
        hist.counts[n - 1][1..grid.cells() as usize]
            .iter()
            .filter(|&&c| c > 0)
            .count()
    };
    eprintln!(
        "{}: {} scenarios of {} (N_obst {}/{}/{}; levels covered {}/{}/{})",
        a.out.display(),
        records.len(),
        a.model,
        hist.total_n(1),
        hist.total_n(2),
        hist.total_n(3),
        levels(1),
        levels(2),
        levels(3)
    );
    Ok(())
}

/// Opens a scenario file of any kind and model under `rules`.
fn open_scenarios(path: &std::path::Path, rules: ReadRules) -> Result<ScenarioFile> {
    Ok(ScenarioFile::open_expecting(path, None, None, rules)?)
}

fn export(a: Export) -> Result<()> {
    refuse_same_file(&a.out, [a.file.as_path()])?;
    let f = open_scenarios(&a.file, rules(a.profile, a.file_preset))?;
    let n = jsonl::export(&f, &a.out)?;
    eprintln!("{}: {n} scenarios", a.out.display());
    Ok(())
}

fn upgrade(a: Upgrade) -> Result<()> {
    refuse_same_file(&a.out, [a.file.as_path()])?;
    let f = open_scenarios(&a.file, rules(a.profile, a.file_preset))?;
    let records = f.read_all()?;
    let header = Header {
        version: scenario_format::FORMAT_VERSION,
        ..*f.header()
    };
    write_scenario_file(&a.out, &header, &records)?;
    eprintln!(
        "{}: {} scenarios, format version {} -> {}",
        a.out.display(),
        records.len(),
        f.header().version,
        header.version
    );
    Ok(())
}

fn import(a: Import) -> Result<()> {
    refuse_same_file(&a.out, [a.file.as_path()])?;
    let profile = a.profile.profile;
    let imp = if a.file.is_dir() {
        let model = a
            .model
            .context("an authors-layout directory needs --model (its files name none)")?;
        let imp = veer_host::scenario::authors::import(&a.file, model, a.grid, profile)?;
        outln!("{} (profile {})", imp.agreement.summary(), profile.name());
        jsonl::Imported {
            model,
            records: imp.records,
            warnings: Vec::new(),
        }
    } else {
        jsonl::import(&a.file, a.grid, a.model, profile)?
    };
    const SHOWN: usize = 10;
    for w in imp.warnings.iter().take(SHOWN) {
        eprintln!("warning: {w}");
    }
    if imp.warnings.len() > SHOWN {
        eprintln!(
            "warning: … and {} more CR disagreements",
            imp.warnings.len() - SHOWN
        );
    }
    let (kind, count) = match a.kind {
        KindArg::Validation => (FileKind::Validation, imp.records.len() as u64),
        KindArg::Pool => (FileKind::Pool, 0),
    };
    // generator 0: not generated, so `pool build` never resumes onto an imported file.
    let preset = imp.model.preset().with_profile(a.profile.profile);
    let header = Header::with_preset(kind, imp.model, &preset, a.grid, 0, 0, count);
    write_scenario_file(&a.out, &header, &imp.records)?;
    eprintln!(
        "{}: {} scenarios of {} ({} CR disagreements)",
        a.out.display(),
        imp.records.len(),
        imp.model,
        imp.warnings.len()
    );
    Ok(())
}

fn sample(a: Sample) -> Result<()> {
    if let Some(out) = &a.out {
        refuse_same_file(out, [a.pool.as_path()])?;
    }
    let pool = ScenarioFile::open_expecting(
        &a.pool,
        None,
        Some(a.model),
        rules(a.profile, a.file_preset),
    )?;
    let index = PoolIndex::build(&pool)?;
    let cells = index.cells();
    let mut s = Sampler::new(index, &a.cr, &a.ratio, a.seed)?;
    let fit = SamplerFit::draw(&mut s, a.count, a.out.is_some());
    let g = fit.gof;
    outln!(
        "{} draws, {} {}: chi2 = {:.2}, df = {}, p = {:.4e} against the target (after renormalisation)",
        a.count, a.cr, ratio_str(&a.ratio), g.statistic, g.df, g.p_value
    );
    let weights = a.cr.weights(cells)?;
    let nominal = weights
        .iter()
        .enumerate()
        .map(|(k, w)| w * k as f64 / f64::from(cells))
        .sum::<f64>()
        / weights.iter().sum::<f64>();
    outln!(
        "N_obst shares {:.4} / {:.4} / {:.4}; mean CR {:.4} (the distribution's own mean {:.4})",
        fit.share(1),
        fit.share(2),
        fit.share(3),
        fit.mean_cr(),
        nominal
    );
    if let Some(out) = &a.out {
        let n = jsonl::export_records(&pool, &fit.drawn, out)?;
        eprintln!("{}: {n} scenarios", out.display());
    }
    Ok(())
}

fn ratio_str(r: &ObstacleRatio) -> String {
    format!("{}/{}/{}", r.0[0], r.0[1], r.0[2])
}

fn baseline_stats(a: BaselineStats) -> Result<()> {
    set_threads(a.threads)?;
    if a.obstacles == 0 || a.obstacles > veer_core::baseline::MAX_BOX_OBSTACLES {
        bail!(
            "--obstacles must be 1..={}",
            veer_core::baseline::MAX_BOX_OBSTACLES
        );
    }
    let model_box = BoxRules::for_preset(&a.model.preset());
    let edge = a.edge.unwrap_or(model_box.edge);
    if !(edge.is_finite() && edge > 0.0) {
        bail!("--edge must be a positive number of metres");
    }
    let rules = BoxRules {
        edge,
        obstacles: a.obstacles,
        ..model_box
    };
    let start = std::time::Instant::now();
    let profile = a.profile.profile;
    let st = box_stats(a.model, profile, rules, a.grid, a.samples, a.seed)?;
    outln!(
        "baseline box, {}, profile {}, edge {} m, {} obstacles, seed {} ({:.1} s)",
        a.model,
        profile.name(),
        edge,
        a.obstacles,
        a.seed,
        start.elapsed().as_secs_f64()
    );
    out!("{}", st.table());
    if let Some(png) = a.png {
        st.render_png(&png, &format!("baseline box, {} situations", st.total()))?;
        eprintln!("wrote {}", png.display());
    }
    Ok(())
}

fn pool_build(a: PoolBuild) -> Result<()> {
    check_threads(a.threads)?;
    let opts = BuildOptions {
        grid: a.grid,
        threads: a.threads,
        progress: !a.quiet,
        profile: a.profile.profile,
        ..BuildOptions::new(a.model, a.size, a.seed)
    };
    let r =
        build_pool(&a.out, &opts).with_context(|| format!("building pool {}", a.out.display()))?;
    if r.torn_bytes > 0 {
        eprintln!("cut a torn last record ({} bytes)", r.torn_bytes);
    }
    if r.repaired > 0 {
        eprintln!(
            "rewrote {} damaged records at the end (they did not match the generator)",
            r.repaired
        );
    }
    if r.resumed_from > 0 {
        eprintln!("resumed after {} existing records", r.resumed_from);
    }
    if r.resumed_from > a.size {
        eprintln!(
            "note: the file already holds {} records, more than --size {}; left unchanged",
            r.resumed_from, a.size
        );
    }
    eprintln!(
        "{}: {} records ({} written in {:.2} s, {:.0} scenarios/s)",
        a.out.display(),
        r.total,
        r.written,
        r.seconds,
        r.rate()
    );
    Ok(())
}

fn pool_stats(a: PoolStats) -> Result<()> {
    if let Some(png) = &a.png {
        refuse_same_file(png, [a.file.as_path()])?;
    }
    let f = open_scenarios(&a.file, rules(a.profile, a.file_preset))?;
    let h = f.header();
    outln!(
        "{}: {} of model {}, profile {}, {} records, seed {}, grid {}",
        a.file.display(),
        h.kind,
        h.model,
        h.profile.name(),
        f.len(),
        h.seed,
        Value::Grid(h.grid)
    );
    let hist = CrHistogram::of(&f)?;
    out!("{}", hist.table());
    if let Some(png) = a.png {
        veer_host::scenario::stats::render_png(
            &hist,
            &png,
            &format!("{} {} ({} records)", h.model, h.kind, f.len()),
        )?;
        eprintln!("wrote {}", png.display());
    }
    Ok(())
}

fn train_cmd(a: TrainArgs) -> Result<()> {
    let resume = a.resume.is_some();
    let dir = a
        .resume
        .clone()
        .or(a.out.clone())
        .context("--out or --resume is required")?;
    let mut cfg: TrainConfig = if let Some(path) = a.config.as_ref() {
        toml::from_str(
            &std::fs::read_to_string(path)
                .with_context(|| format!("reading {}", path.display()))?,
        )
        .with_context(|| format!("{} is not a valid training config", path.display()))?
    } else if resume {
        let path = dir.join("config.toml");
        toml::from_str(
            &std::fs::read_to_string(&path)
                .with_context(|| format!("reading {}", path.display()))?,
        )?
    } else {
        TrainConfig::new(a.model.context("--model is required (or --config)")?)
    };
    if let Some(v) = a.model {
        cfg.model = v;
    }
    if let Some(v) = a.profile {
        cfg.profile = v;
    }
    if let Some(v) = a.env {
        cfg.env = v;
    }
    if let Some(v) = a.cr_dist {
        cfg.cr_dist = v;
    }
    if let Some(v) = a.obstacles {
        cfg.obstacles = v;
    }
    if let Some(v) = a.pool {
        cfg.pool = Some(v);
    }
    if let Some(v) = a.validation {
        cfg.validation = v;
    }
    if let Some(v) = a.steps {
        cfg.steps = v;
    }
    if let Some(v) = a.seed {
        cfg.seed = v;
    }
    if let Some(v) = a.validate_every {
        cfg.validate_every = v;
    }
    if let Some(v) = a.checkpoint_every {
        cfg.checkpoint_every = v;
    }
    if let Some(v) = a.qat_from {
        cfg.qat_from = Some(v);
    }
    if cfg.validation.as_os_str().is_empty() {
        bail!("--validation FILE is required (build one with `veer-train validation build`)");
    }
    if cfg.steps == 0 {
        bail!("--steps must be positive");
    }
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let flag = stop.clone();
    ctrlc::set_handler(move || {
        eprintln!("\ninterrupt: finishing the current episode and writing a checkpoint …");
        flag.store(true, std::sync::atomic::Ordering::SeqCst);
    })
    .context("installing the Ctrl-C handler")?;
    let r = train_on(
        &cfg,
        &dir,
        resume,
        &stop,
        if a.quiet { Show::Quiet } else { Show::Bar },
        a.threads,
    )?;
    match &r.last {
        Some(m) => outln!(
            "{} steps, {} episodes, {:.0} steps/s; last validation success {:.4} (N=1 {:.3}, N=2 {:.3}, N=3 {:.3})",
            r.steps, r.episodes, r.steps_per_second, m.success, m.success_n[0], m.success_n[1], m.success_n[2]
        ),
        None => outln!("{} steps, {} episodes, {:.0} steps/s; no validation yet", r.steps, r.episodes, r.steps_per_second),
    }
    if r.interrupted {
        outln!(
            "interrupted: resume with `veer-train train --resume {}`",
            dir.display()
        );
    } else {
        outln!("run directory: {}", dir.display());
    }
    Ok(())
}

fn eval_cmd(a: EvalArgs) -> Result<()> {
    let file = open_scenarios(&a.scenarios, rules(a.profile, a.file_preset))?;
    let (model, profile) = (file.header().model, a.profile.profile);
    let bytes = actor_bytes(&a.actor, model)?;
    let actor = any_actor(&bytes)?;
    let mut records = file.read_all()?;
    if let Some(n) = a.limit {
        records.truncate(n);
    }
    let scenarios = scenario_format::scenarios(&records)
        .map_err(|e| e.in_file(file.header().kind.name(), &a.scenarios))?;
    let cells = file.header().cells();
    let summary = veer_host::with_model!(model, profile, |m| veer_sim::batch::evaluate(
        &Controller::new(actor, m)?,
        &records,
        &scenarios,
        cells
    ))?;
    outln!(
        "{} scenarios of {} ({})",
        records.len(),
        a.scenarios.display(),
        model.name()
    );
    out!("{}", summary.table());
    if a.plot > 0 {
        let dir = a.plot_dir.clone().unwrap_or_else(|| {
            a.actor
                .parent()
                .map(|p| p.to_path_buf())
                .unwrap_or_default()
        });
        veer_host::output::create_dir(&dir)?;
        for (i, (r, scenario)) in records.iter().zip(&scenarios).take(a.plot).enumerate() {
            let (res, trace) = veer_host::with_model!(model, profile, |m| veer_sim::batch::trace(
                &Controller::new(actor, m)?,
                scenario,
                &SensorNoise::NONE,
                0,
                i
            ))?;
            let path = dir.join(format!("trajectory-{i:04}.png"));
            let title = format!(
                "scenario {i}: N_obst {}, CR {}/{} — {:?} at {:.1} s, min distance {:.2} m",
                r.n_obst, r.hits, cells, res.outcome, res.time, res.min_distance
            );
            veer_host::plot::trajectories(
                &path,
                &veer_host::plot::TrajectoryPlot {
                    title,
                    r_coll: file.header().preset().collision_distance(),
                    trace: &trace,
                },
            )?;
            outln!("wrote {}", path.display());
        }
    }
    Ok(())
}

fn quantize_cmd(a: QuantizeArgs) -> Result<()> {
    use veer_train::quantize;
    refuse_same_file(&a.out, [a.actor.as_path(), a.calibrate.as_path()])?;
    let file = open_scenarios(&a.calibrate, rules(a.profile, a.file_preset))?;
    let (model, profile) = (file.header().model, a.profile.profile);
    let mut actor = read_actor(&a.actor, Some(model))?;
    if actor.model.is_empty() {
        actor.model = model.name().into();
    }
    if actor.model != model.name() {
        bail!(
            "{}: the actor is for {:?}, the calibration set {} holds {} scenarios",
            a.actor.display(),
            actor.model,
            a.calibrate.display(),
            model.name()
        );
    }
    let f32_bytes = actor.to_weights_file()?;
    let f32_actor = any_actor(&f32_bytes)?;
    let mut records = file.read_all()?;
    if let Some(n) = a.limit {
        records.truncate(n);
    }
    let scenarios = scenario_format::scenarios(&records)
        .map_err(|e| e.in_file(file.header().kind.name(), &a.calibrate))?;
    let calibration = veer_host::with_model!(model, profile, |m| quantize::collect_observations(
        &m, &scenarios, &f32_actor
    ))?;
    if quantize::on_int8_grid(&actor) {
        outln!(
            "weights on their int8 grid (quantization-aware training): one scale per layer input"
        );
    }
    let q8 = quantize::quantize(&actor, &calibration)?;
    write_atomically(&a.out, |w| std::io::Write::write_all(w, &q8))?;
    let acc = quantize::accuracy(&f32_bytes, &q8, &calibration)?;
    outln!(
        "calibrated on {} observations from {} episodes of {}",
        calibration.len(),
        records.len(),
        a.calibrate.display()
    );
    outln!("wrote {} ({} bytes)", a.out.display(), q8.len());
    outln!(
        "|a_int8 - a_f32| over the calibration observations: max {:.5}, mean {:.6}",
        acc.max_abs,
        acc.mean_abs
    );
    let q8_actor = any_actor(&q8)?;
    let cells = file.header().cells();
    for (name, p) in [("f32", f32_actor), ("int8", q8_actor)] {
        let s = veer_host::with_model!(model, profile, |m| veer_sim::batch::evaluate(
            &Controller::new(p, m)?,
            &records,
            &scenarios,
            cells
        ))?;
        outln!(
            "success on {}: {name} {:.4}",
            a.calibrate.display(),
            s.overall.ratio()
        );
    }
    Ok(())
}

fn convert_cmd(a: ConvertArgs) -> Result<()> {
    refuse_same_file(&a.out, [a.input.as_path()])?;
    let mut actor = read_actor(&a.input, a.model)?;
    if let Some(m) = a.model {
        actor.model = m.name().into();
    }
    let bytes = if a.out.extension().is_some_and(|e| e == "onnx") {
        #[cfg(not(feature = "onnx"))]
        bail!("{}: {NO_ONNX}", a.out.display());
        #[cfg(feature = "onnx")]
        onnx::export(&actor)?
    } else {
        if actor.model.is_empty() {
            bail!("an ONNX actor carries no model name: give --model");
        }
        actor.to_weights_file()?
    };
    write_atomically(&a.out, |w| std::io::Write::write_all(w, &bytes))?;
    outln!(
        "wrote {} ({} bytes, widths {:?})",
        a.out.display(),
        bytes.len(),
        actor.widths
    );
    Ok(())
}

fn bench_cmd(a: BenchArgs) -> Result<()> {
    // Figures carry across machines only as ratios: name the machine next to them.
    let cpu = veer_train::bench::cpu_model();
    let load = || {
        std::fs::read_to_string("/proc/loadavg")
            .ok()
            .and_then(|l| l.split_whitespace().next().map(str::to_string))
            .unwrap_or_else(|| "?".into())
    };
    outln!("CPU: {cpu}; load average {} at start", load());
    let hp = veer_train::td3::Hyperparameters::default();
    let r = veer_train::bench::bench_steps_per_second(a.steps, hp.clone(), a.seed, a.threads)?;
    outln!(
        "{} env steps ({} updates, {} episodes) on {} thread(s) in {:.2} s: {:.0} env steps/s with one update per step; update {:.1} µs",
        r.steps,
        r.updates,
        r.episodes,
        a.threads,
        r.seconds,
        r.steps_per_second(),
        r.update_micros()
    );
    let obs = veer_core::observation::Observation::len_for(
        &veer_core::dynamics::PointMass::default().preset,
    );
    let update_rate = veer_train::bench::update_macs(obs, &hp) / r.update_micros() / 1e3;
    match veer_train::bench::kernel_rates() {
        Some(k) => {
            let share = |x: f64| 100.0 * x / k.peak;
            outln!(
                "FMA peak of this core {:.1} GMAC/s (register-only burst); GEMM 128x128x32, hot: forward {:.1} ({:.0} %), input gradient {:.1} ({:.0} %), weight gradient {:.1} ({:.0} %); the whole update {:.1} GMAC/s ({:.0} % of peak{})",
                k.peak,
                k.forward,
                share(k.forward),
                k.input_grad,
                share(k.input_grad),
                k.weight_grad,
                share(k.weight_grad),
                update_rate,
                share(update_rate),
                if a.threads > 1 { " of one core" } else { "" }
            );
            outln!(
                "FMA peak of two threads at once {:.1} GMAC/s = {:.2}x one thread: the ceiling of a two-thread speed-up of FMA-bound work on this machine",
                k.peak_two_threads,
                k.peak_two_threads / k.peak
            );
        }
        None => {
            outln!("the whole update {update_rate:.1} GMAC/s (no AVX2+FMA: no peak to compare)")
        }
    }
    outln!("load average {} at end", load());
    Ok(())
}

fn curves_cmd(a: CurvesArgs) -> Result<()> {
    let mut curves = Vec::new();
    for run in &a.runs {
        let (label, dir) = match run.split_once('=') {
            Some((l, d)) => (l.to_string(), PathBuf::from(d)),
            None => (run.clone(), PathBuf::from(run)),
        };
        let path = dir.join("metrics.csv");
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("reading {}", path.display()))?;
        let mut points = Vec::new();
        for (i, line) in text.lines().enumerate().skip(1) {
            let mut cols = line.split(',');
            let step: u64 = cols
                .next()
                .unwrap_or("")
                .parse()
                .with_context(|| format!("{}:{}: bad step", path.display(), i + 1))?;
            let _episodes = cols.next();
            let success: f64 = cols
                .next()
                .unwrap_or("")
                .parse()
                .with_context(|| format!("{}:{}: bad success", path.display(), i + 1))?;
            points.push((step, success));
        }
        curves.push((label, points));
    }
    veer_host::plot::learning_curves(&a.out, &curves)?;
    outln!("wrote {}", a.out.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    fn check(cmd: &clap::Command, path: &str) {
        let path = format!("{path} {}", cmd.get_name());
        if cmd.get_name() != "veer-train" {
            assert!(cmd.get_about().is_some(), "{path}: subcommand without help");
        }
        for arg in cmd.get_arguments() {
            let id = arg.get_id().as_str();
            if id == "help" || id == "version" {
                continue;
            }
            assert!(arg.get_help().is_some(), "{path}: --{id} has no help");
        }
        for sub in cmd.get_subcommands() {
            check(sub, &path);
        }
    }

    #[test]
    fn every_subcommand_and_flag_has_help() {
        Cli::command().debug_assert();
        check(&Cli::command(), "");
    }

    #[test]
    fn grid_parses() {
        assert_eq!(parse_grid("11x11").unwrap(), Grid::default());
        assert_eq!(parse_grid("3X5").unwrap().cells(), 15);
        assert!(parse_grid("0x3").is_err());
        assert!(parse_grid("11").is_err());
        assert!(parse_grid("300x300").is_err());
    }
}
