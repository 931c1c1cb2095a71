//! The training environment's two scenario sources, side by side: [`PoolSampler`] draws the
//! paper's short CR scenarios from a pool, [`BoxSampler`] the random baseline box's initial
//! situations (SPEC §7). Both are index-based: episode e's scenario is a pure function of
//! (seed, e), so a run resumes at any episode without carrying RNG state.
//!
//! # The box
//! [`BoxSampler`]'s situations feed `veer_core::baseline::BoxEpisode` (which owns the wrap-around and the
//! rewards); veer-train's `baseline` counts their CR (`veer-train baseline-stats`).
//!
//! Situation i is a pure function of (seed, i), drawn from ChaCha8 stream i in this order:
//! u₀ ~ U[preset.u0], r₀ ~ U[preset.r0] (agent at the origin, heading 0, v = 0); then for each of
//! the `rules.obstacles` obstacles: a position uniform in the box [−edge/2, edge/2)² centred on
//! the agent, redrawn until it overlaps nothing placed so far (no collision by the profile's
//! `Preset::collides` with the agent nor with any earlier obstacle), then heading
//! U[0, 2π) and speed U[preset.obstacle_speed].

use super::format::{FormatError, Identity};
use super::pool::ScenarioFile;
use super::rng::{stream, uniform, unit};
use super::sampler::{CrDistribution, Draw, ObstacleRatio, PoolIndex, Sampler, SamplerError};
use crate::model::ModelKind;
use std::path::Path;
use veer_core::baseline::{BoxEpisode, BoxRules};
use veer_core::dynamics::Dynamics;
use veer_core::obstacle::Obstacle;
use veer_core::preset::{Preset, RiskProfile};
use veer_core::scenario::Scenario;
use veer_core::state::State;

/// A pool file and a CR sampler over it (the paper's method): episode e plays the pool record
/// [`Sampler::draw_at`] picks for (seed, e).
#[derive(Debug)]
pub struct PoolSampler {
    pool: ScenarioFile,
    sampler: Sampler,
    seed: u64,
    /// The identity of the records the sampler draws from (the pool's first ones).
    identity: Identity,
}

impl PoolSampler {
    /// Opens `path`, a pool of `model` under `profile`, and builds the sampler of `cr` × `ratio`
    /// over its first `records` records (all without); `seed` seeds the episodes' draws.
    pub fn open(
        path: &Path,
        model: ModelKind,
        profile: RiskProfile,
        (cr, ratio): (&CrDistribution, &ObstacleRatio),
        records: Option<u64>,
        seed: u64,
    ) -> Result<Self, SamplerError> {
        let pool = ScenarioFile::open_expecting(path, None, Some(model), profile)
            .map_err(|e| e.in_file("pool", path))?;
        let records = records.unwrap_or(pool.len());
        let (index, identity) = PoolIndex::build_first_identified(&pool, records)?;
        let sampler = Sampler::new(index, cr, ratio, seed)?;
        Ok(PoolSampler {
            pool,
            sampler,
            seed,
            identity,
        })
    }

    /// The identity of the records it draws from (what a resumed training checks), taken in the
    /// pass that indexed them.
    pub fn identity(&self) -> Identity {
        self.identity
    }

    /// The CR grid's cells (CR = hits / cells).
    pub fn cells(&self) -> u32 {
        self.sampler.index().cells()
    }

    /// Episode `e`'s draw and its scenario (validated by veer-core).
    pub fn scenario(&self, e: u64) -> Result<(Draw, Scenario), FormatError> {
        self.scenario_at(self.seed, e)
    }

    /// Episode `e`'s draw and scenario under another `seed`: one pool and index shared by
    /// environments of different seeds (`crate::env`).
    pub fn scenario_at(&self, seed: u64, e: u64) -> Result<(Draw, Scenario), FormatError> {
        let d = self.sampler.draw_at(seed, e);
        Ok((d, self.scenario_of(d)?))
    }

    /// The scenario of a draw made elsewhere (an adaptive curriculum's, over [`Self::sampler`]).
    pub fn scenario_of(&self, d: Draw) -> Result<Scenario, FormatError> {
        self.pool
            .record(d.index)?
            .scenario()
            .map_err(|e| FormatError::BadRecord {
                index: d.index,
                reason: e.to_string(),
            })
    }

    /// The sampler of the run's CR distribution × obstacle ratio.
    pub fn sampler(&self) -> &Sampler {
        &self.sampler
    }
}

/// Position draws per obstacle before giving up (the box is too small for the obstacles).
pub const MAX_PLACEMENT_TRIES: u32 = 10_000;

/// Errors of the box sampler.
#[derive(Debug, Clone, thiserror::Error, PartialEq)]
pub enum BoxError {
    /// The obstacles cannot be placed without overlap.
    #[error("cannot place {obstacles} obstacles without overlap in a box of edge {edge} m with R_coll {r_coll} m")]
    NoRoom {
        /// Obstacles.
        obstacles: usize,
        /// Box edge, m.
        edge: f32,
        /// Collision radius, m.
        r_coll: f32,
    },
    /// veer-core rejected the situation.
    #[error("{0}")]
    Core(#[from] veer_core::Error),
}

/// An initial box situation.
#[derive(Debug, Clone, PartialEq)]
pub struct BoxSituation {
    /// The agent: origin, heading 0, (u₀, 0, r₀).
    pub agent: State,
    /// The obstacles at t = 0, inside the box.
    pub obstacles: Vec<Obstacle>,
}

/// Seeded sampler of box situations for one preset.
#[derive(Debug, Clone)]
pub struct BoxSampler {
    preset: Preset,
    rules: BoxRules,
    seed: u64,
}

impl BoxSampler {
    /// A sampler for `preset` (ranges, R_coll) and `rules` (edge, obstacle count).
    pub fn new(preset: Preset, rules: BoxRules, seed: u64) -> Self {
        BoxSampler {
            preset,
            rules,
            seed,
        }
    }

