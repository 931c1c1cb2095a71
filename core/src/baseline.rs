//! The deterministic rules of the random baseline box (SPEC §7, paper section Baseline agent).
//!
//! A square box of edge 35 m for the point mass ([`BoxRules::for_preset`] scales it with R_coll
//! for the other models), centred on the agent and moving with it, holds 5 linear obstacles;
//! an obstacle that leaves the box re-enters at the opposite side (wrap-around of its position
//! relative to the agent, per axis, into [−edge/2, edge/2)). An episode lasts 500 control steps;
//! the reward of a control step is −1 if the agent overlaps an obstacle (centre distance below
//! the profile's collision distance, `Preset::collides`) after any of its simulation steps, else
//! 0.01; an overlap does not end the episode.
//! The agent observes the same 3-slot state as in the scenario episodes (the 3 obstacles of lowest
//! TCPA), so only the training environment differs. Random placement lives in veer-train.

use crate::dynamics::Dynamics;
use crate::error::Error;
use crate::observation::Observation;
use crate::obstacle::Obstacle;
use crate::preset::Preset;
use crate::state::{Action, State};
use heapless::Vec;

/// Most obstacles in the box.
pub const MAX_BOX_OBSTACLES: usize = 5;

/// The paper's box edge for the point mass (SPEC §7), m, and the point mass's R_coll it goes
/// with (SPEC §2), m: [`BoxRules::for_preset`] keeps their ratio for every model.
const POINT_MASS_EDGE: f32 = 35.0;
const POINT_MASS_R_COLL: f32 = 3.0;

/// Constants of the baseline box (SPEC §7 defaults; `Default` is the point mass's box).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct BoxRules {
    /// Edge length of the square box, m.
    pub edge: f32,
    /// Number of obstacles placed in the box.
    pub obstacles: usize,
    /// Episode length: actions (control periods) per episode.
    pub episode_actions: u32,
    /// Reward of a control step with an overlap.
    pub overlap_reward: f32,
    /// Reward of a control step without one.
    pub clear_reward: f32,
}

impl Default for BoxRules {
    fn default() -> Self {
        BoxRules {
            edge: POINT_MASS_EDGE,
            obstacles: MAX_BOX_OBSTACLES,
            episode_actions: 500,
            overlap_reward: -1.0,
            clear_reward: 0.01,
        }
    }
}

impl BoxRules {
    /// The box for `preset`: SPEC §7's rules with the edge scaled by R_coll,
    /// edge = 35 m · R_coll / 3 m (point mass 35 m, robot 70 m, ship 3.5 km).
    ///
    /// The paper tuned 35 m for the point mass only and trains no baseline for the robot or the
    /// ship; veer's choice for them keeps the box geometrically similar in units of the
    /// collision radius, so the 5 collision discs cover the same share of the box (5π·3²/35² ≈
    /// 11.5 %) and placement without overlap and the overlap penalty have the point mass's odds.
    /// (A 35 m box cannot hold 5 of the ship's 300 m discs at all.)
    pub fn for_preset(preset: &Preset) -> BoxRules {
        BoxRules {
            edge: POINT_MASS_EDGE * preset.r_coll / POINT_MASS_R_COLL,
            ..BoxRules::default()
        }
    }

    /// Wraps `o` into the box centred on (x, y).
    pub fn wrap(&self, o: &Obstacle, x: f32, y: f32) -> Obstacle {
        let half = 0.5 * self.edge;
        let fold = |d: f32| d - self.edge * libm::floorf((d + half) / self.edge);
        Obstacle {
            x: x + fold(o.x - x),
            y: y + fold(o.y - y),
            ..*o
        }
    }

    /// Whether `o` overlaps an agent at (x, y): the episode's collision test
    /// ([`Preset::collides`]) under `preset`'s profile.
    pub fn overlaps(o: &Obstacle, x: f32, y: f32, preset: &Preset) -> bool {
        preset.collides(o.x - x, o.y - y)
    }
}

