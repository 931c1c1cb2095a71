//! `veer-train train`: the training loop around [`crate::td3`].
//!
//! One environment step per control period, one TD3 update per step (after warm-up), validation
//! on the model's fixed validation set every `validate_every` steps, `metrics.csv` and a learning
//! curve PNG in the run directory, checkpoints written atomically (temp file + rename).
//!
//! # Determinism and resume
//! Episode e draws its scenario from ChaCha8 stream e of the run's seed (the pool sampler and the
//! baseline box are index-based), and TD3 carries its own RNG, so the whole run is a function of
//! the config. Checkpoints are taken at episode boundaries (every `checkpoint_every` steps, at
//! Ctrl-C and at the end), where the environment's state is just the episode counter: resuming
//! from one continues bit-identically (tested). A run stopped by its step budget mid-episode
//! resumes with that episode started afresh.
//!
//! # Run directory
//! `config.toml` (the exact config and veer version), `metrics.csv`, `learning_curve.png`,
//! `checkpoint.bin` (TD3 state + loop counters + metrics), `actor.veer` (weights file of the
//! latest actor) and, at the end, `actor.onnx` (feature `onnx`).

#[cfg(feature = "onnx")]
use crate::export::onnx;
use crate::export::ActorParams;
use crate::td3::{Hyperparameters, Td3};
use anyhow::{bail, ensure, Context, Result};
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;
use veer_core::baseline::{BoxEpisode, BoxRules};
use veer_core::controller::Controller;
use veer_core::dynamics::Dynamics;
use veer_core::episode::Episode;
use veer_core::preset::RiskProfile;
use veer_core::state::Action;
use veer_host::eval::CR_BINS;
use veer_host::model::ModelKind;
use veer_host::scenario::pool::{write_atomically, ScenarioFile};
use veer_host::scenario::sampler::{CrDistribution, ObstacleRatio, PoolIndex, Sampler};
use veer_host::scenario::validation::ValidationSet;

/// Which training environment.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum EnvKind {
    /// The paper's method: short scenarios drawn from a pool by CR distribution × obstacle ratio.
    Scenarios,
    /// The random baseline box (SPEC §7).
    Baseline,
}

/// Everything a run depends on; `config.toml` in the run directory holds exactly this.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    /// Dynamics model.
    pub model: ModelKind,
    /// Risk profile (SPEC §4–6: collision distance, CR, placement) of the episodes, the pool and
    /// the validation set. Absent in configs written before profiles existed, which all ran
    /// under `paper-text`.
    #[serde(with = "veer_host::model::profile_name", default = "paper_text")]
    pub profile: RiskProfile,
    /// Training environment.
    pub env: EnvKind,
    /// CR distribution (`mu1-s0.2`, `uniform`, `bin0.6-0.8`, …; scenarios env only).
    pub cr_dist: String,
    /// Obstacle ratio (`1/2/4`, `1/1/1`, `4/2/1` or `a/b/c`; scenarios env only).
    pub obstacles: String,
    /// Scenario pool (scenarios env only).
    pub pool: Option<PathBuf>,
    /// The model's validation set.
    pub validation: PathBuf,
    /// Environment steps (control periods) to train.
    pub steps: u64,
    /// Seed of the run (TD3 and the environment).
    pub seed: u64,
    /// Validate every this many steps (SPEC §8: 2·10⁴).
    pub validate_every: u64,
    /// Checkpoint at the first episode boundary after every this many steps.
    pub checkpoint_every: u64,
    /// Quantization-aware training from this environment step on (veer's addition, off by
    /// default): the actor then acts, learns and is exported on its int8 weight grid
    /// ([`Td3::set_quantization_aware`]), so `veer-train quantize` reproduces it to the int16
    /// activations' rounding. May be set or moved when resuming, to any step not yet trained.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub qat_from: Option<u64>,
    /// TD3's hyperparameters (paper Table hyperparams and SPEC §8).
    pub td3: Hyperparameters,
}

fn paper_text() -> RiskProfile {
    RiskProfile::PaperText
}

