//! The controller: the one call robot firmware makes each control period.
//!
//! [`Controller::command`] takes the own state and the measured obstacles, builds the paper's
//! observation with [`Observation::build`] (the very function training used), runs the policy
//! and maps its action to the model's physical input with [`Dynamics::input`].
//!
//! A sensor model plugs in through [`Sensing`] and [`Controller::sensed_action`]: it decides what
//! is measured of the true obstacles and may change the observation's values before the policy
//! sees them; the observation itself is still built here, by the same function.
//!
//! Invariants: the policy's input length equals the model's observation length (checked once in
//! [`Controller::new`]); no allocation; every bad measurement (NaN, infinite, absurdly large) is
//! an [`Error`], never a panic and never a command.
//!
//! Stack: the policy's scratch dominates. Painted high-water marks on the Cortex-M4F
//! (thumbv7em, release; `firmware-sim/firmware/README.md`): 1,816 bytes for an int8 forward (two
//! 256-byte i16 activation buffers, 512 bytes of accumulators, frames), 2,284 bytes for an f32
//! forward (two 1 KiB vectors); building the observation adds its 84-byte vector and a few
//! frames.

use crate::dynamics::Dynamics;
use crate::error::Error;
use crate::limits::MAX_OBSTACLES;
use crate::observation::{Observation, MAX_LEN, SLOTS, SLOT_LEN};
use crate::obstacle::Obstacle;
use crate::policy::Policy;
use crate::state::{Action, State};
use heapless::Vec;

/// A sensor model between the world and the policy (veer-sim's noise models implement it).
pub trait Sensing {
    /// The obstacles as measured from the true ones (dropped, displaced, or exact).
    fn measure(&mut self, truth: &[Obstacle]) -> Vec<Obstacle, MAX_OBSTACLES>;
    /// Changes the observation's `values` in place before the policy acts: the `own_len`
    /// own-state features come first, then the slots; `occupied[k]` says whether slot k holds an
    /// obstacle (an empty slot's constant pattern is left alone by the paper's noise).
    fn perturb(&mut self, values: &mut [f32], own_len: usize, occupied: &[bool; SLOTS]);
}

/// What [`Controller::sensed_action`] decided, and from what.
#[derive(Debug, Clone, PartialEq)]
pub struct Sensed {
    /// The normalised action.
    pub action: Action,
    /// The obstacles as the sensor measured them.
    pub measured: Vec<Obstacle, MAX_OBSTACLES>,
    input: [f32; MAX_LEN],
    input_len: usize,
}

impl Sensed {
    /// The policy's input: the observation of the measured obstacles after the sensor's
    /// perturbation (without noise, `Observation::build` of the true state).
    pub fn input(&self) -> &[f32] {
        self.input.get(..self.input_len).unwrap_or(&self.input)
    }
}

/// A policy bound to a dynamics model.
#[derive(Debug, Clone)]
pub struct Controller<P, D> {
    policy: P,
    model: D,
}

impl<P: Policy, D: Dynamics> Controller<P, D> {
    /// Binds `policy` to `model`. Errors: [`Error::WrongInputLen`] if the policy does not take the
    /// model's observation length.
    pub fn new(policy: P, model: D) -> Result<Self, Error> {
        let expected = Observation::len_for(model.preset());
        if policy.input_len() != expected {
            return Err(Error::WrongInputLen {
                expected,
                given: policy.input_len(),
            });
        }
        Ok(Controller { policy, model })
    }

    /// The policy.
    pub fn policy(&self) -> &P {
        &self.policy
    }

    /// The model.
    pub fn model(&self) -> &D {
        &self.model
    }

    /// The normalised action a ∈ [−1, 1]² for `own` among the measured `obstacles`.
    pub fn action(&self, own: &State, obstacles: &[Obstacle]) -> Result<Action, Error> {
        let obs = Observation::build(self.model.preset(), own, obstacles)?;
        self.policy.act(obs.as_slice())
    }

    /// The action for `own` among the true obstacles `truth` as `sensing` reports them: measure,
    /// build the observation ([`Observation::build_with_slots`], the function behind
    /// [`Controller::action`]), let `sensing` perturb it, act. Returns the action, what was
    /// measured and what the policy saw.
    pub fn sensed_action(
        &self,
        own: &State,
        truth: &[Obstacle],
        sensing: &mut impl Sensing,
    ) -> Result<Sensed, Error> {
        let measured = sensing.measure(truth);
        let (obs, slots) = Observation::build_with_slots(self.model.preset(), own, &measured)?;
        let mut values = [0.0f32; MAX_LEN];
        let n = obs.len().min(MAX_LEN);
        let (head, _) = values.split_at_mut(n);
        head.copy_from_slice(obs.as_slice());
        let own_len = n.saturating_sub(SLOTS * SLOT_LEN);
        sensing.perturb(head, own_len, &slots.map(|s| s.is_some()));
        Ok(Sensed {
            action: self.policy.act(head)?,
            measured,
            input: values,
            input_len: n,
        })
    }

    /// The physical command for `own` among the measured `obstacles`: the call made each control
    /// period.
    pub fn command(&self, own: &State, obstacles: &[Obstacle]) -> Result<D::Input, Error> {
        Ok(self.model.input(self.action(own, obstacles)?))
    }
}
