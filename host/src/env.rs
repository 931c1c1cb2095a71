//! The reinforcement-learning environment of one model: episodes from either of the
//! [`scenario::source`](crate::scenario::source)s — the paper's CR scenarios from a pool, or the
//! random baseline box (SPEC §7) — behind one reset/step interface.
//!
//! veer-train's training loop and the Python package (`python/`) both step this type, so the
//! MDP a Gymnasium user trains on is the one veer-train trains on, bit for bit.
//!
//! # Invariants
//! - Episode `e` under seed `s` is a pure function of (`s`, `e`) and the source: the pool draw
//!   is `Sampler::draw_at(s, e)`, the box situation is ChaCha8 stream `e` of `s`, a set's
//!   scenario is number e mod len (the seed plays no part). So an
//!   environment resumes at any episode without carrying RNG state, and N copies with seeds
//!   s₁…s_N are N independent streams.
//! - The dynamics, the observation, the reward and the end rules are veer-core's
//!   ([`Episode`], [`BoxEpisode`]); nothing here computes physics.
//! - `terminal` (no bootstrapping) is a collision or a pass; the time cap and the end of a box
//!   episode are truncations.

use crate::scenario::format::FormatError;
use crate::scenario::sampler::Draw;
use crate::scenario::set::ScenarioSet;
use crate::scenario::source::{BoxError, BoxSampler, PoolSampler};
use std::sync::Arc;
use veer_core::baseline::{BoxEpisode, BoxRules};
use veer_core::dynamics::Dynamics;
use veer_core::episode::{Episode, Outcome};
use veer_core::observation::Observation;
use veer_core::scenario::Scenario;
use veer_core::state::{Action, State};

/// Why a reset or a step failed.
#[derive(Debug, thiserror::Error)]
pub enum EnvError {
    /// The pool record the sampler drew could not be read.
    #[error(transparent)]
    Pool(#[from] FormatError),
    /// The box could not place its obstacles.
    #[error(transparent)]
    Box(#[from] BoxError),
    /// veer-core refused the action or the state (a non-finite value, a diverged plant).
    #[error(transparent)]
    Core(#[from] veer_core::Error),
    /// `step` before the first `reset`, or after the episode ended.
    #[error("no episode is running: reset the environment first")]
    NotRunning,
    /// A reset to a pool record in an environment that draws from no pool.
    #[error("this environment draws from no pool: a reset to a pool record needs one")]
    NoPool,
}

/// Where episodes come from.
#[derive(Debug, Clone)]
pub enum Source {
    /// The paper's method: episode e plays the pool record the CR sampler draws for e. The pool
    /// and its index are shared by every copy of the environment.
    Scenarios(Arc<PoolSampler>),
    /// The scenarios of a set in order: episode e plays scenario e mod len (to replay a
    /// validation set, or one scenario, step by step).
    Set(Arc<ScenarioSet>),
    /// The baseline box (SPEC §7) with its rules.
    Box(BoxRules),
}

/// What a reset or a step tells beside the observation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Info {
    /// The agent hit an obstacle in this step (scenarios: the episode ends; the box: the step's
    /// overlap penalty).
    pub collision: bool,
    /// Least centre distance to any obstacle in this episode so far, m.
    pub min_distance: f32,
    /// The scenario's CR (hits / cells); NaN for the box, whose situations have none.
    pub cr: f32,
    /// Obstacles in the episode.
    pub n_obst: u8,
    /// How a scenario episode ended (`None` while it runs, and always for the box).
    pub outcome: Option<Outcome>,
}

/// What one control step produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// The observation after the step.
    pub observation: Observation,
    /// The paper's reward of the step.
    pub reward: f32,
    /// The episode ended in a terminal state (no bootstrapping from `observation`).
    pub terminal: bool,
    /// The episode is over (terminal or truncated).
    pub done: bool,
    /// Collision, distance, CR and N_obst.
    pub info: Info,
}

impl Step {
    /// The episode was cut short (time cap, end of a box episode): done, not terminal.
    pub fn truncated(&self) -> bool {
        self.done && !self.terminal
    }
}

/// The episode being played.
#[derive(Debug, Clone)]
enum Live<D: Dynamics> {
    Idle,
    Scenario(Episode<D>),
    Box(BoxEpisode<D>),
}

/// One model's environment (module docs).
#[derive(Debug, Clone)]
pub struct Env<D: Dynamics + Clone> {
    model: D,
    source: Source,
    seed: u64,
    live: Live<D>,
    /// The live episode has ended: its final state stays readable, `step` refuses.
    ended: bool,
    info: Info,
}

impl<D: Dynamics + Clone> Env<D> {
    /// An environment of `model` over `source` whose episodes draw from streams of `seed`.
    pub fn new(model: D, source: Source, seed: u64) -> Self {
        Env {
            model,
            source,
            seed,
            live: Live::Idle,
            ended: false,
            info: Info {
                collision: false,
                min_distance: f32::INFINITY,
                cr: f32::NAN,
                n_obst: 0,
                outcome: None,
            },
        }
    }

