//! `[swimmer]`: the plate's shape, size, lattice, mass and stiffness (docs/method.md §2.2).

use super::error::check;
use super::{Spec, SpecError};
use crate::sader;
use serde::{Deserialize, Serialize};

/// Poisson ratio of the triangular spring lattice (seed §2.1.2): fixed, not a spec key.
pub const POISSON_RATIO: f64 = 1.0 / 3.0;

/// Default margin of the stability bound: the default k_s puts V_p at half of Δs / Δt_s.
pub const DEFAULT_WAVE_MARGIN: f64 = 0.5;

/// Plan-form of the plate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Shape {
    /// Width w = L / AR.
    Rectangle,
    /// Leading-edge width w_l = L / AR, trailing-edge width w_t = w_l / w_R.
    Trapezoid,
}

/// `[swimmer]` keys. Lengths are in fine-grid lattice units (Δx = 1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SwimmerSpec {
    /// Plan-form.
    pub shape: Shape,
    /// Chord length L along x.
    pub length: f64,
    /// AR = L / w (L / w_l for a trapezoid).
    pub aspect_ratio: f64,
    /// w_R = w_l / w_t; 1 for a rectangle.
    pub width_ratio: f64,
    /// LSM node spacing Δs.
    pub node_spacing: f64,
    /// Thickness taper a = b_l / b_t (>= 1).
    pub taper_ratio: f64,
    /// Mass ratio T = ρ L / (ρ_s b̄); give this or `areal_density`.
    pub mass_ratio: Option<f64>,
    /// Mean areal density σ̄ = ρ_s b̄; give this or `mass_ratio`.
    pub areal_density: Option<f64>,
    /// φ = ω / ω_1f (Sader, docs/method.md eq. 43); give this or `bending_rigidity`.
    pub frequency_ratio: Option<f64>,
    /// EI_ref of a uniform plate of the mean thickness; give this or `frequency_ratio`.
    pub bending_rigidity: Option<f64>,
    /// Stretching spring constant k_s; when absent the solid picks a nearly inextensible
    /// value inside the Verlet stability bound.
    pub stretch_stiffness: Option<f64>,
    /// Dashpot coefficient α of eq. (18), in units of the critical value (see docs/SPEC.md).
    pub dashpot: f64,
    /// Bending dashpots (docs/method.md eq. 60): the damping ratio ζ_max of the lattice's
    /// fastest bending mode ω_max; stiffness-proportional, so a mode of frequency ω gets
    /// ζ_max ω / ω_max. 0 (default) leaves bending undamped, as the seed's plate is.
    pub bending_damping: f64,
    /// Bending-stiffness factor of the units on the sloped edges of a trapezoid (§2.2.2);
    /// 1 leaves them as the cell-area rule gives.
    pub sloped_edge_factor: f64,
}

impl Default for SwimmerSpec {
    fn default() -> Self {
        SwimmerSpec {
            shape: Shape::Rectangle,
            length: 50.0,
            aspect_ratio: 2.5,
            width_ratio: 1.0,
            node_spacing: 2.325,
            taper_ratio: 1.0,
            mass_ratio: None,
            areal_density: None,
            frequency_ratio: None,
            bending_rigidity: None,
            stretch_stiffness: None,
            dashpot: 0.01,
            bending_damping: 0.0,
            sloped_edge_factor: 1.0,
        }
    }
}

