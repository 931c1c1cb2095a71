//! Throughput of the whole training loop: act, environment step, store, update.
//!
//! The environment is veer-core's real point-mass [`Episode`] over a handful of fixed scenarios
//! built by hand ([`scenarios`]); the scenario pool proper is built elsewhere. After the warm-up
//! (random actions, no updates, not timed) every environment step is followed by
//! `updates_per_step` TD3 updates, as in training.

use crate::td3::kernels::{self, Gemm, Init, Isa, Out, Post, FMA_BURST_MACS};
use crate::td3::{Hyperparameters, Td3, Td3Error};
use std::hint::black_box;
use std::time::Instant;
use veer_core::dynamics::PointMass;
use veer_core::episode::Episode;
use veer_core::observation::Observation;
use veer_core::obstacle::Obstacle;
use veer_core::scenario::Scenario;
use veer_core::state::{Action, State};

/// What [`bench_steps_per_second`] measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopReport {
    /// Timed environment steps.
    pub steps: u64,
    /// Updates done in them.
    pub updates: u64,
    /// Episodes finished in them.
    pub episodes: u64,
    /// Wall time of the timed steps, s.
    pub seconds: f64,
    /// Of which inside [`Td3::update`], s.
    pub update_seconds: f64,
}

impl LoopReport {
    /// Environment steps per second, updates included.
    pub fn steps_per_second(&self) -> f64 {
        self.steps as f64 / self.seconds
    }

    /// Mean time of one update, µs.
    pub fn update_micros(&self) -> f64 {
        1e6 * self.update_seconds / self.updates.max(1) as f64
    }

    /// Mean time of the rest of a step (act, environment, store), µs.
    pub fn rest_micros(&self) -> f64 {
        1e6 * (self.seconds - self.update_seconds) / self.steps.max(1) as f64
    }
}

/// Multiply-adds of one [`Td3::update`] at observation width `obs` (the GEMMs only; Adam, the
/// epilogues and the transposes are extra work on top): per sample, the target actor's forward
/// A, the two target critics' and the two critics' forwards 4C, the critics' weight gradients 2C
/// and input gradients below their first layer, and on every `policy_delay`-th update the
/// actor's forward, critic 1's forward and input gradient (its first layer for the 2 action rows
/// only) and the actor's backward.
pub fn update_macs(obs: usize, hp: &Hyperparameters) -> f64 {
    let h = hp.hidden_neurons;
    let hidden = h * h * (hp.hidden_layers - 1);
    let (a_first, a_last) = (obs * h, h * 2);
    let (c_first, c_last) = ((obs + 2) * h, h);
    let (a, c) = (a_first + hidden + a_last, c_first + hidden + c_last);
    let (a_in, c_in) = (hidden + a_last, hidden + c_last);
    let every = a + 4 * c + 2 * c + 2 * c_in;
    let delayed = a + c + (c_in + 2 * h) + (a + a_in);
    (hp.batch_size * every) as f64 + (hp.batch_size * delayed) as f64 / hp.policy_delay as f64
}

/// Rates of this core's FMA units, GMAC/s (multiply-adds per ns): the peak of a register-only
/// burst ([`kernels::fma_burst`]) and the GEMM kernel at the update's main shapes (128 × 128
/// weights, batch 32) with hot caches. Best of several timed batches (a shared machine only ever
/// slows a batch down).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KernelRates {
    /// Register-only FMA burst.
    pub peak: f64,
    /// The same burst on two threads at once, their sum: what two cores give together (two
    /// vCPUs may share one physical core's FMA units). The ceiling of any two-thread speed-up
    /// of FMA-bound work is this over [`Self::peak`].
    pub peak_two_threads: f64,
    /// Forward H = relu(W X + b).
    pub forward: f64,
    /// Input gradient δ = (Wᵀ δ′) ⊙ [H > 0].
    pub input_grad: f64,
    /// Weight gradient X · δᵀ, stored.
    pub weight_grad: f64,
}

/// How many calls of `f` take ≈ 20 ms (one timed batch).
fn calls_per_batch(mut f: impl FnMut()) -> u64 {
    let t0 = Instant::now();
    let mut calls = 0u64;
    while t0.elapsed().as_secs_f64() < 0.02 {
        f();
        calls += 1;
    }
    calls
}

/// The best rate of `macs`-multiply-add calls of `f` over 7 batches of ≈ 20 ms, GMAC/s.
fn best_rate(macs: f64, mut f: impl FnMut()) -> f64 {
    let calls = calls_per_batch(&mut f);
    (0..7)
        .map(|_| {
            let t = Instant::now();
            for _ in 0..calls {
                f();
            }
            macs * calls as f64 / t.elapsed().as_secs_f64() / 1e9
        })
        .fold(0.0, f64::max)
}