    /// The rules.
    pub fn rules(&self) -> &BoxRules {
        &self.rules
    }

    /// Situation `index` (module docs).
    pub fn situation(&self, index: u64) -> Result<BoxSituation, BoxError> {
        let p = &self.preset;
        let mut rng = stream(self.seed, index);
        let u0 = uniform(&mut rng, p.u0.lo, p.u0.hi);
        let r0 = uniform(&mut rng, p.r0.lo, p.r0.hi);
        let agent = State::new(0.0, 0.0, 0.0, u0, 0.0, r0);
        let half = 0.5 * f64::from(self.rules.edge);
        // No initial overlap: by the episode's own collision test, with the agent and between
        // obstacles.
        let clear = |x: f32, y: f32, placed: &[Obstacle]| {
            !p.collides(x, y) && placed.iter().all(|o| !p.collides(o.x - x, o.y - y))
        };
        let mut obstacles: Vec<Obstacle> = Vec::with_capacity(self.rules.obstacles);
        for _ in 0..self.rules.obstacles {
            let mut tries = 0;
            let (x, y) = loop {
                let x = (-half + 2.0 * half * unit(&mut rng)) as f32;
                let y = (-half + 2.0 * half * unit(&mut rng)) as f32;
                if clear(x, y, &obstacles) {
                    break (x, y);
                }
                tries += 1;
                if tries >= MAX_PLACEMENT_TRIES {
                    return Err(BoxError::NoRoom {
                        obstacles: self.rules.obstacles,
                        edge: self.rules.edge,
                        r_coll: p.r_coll,
                    });
                }
            };
            let psi = (std::f64::consts::TAU * unit(&mut rng)) as f32;
            let speed = uniform(&mut rng, p.obstacle_speed.lo, p.obstacle_speed.hi).max(0.0);
            obstacles.push(Obstacle { x, y, psi, speed });
        }
        Ok(BoxSituation { agent, obstacles })
    }

    /// A box episode of `model` starting from situation `index`.
    pub fn episode<D: Dynamics>(&self, model: D, index: u64) -> Result<BoxEpisode<D>, BoxError> {
        let s = self.situation(index)?;
        Ok(BoxEpisode::new(model, self.rules, s.agent, &s.obstacles)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::with_model;

    #[test]
    fn situations_are_seeded_inside_the_box_and_overlap_free() {
        for kind in ModelKind::ALL {
            for profile in RiskProfile::ALL {
                situations_under(kind, profile);
            }
        }
    }

    /// Every model's own box (`BoxRules::for_preset`: 35 m for the point mass, 70 m for the
    /// robot, 3.5 km for the ship) holds its 5 obstacles without overlap.
    fn situations_under(kind: ModelKind, profile: RiskProfile) {
        let mut preset = kind.preset();
        preset.profile = profile;
        // Nothing within the profile's collision distance: R_coll (authors), 2·R_coll
        // (paper-text).
        let clear = preset.collision_distance();
        let rules = BoxRules::for_preset(&preset);
        let half = 0.5 * rules.edge;
        let s = BoxSampler::new(preset, rules, 3);
        for i in 0..500 {
            let a = s.situation(i).unwrap_or_else(|e| panic!("{kind} {i}: {e}"));
            assert_eq!(a, s.situation(i).unwrap());
            assert!(preset.u0.contains(a.agent.twist.u) && preset.r0.contains(a.agent.twist.r));
            assert_eq!(a.obstacles.len(), 5);
            for (j, o) in a.obstacles.iter().enumerate() {
                assert!(o.x.abs() <= half && o.y.abs() <= half, "{kind} {i}");
                assert!(o.x.hypot(o.y) >= clear, "{kind} {i}");
                assert!(preset.obstacle_speed.contains(o.speed));
                for p in &a.obstacles[..j] {
                    assert!((o.x - p.x).hypot(o.y - p.y) >= clear, "{kind} {i}");
                }
            }
        }
        assert_ne!(s.situation(0).unwrap(), s.situation(1).unwrap());
        // Feeds veer-core's episode.
        with_model!(kind, profile, |m| {
            let mut ep = s.episode(m, 7).unwrap();
            let t = ep.step(veer_core::state::Action::ZERO).unwrap();
            assert!(t.reward == 0.01 || t.reward == -1.0, "{kind}");
        });
        let tiny = BoxRules { edge: 5.0, ..rules };
        assert!(matches!(
            BoxSampler::new(preset, tiny, 0).situation(0),
            Err(BoxError::NoRoom { .. })
        ));
    }

    #[test]
    fn the_point_mass_box_cannot_hold_the_ships_obstacles() {
        // The regression behind `BoxRules::for_preset`: in the point mass's 35 m box the ship's
        // 5 discs of 300 m do not fit.
        let ship = ModelKind::Kvlcc2.preset();
        assert!(matches!(
            BoxSampler::new(ship, BoxRules::default(), 1).situation(0),
            Err(BoxError::NoRoom { .. })
        ));
    }
}
