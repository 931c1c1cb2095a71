//! The observation vector (paper eq. state_space, SPEC §3).
//!
//! s = (u/u_s, r/r_s, [v/u_s, ship only], then for each of [`SLOTS`] obstacle slots in ascending
//! TCPA: d/d_s, U_obst/u_s, θ/π, θ_obst/π, DCPA/d_s, TCPA/t_s), i.e. 20 values (21 for the ship).
//!
//! - θ = wrap(atan2(y_o − y, x_o − x) − ψ): bearing of the obstacle from the agent's heading.
//! - θ_obst = wrap(atan2(y − y_o, x − x_o) − ψ_o): bearing of the agent from the obstacle's heading.
//!   wrap maps to [−π, π), so both angle features lie in [−1, 1).
//! - DCPA/TCPA come from [`crate::cpa::predicted`] over the horizon t_scale, so TCPA/t_s ∈ [0, 1].
//! - Order: ascending TCPA, ties by ascending distance, then by input order. With more obstacles
//!   than slots, the [`SLOTS`] of lowest TCPA are kept (SPEC §7), with the same tie rule.
//! - Empty slots (fewer obstacles than slots) hold [`EMPTY_SLOT`]: a stationary obstacle
//!   [`EMPTY_DISTANCE`]·d_s dead astern, which is receding, so TCPA = 0 and DCPA = d. It is the
//!   same in training, validation and firmware, because this function is the only encoder.
//!
//! # Bounds
//! For finite inputs every feature is finite and in [−[`FEATURE_BOUND`], [`FEATURE_BOUND`]]:
//! the speeds and yaw rate are clipped there, d/d_s and DCPA/d_s lie in [0, FEATURE_BOUND]
//! (clipped), angles in [−1, 1), TCPA/t_s in [0, 1]. Clipping only touches values far outside
//! any scenario (10 d_s is 150 m for the point mass). Inputs must be finite and no larger than
//! [`MAX_INPUT`] in magnitude, and the preset's scales positive and finite; otherwise
//! [`Error`] says which.

use crate::cpa::{predicted, Cpa};
use crate::error::{finite, Error};
use crate::math::{atan2, hypot, wrap_angle};
use crate::obstacle::Obstacle;
use crate::preset::Preset;
use crate::state::State;
use core::f32::consts::PI;

/// Obstacle slots in the observation (N_max).
pub const SLOTS: usize = crate::scenario::MAX_OBSTACLES;
/// Values per obstacle slot.
pub const SLOT_LEN: usize = 6;
/// Largest observation length (the ship: 3 + 6·3 = 21).
pub const MAX_LEN: usize = 3 + SLOT_LEN * SLOTS;
/// Every feature lies in [−FEATURE_BOUND, FEATURE_BOUND].
pub const FEATURE_BOUND: f32 = 10.0;
pub use crate::limits::MAX_INPUT;
/// Distance of the empty-slot encoding, in units of d_s.
pub const EMPTY_DISTANCE: f32 = 5.0;
/// The empty-slot encoding (d/d_s, U_obst/u_s, θ/π, θ_obst/π, DCPA/d_s, TCPA/t_s).
pub const EMPTY_SLOT: [f32; SLOT_LEN] = [EMPTY_DISTANCE, 0.0, -1.0, 0.0, EMPTY_DISTANCE, 0.0];

/// A built observation: `len()` values (20, or 21 for the ship) in a fixed-size buffer.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Observation {
    values: [f32; MAX_LEN],
    len: usize,
}

/// One occupied slot: which input obstacle it shows, with its distance and CPA.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Slot {
    /// Index of the obstacle in the input slice.
    pub index: usize,
    /// Centre distance, m.
    pub distance: f32,
    /// DCPA and TCPA under the zero-input prediction.
    pub cpa: Cpa,
}

impl Slot {
    /// The ordering key: (TCPA, distance, index), compared lexicographically.
    fn before(&self, other: &Slot) -> bool {
        (self.cpa.tcpa, self.distance, self.index) < (other.cpa.tcpa, other.distance, other.index)
    }
}

impl Observation {
    /// The values.
    pub fn as_slice(&self) -> &[f32] {
        self.values.get(..self.len).unwrap_or(&self.values)
    }

