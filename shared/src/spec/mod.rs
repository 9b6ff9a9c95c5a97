//! The swimmer spec: one TOML file with sections `[swimmer]`, `[actuation]`, `[fluid]` and
//! `[run]`, parsed with serde (unknown keys refused), overridden by `--set key=value`, then
//! validated. Every key is documented in `docs/SPEC.md`.
//!
//! Loading is two steps, so that file values and overrides are checked the same way:
//! TOML text → `toml::Table` (+ overrides) → [`Spec`] → [`Spec::validate`].

mod actuation;
mod error;
mod fluid;
#[cfg(test)]
mod fuzz;
mod overrides;
mod run;
mod swimmer;

pub use actuation::{ActuationKind, ActuationSpec, LeadingEdge};
pub use error::{check, SpecError};
pub use fluid::{
    Backend, FluidSpec, MomentumExchange, Precision, Refill, StandaloneBody, StandaloneMotion,
    StandaloneSpec, SurfaceMethod, MAX_GRID_REYNOLDS,
};
pub use overrides::{apply_overrides, parse_override};
pub use run::RunSpec;
pub use swimmer::{Shape, SwimmerDerived, SwimmerSpec, POISSON_RATIO};

use serde::{Deserialize, Serialize};
use std::path::Path;

/// The keys that have no default (the pairs of which exactly one must be given), as the
/// built-in reference case sets them: T = 1, φ = 1.1 (seed Ch. 3).
pub const DEFAULT_SPEC: &str = "[swimmer]\nmass_ratio = 1.0\nfrequency_ratio = 1.1\n";

/// The `[coordinator]` section (coordinator/src/settings.rs): ignored by [`Spec`].
pub const COORDINATOR_SECTION: &str = "coordinator";

/// A complete, validated description of one case.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    /// The plate: shape, size, lattice, mass and stiffness.
    #[serde(default)]
    pub swimmer: SwimmerSpec,
    /// How the plate is driven.
    #[serde(default)]
    pub actuation: ActuationSpec,
    /// The lattice Boltzmann grids and the fluid.
    #[serde(default)]
    pub fluid: FluidSpec,
    /// Length of the run, subcycling and output.
    #[serde(default)]
    pub run: RunSpec,
}

impl Spec {
    /// Reads `path`, applies `overrides` (`key=value`) and validates.
    pub fn load(path: &Path, overrides: &[String]) -> Result<Spec, SpecError> {
        let text = std::fs::read_to_string(path).map_err(|source| SpecError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Spec::from_toml_str(&text, &path.display().to_string(), overrides)
    }

    /// Parses `text` (named `origin` in messages), applies `overrides` and validates.
    pub fn from_toml_str(
        text: &str,
        origin: &str,
        overrides: &[String],
    ) -> Result<Spec, SpecError> {
        let mut table: toml::Table =
            text.parse()
                .map_err(|e: toml::de::Error| SpecError::Syntax {
                    origin: origin.to_string(),
                    message: e.to_string().trim().to_string(),
                })?;
        apply_overrides(&mut table, overrides)?;
        // The coordinator's own section is read and validated by the coordinator alone, so
        // one spec file serves `coordinator`, `fluid` and `solid` alike.
        table.remove(COORDINATOR_SECTION);
        let spec: Spec =
            serde_path_to_error::deserialize(toml::Value::Table(table)).map_err(|e| {
                SpecError::Shape {
                    origin: origin.to_string(),
                    key: e.path().to_string(),
                    message: e.inner().to_string(),
                }
            })?;
        spec.validate()?;
        Ok(spec)
    }

    /// The built-in defaults (the seed's AR 2.5 reference plate, [`DEFAULT_SPEC`]) with
    /// `overrides` applied.
    pub fn from_overrides(overrides: &[String]) -> Result<Spec, SpecError> {
        Spec::from_toml_str(DEFAULT_SPEC, "built-in default spec", overrides)
    }

    /// Checks every section and the constraints between sections.
    pub fn validate(&self) -> Result<(), SpecError> {
        self.swimmer.validate()?;
        self.actuation.validate()?;
        self.run.validate()?;
        self.fluid.validate(self)?;
        // Needs the fluid (viscosity for φ → EI) and the run (Δt_s), so it comes last.
        self.swimmer.validate_with(self)?;
        Ok(())
    }

    /// Warnings for a valid spec, one sentence each (printed before a run starts).
    pub fn warnings(&self) -> Vec<String> {
        self.fluid.warnings()
    }

    /// The spec as TOML text (for summaries and checkpoints).
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).expect("a Spec always serialises")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_key_is_named() {
        let err = Spec::from_toml_str("[swimmer]\nlenght = 5.0\n", "t.toml", &[])
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("t.toml") && err.contains("swimmer.lenght"),
            "{err}"
        );
    }

    #[test]
    fn the_coordinator_section_is_left_to_the_coordinator() {
        let text = format!("{DEFAULT_SPEC}\n[coordinator]\nfollow_swimmer = false\n");
        let sets = [
            "coordinator.steady_periods=3".into(),
            "run.periods=2.0".into(),
        ];
        let spec = Spec::from_toml_str(&text, "t.toml", &sets).unwrap();
        assert_eq!(
            spec,
            Spec::from_overrides(&["run.periods=2.0".into()]).unwrap()
        );
        let typo = format!("{DEFAULT_SPEC}\n[coordinatr]\nx = 1\n");
        let err = Spec::from_toml_str(&typo, "t.toml", &[]).unwrap_err();
        assert!(err.to_string().contains("coordinatr"), "{err}");
    }

    #[test]
    fn override_is_validated_like_the_file() {
        let err = Spec::from_overrides(&["swimmer.aspect_ratio=-1".into()])
            .unwrap_err()
            .to_string();
        assert_eq!(err, "swimmer.aspect_ratio: must be > 0, got -1");
    }

    /// The case: μ = 10⁻¹² (τ = ½ + 3·10⁻¹²) ran on unrefused; now refused at the
    /// grid Reynolds limit, naming the key and the smallest viscosity that passes, which does.
    #[test]
    fn viscosity_too_close_to_tau_one_half_is_refused() {
        let err = Spec::from_overrides(&["fluid.viscosity=1e-12".into()])
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with(
                "fluid.viscosity: 0.000000000001 gives τ = ½ + 1.500e-12 on the coarse level"
            ),
            "{err}"
        );
        assert!(err.contains("stability limit 250"), "{err}");
        // The seed's case: Re_Δ = ω A0 / (μ/2) = 10 on the coarse level.
        let spec = Spec::from_overrides(&[]).unwrap();
        let re = spec.fluid.reference_speed(&spec) / (spec.fluid.viscosity / 2.0);
        assert!((re - 10.0).abs() < 1e-9, "{re}");
        // Just above and just below the limit, one level: μ = u / 250.
        let u = spec.fluid.reference_speed(&spec);
        let at = |mu: f64| {
            Spec::from_overrides(&["fluid.levels=1".into(), format!("fluid.viscosity={mu}")])
        };
        assert!(at(u / MAX_GRID_REYNOLDS * 1.001).is_ok());
        assert!(at(u / MAX_GRID_REYNOLDS * 0.999).is_err());
    }

    #[test]
    fn round_trip_through_toml() {
        let spec = Spec::from_overrides(&[]).unwrap();
        let again = Spec::from_toml_str(&spec.to_toml_string(), "round trip", &[]).unwrap();
        assert_eq!(spec, again);
    }
}