impl TrainConfig {
    /// The defaults of `veer-train train` for `model`: the paper's method (mu1-s0.2, 1/2/4),
    /// validation every 2·10⁴ steps (SPEC §8), a checkpoint every 5·10⁴; no pool, no validation
    /// set and no step budget yet (the caller must set them).
    pub fn new(model: ModelKind) -> Self {
        TrainConfig {
            model,
            profile: RiskProfile::default(),
            env: EnvKind::Scenarios,
            cr_dist: "mu1-s0.2".into(),
            obstacles: "1/2/4".into(),
            pool: None,
            validation: PathBuf::new(),
            steps: 0,
            seed: 0,
            validate_every: 20_000,
            checkpoint_every: 50_000,
            qat_from: None,
            td3: Hyperparameters::default(),
        }
    }
}

/// How a training run shows its progress.
#[derive(Debug, Clone, Copy)]
pub enum Show<'a> {
    /// A progress bar on stderr.
    Bar,
    /// Nothing.
    Quiet,
    /// The step count, stored every 1000 steps (a study's progress view over many runs).
    Steps(&'a std::sync::atomic::AtomicU64),
}

/// One line of `metrics.csv`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MetricsRow {
    /// Environment steps so far.
    pub step: u64,
    /// Episodes finished so far.
    pub episodes: u64,
    /// Validation success ratio, all scenarios.
    #[serde(with = "nan_as_null")]
    pub success: f64,
    /// Per N_obst (NaN for an N the validation set leaves empty).
    #[serde(with = "nan_as_null")]
    pub success_n: [f64; 3],
    /// Per CR bin (NaN for a bin the validation set leaves empty).
    #[serde(with = "nan_as_null")]
    pub success_cr: [f64; 5],
    /// Mean critic loss since the last row (NaN before the first update).
    #[serde(with = "nan_as_null")]
    pub critic_loss: f64,
    /// Mean actor loss since the last row (NaN before the first actor update).
    #[serde(with = "nan_as_null")]
    pub actor_loss: f64,
}

/// JSON has no NaN: serde_json writes it as `null`, which must read back as NaN, or a run
/// validated before its first update (losses NaN), or whose validation set leaves a CR bin
/// empty, could not resume from its checkpoint.
mod nan_as_null {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    /// Floats and arrays of floats, each NaN as `null`.
    pub trait Nullable: Sized {
        /// The form on disk.
        type Repr: Serialize + for<'de> Deserialize<'de>;
        fn to_repr(&self) -> Self::Repr;
        fn from_repr(r: Self::Repr) -> Self;
    }

    fn opt(x: f64) -> Option<f64> {
        (!x.is_nan()).then_some(x)
    }

    impl Nullable for f64 {
        type Repr = Option<f64>;
        fn to_repr(&self) -> Option<f64> {
            opt(*self)
        }
        fn from_repr(r: Option<f64>) -> f64 {
            r.unwrap_or(f64::NAN)
        }
    }

    macro_rules! arrays {
        ($($n:literal)*) => {$(
            impl Nullable for [f64; $n] {
                type Repr = [Option<f64>; $n];
                fn to_repr(&self) -> Self::Repr {
                    self.map(opt)
                }
                fn from_repr(r: Self::Repr) -> Self {
                    r.map(|x| x.unwrap_or(f64::NAN))
                }
            }
        )*};
    }
    arrays!(2 3 5);

    pub fn serialize<T: Nullable, S: Serializer>(v: &T, s: S) -> Result<S::Ok, S::Error> {
        v.to_repr().serialize(s)
    }

    pub fn deserialize<'de, T: Nullable, D: Deserializer<'de>>(d: D) -> Result<T, D::Error> {
        Ok(T::from_repr(T::Repr::deserialize(d)?))
    }
}

impl MetricsRow {
    fn header() -> String {
        let mut h = "step,episodes,success,success_n1,success_n2,success_n3".to_string();
        for b in CR_BINS {
            h += &format!(",success_cr{b}");
        }
        h + ",critic_loss,actor_loss"
    }

    fn csv(&self) -> String {
        let mut s = format!("{},{},{:.6}", self.step, self.episodes, self.success);
        for v in self.success_n.iter().chain(&self.success_cr) {
            s += &format!(",{v:.6}");
        }
        s + &format!(",{:.6e},{:.6e}", self.critic_loss, self.actor_loss)
    }
}

/// Loop state besides TD3's, saved in the checkpoint.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
struct Progress {
    step: u64,
    episodes: u64,
    metrics: Vec<MetricsRow>,
    /// Loss sums (critic, actor) since the last validation.
    #[serde(with = "nan_as_null")]
    loss_sum: [f64; 2],
    loss_count: (u64, u64),
}

