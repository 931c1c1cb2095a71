//! TD3 (Fujimoto et al. 2018) as the paper runs it (Algorithm TD3, Table hyperparams, SPEC §8).
//!
//! One file, top to bottom, in the order of the algorithm: hyperparameters, the agent's state,
//! acting, storing, and [`Td3::update`] — the target with clipped double-Q and target policy
//! smoothing, the critic step, and every d-th step the actor step and the soft target updates.
//! The numerics live in the submodules: [`mlp`] (networks, forward and backward), [`kernels`]
//! (the SIMD matrix kernels), [`adam`] (PyTorch's Adam), [`replay`] (the ring buffer);
//! [`checkpoint`] saves and restores all of it. One addition to the paper's algorithm, off unless
//! asked for: quantization-aware training of the actor ([`Td3::set_quantization_aware`]).
//!
//! # Randomness
//! Everything random comes from ChaCha8 ([`rand_chacha::ChaCha8Rng`]) seeded by
//! `seed_from_u64(seed)`, on three streams: 0 for acting (warm-up actions, exploration noise),
//! 1 for learning (batch indices, target smoothing noise), 2 for the initial weights. Normal
//! variates come from the Box–Muller transform in f32 with libm's `logf`/`sincosf` (pure Rust, so
//! the same bits on every platform; the 24-bit uniforms put its largest variate at 5.8σ), batch
//! indices from a 64-bit widening multiply (bias below 2⁻⁴⁷ for a buffer of 10⁵). The same seed
//! and the same calls give the same bits on the same instruction set ([`kernels::Isa`]).

pub mod adam;
pub mod checkpoint;
// The exceptions to `deny(unsafe_code)` (lib.rs): AVX2+FMA intrinsics, the pair's job hand-off.
#[allow(unsafe_code)]
pub mod kernels;
pub mod mlp;
#[allow(unsafe_code)]
mod pair;
pub mod replay;

use adam::{Adam, AdamConfig, Soft};
use kernels::{FlushSubnormals, Isa};
use mlp::{Acts, BackWs, InputGrad, Learn, Mlp, Mode};
use pair::Pair;
use rand_chacha::rand_core::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use replay::{Batch, Replay};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::sync::{Arc, Mutex};

/// Action dimensions: (a_u, a_r).
pub const ACTION_DIM: usize = 2;

/// Largest observation and hidden width: veer-core's weights file holds layers up to this.
pub const MAX_WIDTH: usize = veer_core::policy::weights::MAX_WIDTH;

/// TD3's hyperparameters. The first block mirrors the paper's Table hyperparams line by line;
/// the second holds what SPEC §8 adds from the authors' code.
///
/// Fixed, not configurable (SPEC §8): weights and biases initialised U(±1/√fan_in) like
/// PyTorch's `nn.Linear`; no gradient clipping; no input normalisation; ReLU hidden layers and a
/// tanh actor output (paper, Architecture and hyperparameters).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Hyperparameters {
    /// Discount factor γ (paper Table hyperparams: 0.99).
    pub gamma: f64,
    /// Batch size N (paper Table hyperparams: 32).
    pub batch_size: usize,
    /// Replay buffer size |D| (paper Table hyperparams: 10⁵).
    pub replay_size: usize,
    /// Learning rate actor α_actor (paper Table hyperparams: 0.0001; the paper's text says
    /// 0.001, SPEC §8 takes the table).
    pub lr_actor: f64,
    /// Learning rate critic α_critic (paper Table hyperparams: 0.0001; text 0.001, as above).
    pub lr_critic: f64,
    /// Soft target update rate τ (paper Table hyperparams: 0.001).
    pub tau: f64,
    /// Optimizer (paper Table hyperparams: Adam): β₁ (PyTorch's default 0.9, as the brief fixes).
    pub adam_beta1: f64,
    /// Adam β₂ (PyTorch's default 0.999).
    pub adam_beta2: f64,
    /// Adam ε, added after the square root of v̂ (PyTorch's default 1e-8).
    pub adam_eps: f64,
    /// Target noise σ̃ of the target policy smoothing (paper Table hyperparams: 0.2).
    pub target_noise: f64,
    /// Target noise clip c (paper Table hyperparams: 0.5).
    pub target_noise_clip: f64,
    /// Number of hidden layers (paper Table hyperparams: 2).
    pub hidden_layers: usize,
    /// Neurons per hidden layer (paper Table hyperparams: 128).
    pub hidden_neurons: usize,
    /// Policy update frequency d: actor and target updates every d-th critic update (paper
    /// Table hyperparams: 2).
    pub policy_delay: u64,
    /// Exploration noise σ: a = clip(μ(s) + N(0, σ), −1, 1) (SPEC §8, authors' code: 0.1).
    pub exploration_noise: f64,
    /// Warm-up: the first this many actions are uniform on [−1, 1]², and learning starts after
    /// them (SPEC §8, authors' code: 5000).
    pub warmup_steps: u64,
    /// Gradient updates per environment step after warm-up (SPEC §8, authors' code: 1).
    pub updates_per_step: u32,
}

