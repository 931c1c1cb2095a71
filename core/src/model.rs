//! The three dynamics models by name: the one [`ModelKind`] that scenario-file headers, actor
//! files, both CLIs and the firmware use to say which model a thing is for.
//!
//! Every model's constants come from its `Default` in [`crate::dynamics`] (SPEC §2); this enum
//! only names them. With the `serde` feature it (de)serialises by name (`point-mass`, `robot`,
//! `kvlcc2`); with the `clap` feature it is a `clap::ValueEnum` under the same names.

use crate::dynamics::{Bicycle, Kvlcc2, PointMass};
use crate::preset::Preset;
use core::fmt;

/// A dynamics model, as the CLI and the file headers spell it: `point-mass`, `robot`, `kvlcc2`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "kebab-case")
)]
pub enum ModelKind {
    // The CLI's help says it in words of its own: rustdoc's links would show as `[`PointMass`]`.
    /// The paper's point mass ([`PointMass`]; inputs surge force, yaw torque).
    #[cfg_attr(
        feature = "clap",
        value(help = "the paper's point mass (inputs: surge force, yaw torque)")
    )]
    PointMass,
    /// The kinematic bicycle mobile robot ([`Bicycle`]; force, steering).
    #[cfg_attr(
        feature = "clap",
        value(help = "the kinematic bicycle mobile robot (inputs: force, steering)")
    )]
    Robot,
    /// The KVLCC2 tanker, MMG model ([`Kvlcc2`]; propeller rps, rudder).
    #[cfg_attr(
        feature = "clap",
        value(help = "the KVLCC2 tanker, MMG model (inputs: propeller rps, rudder)")
    )]
    Kvlcc2,
}

impl ModelKind {
    /// All models.
    pub const ALL: [ModelKind; 3] = [ModelKind::PointMass, ModelKind::Robot, ModelKind::Kvlcc2];

    /// The name the CLI and the file headers use (equal to the preset's `name`).
    pub const fn name(self) -> &'static str {
        match self {
            ModelKind::PointMass => "point-mass",
            ModelKind::Robot => "robot",
            ModelKind::Kvlcc2 => "kvlcc2",
        }
    }

    /// The model of a name, if any.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }

    /// The model's SPEC §2 preset (under the default risk profile, `authors`).
    pub fn preset(self) -> Preset {
        match self {
            ModelKind::PointMass => PointMass::default().preset,
            ModelKind::Robot => Bicycle::default().preset,
            ModelKind::Kvlcc2 => Kvlcc2::default().preset,
        }
    }
}

impl fmt::Display for ModelKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A name that is no model's.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct UnknownModel;

impl fmt::Display for UnknownModel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("unknown model (expected one of: point-mass, robot, kvlcc2)")
    }
}

#[cfg(feature = "std")]
impl std::error::Error for UnknownModel {}

impl core::str::FromStr for ModelKind {
    type Err = UnknownModel;
    fn from_str(s: &str) -> Result<Self, UnknownModel> {
        Self::from_name(s).ok_or(UnknownModel)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_match_presets() {
        for k in ModelKind::ALL {
            assert_eq!(ModelKind::from_name(k.name()), Some(k));
            assert_eq!(k.preset().name, k.name());
            assert_eq!(k.name().parse::<ModelKind>(), Ok(k));
        }
        assert_eq!("tanker".parse::<ModelKind>(), Err(UnknownModel));
    }
}