/// [`best_rate`] with `f` on two threads at once (started together at a barrier), the sum of
/// both threads' multiply-adds over the slower thread's time.
fn best_rate_two_threads(macs: f64, f: impl Fn() + Sync) -> f64 {
    let calls = calls_per_batch(&f);
    let barrier = std::sync::Barrier::new(2);
    let timed = || {
        barrier.wait();
        let t = Instant::now();
        for _ in 0..calls {
            f();
        }
        t.elapsed().as_secs_f64()
    };
    (0..7)
        .map(|_| {
            let (a, b) = std::thread::scope(|s| {
                let other = s.spawn(timed);
                let mine = timed();
                (mine, other.join().unwrap_or(f64::INFINITY))
            });
            2.0 * macs * calls as f64 / a.max(b) / 1e9
        })
        .fold(0.0, f64::max)
}

/// The operands of the update's main GEMM shapes at the paper's sizes (128 × 128 weights, batch
/// 32), filled with fixed values in (-0.5, 0.5): timed by [`kernel_rates`] and by the criterion
/// bench (`benches/td3.rs`). Each shape's C is row-major with row stride `n`.
#[derive(Debug, Clone, PartialEq)]
pub struct GemmFixture {
    /// Hidden width (rows and columns of `w`).
    pub h: usize,
    /// Batch size.
    pub bsz: usize,
    /// An `h × h` weight matrix, row-major.
    pub w: Vec<f32>,
    /// An `h × bsz` matrix: the layer input X, the ReLU mask and the δ of the shapes.
    pub x: Vec<f32>,
    /// A bias of 0.01 per row.
    pub bias: Vec<f32>,
}

impl GemmFixture {
    /// The fixture at `h` = 128, `bsz` = 32.
    #[allow(clippy::new_without_default)]
    pub fn new() -> Self {
        let (h, bsz) = (128, 32);
        let w: Vec<f32> = (0..h * h)
            .map(|i| ((i % 97) as f32 - 48.0) / 97.0)
            .collect();
        let x: Vec<f32> = (0..h * bsz)
            .map(|i| ((i % 89) as f32 - 44.0) / 89.0)
            .collect();
        let bias = vec![0.01f32; h];
        GemmFixture { h, bsz, w, x, bias }
    }

    /// Forward H = relu(W X + b): `h × bsz`.
    pub fn forward(&self) -> Gemm<'_> {
        Gemm {
            m: self.h,
            n: self.bsz,
            k: self.h,
            a: &self.w,
            a_rs: 1,
            a_cs: self.h,
            b: &self.x,
            ldb: self.bsz,
            init: Init::RowBias(&self.bias),
            post: Post::Relu,
        }
    }

    /// Input gradient δ = (Wᵀ δ′) ⊙ [H > 0]: `h × bsz`.
    pub fn input_grad(&self) -> Gemm<'_> {
        Gemm {
            a_rs: self.h,
            a_cs: 1,
            init: Init::Zero,
            post: Post::ReluMask {
                mask: &self.x,
                ld: self.bsz,
            },
            ..self.forward()
        }
    }

    /// Weight gradient X · δᵀ: `h × h`.
    pub fn weight_grad(&self) -> Gemm<'_> {
        Gemm {
            m: self.h,
            n: self.h,
            k: self.bsz,
            a: &self.x,
            a_rs: self.bsz,
            a_cs: 1,
            b: &self.x,
            ldb: self.h,
            init: Init::Zero,
            post: Post::None,
        }
    }
}

/// [`KernelRates`] on AVX2+FMA, or `None` on a CPU without it.
pub fn kernel_rates() -> Option<KernelRates> {
    let isa = Isa::Avx2Fma;
    kernels::fma_burst(1)?;
    let rounds = 100_000;
    let peak = best_rate((rounds * FMA_BURST_MACS) as f64, || {
        black_box(kernels::fma_burst(black_box(rounds)));
    });
    let peak_two_threads = best_rate_two_threads((rounds * FMA_BURST_MACS) as f64, || {
        black_box(kernels::fma_burst(black_box(rounds)));
    });
    let f = GemmFixture::new();
    let mut out = vec![0.0f32; f.h * f.h];
    let macs = (f.h * f.h * f.bsz) as f64;
    let mut rate = |g: &Gemm<'_>| {
        best_rate(macs, || {
            kernels::gemm(
                isa,
                black_box(g),
                Out::Store {
                    c: &mut out,
                    ldc: g.n,
                },
            )
        })
    };
    Some(KernelRates {
        peak,
        peak_two_threads,
        forward: rate(&f.forward()),
        input_grad: rate(&f.input_grad()),
        weight_grad: rate(&f.weight_grad()),
    })
}