impl Default for Hyperparameters {
    fn default() -> Self {
        Hyperparameters {
            gamma: 0.99,
            batch_size: 32,
            replay_size: 100_000,
            lr_actor: 1e-4,
            lr_critic: 1e-4,
            tau: 0.001,
            adam_beta1: 0.9,
            adam_beta2: 0.999,
            adam_eps: 1e-8,
            target_noise: 0.2,
            target_noise_clip: 0.5,
            hidden_layers: 2,
            hidden_neurons: 128,
            policy_delay: 2,
            exploration_noise: 0.1,
            warmup_steps: 5000,
            updates_per_step: 1,
        }
    }
}

impl Hyperparameters {
    /// Checks every value's domain; the error names the first bad field.
    pub fn validate(&self) -> Result<(), Td3Error> {
        let bad = |what: &'static str| Err(Td3Error::InvalidHyperparameter(what));
        let unit = |x: f64| x.is_finite() && (0.0..=1.0).contains(&x);
        let pos = |x: f64| x.is_finite() && x > 0.0;
        let nonneg = |x: f64| x.is_finite() && x >= 0.0;
        if !unit(self.gamma) {
            return bad("gamma must be in [0, 1]");
        }
        if self.batch_size == 0 || self.batch_size > 1 << 16 {
            return bad("batch_size must be in 1 ..= 65536");
        }
        if self.replay_size == 0 || self.replay_size > 100_000_000 {
            return bad("replay_size must be in 1 ..= 10^8");
        }
        if !pos(self.lr_actor) || !pos(self.lr_critic) {
            return bad("learning rates must be positive");
        }
        if !(pos(self.tau) && self.tau <= 1.0) {
            return bad("tau must be in (0, 1]");
        }
        if !unit(self.adam_beta1) || self.adam_beta1 == 1.0 {
            return bad("adam_beta1 must be in [0, 1)");
        }
        if !unit(self.adam_beta2) || self.adam_beta2 == 1.0 {
            return bad("adam_beta2 must be in [0, 1)");
        }
        if !pos(self.adam_eps) {
            return bad("adam_eps must be positive");
        }
        if !nonneg(self.target_noise) || !nonneg(self.target_noise_clip) {
            return bad("target noise and its clip must be >= 0");
        }
        // veer-core's weights file holds at most MAX_LAYERS layers (hidden + output; written
        // without `+ 1`, which overflows for a crafted hidden_layers = usize::MAX: found by
        // fuzzing the checkpoint reader).
        if self.hidden_layers == 0 || self.hidden_layers >= veer_core::policy::weights::MAX_LAYERS {
            return bad("hidden_layers must be in 1 ..= 3");
        }
        if self.hidden_neurons == 0 || self.hidden_neurons > MAX_WIDTH {
            return bad("hidden_neurons must be in 1 ..= 256");
        }
        if self.policy_delay == 0 {
            return bad("policy_delay must be >= 1");
        }
        if !nonneg(self.exploration_noise) {
            return bad("exploration_noise must be >= 0");
        }
        if self.updates_per_step == 0 {
            return bad("updates_per_step must be >= 1");
        }
        Ok(())
    }
}

/// The losses of one update, for logging.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Losses {
    /// Σⱼ N⁻¹ Σᵢ (yᵢ − Q_ωⱼ(sᵢ, aᵢ))², before the step.
    pub critic: f32,
    /// −N⁻¹ Σᵢ Q_ω₁(sᵢ, μ(sᵢ)) before the actor step, on the steps that update the actor.
    pub actor: Option<f32>,
}