/// What a checkpoint holds besides TD3's state: the configuration it was trained under, so that
/// a resume is held to it whatever `config.toml` now says, and the loop state.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct RunState {
    config: TrainConfig,
    progress: Progress,
}

/// Version 2: magic, the length of the JSON [`RunState`], the JSON, TD3's checkpoint, and a
/// CRC-32 of everything before it (so an edited step count or seed is caught, not trusted).
const CHECKPOINT_MAGIC: &[u8; 8] = b"VEERRUN2";
/// Version 1 (no config, no CRC over the loop state): still resumed, with the checks it allows.
const CHECKPOINT_MAGIC_V1: &[u8; 8] = b"VEERRUN1";

/// Writes `bytes` to `path` atomically (temp file + rename).
fn write_file(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomically(path, |w| w.write_all(bytes))
        .with_context(|| format!("writing {}", path.display()))
}

fn save_checkpoint(dir: &Path, cfg: &TrainConfig, td3: &Td3, progress: &Progress) -> Result<()> {
    let mut bytes = CHECKPOINT_MAGIC.to_vec();
    let state = RunState {
        config: cfg.clone(),
        progress: progress.clone(),
    };
    let p = serde_json::to_vec(&state)?;
    bytes.extend_from_slice(&(p.len() as u64).to_le_bytes());
    bytes.extend_from_slice(&p);
    td3.save(&mut bytes)?;
    let crc = crc32fast::hash(&bytes);
    bytes.extend_from_slice(&crc.to_le_bytes());
    write_file(&dir.join("checkpoint.bin"), &bytes)
}

/// The checkpoint of `dir`: TD3, the loop state and (version 2) the configuration it was trained
/// under.
fn load_checkpoint(dir: &Path) -> Result<(Td3, Progress, Option<TrainConfig>)> {
    let path = dir.join("checkpoint.bin");
    let bytes = std::fs::read(&path).with_context(|| format!("reading {}", path.display()))?;
    let name = path.display();
    let v1 = bytes.get(..8) == Some(&CHECKPOINT_MAGIC_V1[..]);
    ensure!(
        v1 || bytes.get(..8) == Some(&CHECKPOINT_MAGIC[..]),
        "{name} is not a veer run checkpoint (magic {:?}, expected {:?})",
        String::from_utf8_lossy(bytes.get(..8).unwrap_or(&bytes)),
        String::from_utf8_lossy(CHECKPOINT_MAGIC)
    );
    let body = if v1 {
        &bytes[..]
    } else {
        ensure!(
            bytes.len() >= 20,
            "{name}: truncated ({} bytes)",
            bytes.len()
        );
        let (body, crc) = bytes.split_at(bytes.len() - 4);
        let stored = u32::from_le_bytes(crc.try_into()?);
        ensure!(
            stored == crc32fast::hash(body),
            "{name}: checksum mismatch: the file is damaged or was edited (a checkpoint is only ever written whole by veer-train)"
        );
        body
    };
    let len = u64::from_le_bytes(
        body.get(8..16)
            .with_context(|| format!("{name}: truncated"))?
            .try_into()?,
    );
    let end = usize::try_from(len)
        .ok()
        .and_then(|l| l.checked_add(16))
        .filter(|&e| e <= body.len())
        .with_context(|| format!("{name}: truncated (loop state of {len} bytes)"))?;
    let p = &body[16..end];
    let (progress, config) = if v1 {
        let progress: Progress =
            serde_json::from_slice(p).with_context(|| format!("{name}: bad loop state"))?;
        (progress, None)
    } else {
        let state: RunState =
            serde_json::from_slice(p).with_context(|| format!("{name}: bad loop state"))?;
        (state.progress, Some(state.config))
    };
    let td3 =
        Td3::from_checkpoint(&body[end..]).with_context(|| format!("{name}: bad TD3 state"))?;
    Ok((td3, progress, config))
}

