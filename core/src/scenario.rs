//! A scenario: the agent's initial state and 1 to [`MAX_OBSTACLES`] linear obstacles.
//!
//! A [`Scenario`] can only be built through [`Scenario::new`], which checks every value, so a
//! `Scenario` in hand is always valid: finite, 1..=3 obstacles, non-negative obstacle speeds.

use crate::error::Error;
use crate::obstacle::Obstacle;
use crate::state::State;
use heapless::Vec;

// Defined in the leaf `limits`, so that `error` can name it without importing this module.
pub use crate::limits::MAX_OBSTACLES;

/// The agent's initial state and the obstacles.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Scenario {
    agent: State,
    obstacles: Vec<Obstacle, MAX_OBSTACLES>,
}

impl Scenario {
    /// A scenario. Errors: a non-finite value, a position, velocity or yaw rate beyond
    /// [`MAX_INPUT`](crate::observation::MAX_INPUT) (which the observation refuses), a negative
    /// obstacle speed, no obstacle, or more than [`MAX_OBSTACLES`].
    pub fn new(agent: State, obstacles: &[Obstacle]) -> Result<Self, Error> {
        // Bounded, not only finite: a scenario must be one the observation accepts.
        let agent = agent.bounded()?;
        if obstacles.is_empty() {
            return Err(Error::NoObstacles);
        }
        let mut held = Vec::new();
        for o in obstacles {
            held.push(o.bounded()?)
                .map_err(|_| Error::TooManyObstacles {
                    given: obstacles.len(),
                })?;
        }
        Ok(Scenario {
            agent,
            obstacles: held,
        })
    }

    /// The agent's initial state.
    pub fn agent(&self) -> &State {
        &self.agent
    }

    /// The obstacles at t = 0 (1..=3 of them).
    pub fn obstacles(&self) -> &[Obstacle] {
        &self.obstacles
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_bad_scenarios() {
        let a = State::new(0.0, 0.0, 0.0, 1.0, 0.0, 0.0);
        let o = Obstacle::default();
        assert_eq!(Scenario::new(a, &[]), Err(Error::NoObstacles));
        assert_eq!(
            Scenario::new(a, &[o; 7]),
            Err(Error::TooManyObstacles { given: 7 })
        );
        let nan = State {
            twist: crate::state::Twist::new(f32::NAN, 0.0, 0.0),
            ..a
        };
        assert!(matches!(Scenario::new(nan, &[o]), Err(Error::NonFinite(_))));
        // Beyond the observation's bound: refused here already (issue 13: imported, then
        // refused by eval).
        let far = Obstacle { x: 1e30, ..o };
        assert_eq!(
            Scenario::new(a, &[far]),
            Err(Error::BeyondBound("obstacle x"))
        );
        let spin = State::new(0.0, 0.0, 0.0, 1.0, 0.0, 1e30);
        assert_eq!(
            Scenario::new(spin, &[o]),
            Err(Error::BeyondBound("state r"))
        );
        let back = Obstacle { speed: -1.0, ..o };
        assert!(matches!(
            Scenario::new(a, &[back]),
            Err(Error::OutOfRange(_))
        ));
        assert_eq!(
            Scenario::new(a, &[o; 3]).map(|s| s.obstacles().len()),
            Ok(3)
        );
    }
}