/// What can go wrong building, restoring or exporting an agent.
#[derive(Debug)]
pub enum Td3Error {
    /// A hyperparameter (or the observation width) outside its domain.
    InvalidHyperparameter(&'static str),
    /// Reading or writing a checkpoint failed.
    Io(std::io::Error),
    /// The checkpoint does not start with the magic bytes.
    BadMagic,
    /// A checkpoint of a format version this build does not read.
    UnsupportedVersion(u32),
    /// The checkpoint ends early.
    Truncated,
    /// The checkpoint's CRC-32 does not match its contents.
    Checksum,
    /// The checkpoint's parts do not fit together (the payload names which).
    Corrupt(&'static str),
    /// veer-core rejected a value (the exported weights, an environment step).
    Core(veer_core::Error),
    /// The update's worker threads could not be started.
    Threads(std::io::Error),
}

impl fmt::Display for Td3Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Td3Error::InvalidHyperparameter(w) => write!(f, "invalid hyperparameter: {w}"),
            Td3Error::Io(e) => write!(f, "checkpoint i/o: {e}"),
            Td3Error::BadMagic => write!(f, "not a veer TD3 checkpoint (bad magic)"),
            Td3Error::UnsupportedVersion(v) => write!(f, "unsupported checkpoint version {v}"),
            Td3Error::Truncated => write!(f, "checkpoint is truncated"),
            Td3Error::Checksum => write!(f, "checkpoint checksum mismatch (corrupt)"),
            Td3Error::Corrupt(w) => write!(f, "corrupt checkpoint: {w}"),
            Td3Error::Core(e) => write!(f, "veer-core: {e}"),
            Td3Error::Threads(e) => write!(f, "starting the update's threads: {e}"),
        }
    }
}

impl std::error::Error for Td3Error {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Td3Error::Io(e) => Some(e),
            Td3Error::Core(e) => Some(e),
            Td3Error::Threads(e) => Some(e),
            _ => None,
        }
    }
}

impl From<std::io::Error> for Td3Error {
    fn from(e: std::io::Error) -> Self {
        Td3Error::Io(e)
    }
}

/// A standard normal pair by Box–Muller: u₁ ∈ (0, 1], u₂ ∈ [0, 1) from 24-bit uniforms.
fn normal_pair(rng: &mut ChaCha8Rng) -> (f32, f32) {
    let u1 = ((rng.next_u32() >> 8) + 1) as f32 * (1.0 / 16_777_216.0);
    let u2 = mlp::unit_f32(rng);
    let r = libm::sqrtf(-2.0 * libm::logf(u1));
    let (s, c) = libm::sincosf(2.0 * core::f32::consts::PI * u2);
    (r * c, r * s)
}

/// A uniform index in 0..n (n ≥ 1) by a 64-bit widening multiply.
fn uniform_index(rng: &mut ChaCha8Rng, n: usize) -> usize {
    ((u128::from(rng.next_u64()) * n as u128) >> 64) as usize
}

/// Buffers of one update, sized once (nothing is allocated per update).
#[derive(Debug, Clone)]
struct Work {
    idx: Vec<usize>,
    /// (obs + 2) × N: s then a; later s then μ(s) for the actor loss.
    x: Vec<f32>,
    /// (obs + 2) × N: s′ then the smoothed target action ã.
    x2: Vec<f32>,
    r: Vec<f32>,
    terminal: Vec<f32>,
    y: Vec<f32>,
    /// ∂loss/∂Q per critic (the actor step uses the first).
    dq: [Vec<f32>; 2],
    da: Vec<f32>,
    actor: Acts,
    actor_back: BackWs,
    c1: Acts,
    c2: Acts,
    /// Backward scratch per critic, so the two can run on two threads.
    critic_back: [BackWs; 2],
}

impl Work {
    fn new(actor: &Mlp, critic: &Mlp, obs: usize, n: usize) -> Work {
        Work {
            idx: vec![0; n],
            x: vec![0.0; (obs + ACTION_DIM) * n],
            x2: vec![0.0; (obs + ACTION_DIM) * n],
            r: vec![0.0; n],
            terminal: vec![0.0; n],
            y: vec![0.0; n],
            dq: [vec![0.0; n], vec![0.0; n]],
            da: vec![0.0; ACTION_DIM * n],
            actor: actor.acts(n),
            actor_back: actor.back_ws(n),
            c1: critic.acts(n),
            c2: critic.acts(n),
            critic_back: [critic.back_ws(n), critic.back_ws(n)],
        }
    }
}

