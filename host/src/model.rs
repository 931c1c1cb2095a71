//! The three dynamics models by name, and dispatch from a runtime [`ModelKind`] to generic code.
//!
//! Every model's constants come from its veer-core `Default` (SPEC §2); nothing physical is
//! re-implemented here.

use veer_core::dynamics::{Bicycle, Kvlcc2, PointMass};
use veer_core::preset::{Preset, RiskProfile};

/// A dynamics model, as the CLI spells it: `point-mass`, `robot`, `kvlcc2`.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Hash,
    PartialOrd,
    Ord,
    clap::ValueEnum,
    serde::Serialize,
    serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum ModelKind {
    /// The paper's point mass (`veer_core::dynamics::PointMass`; inputs surge force, yaw torque).
    PointMass,
    /// The kinematic bicycle mobile robot (`veer_core::dynamics::Bicycle`; force, steering).
    Robot,
    /// The KVLCC2 tanker, MMG model (`veer_core::dynamics::Kvlcc2`; propeller rps, rudder).
    Kvlcc2,
}

impl ModelKind {
    /// All models.
    pub const ALL: [ModelKind; 3] = [ModelKind::PointMass, ModelKind::Robot, ModelKind::Kvlcc2];

    /// The name the CLI and the file headers use (equal to the preset's `name`).
    pub fn name(self) -> &'static str {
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

impl std::fmt::Display for ModelKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for ModelKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Self::from_name(s).ok_or_else(|| {
            format!("unknown model `{s}` (expected one of: point-mass, robot, kvlcc2)")
        })
    }
}

/// Parses a risk profile name for clap (`--profile authors|paper-text`).
pub fn parse_profile(s: &str) -> Result<RiskProfile, String> {
    RiskProfile::from_name(s)
        .ok_or_else(|| format!("unknown risk profile `{s}` (expected one of: authors, paper-text)"))
}

/// serde for a [`RiskProfile`] by its name (`#[serde(with = "veer_host::model::profile_name")]`).
pub mod profile_name {
    use veer_core::preset::RiskProfile;

    /// Writes the profile's name.
    pub fn serialize<S: serde::Serializer>(p: &RiskProfile, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(p.name())
    }

    /// Reads a profile name.
    pub fn deserialize<'de, D: serde::Deserializer<'de>>(d: D) -> Result<RiskProfile, D::Error> {
        let name = <String as serde::Deserialize>::deserialize(d)?;
        super::parse_profile(&name).map_err(serde::de::Error::custom)
    }
}

/// Runs generic code on the veer-core model of a [`ModelKind`], with its `Default` (SPEC) preset,
/// under the default risk profile or the one given:
///
/// ```
/// use veer_core::dynamics::Dynamics;
/// use veer_core::preset::RiskProfile;
/// use veer_host::{model::ModelKind, with_model};
/// let kind = ModelKind::Robot;
/// let dt = with_model!(kind, |m| m.preset().dt);
/// assert_eq!(dt, 0.1);
/// let d = with_model!(kind, RiskProfile::PaperText, |m| m.preset().collision_distance());
/// assert_eq!(d, 12.0);
/// ```
///
/// The body is compiled once per model (monomorphised), so it can call generic functions
/// `fn f<D: Dynamics>(model: D)`; every arm must evaluate to the same type.
#[macro_export]
macro_rules! with_model {
    ($kind:expr, |$m:ident| $body:expr) => {
        $crate::with_model!($kind, ::veer_core::preset::RiskProfile::default(), |$m| {
            $body
        })
    };
    ($kind:expr, $profile:expr, |$m:ident| $body:expr) => {{
        let profile: ::veer_core::preset::RiskProfile = $profile;
        match $kind {
            $crate::model::ModelKind::PointMass => {
                let mut $m = ::veer_core::dynamics::PointMass::default();
                $m.preset.profile = profile;
                $body
            }
            $crate::model::ModelKind::Robot => {
                let mut $m = ::veer_core::dynamics::Bicycle::default();
                $m.preset.profile = profile;
                $body
            }
            $crate::model::ModelKind::Kvlcc2 => {
                let mut $m = ::veer_core::dynamics::Kvlcc2::default();
                $m.preset.profile = profile;
                $body
            }
        }
    }};
}

#[cfg(test)]
mod tests {
    use super::*;
    use veer_core::dynamics::Dynamics;

    #[test]
    fn names_round_trip_and_match_presets() {
        for k in ModelKind::ALL {
            assert_eq!(ModelKind::from_name(k.name()), Some(k));
            assert_eq!(k.preset().name, k.name());
            let name = with_model!(k, |m| m.preset().name);
            assert_eq!(name, k.name());
            let parsed: ModelKind = k.name().parse().unwrap();
            assert_eq!(parsed, k);
            use clap::ValueEnum;
            assert_eq!(
                k.to_possible_value().map(|v| v.get_name().to_string()),
                Some(k.name().to_string())
            );
        }
        assert!("tanker".parse::<ModelKind>().is_err());
    }
}