    /// The baseline box of `model` with its preset's rules (SPEC §7).
    pub fn baseline(model: D, seed: u64) -> Self {
        let rules = BoxRules::for_preset(model.preset());
        Self::new(model, Source::Box(rules), seed)
    }

    /// The model.
    pub fn model(&self) -> &D {
        &self.model
    }

    /// The seed of the episodes' streams.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// Draws later episodes from streams of `seed` (the running episode is dropped).
    pub fn reseed(&mut self, seed: u64) {
        self.seed = seed;
        self.live = Live::Idle;
    }

    /// Observation length (20; 21 for the ship).
    pub fn observation_len(&self) -> usize {
        Observation::len_for(self.model.preset())
    }

    /// The info of the last reset or step.
    pub fn info(&self) -> &Info {
        &self.info
    }

    /// Starts an episode on the pool record of `draw` (drawn elsewhere, e.g. by a
    /// [`crate::scenario::curriculum::Curriculum`] over the pool's sampler) and returns its first
    /// observation. Only for a [`Source::Scenarios`] environment.
    pub fn reset_to(&mut self, draw: Draw) -> Result<Observation, EnvError> {
        self.live = Live::Idle;
        let Source::Scenarios(pool) = &self.source else {
            return Err(EnvError::NoPool);
        };
        let scenario = pool.scenario_of(draw)?;
        let cr = f32::from(draw.hits) / pool.cells() as f32;
        let started = self.scenario_episode(&scenario, cr, draw.n_obst)?;
        Ok(self.begin(started))
    }

    /// Makes a new episode the live one and returns its first observation.
    fn begin(&mut self, (live, observation, info): (Live<D>, Observation, Info)) -> Observation {
        self.live = live;
        self.ended = false;
        self.info = info;
        observation
    }

    /// Starts episode `e` and returns its first observation.
    pub fn reset(&mut self, e: u64) -> Result<Observation, EnvError> {
        self.live = Live::Idle;
        let (live, observation, info) = match &self.source {
            Source::Scenarios(pool) => {
                let draw = pool.sampler().draw_at(self.seed, e);
                return self.reset_to(draw);
            }
            Source::Set(set) => {
                // len ≥ 1: ScenarioSet refuses empty sets.
                let i = (e % set.len() as u64) as usize;
                let rec = &set.records()[i];
                let cr = f32::from(rec.hits) / set.cells() as f32;
                self.scenario_episode(&set.scenarios()[i], cr, rec.n_obst)?
            }
            Source::Box(rules) => {
                let sampler = BoxSampler::new(*self.model.preset(), *rules, self.seed);
                let ep = sampler.episode(self.model.clone(), e)?;
                let observation = ep.observation()?;
                let info = Info {
                    collision: false,
                    min_distance: ep.nearest_distance(),
                    cr: f32::NAN,
                    n_obst: ep.obstacles().len() as u8,
                    outcome: None,
                };
                (Live::Box(ep), observation, info)
            }
        };
        Ok(self.begin((live, observation, info)))
    }