fn obstacle(x: f32, y: f32, psi: f32, speed: f32) -> Result<Obstacle, Td3Error> {
    Obstacle::new(x, y, psi, speed).map_err(Td3Error::Core)
}

/// Six fixed point-mass scenarios with 1 to 3 obstacles on collision courses (head-on,
/// crossing from either side, a stationary obstacle, overtaking, a three-obstacle mix).
pub fn scenarios() -> Result<Vec<Scenario>, Td3Error> {
    use core::f32::consts::{FRAC_PI_2, PI};
    let agent = |u: f32, r: f32| State::new(0.0, 0.0, 0.0, u, 0.0, r);
    let s = |a: State, o: &[Obstacle]| Scenario::new(a, o).map_err(Td3Error::Core);
    Ok(vec![
        s(agent(1.5, 0.0), &[obstacle(30.0, 0.0, PI, 1.0)?])?,
        s(agent(1.5, 0.0), &[obstacle(15.0, -15.0, FRAC_PI_2, 1.5)?])?,
        s(
            agent(1.2, 0.05),
            &[
                obstacle(12.0, 16.0, -FRAC_PI_2, 1.6)?,
                obstacle(20.0, 0.0, 0.0, 0.0)?,
            ],
        )?,
        s(agent(2.0, 0.0), &[obstacle(8.0, 0.0, 0.0, 0.5)?])?,
        s(
            agent(1.5, -0.05),
            &[
                obstacle(2.0, 14.0, -1.3, 0.9)?,
                obstacle(24.0, 9.0, PI, 1.0)?,
                obstacle(9.0, -19.0, 1.7, 1.5)?,
            ],
        )?,
        s(agent(1.0, 0.1), &[obstacle(18.0, 0.0, 0.0, 0.0)?])?,
    ])
}

/// One control step of the bench's environment: (observation, reward, done, terminal). A
/// diverged plant ends the episode as a collision would (`obs` is the last observation).
fn step(
    episode: &mut Episode<PointMass>,
    obs: Observation,
    action: Action,
) -> (Observation, f32, bool, bool) {
    match episode.step(action) {
        Ok(tr) => (
            tr.observation,
            tr.reward,
            tr.outcome.is_some(),
            tr.outcome.is_some_and(|o| o.is_terminal()),
        ),
        Err(_) => (obs, -1.0, true, true),
    }
}

/// The CPU's model name (`/proc/cpuinfo`), printed next to every figure: figures carry across
/// machines only as ratios measured on one.
pub fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|c| {
            c.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, m)| m.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into())
}

/// Runs the training loop for `hp.warmup_steps` untimed warm-up steps, then `steps` timed
/// steps with `hp.updates_per_step` updates each, the update on `threads` threads
/// ([`Td3::set_threads`]), and reports the throughput.
pub fn bench_steps_per_second(
    steps: u64,
    hp: Hyperparameters,
    seed: u64,
    threads: usize,
) -> Result<LoopReport, Td3Error> {
    let pool = scenarios()?;
    let model = PointMass::default();
    let mut which = 0;
    let mut episode = Episode::new(model, &pool[0]);
    let mut obs = episode.observation().map_err(Td3Error::Core)?;
    let mut agent = Td3::new(obs.as_slice().len(), hp, seed)?;
    agent.set_threads(threads)?;
    let mut report = LoopReport {
        steps: 0,
        updates: 0,
        episodes: 0,
        seconds: 0.0,
        update_seconds: 0.0,
    };
    let warmup = agent.hyperparameters().warmup_steps;
    let per_step = agent.hyperparameters().updates_per_step;
    let mut start = Instant::now();
    for t in 0..warmup + steps {
        if t == warmup {
            start = Instant::now();
        }
        let a = agent.explore(obs.as_slice());
        let action = Action::new(a[0], a[1]).map_err(Td3Error::Core)?;
        let (next, reward, done, terminal) = step(&mut episode, obs, action);
        agent.store(obs.as_slice(), a, reward, next.as_slice(), terminal);
        obs = next;
        if agent.warmed_up() {
            let u0 = Instant::now();
            for _ in 0..per_step {
                if agent.update().is_some() && t >= warmup {
                    report.updates += 1;
                }
            }
            if t >= warmup {
                report.update_seconds += u0.elapsed().as_secs_f64();
            }
        }
        if done {
            if t >= warmup {
                report.episodes += 1;
            }
            which = (which + 1) % pool.len();
            episode = Episode::new(model, &pool[which]);
            obs = episode.observation().map_err(Td3Error::Core)?;
        }
    }
    report.steps = steps;
    report.seconds = start.elapsed().as_secs_f64();
    Ok(report)
}