/// What one control step of the box produced.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct BoxTransition {
    /// Observation after the step.
    pub observation: Observation,
    /// Reward of the step.
    pub reward: f32,
    /// Whether the agent overlapped an obstacle during the step.
    pub overlapped: bool,
    /// Least centre distance to any obstacle over the step's plant steps, m (∞ without
    /// obstacles).
    pub nearest_distance: f32,
    /// Whether the episode reached its length (a truncation, never terminal).
    pub truncated: bool,
}

/// A running baseline-box episode.
#[derive(Debug, Clone)]
pub struct BoxEpisode<D: Dynamics> {
    model: D,
    rules: BoxRules,
    agent: State,
    obstacles: Vec<Obstacle, MAX_BOX_OBSTACLES>,
    actions_taken: u32,
}

impl<D: Dynamics> BoxEpisode<D> {
    /// Starts a box episode. Obstacles are wrapped into the box; errors on non-finite values,
    /// negative speeds, more than [`MAX_BOX_OBSTACLES`] obstacles or a non-positive edge.
    pub fn new(
        model: D,
        rules: BoxRules,
        agent: State,
        obstacles: &[Obstacle],
    ) -> Result<Self, Error> {
        let agent = agent.validated()?;
        if !(rules.edge > 0.0 && rules.edge.is_finite()) {
            return Err(Error::OutOfRange("box edge"));
        }
        let mut held = Vec::new();
        for o in obstacles {
            let o = rules.wrap(&o.validated()?, agent.pose.x, agent.pose.y);
            held.push(o).map_err(|_| Error::TooManyObstacles {
                given: obstacles.len(),
            })?;
        }
        Ok(BoxEpisode {
            model,
            rules,
            agent,
            obstacles: held,
            actions_taken: 0,
        })
    }

    /// The agent's state.
    pub fn agent(&self) -> &State {
        &self.agent
    }

    /// The obstacles (inside the box).
    pub fn obstacles(&self) -> &[Obstacle] {
        &self.obstacles
    }

    /// Centre distance from the agent to the nearest obstacle now, m (∞ without obstacles).
    pub fn nearest_distance(&self) -> f32 {
        let (x, y) = (self.agent.pose.x, self.agent.pose.y);
        self.obstacles
            .iter()
            .map(|o| o.distance_to(x, y))
            .fold(f32::INFINITY, f32::min)
    }

    /// The current observation.
    pub fn observation(&self) -> Result<Observation, Error> {
        Observation::build(self.model.preset(), &self.agent, &self.obstacles)
    }

    /// Holds `action` for one control period. [`Error::EpisodeOver`] after the last step.
    pub fn step(&mut self, action: Action) -> Result<BoxTransition, Error> {
        if self.actions_taken >= self.rules.episode_actions {
            return Err(Error::EpisodeOver);
        }
        let p = *self.model.preset();
        let input = self.model.input(action);
        let mut overlapped = false;
        let mut nearest = f32::INFINITY;
        for _ in 0..p.sim_steps_per_action.max(1) {
            self.agent = self.model.step(&self.agent, &input);
            if !self.agent.is_finite() {
                self.actions_taken = self.rules.episode_actions;
                return Err(Error::NonFinite("plant state"));
            }
            let (x, y) = (self.agent.pose.x, self.agent.pose.y);
            for o in self.obstacles.iter_mut() {
                *o = self.rules.wrap(&o.advanced(p.dt), x, y);
                overlapped |= BoxRules::overlaps(o, x, y, &p);
            }
            nearest = nearest.min(self.nearest_distance());
        }
        self.actions_taken += 1;
        Ok(BoxTransition {
            observation: self.observation()?,
            reward: if overlapped {
                self.rules.overlap_reward
            } else {
                self.rules.clear_reward
            },
            overlapped,
            nearest_distance: nearest,
            truncated: self.actions_taken >= self.rules.episode_actions,
        })
    }
}