impl SwimmerSpec {
    /// Checks each key on its own (cross-section checks live in [`super::Spec::validate`]).
    pub fn validate(&self) -> Result<(), SpecError> {
        check::positive("swimmer.length", self.length)?;
        check::positive("swimmer.aspect_ratio", self.aspect_ratio)?;
        check::positive("swimmer.width_ratio", self.width_ratio)?;
        if self.shape == Shape::Rectangle && self.width_ratio != 1.0 {
            return Err(SpecError::invalid(
                "swimmer.width_ratio",
                format!(
                    "a rectangle has width_ratio = 1, got {} (use shape = \"trapezoid\")",
                    self.width_ratio
                ),
            ));
        }
        check::positive("swimmer.node_spacing", self.node_spacing)?;
        if self.node_spacing > self.length / 2.0 {
            return Err(SpecError::invalid(
                "swimmer.node_spacing",
                format!(
                    "must be at most length / 2 = {} so the plate has 3 node columns, got {}",
                    self.length / 2.0,
                    self.node_spacing
                ),
            ));
        }
        check::at_least("swimmer.taper_ratio", self.taper_ratio, 1.0)?;
        match (self.mass_ratio, self.areal_density) {
            (Some(t), None) => check::positive("swimmer.mass_ratio", t)?,
            (None, Some(s)) => check::positive("swimmer.areal_density", s)?,
            _ => {
                return Err(SpecError::invalid(
                    "swimmer.mass_ratio",
                    "give exactly one of swimmer.mass_ratio and swimmer.areal_density",
                ))
            }
        }
        match (self.frequency_ratio, self.bending_rigidity) {
            (Some(phi), None) => check::positive("swimmer.frequency_ratio", phi)?,
            (None, Some(ei)) => check::positive("swimmer.bending_rigidity", ei)?,
            _ => {
                return Err(SpecError::invalid(
                    "swimmer.frequency_ratio",
                    "give exactly one of swimmer.frequency_ratio and swimmer.bending_rigidity",
                ))
            }
        }
        if let Some(ks) = self.stretch_stiffness {
            check::positive("swimmer.stretch_stiffness", ks)?;
        }
        check::non_negative("swimmer.dashpot", self.dashpot)?;
        check::non_negative("swimmer.bending_damping", self.bending_damping)?;
        check::positive("swimmer.sloped_edge_factor", self.sloped_edge_factor)?;
        Ok(())
    }

    /// Checks that need other sections (the fluid for φ → EI, the run for Δt_s): the derived
    /// constants exist and the solid time step is stable, Δt_s < Δs / V_p (seed §2.1.2).
    pub fn validate_with(&self, spec: &Spec) -> Result<(), SpecError> {
        self.derived(spec).map(|_| ())
    }

    /// Mean width w̄: w for a rectangle, (w_l + w_t)/2 for a trapezoid (same area L w̄).
    pub fn mean_width(&self) -> f64 {
        0.5 * (self.leading_width() + self.trailing_width())
    }

    /// Thickness profile b(x)/b̄ of eq. (28), x from the leading edge.
    pub fn thickness_factor(&self, x: f64) -> f64 {
        let a = self.taper_ratio;
        2.0 / (a + 1.0) * (a - (a - 1.0) * (x / self.length).clamp(0.0, 1.0))
    }