    fn scenario_episode(
        &self,
        scenario: &Scenario,
        cr: f32,
        n_obst: u8,
    ) -> Result<(Live<D>, Observation, Info), EnvError> {
        let ep = Episode::new(self.model.clone(), scenario);
        let observation = ep.observation()?;
        let info = Info {
            collision: false,
            min_distance: ep.min_distance(),
            cr,
            n_obst,
            outcome: None,
        };
        Ok((Live::Scenario(ep), observation, info))
    }

    /// The agent's state in the running episode, or its final state once it ended (`None`
    /// before the first reset).
    pub fn agent(&self) -> Option<&State> {
        match &self.live {
            Live::Idle => None,
            Live::Scenario(ep) => Some(ep.agent()),
            Live::Box(ep) => Some(ep.agent()),
        }
    }

    /// One control step of the running episode: `a` is clamped into [−1, 1]² (NaN refused).
    /// After the episode's last step the environment needs a reset.
    pub fn step(&mut self, a: [f32; 2]) -> Result<Step, EnvError> {
        if self.ended {
            return Err(EnvError::NotRunning);
        }
        let action = Action::new(a[0], a[1])?;
        let step = match &mut self.live {
            Live::Idle => return Err(EnvError::NotRunning),
            Live::Scenario(ep) => {
                let t = ep.step(action)?;
                self.info.collision = t.outcome == Some(Outcome::Collision);
                self.info.min_distance = t.min_distance;
                self.info.outcome = t.outcome;
                Step {
                    observation: t.observation,
                    reward: t.reward,
                    terminal: t.outcome.is_some_and(|o| o.is_terminal()),
                    done: t.outcome.is_some(),
                    info: self.info,
                }
            }
            Live::Box(ep) => {
                let t = ep.step(action)?;
                self.info.collision = t.overlapped;
                self.info.min_distance = self.info.min_distance.min(t.nearest_distance);
                Step {
                    observation: t.observation,
                    reward: t.reward,
                    terminal: false,
                    done: t.truncated,
                    info: self.info,
                }
            }
        };
        self.ended = step.done;
        Ok(step)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::ModelKind;
    use crate::scenario::pool::{build_pool, BuildOptions};
    use crate::scenario::sampler::{CrDistribution, ObstacleRatio};
    use veer_core::dynamics::PointMass;
    use veer_core::preset::RiskProfile;

    /// An environment over a fresh 400-scenario pool (the directory lives as long as it).
    fn pool_env(seed: u64) -> (tempfile::TempDir, Env<PointMass>) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("pm.pool");
        build_pool(&path, &BuildOptions::new(ModelKind::PointMass, 400, 3)).unwrap();
        let cr = CrDistribution::parse("uniform").unwrap();
        let ratio = ObstacleRatio::parse("1/1/1").unwrap();
        let source = PoolSampler::open(
            &path,
            ModelKind::PointMass,
            RiskProfile::default(),
            (&cr, &ratio),
            None,
            seed,
        )
        .unwrap();
        let env = Env::new(
            PointMass::default(),
            Source::Scenarios(Arc::new(source)),
            seed,
        );
        (dir, env)
    }

    /// Plays episode `e` with a fixed action to its end; the observations and rewards.
    fn play(env: &mut Env<PointMass>, e: u64) -> (Vec<f32>, Vec<f32>, Step) {
        let mut obs = env.reset(e).unwrap().as_slice().to_vec();
        let mut rewards = Vec::new();
        loop {
            let s = env.step([0.3, -0.7]).unwrap();
            obs.extend_from_slice(s.observation.as_slice());
            rewards.push(s.reward);
            if s.done {
                return (obs, rewards, s);
            }
        }
    }