/// The bench's environment over a byte pipe, so that other learners (Stable-Baselines3, a plain
/// PyTorch loop: `bench/peers/`) step the very same point-mass [`Episode`]s as
/// [`bench_steps_per_second`], cycling through [`scenarios`] in the same way.
///
/// Protocol, little-endian, one request then one reply at a time:
/// - request `r` (1 byte): start the next scenario; reply: the observation.
/// - request `s` + a_u, a_r (2 × f32): one control step; reply: the observation, the reward
///   (f32), `done` (u8: the episode ended) and `terminal` (u8: collision or passed, not the time
///   cap).
///
/// The observation is [`Observation::as_slice`](veer_core::observation::Observation::as_slice)
/// as f32s (20 for the point mass); after `done` the next request must be `r`. A diverged plant
/// ends the episode as a collision, as in the bench. End of input ends the server.
pub fn serve_env(
    mut input: impl std::io::Read,
    mut output: impl std::io::Write,
) -> Result<(), Td3Error> {
    let pool = scenarios()?;
    let model = PointMass::default();
    let mut which = pool.len() - 1;
    let mut episode = Episode::new(model, &pool[which]);
    let mut obs = episode.observation().map_err(Td3Error::Core)?;
    let mut reply = Vec::new();
    let mut op = [0u8; 1];
    loop {
        match input.read_exact(&mut op) {
            Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => return Ok(()),
            r => r?,
        }
        reply.clear();
        match op[0] {
            b'r' => {
                which = (which + 1) % pool.len();
                episode = Episode::new(model, &pool[which]);
                obs = episode.observation().map_err(Td3Error::Core)?;
                reply.extend(obs.as_slice().iter().flat_map(|x| x.to_le_bytes()));
            }
            b's' => {
                let mut a = [0u8; 8];
                input.read_exact(&mut a)?;
                let f = |i: usize| f32::from_le_bytes([a[i], a[i + 1], a[i + 2], a[i + 3]]);
                let action = Action::new(f(0), f(4)).map_err(Td3Error::Core)?;
                let (next, reward, done, terminal) = step(&mut episode, obs, action);
                obs = next;
                reply.extend(obs.as_slice().iter().flat_map(|x| x.to_le_bytes()));
                reply.extend(reward.to_le_bytes());
                reply.extend([u8::from(done), u8::from(terminal)]);
            }
            other => {
                return Err(Td3Error::Io(std::io::Error::new(
                    std::io::ErrorKind::InvalidData,
                    format!("env server: unknown request byte {other:#04x} (expected `r` or `s`)"),
                )))
            }
        }
        output.write_all(&reply)?;
        output.flush()?;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn env_server_steps_the_bench_episodes() {
        // Two resets, a few steps of the first scenario, then an unknown byte.
        let actions = [[0.5f32, -0.25], [1.0, 1.0], [-1.0, 0.0]];
        let mut req = vec![b'r'];
        for a in actions {
            req.push(b's');
            req.extend(a.iter().flat_map(|x| x.to_le_bytes()));
        }
        req.push(b'r');
        let mut out = Vec::new();
        serve_env(&req[..], &mut out).unwrap();

        // The same by hand: scenario 0, then scenario 1 after the second reset.
        let pool = scenarios().unwrap();
        let mut expect = Vec::new();
        let mut e = Episode::new(PointMass::default(), &pool[0]);
        let o = e.observation().unwrap();
        expect.extend(o.as_slice().iter().flat_map(|x| x.to_le_bytes()));
        for a in actions {
            let tr = e.step(Action::new(a[0], a[1]).unwrap()).unwrap();
            expect.extend(
                tr.observation
                    .as_slice()
                    .iter()
                    .flat_map(|x| x.to_le_bytes()),
            );
            expect.extend(tr.reward.to_le_bytes());
            let done = tr.outcome.is_some();
            expect.extend([
                u8::from(done),
                u8::from(tr.outcome.is_some_and(|o| o.is_terminal())),
            ]);
        }
        let o = Episode::new(PointMass::default(), &pool[1])
            .observation()
            .unwrap();
        expect.extend(o.as_slice().iter().flat_map(|x| x.to_le_bytes()));
        assert_eq!(out, expect);
        assert_eq!(out.len(), 4 * (20 + 20) + 3 * (4 * 20 + 6));

        let e = serve_env(&b"x"[..], Vec::new()).unwrap_err();
        assert!(e.to_string().contains("unknown request byte 0x78"), "{e}");
        // A truncated step request is an error, not a silent end.
        assert!(serve_env(&b"rs\x00\x00"[..], Vec::new()).is_err());
    }
}