    /// Number of values: 20, or 21 when the preset observes v.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Never true (an observation always has the agent's values); for API completeness.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Observation length for `preset`.
    pub fn len_for(preset: &Preset) -> usize {
        if preset.observe_v {
            MAX_LEN
        } else {
            MAX_LEN - 1
        }
    }

    /// Builds the observation of `agent` among `obstacles` (any number; see the module docs).
    pub fn build(preset: &Preset, agent: &State, obstacles: &[Obstacle]) -> Result<Self, Error> {
        Ok(Self::build_with_slots(preset, agent, obstacles)?.0)
    }

    /// [`Observation::build`], also returning the chosen slots in observation order (`None` for
    /// empty slots).
    pub fn build_with_slots(
        preset: &Preset,
        agent: &State,
        obstacles: &[Obstacle],
    ) -> Result<(Self, [Option<Slot>; SLOTS]), Error> {
        check_preset(preset)?;
        check_state(agent)?;
        let mut slots: [Option<Slot>; SLOTS] = [None; SLOTS];
        for (index, o) in obstacles.iter().enumerate() {
            check_obstacle(o)?;
            let slot = Slot {
                index,
                distance: hypot(o.x - agent.pose.x, o.y - agent.pose.y),
                cpa: predicted(agent, o, preset.t_scale),
            };
            insert_sorted(&mut slots, slot);
        }

        let mut values = [0.0; MAX_LEN];
        let mut w = values.iter_mut();
        let mut push = |x: f32| {
            if let Some(v) = w.next() {
                *v = x;
            }
        };
        let t = &agent.twist;
        push(clip(t.u / preset.u_scale));
        push(clip(t.r / preset.r_scale));
        if preset.observe_v {
            push(clip(t.v / preset.u_scale));
        }
        for slot in &slots {
            let features = match slot {
                Some(s) => match obstacles.get(s.index) {
                    Some(o) => slot_features(preset, agent, o, s),
                    None => EMPTY_SLOT,
                },
                None => EMPTY_SLOT,
            };
            for x in features {
                push(x);
            }
        }
        let len = Self::len_for(preset);
        Ok((Observation { values, len }, slots))
    }
}

/// Keeps the `SLOTS` smallest slots in order (insertion into a fixed array; no allocation).
fn insert_sorted(slots: &mut [Option<Slot>; SLOTS], mut slot: Slot) {
    for place in slots.iter_mut() {
        match place {
            None => {
                *place = Some(slot);
                return;
            }
            Some(held) if slot.before(held) => core::mem::swap(held, &mut slot),
            Some(_) => {}
        }
    }
}

fn slot_features(p: &Preset, agent: &State, o: &Obstacle, s: &Slot) -> [f32; SLOT_LEN] {
    let theta = wrap_angle(atan2(o.y - agent.pose.y, o.x - agent.pose.x) - agent.pose.psi);
    let theta_obst = wrap_angle(atan2(agent.pose.y - o.y, agent.pose.x - o.x) - o.psi);
    [
        clip(s.distance / p.d_scale),
        clip(o.speed / p.u_scale),
        angle(theta),
        angle(theta_obst),
        clip(s.cpa.dcpa / p.d_scale),
        (s.cpa.tcpa / p.t_scale).clamp(0.0, 1.0),
    ]
}

/// Clip into [−FEATURE_BOUND, FEATURE_BOUND].
#[inline]
fn clip(x: f32) -> f32 {
    x.clamp(-FEATURE_BOUND, FEATURE_BOUND)
}

/// A wrapped angle in [−π, π) as a feature in [−1, 1).
#[inline]
fn angle(a: f32) -> f32 {
    let f = a / PI;
    // a < π guarantees f < 1 mathematically; rounding could still give 1.0.
    if f >= 1.0 {
        -1.0
    } else {
        f.max(-1.0)
    }
}

fn check_state(s: &State) -> Result<(), Error> {
    s.bounded().map(|_| ())
}

fn check_obstacle(o: &Obstacle) -> Result<(), Error> {
    o.bounded().map(|_| ())
}