    /// The constants the solid needs, derived from the spec and checked.
    pub fn derived(&self, spec: &Spec) -> Result<SwimmerDerived, SpecError> {
        let rho = spec.fluid.density();
        let sigma = self.mean_areal_density(rho);
        check::positive("swimmer.mass_ratio", sigma)?;
        let w = self.mean_width();
        let ei_ref = match (self.bending_rigidity, self.frequency_ratio) {
            (Some(ei), _) => ei,
            (None, Some(phi)) => {
                let strip = sader::Strip {
                    length: self.length,
                    width: w,
                    areal_density: sigma,
                    fluid_density: rho,
                    viscosity: spec.fluid.viscosity,
                };
                strip.rigidity_for_frequency(spec.actuation.omega() / phi)
            }
            (None, None) => f64::NAN,
        };
        if !(ei_ref.is_finite() && ei_ref > 0.0) {
            return Err(SpecError::invalid(
                "swimmer.frequency_ratio",
                format!("gives no positive finite bending rigidity (EI = {ei_ref})"),
            ));
        }
        // D = EI / (w (1 − ν²)) (eq. 26), k_b = 4 D / (3√3).
        let plate_d = ei_ref / (w * (1.0 - POISSON_RATIO * POISSON_RATIO));
        let bend_stiffness = 4.0 * plate_d / (3.0 * 3f64.sqrt());
        let dt = spec.run.solid_time_step();
        let ds = self.node_spacing;
        // The lightest material (trailing edge of a tapered plate) has the fastest waves.
        let sigma_min = sigma * self.thickness_factor(self.length);
        let stretch_stiffness = match self.stretch_stiffness {
            Some(ks) => ks,
            None => {
                let vp = DEFAULT_WAVE_MARGIN * ds / dt;
                4.0 * sigma_min * vp * vp / (3.0 * 3f64.sqrt())
            }
        };
        // 2D P-wave modulus of the spring lattice λ + 2μ = 3√3 k_s / 4 (λ = μ = √3 k_s / 4).
        let vp = (3.0 * 3f64.sqrt() * stretch_stiffness / (4.0 * sigma_min)).sqrt();
        if dt >= ds / vp {
            return Err(SpecError::invalid(
                "swimmer.stretch_stiffness",
                format!(
                    "unstable solid time step: Δt_s = {dt} (run.substeps = {}) must be < Δs / V_p = {} \
                     (k_s = {stretch_stiffness}, V_p = {vp}); lower k_s or raise run.substeps",
                    spec.run.substeps,
                    ds / vp
                ),
            ));
        }
        // The Verlet bound itself, ω_max Δt_s < 2 (with a 10 % margin), on the lattice's fastest
        // modes: in-plane ω² = 6 k_s / m on the lightest nodes (the zone-boundary mode of the
        // triangular spring lattice), out-of-plane ω² = 32 k_b / (m Δs²) where k_b/m ∝ b² is
        // largest (the leading edge); the seed's V_p bound alone allows k_s up to 4/3 of it.
        let cell = 0.5 * 3f64.sqrt() * ds * ds;
        let omega_stretch = (6.0 * stretch_stiffness / (sigma_min * cell)).sqrt();
        if omega_stretch * dt >= 1.8 {
            return Err(SpecError::invalid(
                "swimmer.stretch_stiffness",
                format!(
                    "unstable solid time step: in-plane waves of ω = {omega_stretch} need \
                     Δt_s < {}, got {dt}; lower k_s or raise run.substeps",
                    1.8 / omega_stretch
                ),
            ));
        }
        let b_max = self.thickness_factor(0.0);
        let omega_bend = (32.0 * bend_stiffness * b_max * b_max / (sigma * cell * ds * ds)).sqrt();
        if omega_bend * dt >= 1.8 {
            let key = if self.bending_rigidity.is_some() {
                "swimmer.bending_rigidity"
            } else {
                "swimmer.frequency_ratio"
            };
            return Err(SpecError::invalid(
                key,
                format!(
                    "unstable solid time step: bending waves of ω = {omega_bend} (EI = {ei_ref}) need \
                     Δt_s < {}, got {dt}; lower the rigidity, raise swimmer.node_spacing or run.substeps",
                    1.8 / omega_bend
                ),
            ));
        }
        // The bending dashpots damp the fastest bending mode at λ = 2 ζ ω.
        let wdt = omega_bend * dt;
        let room = max_damping_step(wdt);
        if 2.0 * self.bending_damping * wdt >= room {
            return Err(SpecError::invalid(
                "swimmer.bending_damping",
                format!(
                    "unstable solid time step: bending waves of ω = {omega_bend} at Δt_s = {dt} \
                     allow a damping ratio below {}, got {}; lower it or raise run.substeps",
                    room / (2.0 * wdt),
                    self.bending_damping
                ),
            ));
        }
        let m_mean = sigma * cell;
        let dashpot = self.dashpot * (2.0 * stretch_stiffness * m_mean).sqrt();
        // The link dashpots damp the in-plane zone-boundary mode (ω² = 6 k_s / m) at
        // λ = 6 α / m on the lightest nodes.
        let ldt = 6.0 * dashpot / (sigma_min * cell) * dt;
        let room = max_damping_step(omega_stretch * dt);
        if ldt >= room {
            return Err(SpecError::invalid(
                "swimmer.dashpot",
                format!(
                    "unstable solid time step: in-plane waves of ω = {omega_stretch} at Δt_s = {dt} \
                     allow a dashpot below {} of critical, got {}; lower it (bending is damped by \
                     swimmer.bending_damping) or raise run.substeps",
                    self.dashpot * room / ldt,
                    self.dashpot
                ),
            ));
        }
        Ok(SwimmerDerived {
            areal_density: sigma,
            mean_width: w,
            bending_rigidity: ei_ref,
            plate_rigidity: plate_d,
            bend_stiffness,
            stretch_stiffness,
            dashpot,
            bend_dashpot: 2.0 * self.bending_damping / omega_bend,
            p_wave_speed: vp,
        })
    }