/// The first key (dotted, e.g. `td3.hidden_neurons`) whose value differs between two configs, with
/// both values, or `None` if they are equal.
fn config_difference(a: &TrainConfig, b: &TrainConfig) -> Option<(String, String, String)> {
    fn walk(prefix: &str, a: &toml::Table, b: &toml::Table) -> Option<(String, String, String)> {
        let keys: std::collections::BTreeSet<&String> = a.keys().chain(b.keys()).collect();
        for k in keys {
            let key = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            match (a.get(k), b.get(k)) {
                (Some(toml::Value::Table(x)), Some(toml::Value::Table(y))) => {
                    if let Some(d) = walk(&key, x, y) {
                        return Some(d);
                    }
                }
                (x, y) if x != y => {
                    let show =
                        |v: Option<&toml::Value>| v.map_or("(absent)".into(), |v| v.to_string());
                    return Some((key, show(x), show(y)));
                }
                _ => {}
            }
        }
        None
    }
    let table = |c: &TrainConfig| toml::Table::try_from(c).unwrap_or_default();
    walk("", &table(a), &table(b))
}

/// What the environment returns per control step.
struct EnvStep {
    obs: Vec<f32>,
    reward: f32,
    terminal: bool,
    done: bool,
}

/// The two training environments, over one model. One exists per run, so the size difference
/// of the variants costs nothing.
#[allow(clippy::large_enum_variant)]
enum Env<D: Dynamics + Clone> {
    Scenarios {
        model: D,
        pool: ScenarioFile,
        sampler: Sampler,
        seed: u64,
        episode: Option<Episode<D>>,
    },
    Baseline {
        model: D,
        sampler: crate::baseline::BoxSampler,
        episode: Option<BoxEpisode<D>>,
    },
}

impl<D: Dynamics + Clone> Env<D> {
    /// Starts episode `e` and returns its first observation.
    fn reset(&mut self, e: u64) -> Result<Vec<f32>> {
        match self {
            Env::Scenarios {
                model,
                pool,
                sampler,
                seed,
                episode,
            } => {
                let (i, _, _) = sampler.draw_at(*seed, e);
                let scenario = pool
                    .record(i)?
                    .scenario()
                    .with_context(|| format!("pool record {i}"))?;
                let ep = Episode::new(model.clone(), &scenario);
                let obs = ep.observation()?;
                *episode = Some(ep);
                Ok(obs.as_slice().to_vec())
            }
            Env::Baseline {
                model,
                sampler,
                episode,
            } => {
                let ep = sampler.episode(model.clone(), e)?;
                let obs = ep.observation()?;
                *episode = Some(ep);
                Ok(obs.as_slice().to_vec())
            }
        }
    }

    fn step(&mut self, a: [f32; 2]) -> Result<EnvStep> {
        let action = Action::new(a[0], a[1])?;
        match self {
            Env::Scenarios { episode, .. } => {
                let ep = episode.as_mut().context("step before reset")?;
                let t = ep.step(action)?;
                Ok(EnvStep {
                    obs: t.observation.as_slice().to_vec(),
                    reward: t.reward,
                    terminal: t.outcome.is_some_and(|o| o.is_terminal()),
                    done: t.outcome.is_some(),
                })
            }
            Env::Baseline { episode, .. } => {
                let ep = episode.as_mut().context("step before reset")?;
                let t = ep.step(action)?;
                Ok(EnvStep {
                    obs: t.observation.as_slice().to_vec(),
                    reward: t.reward,
                    terminal: false,
                    done: t.truncated,
                })
            }
        }
    }
}

/// Outcome of [`train`].
#[derive(Debug)]
pub struct TrainReport {
    /// Steps done.
    pub steps: u64,
    /// Episodes done.
    pub episodes: u64,
    /// Whether the run stopped early on request (Ctrl-C).
    pub interrupted: bool,
    /// The last validation.
    pub last: Option<MetricsRow>,
    /// Environment steps per second of this invocation (including validation).
    pub steps_per_second: f64,
}

/// Trains per `cfg` in `dir`; with `resume`, continues from `dir/checkpoint.bin`. Stops at an
/// episode boundary with a checkpoint when `stop` becomes true. The updates run on one thread;
/// [`train_on`] chooses.
pub fn train(
    cfg: &TrainConfig,
    dir: &Path,
    resume: bool,
    stop: &AtomicBool,
    progress: Show<'_>,
) -> Result<TrainReport> {
    train_on(cfg, dir, resume, stop, progress, 1)
}

