//! `veer-train pool`, `validation`, `scenarios` and `baseline-stats`: building, reading,
//! converting and sampling scenario files, and the random box's CR statistics.

use super::args::{check_threads, parse_grid, set_threads};
use crate::baseline::box_stats;
use crate::gof::SamplerFit;
use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};
use std::path::{Path, PathBuf};
use veer_core::baseline::BoxRules;
use veer_core::risk::Grid;
use veer_host::cli::{ProfileArg, ReadArgs};
use veer_host::model::ModelKind;
use veer_host::output::refuse_same_file;
use veer_host::scenario::format::{self as scenario_format, FileKind, Header, ReadRules, Value};
use veer_host::scenario::jsonl;
use veer_host::scenario::pool::{build_pool, write_scenario_file, BuildOptions, ScenarioFile};
use veer_host::scenario::sampler::{CrDistribution, ObstacleRatio, PoolIndex, Sampler};
use veer_host::scenario::stats::CrHistogram;
use veer_host::scenario::validation;
use veer_host::{out, outln};

#[derive(Subcommand, Debug)]
pub enum ValidationCmd {
    /// Build a validation file, from a pool or from scenarios generated on the fly.
    Build(ValidationBuild),
}

#[derive(Args, Debug)]
pub struct ValidationBuild {
    #[command(flatten)]
    read: ReadArgs,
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
pub enum ScenariosCmd {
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
pub struct Upgrade {
    #[command(flatten)]
    read: ReadArgs,
    /// A pool or validation file of any supported format version.
    file: PathBuf,
    /// Output scenario file (written atomically; not the input).
    #[arg(long)]
    out: PathBuf,
}

#[derive(Args, Debug)]
pub struct Export {
    #[command(flatten)]
    read: ReadArgs,
    /// A pool or validation file.
    file: PathBuf,
    /// Output JSONL file.
    #[arg(long)]
    out: PathBuf,
}

#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum KindArg {
    /// A fixed list (validation set).
    Validation,
    /// A pool to sample from (never resumable by `pool build`).
    Pool,
}

#[derive(Args, Debug)]
pub struct Import {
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
pub struct Sample {
    #[command(flatten)]
    read: ReadArgs,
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
pub struct BaselineStats {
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
pub enum PoolCmd {
    /// Generate (or resume) a pool file: record i is a pure function of (seed, i).
    Build(PoolBuild),
    /// CR histogram per number of obstacles of a pool or validation file.
    Stats(PoolStats),
}

#[derive(Args, Debug)]
pub struct PoolBuild {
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
pub struct PoolStats {
    #[command(flatten)]
    read: ReadArgs,
    /// A pool or validation file.
    file: PathBuf,
    /// Also write a PNG histogram (stacked by N_obst) here.
    #[arg(long)]
    png: Option<PathBuf>,
}

pub(super) fn validation_build(a: ValidationBuild) -> Result<()> {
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
            let pool = ScenarioFile::open_expecting(path, None, Some(a.model), a.read.rules())?;
            let grid = pool.header().grid;
            (validation::from_pool(&pool, a.size, a.seed)?, grid)
        }
        None => {
            let (records, candidates) = validation::generated_counted(
                a.model,
                a.read.profile(),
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
    validation::write(&a.out, a.model, a.read.profile(), grid, a.seed, &records)?;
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
fn open_scenarios(path: &Path, rules: ReadRules) -> Result<ScenarioFile> {
    Ok(ScenarioFile::open_expecting(path, None, None, rules)?)
}

pub(super) fn export(a: Export) -> Result<()> {
    refuse_same_file(&a.out, [a.file.as_path()])?;
    let f = open_scenarios(&a.file, a.read.rules())?;
    let n = jsonl::export(&f, &a.out)?;
    eprintln!("{}: {n} scenarios", a.out.display());
    Ok(())
}

pub(super) fn upgrade(a: Upgrade) -> Result<()> {
    refuse_same_file(&a.out, [a.file.as_path()])?;
    let f = open_scenarios(&a.file, a.read.rules())?;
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

pub(super) fn import(a: Import) -> Result<()> {
    refuse_same_file(&a.out, [a.file.as_path()])?;
    let profile = a.profile.profile;
    // Scenarios whose stored CR is not veer's: the authors' layout counts them in its agreement,
    // JSON Lines warns once per scenario.
    let (imp, disagreements) = if a.file.is_dir() {
        let model = a
            .model
            .context("an authors-layout directory needs --model (its files name none)")?;
        let imp = veer_host::scenario::authors::import(&a.file, model, a.grid, profile)?;
        outln!("{} (profile {})", imp.agreement.summary(), profile.name());
        let disagreements = imp.agreement.scenarios - imp.agreement.exact;
        let imported = jsonl::Imported {
            model,
            records: imp.records,
            warnings: Vec::new(),
        };
        (imported, disagreements)
    } else {
        let imp = jsonl::import(&a.file, a.grid, a.model, profile)?;
        let n = imp.warnings.len();
        (imp, n)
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
        disagreements
    );
    Ok(())
}

pub(super) fn sample(a: Sample) -> Result<()> {
    if let Some(out) = &a.out {
        refuse_same_file(out, [a.pool.as_path()])?;
    }
    let pool = ScenarioFile::open_expecting(&a.pool, None, Some(a.model), a.read.rules())?;
    let index = PoolIndex::build(&pool)?;
    let cells = index.cells();
    let mut s = Sampler::new(index, &a.cr, &a.ratio, a.seed)?;
    let fit = SamplerFit::draw(&mut s, a.count, a.out.is_some());
    let g = fit.gof;
    if g.tested() {
        outln!(
            "{} draws, {} {}: chi2 = {:.2}, df = {}, p = {:.4e} against the target (after renormalisation)",
            a.count, a.cr, ratio_str(&a.ratio), g.statistic, g.df, g.p_value
        );
    } else {
        outln!(
            "{} draws, {} {}: too few draws for a chi-square test against the target (every cell expects fewer than 5; draw more with --count)",
            a.count, a.cr, ratio_str(&a.ratio)
        );
    }
    let nominal = a.cr.mean_cr(cells)?;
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

pub(super) fn baseline_stats(a: BaselineStats) -> Result<()> {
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

pub(super) fn pool_build(a: PoolBuild) -> Result<()> {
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
            "rewrote {} damaged records (a bad checksum, or at the end not the generator's)",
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

pub(super) fn pool_stats(a: PoolStats) -> Result<()> {
    if let Some(png) = &a.png {
        refuse_same_file(png, [a.file.as_path()])?;
    }
    let f = open_scenarios(&a.file, a.read.rules())?;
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
