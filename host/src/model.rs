//! The three dynamics models by name (veer-core's [`ModelKind`], with its `serde` and `clap`
//! features), and dispatch from a runtime [`ModelKind`] to generic code.
//!
//! Every model's constants come from its veer-core `Default` (SPEC §2); nothing physical is
//! re-implemented here.

use veer_core::preset::RiskProfile;

pub use veer_core::model::ModelKind;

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
    fn dispatch_and_clap_use_the_model_names() {
        for k in ModelKind::ALL {
            let name = with_model!(k, |m| m.preset().name);
            assert_eq!(name, k.name());
            use clap::ValueEnum;
            assert_eq!(
                k.to_possible_value().map(|v| v.get_name().to_string()),
                Some(k.name().to_string())
            );
        }
    }

    #[test]
    fn serde_uses_the_cli_names() {
        for k in ModelKind::ALL {
            let json = serde_json::to_string(&k).unwrap();
            assert_eq!(json, format!("\"{}\"", k.name()));
            assert_eq!(serde_json::from_str::<ModelKind>(&json).unwrap(), k);
        }
    }
}