/// A TD3 agent: actor μ_θ, twin critics Q_ω₁, Q_ω₂, their targets, two Adam optimizers, the
/// replay buffer and the random streams.
#[derive(Debug, Clone)]
pub struct Td3 {
    hp: Hyperparameters,
    obs_dim: usize,
    isa: Isa,
    actor: Mlp,
    critic: Mlp,
    /// θ, θ′.
    actor_p: Vec<f32>,
    actor_t: Vec<f32>,
    actor_opt: Adam,
    /// ω₁ then ω₂ (each `critic.param_len()`), and ω′₁, ω′₂; one Adam over both (as one
    /// optimizer over a module holding both critics, which is what the reference code does).
    critic_p: Vec<f32>,
    critic_t: Vec<f32>,
    critic_opt: Adam,
    replay: Replay,
    rng_act: ChaCha8Rng,
    rng_learn: ChaCha8Rng,
    /// Calls of [`Td3::explore`] (environment steps).
    steps: u64,
    /// Critic updates done.
    updates: u64,
    work: Work,
    /// Quantization-aware training, when on (see [`Td3::set_quantization_aware`]).
    qat: Option<Qat>,
    /// The second thread for the twin critics (see [`Td3::set_threads`]); none: one thread.
    /// Clones share it, one update at a time.
    pair: Option<Arc<Mutex<Pair>>>,
}

/// Runs `a` and `b`: `a` here and `b` on the pair's worker when there is one, else one after
/// the other. Each touches only its own critic's buffers, and the arithmetic of each does not
/// depend on the thread, so the bits are the same either way.
fn both<RA, RB: Send>(
    pair: Option<&mut Pair>,
    a: impl FnOnce() -> RA,
    b: impl FnOnce() -> RB + Send,
) -> (RA, RB) {
    match pair {
        Some(pair) => pair.join(a, b),
        None => (a(), b()),
    }
}

/// The parameters of the actor that acts: θ, or P = grid(θ) under quantization-aware training.
fn deployed<'a>(qat: &'a Option<Qat>, theta: &'a [f32]) -> &'a [f32] {
    qat.as_ref().map_or(theta, |q| &q.deployed)
}

/// The state of quantization-aware training: the deployed actor P = grid(θ) and a gradient
/// buffer (the fused Adam epilogue would update the wrong vector, P instead of θ).
#[derive(Debug, Clone)]
struct Qat {
    deployed: Vec<f32>,
    grad: Vec<f32>,
}

impl Td3 {
    /// A fresh agent for observations of `obs_dim` values (20 for the point mass and the robot,
    /// 21 for the ship), on the fastest instruction set of this CPU.
    pub fn new(obs_dim: usize, hp: Hyperparameters, seed: u64) -> Result<Td3, Td3Error> {
        Self::with_isa(obs_dim, hp, seed, Isa::detect())
    }

    /// Like [`Td3::new`] on a chosen instruction set (falls back to portable if unsupported).
    pub fn with_isa(
        obs_dim: usize,
        hp: Hyperparameters,
        seed: u64,
        isa: Isa,
    ) -> Result<Td3, Td3Error> {
        hp.validate()?;
        if obs_dim == 0 || obs_dim > MAX_WIDTH {
            return Err(Td3Error::InvalidHyperparameter(
                "observation width must be in 1 ..= 256",
            ));
        }
        let (actor, critic) = Self::shapes(obs_dim, &hp);
        let stream = |s: u64| {
            let mut r = ChaCha8Rng::seed_from_u64(seed);
            r.set_stream(s);
            r
        };
        let mut rng_init = stream(2);
        // Randomly initialise critics and actor; targets start as copies.
        let actor_p = actor.init(&mut rng_init);
        let mut critic_p = critic.init(&mut rng_init);
        critic_p.extend(critic.init(&mut rng_init));
        let adam = |lr| AdamConfig {
            lr,
            beta1: hp.adam_beta1,
            beta2: hp.adam_beta2,
            eps: hp.adam_eps,
        };
        Ok(Td3 {
            obs_dim,
            isa: isa.supported(),
            actor_t: actor_p.clone(),
            actor_opt: Adam::new(actor_p.len(), adam(hp.lr_actor)),
            critic_t: critic_p.clone(),
            critic_opt: Adam::new(critic_p.len(), adam(hp.lr_critic)),
            actor_p,
            critic_p,
            replay: Replay::new(obs_dim, hp.replay_size),
            rng_act: stream(0),
            rng_learn: stream(1),
            steps: 0,
            updates: 0,
            work: Work::new(&actor, &critic, obs_dim, hp.batch_size),
            actor,
            critic,
            hp,
            qat: None,
            pair: None,
        })
    }