    #[test]
    fn an_episode_is_a_function_of_seed_and_index() {
        let ((_da, mut a), (_db, mut b)) = (pool_env(7), pool_env(7));
        // Episode 3 played first in one and after 0–2 in the other: the same bits.
        let first = play(&mut a, 3);
        for e in 0..3 {
            play(&mut b, e);
        }
        assert_eq!(play(&mut b, 3).0, first.0);
        // It is the pool record the sampler draws, played by veer-core's Episode.
        let Source::Scenarios(pool) = &a.source else {
            panic!("pool_env builds a pool environment");
        };
        let (draw, scenario) = pool.scenario_at(7, 3).unwrap();
        let mut ep = Episode::new(PointMass::default(), &scenario);
        let mut direct = ep.observation().unwrap().as_slice().to_vec();
        loop {
            let t = ep.step(Action::new(0.3, -0.7).unwrap()).unwrap();
            direct.extend_from_slice(t.observation.as_slice());
            if t.outcome.is_some() {
                break;
            }
        }
        assert_eq!(direct, first.0);
        let end = first.2;
        assert_eq!(end.info.n_obst, draw.n_obst);
        assert_eq!(end.info.cr, f32::from(draw.hits) / 121.0);
        assert_eq!(
            end.info.collision,
            end.info.outcome == Some(Outcome::Collision)
        );
        assert_eq!(end.terminal, end.info.outcome != Some(Outcome::TimeCap));
        // Another seed, another stream.
        let (_dc, mut c) = pool_env(8);
        assert_ne!((0..5).map(|e| play(&mut c, e).0).collect::<Vec<_>>(), {
            (0..5).map(|e| play(&mut a, e).0).collect::<Vec<_>>()
        });
    }

    #[test]
    fn stepping_without_an_episode_is_an_error() {
        let (_dir, mut env) = pool_env(1);
        assert!(matches!(env.step([0.0, 0.0]), Err(EnvError::NotRunning)));
        assert!(env.agent().is_none());
        play(&mut env, 0);
        // Ended: the final state stays readable, a step is refused.
        assert!(env.agent().is_some());
        assert!(matches!(env.step([0.0, 0.0]), Err(EnvError::NotRunning)));
        env.reset(1).unwrap();
        assert!(matches!(
            env.step([f32::NAN, 0.0]),
            Err(EnvError::Core(veer_core::Error::NonFinite(_)))
        ));
    }

    #[test]
    fn a_set_replays_its_scenarios_in_order() {
        let (dir, _) = pool_env(1);
        let path = dir.path().join("pm.pool");
        let set = ScenarioSet::open(
            &path,
            crate::scenario::set::Expect::any(None),
            RiskProfile::default().into(),
        )
        .unwrap();
        let n = set.len() as u64;
        let rec = set.records()[5];
        let mut env = Env::new(PointMass::default(), Source::Set(Arc::new(set)), 99);
        let (fifth, _, end) = play(&mut env, 5);
        // Episode e is scenario e mod len, whatever the seed.
        env.reseed(1);
        assert_eq!(play(&mut env, 5 + 2 * n).0, fifth);
        assert_eq!(end.info.n_obst, rec.n_obst);
        assert_eq!(end.info.cr, f32::from(rec.hits) / 121.0);
    }

    #[test]
    fn the_box_truncates_and_tracks_the_nearest_obstacle() {
        let mut env = Env::baseline(PointMass::default(), 5);
        let obs = env.reset(0).unwrap();
        assert_eq!(obs.len(), env.observation_len());
        let start = env.info().min_distance;
        assert!(start.is_finite() && start > 0.0);
        let mut steps = 0;
        let mut least = start;
        loop {
            let s = env.step([1.0, 0.0]).unwrap();
            steps += 1;
            assert!(!s.terminal);
            assert!(s.info.cr.is_nan());
            assert!(s.info.min_distance <= least);
            least = s.info.min_distance;
            if s.done {
                assert!(s.truncated());
                break;
            }
        }
        let rules = BoxRules::for_preset(env.model().preset());
        assert_eq!(steps, rules.episode_actions);
    }
}