/// [`train`] with the updates on `threads` threads (1 or 2, [`Td3::set_threads`]): the same
/// bits either way, so a run may be resumed with another count.
pub fn train_on(
    cfg: &TrainConfig,
    dir: &Path,
    resume: bool,
    stop: &AtomicBool,
    progress: Show<'_>,
    threads: usize,
) -> Result<TrainReport> {
    ensure!(
        cfg.validate_every > 0 && cfg.checkpoint_every > 0,
        "validate_every and checkpoint_every must be positive"
    );
    cfg.td3.validate()?;
    veer_host::with_model!(cfg.model, cfg.profile, |m| run(
        m, cfg, dir, resume, stop, progress, threads
    ))
}

fn run<D: Dynamics + Clone + Sync>(
    model: D,
    cfg: &TrainConfig,
    dir: &Path,
    resume: bool,
    stop: &AtomicBool,
    show: Show<'_>,
    threads: usize,
) -> Result<TrainReport> {
    let config_path = dir.join("config.toml");
    let config_text = format!(
        "# veer-train {} — the exact configuration of this run\n{}",
        env!("CARGO_PKG_VERSION"),
        toml::to_string(cfg)?
    );
    if let Some(q) = cfg.qat_from.filter(|&q| q >= cfg.steps) {
        bail!(
            "--qat-from {q} is not below --steps {}: quantization-aware training would never start",
            cfg.steps
        );
    }
    if cfg.env == EnvKind::Baseline {
        if let Some(pool) = &cfg.pool {
            bail!(
                "--pool {} is for --env scenarios: the baseline environment draws its own scenarios in the box",
                pool.display()
            );
        }
    }
    // Resuming: the checkpoint's own configuration (version 2) is the truth; the one in force
    // (config.toml and the flags) must equal it but for the step budget and --qat-from.
    let mut resumed = None;
    if resume {
        let text = std::fs::read_to_string(&config_path)
            .with_context(|| format!("reading {}", config_path.display()))?;
        let saved: TrainConfig = toml::from_str(&text)
            .with_context(|| format!("{}: not a valid run configuration", config_path.display()))?;
        let (td3, progress, trained) = load_checkpoint(dir)?;
        let trained = trained.unwrap_or(saved);
        let mut want = trained.clone();
        want.steps = cfg.steps;
        want.qat_from = cfg.qat_from;
        if let Some((key, here, there)) = config_difference(cfg, &want) {
            bail!(
                "the run in {} was trained with {key} = {there}, but {here} is in force ({} or the flags): resume with the configuration it was trained under (only --steps may grow, --qat-from may move)",
                dir.display(),
                config_path.display()
            );
        }
        ensure!(
            *td3.hyperparameters() == cfg.td3,
            "{}: the TD3 state was trained with other hyperparameters than [td3] of {}",
            dir.join("checkpoint.bin").display(),
            config_path.display()
        );
        resumed = Some((td3, progress, trained.qat_from));
    } else if dir.join("checkpoint.bin").exists() {
        bail!(
            "{} already holds a run; use --resume to continue it or choose another --out",
            dir.display()
        );
    }
    let saved_qat_from = resumed.as_ref().map(|r| r.2);

    let validation = ValidationSet::load(&cfg.validation, cfg.model, cfg.profile)?;
    // The environment's streams come from a seed of their own, so that they never coincide with
    // TD3's (seeded with the run seed itself).
    let env_seed = cfg.seed ^ 0x9E37_79B9_7F4A_7C15;
    let cells = validation.header().cells();
    let mut env = match cfg.env {
        EnvKind::Scenarios => {
            let pool_path = cfg
                .pool
                .as_ref()
                .context("the scenarios environment needs --pool")?;
            let pool = ScenarioFile::open_expecting(pool_path, None, Some(cfg.model), cfg.profile)
                .map_err(|e| e.in_file("pool", pool_path))?;
            let cr = CrDistribution::parse(&cfg.cr_dist)?;
            let ratio = ObstacleRatio::parse(&cfg.obstacles)?;
            let sampler = Sampler::new(PoolIndex::build(&pool)?, &cr, &ratio, env_seed)?;
            Env::Scenarios {
                model: model.clone(),
                pool,
                sampler,
                seed: env_seed,
                episode: None,
            }
        }
        EnvKind::Baseline => Env::Baseline {
            model: model.clone(),
            sampler: crate::baseline::BoxSampler::new(
                *model.preset(),
                BoxRules::for_preset(model.preset()),
                env_seed,
            ),
            episode: None,
        },
    };
    let obs_dim = veer_core::observation::Observation::len_for(model.preset());
    let (mut td3, mut p) = match resumed {
        Some((td3, p, _)) => (td3, p),
        None => (
            Td3::new(obs_dim, cfg.td3.clone(), cfg.seed)?,
            Progress::default(),
        ),
    };
    ensure!(
        td3.obs_dim() == obs_dim,
        "checkpoint has observation size {}, the model {obs_dim}",
        td3.obs_dim()
    );
    td3.set_threads(threads)?;
    // Moving the start of quantization-aware training must not rewrite steps already trained.
    if let Some(old) = saved_qat_from.filter(|&old| old != cfg.qat_from) {
        let trained = |s: Option<u64>| s.is_some_and(|s| s < p.step);
        ensure!(
            !trained(old) && !trained(cfg.qat_from),
            "--qat-from can only move within steps not yet trained (the checkpoint is at step {})",
            p.step
        );
    }

    // Only now, with every input checked, does the run directory get its files: a run that
    // fails to start leaves nothing behind.
    veer_host::output::create_dir(dir)?;
    write_file(&config_path, config_text.as_bytes())?;

    let bar = if matches!(show, Show::Bar) {
        let b = indicatif::ProgressBar::new(cfg.steps);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{elapsed_precise} [{bar:30}] {pos}/{len} steps {per_sec} · {msg}",
            )?
            .progress_chars("=> "),
        );
        b.set_position(p.step);
        b
    } else {
        indicatif::ProgressBar::hidden()
    };
    let start = Instant::now();
    let start_step = p.step;
    let mut next_checkpoint = (p.step / cfg.checkpoint_every + 1) * cfg.checkpoint_every;
    let mut interrupted = false;
    'episodes: while p.step < cfg.steps {
        let mut obs = env.reset(p.episodes)?;
        loop {
            td3.set_quantization_aware(cfg.qat_from.is_some_and(|s| p.step >= s));
            let a = td3.explore(&obs);
            let st = env.step(a)?;
            td3.store(&obs, a, st.reward, &st.obs, st.terminal);
            // One update per step after the warm-up (SPEC §8), as in Fujimoto's code.
            if td3.warmed_up() {
                for _ in 0..cfg.td3.updates_per_step {
                    if let Some(l) = td3.update() {
                        p.loss_sum[0] += f64::from(l.critic);
                        p.loss_count.0 += 1;
                        if let Some(actor) = l.actor {
                            p.loss_sum[1] += f64::from(actor);
                            p.loss_count.1 += 1;
                        }
                    }
                }
            }
            p.step += 1;
            if p.step % 1000 == 0 {
                bar.set_position(p.step);
                if let Show::Steps(count) = show {
                    count.store(p.step, Ordering::Relaxed);
                }
            }
            if p.step % cfg.validate_every == 0 {
                let row = validate(&model, &td3, &validation, cells, &p)?;
                bar.set_message(format!(
                    "episodes {} · validation success {:.3}",
                    p.episodes, row.success
                ));
                p.metrics.push(row);
                p.loss_sum = [0.0; 2];
                p.loss_count = (0, 0);
                write_outputs(dir, cfg, &td3, &p)?;
            }
            if st.done {
                p.episodes += 1;
                break;
            }
            if p.step >= cfg.steps {
                break 'episodes;
            }
            obs = st.obs;
        }
        if stop.load(Ordering::SeqCst) {
            interrupted = true;
            save_checkpoint(dir, cfg, &td3, &p)?;
            break;
        }
        if p.step >= next_checkpoint {
            save_checkpoint(dir, cfg, &td3, &p)?;
            next_checkpoint = (p.step / cfg.checkpoint_every + 1) * cfg.checkpoint_every;
        }
    }
    if !interrupted {
        save_checkpoint(dir, cfg, &td3, &p)?;
        write_outputs(dir, cfg, &td3, &p)?;
        // Built without ONNX (`--no-default-features`): the weights file alone.
        #[cfg(feature = "onnx")]
        write_file(
            &dir.join("actor.onnx"),
            &onnx::export(&actor_params(cfg, &td3))?,
        )?;
    }
    bar.finish_and_clear();
    let secs = start.elapsed().as_secs_f64();
    Ok(TrainReport {
        steps: p.step,
        episodes: p.episodes,
        interrupted,
        last: p.metrics.last().cloned(),
        steps_per_second: (p.step - start_step) as f64 / secs.max(1e-9),
    })
}