    /// Actor obs → hidden… → 2 (tanh) and critic obs+2 → hidden… → 1.
    fn shapes(obs_dim: usize, hp: &Hyperparameters) -> (Mlp, Mlp) {
        let hidden = vec![hp.hidden_neurons; hp.hidden_layers];
        let widths = |i: usize, o: usize| [&[i][..], &hidden, &[o]].concat();
        (
            Mlp::new(&widths(obs_dim, ACTION_DIM), true),
            Mlp::new(&widths(obs_dim + ACTION_DIM, 1), false),
        )
    }

    /// Runs the update on `threads` threads: 1 (this one) or 2 (the twin critics' target
    /// forwards and their forward, backward and Adam halves in parallel: this thread and one
    /// spinning worker that flushes subnormals, `td3/pair.rs`). Bit-identical results for
    /// either; not stored in checkpoints.
    pub fn set_threads(&mut self, threads: usize) -> Result<(), Td3Error> {
        self.pair = match threads {
            1 => None,
            2 => Some(Arc::new(Mutex::new(
                Pair::new("td3-critic").map_err(Td3Error::Threads)?,
            ))),
            _ => return Err(Td3Error::InvalidHyperparameter(
                "threads must be 1 or 2 (the update has two independent halves, the twin critics)",
            )),
        };
        Ok(())
    }

    /// Threads the update runs on (1 or 2).
    pub fn threads(&self) -> usize {
        if self.pair.is_some() {
            2
        } else {
            1
        }
    }

    /// The hyperparameters.
    pub fn hyperparameters(&self) -> &Hyperparameters {
        &self.hp
    }

    /// Observation width.
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// The instruction set the kernels use.
    pub fn isa(&self) -> Isa {
        self.isa
    }

    /// Switches the kernels' instruction set (falls back to portable if unsupported).
    pub fn set_isa(&mut self, isa: Isa) {
        self.isa = isa.supported();
    }

    /// Environment steps so far (calls of [`Td3::explore`]).
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Critic updates so far (calls of [`Td3::update`] that returned `Some`).
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// Whether the warm-up is over, i.e. the training loop should call [`Td3::update`]
    /// (`updates_per_step` times per environment step).
    pub fn warmed_up(&self) -> bool {
        self.steps >= self.hp.warmup_steps
    }

    /// The replay buffer.
    pub fn replay(&self) -> &Replay {
        &self.replay
    }

    /// The training action for `obs`: uniform on [−1, 1]² for the first `warmup_steps` calls,
    /// then clip(μ(s) + N(0, σ), −1, 1). Counts one environment step.
    ///
    /// Panics if `obs` is not `obs_dim` long.
    pub fn explore(&mut self, obs: &[f32]) -> [f32; ACTION_DIM] {
        let t = self.steps;
        self.steps += 1;
        if t < self.hp.warmup_steps {
            let mut u = || 2.0 * mlp::unit_f32(&mut self.rng_act) - 1.0;
            return [u(), u()];
        }
        let a = self.act(obs);
        let (n0, n1) = normal_pair(&mut self.rng_act);
        let sigma = self.hp.exploration_noise as f32;
        [
            (a[0] + sigma * n0).clamp(-1.0, 1.0),
            (a[1] + sigma * n1).clamp(-1.0, 1.0),
        ]
    }

    /// The deterministic action μ(s): within 1e-6 of veer-core's `Actor` on the exported weights
    /// (tests/td3_agent.rs), not bit-identical, as the host kernels sum in another order and
    /// fuse multiply-adds. A closed loop that passes near a collision can therefore end the
    /// other way: a training run's last validation and `eval` of its exported `actor.veer` (the
    /// firmware's arithmetic) may differ by a few scenarios (docs/study.md).
    ///
    /// Panics if `obs` is not `obs_dim` long.
    pub fn act(&self, obs: &[f32]) -> [f32; ACTION_DIM] {
        let mut a = [0.0; ACTION_DIM];
        self.actor
            .forward_one(self.isa, self.deployed(), obs, &mut a);
        a
    }

