//! Episodes of a scenario (SPEC §6, paper eq. reward).
//!
//! An [`Episode`] steps the plant with an action held for the control period
//! ([`Preset::sim_steps_per_action`](crate::preset::Preset) simulation steps). After every simulation
//! step the rules run in this order:
//! 1. collision: any obstacle within the profile's collision distance
//!    ([`Preset::collides`](crate::preset::Preset::collides), the rule CR uses) → reward −1,
//!    [`Outcome::Collision`];
//! 2. passed: every obstacle's distance grew during the step → reward +1, [`Outcome::Passed`];
//! 3. time cap: 4·t_lim reached → reward 0, [`Outcome::TimeCap`] (a truncation: a success, and
//!    not a terminal state for bootstrapping).
//!
//! Otherwise the reward is 0. An episode ends at the latest at the time cap, so every episode
//! terminates. Obstacle positions are computed from t = 0 (p₀ + t·v), so they do not drift.

use crate::dynamics::Dynamics;
use crate::error::Error;
use crate::math::hypot;
use crate::observation::Observation;
use crate::obstacle::Obstacle;
use crate::scenario::{Scenario, MAX_OBSTACLES};
use crate::state::{Action, State};
use heapless::Vec;

/// How an episode ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Outcome {
    /// The agent came within the collision distance of an obstacle.
    Collision,
    /// Every obstacle's distance grew: the encounter is over.
    Passed,
    /// The time cap 4·t_lim was reached first (truncated; counted as a success).
    TimeCap,
}

impl Outcome {
    /// Success is anything but a collision.
    pub fn is_success(&self) -> bool {
        !matches!(self, Outcome::Collision)
    }

    /// Whether the final state is terminal for value bootstrapping (the time cap is not).
    pub fn is_terminal(&self) -> bool {
        !matches!(self, Outcome::TimeCap)
    }
}

/// What one control step produced.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Transition {
    /// The observation after the step.
    pub observation: Observation,
    /// The reward of the step.
    pub reward: f32,
    /// `Some` when the episode ended during this step.
    pub outcome: Option<Outcome>,
    /// Least centre distance to any obstacle so far, m (including t = 0).
    pub min_distance: f32,
    /// Simulated time, s.
    pub time: f32,
}

/// A running episode of one scenario under one model.
#[derive(Debug, Clone)]
pub struct Episode<D: Dynamics> {
    model: D,
    start: Vec<Obstacle, MAX_OBSTACLES>,
    agent: State,
    steps: u32,
    distances: [f32; MAX_OBSTACLES],
    min_distance: f32,
    outcome: Option<Outcome>,
}

impl<D: Dynamics> Episode<D> {
    /// Starts `scenario` (already validated by construction) under `model`.
    pub fn new(model: D, scenario: &Scenario) -> Self {
        let agent = *scenario.agent();
        let mut start = Vec::new();
        let mut distances = [f32::INFINITY; MAX_OBSTACLES];
        for (o, d) in scenario.obstacles().iter().zip(distances.iter_mut()) {
            // A scenario holds at most MAX_OBSTACLES, so this push cannot fail.
            let _ = start.push(*o);
            *d = o.distance_to(agent.pose.x, agent.pose.y);
        }
        let min_distance = distances.iter().copied().fold(f32::INFINITY, f32::min);
        Episode {
            model,
            start,
            agent,
            steps: 0,
            distances,
            min_distance,
            outcome: None,
        }
    }

    /// The model.
    pub fn model(&self) -> &D {
        &self.model
    }

    /// The agent's current state.
    pub fn agent(&self) -> &State {
        &self.agent
    }

    /// Simulated time, s.
    pub fn time(&self) -> f32 {
        self.steps as f32 * self.model.preset().dt
    }

    /// Simulation steps taken.
    pub fn steps(&self) -> u32 {
        self.steps
    }

    /// The outcome, once the episode has ended.
    pub fn outcome(&self) -> Option<Outcome> {
        self.outcome
    }

    /// Least centre distance so far, m.
    pub fn min_distance(&self) -> f32 {
        self.min_distance
    }

    /// The obstacles at the current time.
    pub fn obstacles(&self) -> Vec<Obstacle, MAX_OBSTACLES> {
        let t = self.time();
        self.start.iter().map(|o| o.advanced(t)).collect()
    }

    /// The current observation.
    pub fn observation(&self) -> Result<Observation, Error> {
        Observation::build(self.model.preset(), &self.agent, &self.obstacles())
    }

    /// Holds `action` for one control period (or until the episode ends within it).
    ///
    /// Errors: [`Error::EpisodeOver`] after the end; [`Error::NonFinite`] if the plant diverged
    /// (the episode then ends too).
    pub fn step(&mut self, action: Action) -> Result<Transition, Error> {
        if self.outcome.is_some() {
            return Err(Error::EpisodeOver);
        }
        let p = *self.model.preset();
        let input = self.model.input(action);
        let mut reward = 0.0;
        for _ in 0..p.sim_steps_per_action.max(1) {
            self.agent = self.model.step(&self.agent, &input);
            self.steps = self.steps.saturating_add(1);
            if !self.agent.is_finite() {
                self.outcome = Some(Outcome::Collision);
                return Err(Error::NonFinite("plant state"));
            }
            let t = self.time();
            let (x, y) = (self.agent.pose.x, self.agent.pose.y);
            let mut collided = false;
            let mut all_grew = true;
            for (o, last) in self.start.iter().zip(self.distances.iter_mut()) {
                let o = o.advanced(t);
                let (dx, dy) = (o.x - x, o.y - y);
                let d = hypot(dx, dy);
                collided |= p.collides(dx, dy);
                all_grew &= d > *last;
                *last = d;
                self.min_distance = self.min_distance.min(d);
            }
            let outcome = if collided {
                reward = -1.0;
                Some(Outcome::Collision)
            } else if all_grew {
                reward = 1.0;
                Some(Outcome::Passed)
            } else if self.steps >= p.time_cap_steps() {
                Some(Outcome::TimeCap)
            } else {
                None
            };
            if outcome.is_some() {
                self.outcome = outcome;
                break;
            }
        }
        Ok(Transition {
            observation: self.observation()?,
            reward,
            outcome: self.outcome,
            min_distance: self.min_distance,
            time: self.time(),
        })
    }
}