    /// Mean areal density σ̄ = ρ_s b̄ for fluid density `rho` (σ̄ = ρ L / T).
    pub fn mean_areal_density(&self, rho: f64) -> f64 {
        match (self.mass_ratio, self.areal_density) {
            (_, Some(s)) => s,
            (Some(t), None) => rho * self.length / t,
            (None, None) => f64::NAN,
        }
    }

    /// Leading-edge width w_l = L / AR (the width of a rectangle).
    pub fn leading_width(&self) -> f64 {
        self.length / self.aspect_ratio
    }

    /// Trailing-edge width w_t = w_l / w_R.
    pub fn trailing_width(&self) -> f64 {
        self.leading_width() / self.width_ratio
    }
}

/// The largest λ Δt the leapfrog allows for a mode of ω Δt = `w_dt` damped at rate λ at the
/// half-step velocity: (ω Δt)² + 2 λ Δt < 4 (Jury's conditions), with the 10 % margin of the
/// undamped bound.
fn max_damping_step(w_dt: f64) -> f64 {
    0.5 * (0.9 * 4.0 - w_dt * w_dt)
}

/// Constants derived from `[swimmer]` with the other sections (lattice units).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SwimmerDerived {
    /// Mean areal density σ̄ = ρ_s b̄.
    pub areal_density: f64,
    /// Mean width w̄.
    pub mean_width: f64,
    /// EI_ref of the uniform plate of mean thickness and width w̄.
    pub bending_rigidity: f64,
    /// Plate rigidity D = EI_ref / (w̄ (1 − ν²)) of the mean thickness (eq. 26).
    pub plate_rigidity: f64,
    /// k_b of a full bending unit at the mean thickness, 4 D / (3√3).
    pub bend_stiffness: f64,
    /// k_s of a full stretching spring.
    pub stretch_stiffness: f64,
    /// Dashpot coefficient α of eq. (18) in force per velocity.
    pub dashpot: f64,
    /// β = 2 ζ_max / ω_max of the bending dashpots (eq. 60), in fluid steps.
    pub bend_dashpot: f64,
    /// P-wave speed of the lightest material, √(3√3 k_s / (4 σ_min)).
    pub p_wave_speed: f64,
}

#[cfg(test)]
mod tests {
    use crate::sader::Strip;
    use crate::Spec;

    fn spec(sets: &[&str]) -> Result<Spec, crate::SpecError> {
        let s: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        Spec::from_overrides(&s)
    }

    /// φ → EI goes through Sader's formula: the strip of the derived EI has ω_1f = ω/φ.
    #[test]
    fn frequency_ratio_gives_the_sader_rigidity() {
        let s = spec(&["swimmer.frequency_ratio=1.7"]).unwrap();
        let d = s.swimmer.derived(&s).unwrap();
        let strip = Strip {
            length: 50.0,
            width: 20.0,
            areal_density: 50.0,
            fluid_density: 1.0,
            viscosity: s.fluid.viscosity,
        };
        let w1f = strip.fluid_frequency(d.bending_rigidity);
        assert!((w1f - s.actuation.omega() / 1.7).abs() < 1e-9 * w1f);
        // D = EI/(w (1 − ν²)), k_b = 4D/(3√3).
        assert!((d.bend_stiffness * 3.0 * 3f64.sqrt() / 4.0 - d.plate_rigidity).abs() < 1e-9);
    }