    /// Switches quantization-aware training (veer's addition, not in the paper) on or off.
    ///
    /// While on, the actor that acts, is trained through and is exported is P = grid(θ): every
    /// output row of every weight matrix rounded to its own symmetric int8 grid
    /// ([`Mlp::project_int8`], the grid `veer-train quantize` uses). The actor step computes the
    /// gradient at P and applies it to θ (the straight-through estimator); the target actor θ′
    /// still follows θ. An actor trained so quantizes without weight error (docs/quantization.md).
    /// Turning it on projects θ at once; the state is not in checkpoints (P is a function of θ),
    /// the training loop sets it from its config at every step.
    pub fn set_quantization_aware(&mut self, on: bool) {
        match (on, self.qat.is_some()) {
            (true, false) => {
                let mut deployed = vec![0.0; self.actor_p.len()];
                self.actor.project_int8(&self.actor_p, &mut deployed);
                self.qat = Some(Qat {
                    deployed,
                    grad: vec![0.0; self.actor_p.len()],
                });
            }
            (false, true) => self.qat = None,
            _ => {}
        }
    }

    /// Scales both learning rates to `scale` × their hyperparameters (veer's addition: the
    /// training loop's annealing, `anneal_from` of a run). Like quantization-aware training the
    /// scale is not in checkpoints: the loop sets it from its config before every step.
    pub fn set_lr_scale(&mut self, scale: f64) {
        self.actor_opt.config.lr = self.hp.lr_actor * scale;
        self.critic_opt.config.lr = self.hp.lr_critic * scale;
    }

    /// Whether quantization-aware training is on.
    pub fn quantization_aware(&self) -> bool {
        self.qat.is_some()
    }

    /// The parameters of the actor that acts (see [`deployed`]).
    fn deployed(&self) -> &[f32] {
        deployed(&self.qat, &self.actor_p)
    }

    /// Stores a transition (s, a, r, s′, terminal). `terminal` is true only for a true end
    /// (collision, passed), not for a time-cap truncation, which is bootstrapped.
    ///
    /// Panics if `s` or `s2` is not `obs_dim` long.
    pub fn store(&mut self, s: &[f32], a: [f32; ACTION_DIM], r: f32, s2: &[f32], terminal: bool) {
        self.replay.push(s, a, r, s2, terminal);
    }

    /// One TD3 update on a uniformly sampled mini-batch: the critic step, and on every d-th call
    /// the actor step and the soft target updates. `None` (nothing done) until the buffer holds
    /// one batch.
    pub fn update(&mut self) -> Option<Losses> {
        // The pair's worker flushes subnormals for good; this thread for the update.
        let _flush = FlushSubnormals::new();
        match self.pair.clone() {
            Some(pair) => {
                // Poisoned only if an earlier update panicked; the pair itself is intact then
                // (`Pair::join` returns only after its worker has stopped).
                let mut pair = pair.lock().unwrap_or_else(|p| p.into_inner());
                self.update_on(Some(&mut *pair))
            }
            None => self.update_on(None),
        }
    }