fn check_preset(p: &Preset) -> Result<(), Error> {
    for (x, what) in [
        (p.u_scale, "preset u_scale"),
        (p.r_scale, "preset r_scale"),
        (p.d_scale, "preset d_scale"),
        (p.t_scale, "preset t_scale"),
    ] {
        if finite(x, what)? <= 0.0 {
            return Err(Error::OutOfRange(what));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::{Dynamics, Kvlcc2, PointMass};

    #[test]
    fn layout_sorting_and_empty_slots() {
        let pm = PointMass::default();
        let p = pm.preset();
        let agent = State::new(0.0, 0.0, 0.0, 1.5, 0.0, 0.25);
        // Obstacle A receding behind (TCPA 0), B approaching head-on.
        let a = Obstacle {
            x: -6.0,
            y: 0.0,
            psi: core::f32::consts::PI,
            speed: 1.0,
        };
        let b = Obstacle {
            x: 15.0,
            y: 0.0,
            psi: core::f32::consts::PI,
            speed: 1.5,
        };
        let (obs, slots) = Observation::build_with_slots(p, &agent, &[b, a]).unwrap();
        let s = obs.as_slice();
        assert_eq!(s.len(), 20);
        assert_eq!(&s[..2], &[1.0, 0.5]);
        // Ascending TCPA: A (0) first, then B.
        assert_eq!(slots[0].map(|s| s.index), Some(1));
        assert_eq!(slots[1].map(|s| s.index), Some(0));
        assert!(slots[2].is_none());
        // A: d = 6 → 0.4; speed 1 → 1/1.5; θ = bearing π → −1; θ_obst: agent at bearing 0 from
        // A's position, A heads π → wrap(−π) = −π → −1; DCPA = d; TCPA = 0.
        let want_a = [0.4, 1.0 / 1.5, -1.0, -1.0, 0.4, 0.0];
        for (x, w) in s[2..8].iter().zip(want_a) {
            assert!((x - w).abs() < 1e-6, "{:?}", &s[2..8]);
        }
        assert_eq!(&s[14..20], &EMPTY_SLOT);
        // The ship observes v: 21 values.
        let ship = Kvlcc2::default();
        let obs = Observation::build(ship.preset(), &agent, &[a]).unwrap();
        assert_eq!(obs.len(), 21);
    }

    #[test]
    fn keeps_the_three_lowest_tcpa() {
        let pm = PointMass::default();
        let agent = State::new(0.0, 0.0, 0.0, 1.0, 0.0, 0.0);
        // Five stationary obstacles ahead at x = 2..=6: TCPA = x / 1 m/s.
        let obs: [Obstacle; 5] = core::array::from_fn(|i| Obstacle {
            x: 6.0 - i as f32,
            y: 1.0,
            psi: 0.0,
            speed: 0.0,
        });
        let (_, slots) = Observation::build_with_slots(pm.preset(), &agent, &obs).unwrap();
        let kept: [Option<usize>; 3] = slots.map(|s| s.map(|s| s.index));
        assert_eq!(kept, [Some(4), Some(3), Some(2)]);
    }

    #[test]
    fn rejects_bad_input() {
        let pm = PointMass::default();
        let agent = State::new(0.0, 0.0, 0.0, 1.0, 0.0, 0.0);
        let nan = Obstacle {
            x: f32::NAN,
            ..Obstacle::default()
        };
        assert!(matches!(
            Observation::build(pm.preset(), &agent, &[nan]),
            Err(Error::NonFinite(_))
        ));
        let far = Obstacle {
            x: 1e30,
            ..Obstacle::default()
        };
        assert_eq!(
            Observation::build(pm.preset(), &agent, &[far]),
            Err(Error::BeyondBound("obstacle x"))
        );
        let mut p = *pm.preset();
        p.d_scale = 0.0;
        assert!(matches!(
            Observation::build(&p, &agent, &[]),
            Err(Error::OutOfRange(_))
        ));
        // No obstacles at all is fine: three empty slots.
        let obs = Observation::build(pm.preset(), &agent, &[]).unwrap();
        assert_eq!(&obs.as_slice()[2..8], &EMPTY_SLOT);
    }
}