    /// The taper profile (eq. 28) has mean 1 and ratio a between the ends.
    #[test]
    fn thickness_profile_has_mean_one() {
        let s = spec(&["swimmer.taper_ratio=5"]).unwrap().swimmer;
        let n = 10_000;
        let mean: f64 = (0..n)
            .map(|k| s.thickness_factor((k as f64 + 0.5) / n as f64 * s.length))
            .sum::<f64>()
            / n as f64;
        assert!((mean - 1.0).abs() < 1e-9);
        assert!((s.thickness_factor(0.0) / s.thickness_factor(s.length) - 5.0).abs() < 1e-12);
    }

    /// Bending dashpots: β = 2 ζ_max / ω_max, and ζ_max beyond the damped leapfrog's bound
    /// (ω Δt)² + 4 ζ ω Δt < 0.9 · 4 or below 0 is refused naming the key.
    #[test]
    fn bending_damping_is_checked_against_the_leapfrog_bound() {
        let s = spec(&["swimmer.bending_damping=0.5"]).unwrap();
        let d = s.swimmer.derived(&s).unwrap();
        let cell = 0.5 * 3f64.sqrt() * s.swimmer.node_spacing.powi(2);
        let w =
            (32.0 * d.bend_stiffness / (d.areal_density * cell)).sqrt() / s.swimmer.node_spacing;
        assert!((d.bend_dashpot - 1.0 / w).abs() < 1e-12 / w);
        let wdt = w * s.run.solid_time_step();
        let limit = (3.6 - wdt * wdt) / (4.0 * wdt);
        let ok = format!("swimmer.bending_damping={}", 0.99 * limit);
        assert!(spec(&[&ok]).is_ok());
        for bad in [1.01 * limit, -0.1] {
            let err = spec(&[&format!("swimmer.bending_damping={bad}")])
                .unwrap_err()
                .to_string();
            assert!(err.starts_with("swimmer.bending_damping:"), "{err}");
        }
    }

    /// Link dashpots: with the default k_s (ω Δt_s = 2/√3 for the in-plane zone-boundary
    /// mode) λ Δt_s = 4 α' on a uniform plate (α' in units of critical), so the damped
    /// leapfrog's bound 4/3 + 8 α' < 0.9 · 4 admits α' < 0.283: the reduced studies' 0.2 runs
    /// and 0.4, which diverged at step 5 in the coupled run, is refused naming the key.
    #[test]
    fn link_dashpot_is_checked_against_the_leapfrog_bound() {
        let at = |a: f64| spec(&[&format!("swimmer.dashpot={a}")]);
        assert!(at(0.2).is_ok());
        assert!(at(0.28).is_ok());
        let err = at(0.29).unwrap_err().to_string();
        assert!(
            err.starts_with("swimmer.dashpot: unstable solid time step"),
            "{err}"
        );
        assert!(at(0.4).is_err());
    }

    /// An unstable time step is refused with the key and the bound.
    #[test]
    fn unstable_time_step_is_refused() {
        // Loading validates the time step, so the spec itself is refused.
        let err = spec(&["swimmer.stretch_stiffness=1e6"])
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with("swimmer.stretch_stiffness: unstable solid time step"),
            "{err}"
        );
        let both = "[swimmer]\nmass_ratio = 1\nbending_rigidity = 1e4\nfrequency_ratio = 1\n";
        let err = Spec::from_toml_str(both, "t", &[]).unwrap_err().to_string();
        assert!(
            err.contains("give exactly one"),
            "both rigidity keys given: {err}"
        );
        let err = Spec::from_toml_str(
            "[swimmer]\nmass_ratio = 1\nbending_rigidity = 1e8\n",
            "t",
            &[],
        )
        .unwrap_err()
        .to_string();
        assert!(
            err.starts_with("swimmer.bending_rigidity: unstable solid time step"),
            "{err}"
        );
        let s = spec(&[]).unwrap();
        assert!(s.swimmer.validate_with(&s).is_ok());
    }
}