    /// [`Td3::update`], the twin critics' halves on the pair's two threads when there is one.
    fn update_on(&mut self, mut pair: Option<&mut Pair>) -> Option<Losses> {
        let n = self.hp.batch_size;
        if self.replay.len() < n {
            return None;
        }
        let (obs, isa) = (self.obs_dim, self.isa);
        let (actor, critic) = (&self.actor, &self.critic);
        let cl = critic.param_len();
        let w = &mut self.work;

        // Sample a random mini-batch (sᵢ, aᵢ, rᵢ₊₁, sᵢ₊₁, dᵢ) from D.
        for i in w.idx.iter_mut() {
            *i = uniform_index(&mut self.rng_learn, self.replay.len());
        }
        self.replay.gather(
            &w.idx,
            Batch {
                x: &mut w.x,
                x2: &mut w.x2,
                r: &mut w.r,
                terminal: &mut w.terminal,
            },
        );

        // Targets: ãᵢ₊₁ = clip(μ_θ′(sᵢ₊₁) + clip(ε̃, −c, c), −1, 1), ε̃ ~ N(0, σ̃);
        // yᵢ = rᵢ₊₁ + γ(1 − dᵢ) minⱼ Q_ω′ⱼ(sᵢ₊₁, ãᵢ₊₁).
        actor.forward(isa, &self.actor_t, &w.x2[..obs * n], &mut w.actor);
        let (sigma, c) = (
            self.hp.target_noise as f32,
            self.hp.target_noise_clip as f32,
        );
        let a2 = &mut w.x2[obs * n..];
        for (pair_a, pair_mu) in a2.chunks_mut(2).zip(w.actor.out.chunks(2)) {
            let (e0, e1) = normal_pair(&mut self.rng_learn);
            for ((a, &mu), e) in pair_a.iter_mut().zip(pair_mu).zip([e0, e1]) {
                *a = (mu + (sigma * e).clamp(-c, c)).clamp(-1.0, 1.0);
            }
        }
        let (t1, t2) = self.critic_t.split_at(cl);
        let x2 = &w.x2;
        let (c1, c2) = (&mut w.c1, &mut w.c2);
        both(
            pair.as_deref_mut(),
            || critic.forward(isa, t1, x2, c1),
            || critic.forward(isa, t2, x2, c2),
        );
        let gamma = self.hp.gamma as f32;
        for i in 0..n {
            let q_next = w.c1.out[i].min(w.c2.out[i]);
            w.y[i] = w.r[i] + gamma * (1.0 - w.terminal[i]) * q_next;
        }

        // Critic step: minimise Σⱼ N⁻¹ Σᵢ (yᵢ − Q_ωⱼ(sᵢ, aᵢ))² (one Adam over ω₁, ω₂: it is
        // elementwise, so each critic's half steps on its own).
        // On policy-delay steps the critic targets follow in the same pass (ω′ ← τω + (1−τ)ω′,
        // with the just-updated ω), fused into the optimizer's epilogue. Each critic's forward
        // runs right before its backward, so its weights are still in L2 when Adam reads them.
        let delay = (self.updates + 1).is_multiple_of(self.hp.policy_delay);
        let soft = Soft::new(self.hp.tau);
        let step = self.critic_opt.begin_step();
        let (p1, p2) = self.critic_p.split_at_mut(cl);
        let (m1, m2) = self.critic_opt.m.split_at_mut(cl);
        let (v1, v2) = self.critic_opt.v.split_at_mut(cl);
        let (tg1, tg2) = self.critic_t.split_at_mut(cl);
        let (x, y) = (&w.x, &w.y);
        let [dq1, dq2] = &mut w.dq;
        let [ws1, ws2] = &mut w.critic_back;
        let train = |q: &mut Acts,
                     p: &mut [f32],
                     m: &mut [f32],
                     v: &mut [f32],
                     tg: &mut [f32],
                     dq: &mut [f32],
                     ws: &mut BackWs| {
            critic.forward(isa, p, x, q);
            let mut sq = 0.0;
            for ((d, &q), &y) in dq.iter_mut().zip(&q.out).zip(y) {
                sq += (q - y) * (q - y);
                *d = 2.0 * (q - y) / n as f32;
            }
            let learn = Learn {
                m,
                v,
                step,
                target: delay.then_some((tg, soft)),
            };
            critic.backward(isa, p, x, q, dq, ws, Mode::Adam(learn), None);
            sq / n as f32
        };
        let (c1, c2) = (&mut w.c1, &mut w.c2);
        let (l1, l2) = both(
            pair,
            || train(c1, p1, m1, v1, tg1, dq1, ws1),
            || train(c2, p2, m2, v2, tg2, dq2, ws2),
        );
        // The two-term sum in the order of one thread's loop.
        let critic_loss = 0.0 + l1 + l2;
        self.updates += 1;
        if !delay {
            return Some(Losses {
                critic: critic_loss,
                actor: None,
            });
        }

        // Actor step: maximise N⁻¹ Σᵢ Q_ω₁(sᵢ, μ_θ(sᵢ)) through the updated critic 1;
        // then θ′ ← τθ + (1−τ)θ′, fused into the optimizer's epilogue.
        // (The free function, as the work buffers already borrow `self` mutably.)
        let acting = deployed(&self.qat, &self.actor_p);
        actor.forward(isa, acting, &w.x[..obs * n], &mut w.actor);
        w.x[obs * n..].copy_from_slice(&w.actor.out);
        let p1 = &mut self.critic_p[..cl];
        critic.forward(isa, p1, &w.x, &mut w.c1);
        let actor_loss = -w.c1.out.iter().sum::<f32>() / n as f32;
        w.dq[0].fill(-1.0 / n as f32);
        critic.backward(
            isa,
            p1,
            &w.x,
            &w.c1,
            &w.dq[0],
            &mut w.critic_back[0],
            Mode::InputOnly,
            Some(InputGrad {
                rows: obs..obs + ACTION_DIM,
                out: &mut w.da,
            }),
        );
        if let Some(q) = &mut self.qat {
            // Straight-through: the gradient at P, applied to θ; then P = grid(θ) again.
            actor.backward(
                isa,
                &mut q.deployed,
                &w.x[..obs * n],
                &w.actor,
                &w.da,
                &mut w.actor_back,
                Mode::Store(&mut q.grad),
                None,
            );
            self.actor_opt.step(&mut self.actor_p, &q.grad);
            for (t, &p) in self.actor_t.iter_mut().zip(&self.actor_p) {
                *t = adam::soft(p, *t, &soft);
            }
            actor.project_int8(&self.actor_p, &mut q.deployed);
        } else {
            let step = self.actor_opt.begin_step();
            let learn = Learn {
                m: &mut self.actor_opt.m,
                v: &mut self.actor_opt.v,
                step,
                target: Some((&mut self.actor_t, soft)),
            };
            actor.backward(
                isa,
                &mut self.actor_p,
                &w.x[..obs * n],
                &w.actor,
                &w.da,
                &mut w.actor_back,
                Mode::Adam(learn),
                None,
            );
        }
        Some(Losses {
            critic: critic_loss,
            actor: Some(actor_loss),
        })
    }