fn actor_params(cfg: &TrainConfig, td3: &Td3) -> ActorParams {
    ActorParams {
        model: cfg.model.name().to_string(),
        widths: td3.actor_widths(),
        params: td3.actor_params(),
    }
}

fn validate<D: Dynamics + Clone + Sync>(
    model: &D,
    td3: &Td3,
    validation: &ValidationSet,
    cells: u32,
    p: &Progress,
) -> Result<MetricsRow> {
    let controller = Controller::new(td3, model.clone())?;
    let s = veer_sim::batch::evaluate(
        &controller,
        validation.records(),
        validation.scenarios(),
        cells,
    )?;
    let mean = |sum: f64, n: u64| if n == 0 { f64::NAN } else { sum / n as f64 };
    Ok(MetricsRow {
        step: p.step,
        episodes: p.episodes,
        success: s.overall.ratio(),
        success_n: [s.per_n[0].ratio(), s.per_n[1].ratio(), s.per_n[2].ratio()],
        success_cr: std::array::from_fn(|b| s.per_bin[b].ratio()),
        critic_loss: mean(p.loss_sum[0], p.loss_count.0),
        actor_loss: mean(p.loss_sum[1], p.loss_count.1),
    })
}

/// metrics.csv, the learning curve and the latest actor, each written atomically.
fn write_outputs(dir: &Path, cfg: &TrainConfig, td3: &Td3, p: &Progress) -> Result<()> {
    let mut csv = MetricsRow::header() + "\n";
    for r in &p.metrics {
        csv += &(r.csv() + "\n");
    }
    write_file(&dir.join("metrics.csv"), csv.as_bytes())?;
    if !p.metrics.is_empty() {
        let label = match cfg.env {
            EnvKind::Scenarios => format!("{} {} {}", cfg.model.name(), cfg.cr_dist, cfg.obstacles),
            EnvKind::Baseline => format!("{} baseline box", cfg.model.name()),
        };
        let points = p.metrics.iter().map(|r| (r.step, r.success)).collect();
        veer_host::plot::learning_curves(&dir.join("learning_curve.png"), &[(label, points)])?;
    }
    write_file(
        &dir.join("actor.veer"),
        &actor_params(cfg, td3).to_weights_file()?,
    )?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loop_state_floats_read_back_to_the_same_bits() {
        // Found by the Slurm smoke (ci/slurm/smoke): without serde_json's float_roundtrip,
        // 0.36881559220389803 read back one ulp off and a resumed run's checkpoint differed.
        let hard = [
            0.368_815_592_203_898_03,
            0.913_705_583_756_345_1,
            0.123_393_316_195_372_76,
        ];
        let mut rng = veer_testkit::Lcg(7);
        let mut values: Vec<f64> = hard.to_vec();
        values.extend((0..2000).map(|_| (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64));
        let p = Progress {
            metrics: values
                .iter()
                .map(|&v| MetricsRow {
                    step: 1,
                    episodes: 1,
                    success: v,
                    success_n: [v; 3],
                    success_cr: [v; 5],
                    critic_loss: v,
                    actor_loss: v,
                })
                .collect(),
            ..Progress::default()
        };
        let back: Progress = serde_json::from_slice(&serde_json::to_vec(&p).unwrap()).unwrap();
        for (a, b) in p.metrics.iter().zip(&back.metrics) {
            assert_eq!(a.success.to_bits(), b.success.to_bits(), "{}", a.success);
        }
    }

    #[test]
    fn loop_state_with_an_empty_cr_bin_survives_the_checkpoint() {
        let row = MetricsRow {
            step: 20_000,
            episodes: 7,
            success: 0.5,
            success_n: [0.25, 0.5, 0.75],
            success_cr: [f64::NAN, 0.1, 0.2, 0.3, 0.4],
            critic_loss: 0.01,
            actor_loss: -0.2,
        };
        let p = Progress {
            metrics: vec![row.clone()],
            ..Progress::default()
        };
        let back: Progress = serde_json::from_slice(&serde_json::to_vec(&p).unwrap()).unwrap();
        let got = &back.metrics[0];
        assert!(got.success_cr[0].is_nan());
        assert_eq!(got.success_cr[1..], row.success_cr[1..]);
        assert_eq!(got.csv(), row.csv());
    }
}