    /// The actor's layer widths n₀ … n_L, as veer-core's weights file stores them.
    pub fn actor_widths(&self) -> Vec<u16> {
        self.actor.widths().iter().map(|&w| w as u16).collect()
    }

    /// The actor's parameters in veer-core's weights-file order: W₁ (row-major, out × in), b₁,
    /// W₂, b₂, W₃, b₃.
    pub fn actor_params(&self) -> Vec<f32> {
        self.actor.export(self.deployed())
    }

    /// The actor as a veer-core weights file (`VEERACTR`) with model name `model`.
    pub fn export_actor(&self, model: &str) -> Result<Vec<u8>, Td3Error> {
        use veer_core::policy::weights;
        let widths = self.actor_widths();
        let mut out = vec![0u8; weights::file_len(&widths)];
        let n = weights::write(model, &widths, &self.actor_params(), &mut out)
            .map_err(Td3Error::Core)?;
        out.truncate(n);
        Ok(out)
    }

    /// The critics' parameters (critic `j` ∈ {0, 1}) in weights-file order, for inspection.
    pub fn critic_params(&self, j: usize) -> Vec<f32> {
        let cl = self.critic.param_len();
        self.critic.export(&self.critic_p[j * cl..(j + 1) * cl])
    }

    /// The critics' value Q_ωⱼ(s, a) of one state-action pair (critic `j` ∈ {0, 1}).
    pub fn q_value(&self, j: usize, obs: &[f32], a: [f32; ACTION_DIM]) -> f32 {
        let cl = self.critic.param_len();
        let x = [obs, &a[..]].concat();
        let mut q = [0.0];
        self.critic
            .forward_one(self.isa, &self.critic_p[j * cl..(j + 1) * cl], &x, &mut q);
        q[0]
    }
}

/// The deterministic actor μ(s) as a veer-core policy, so that validation runs it through the
/// same closed loop as the firmware's actors (`veer_sim::batch`).
impl veer_core::policy::Policy for Td3 {
    fn input_len(&self) -> usize {
        self.obs_dim
    }

    fn act(&self, obs: &[f32]) -> Result<veer_core::state::Action, veer_core::Error> {
        if obs.len() != self.obs_dim {
            return Err(veer_core::Error::WrongInputLen {
                expected: self.obs_dim,
                given: obs.len(),
            });
        }
        let [a_u, a_r] = Td3::act(self, obs);
        veer_core::state::Action::new(a_u, a_r)
    }
}
