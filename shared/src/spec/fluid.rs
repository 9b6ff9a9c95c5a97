//! `[fluid]`: the lattice Boltzmann grids, the fluid, and the standalone fluid-only mode
//! (docs/SPEC.md documents every key; docs/method.md the method, seed §2.1).
//!
//! Geometry is cell-centred in fine lattice units measured from the coarse box's lower corner:
//! coarse node i sits at 2i + 1 (Δc = 2), fine node j at `fine_offset + j + ½` (Δf = 1). With
//! an even `fine_offset` every coarse cell holds 2 × 2 × 2 fine cells and coarse nodes fall
//! between fine nodes, the staggering the seed's multi-step coupling needs (§2.1.4).

use super::error::check;
use super::{Spec, SpecError};
use serde::{Deserialize, Serialize};

/// Floating-point type of the stored populations.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Precision {
    /// 4 bytes per population, stored as deviations from rest.
    F32,
    /// 8 bytes per population.
    F64,
    /// 2 bytes per population: IEEE binary16 of the deviation times 2¹⁵, computed in f32
    /// (docs/method.md, "16-bit population storage").
    F16s,
    /// 2 bytes per population: the 1-4-11 format of Lehmann et al. (2022), computed in f32.
    F16c,
}

impl Precision {
    /// The key's value as written in a spec.
    pub fn as_str(&self) -> &'static str {
        match self {
            Precision::F32 => "f32",
            Precision::F64 => "f64",
            Precision::F16s => "f16s",
            Precision::F16c => "f16c",
        }
    }

    /// Whether populations are stored in 16 bits.
    pub fn is_16_bit(&self) -> bool {
        matches!(self, Precision::F16s | Precision::F16c)
    }
}

/// Where the fluid runs (docs/method.md, "The GPU backend").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Backend {
    /// The CPU kernels, the reference.
    Cpu,
    /// The wgpu backend (a build with the `gpu` feature): one periodic level in f32.
    Gpu,
}

impl Backend {
    /// The key's value as written in a spec.
    pub fn as_str(&self) -> &'static str {
        match self {
            Backend::Cpu => "cpu",
            Backend::Gpu => "gpu",
        }
    }
}

/// How a node the moving surface sweeps over gets the populations of its new side
/// (docs/method.md, "Refill of swept nodes").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Refill {
    /// Equilibrium at the wall velocity and the mean density of the new side's neighbours.
    Equilibrium,
    /// Velocity interpolated between the wall and the fluid neighbour along the normal, that
    /// neighbour's density and non-equilibrium part (Caiazzo 2008).
    Extrapolation,
}

impl Refill {
    /// The key's value as written in a spec.
    pub fn as_str(&self) -> &'static str {
        match self {
            Refill::Equilibrium => "equilibrium",
            Refill::Extrapolation => "extrapolation",
        }
    }
}

/// How the moving surface imposes its velocity on the fluid (docs/method.md, "Immersed
/// boundary").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SurfaceMethod {
    /// Interpolated bounce-back on the links the surface cuts, with the refill of swept nodes
    /// (`fluid.refill`, `fluid.momentum_exchange`, `fluid.link_ramp`).
    Links,
    /// Immersed boundary: the surface's velocity imposed on the nodes around it through
    /// Peskin's 4-point kernel by multi-direct forcing (`fluid.immersed_iterations`).
    Immersed,
}

impl SurfaceMethod {
    /// The key's value as written in a spec.
    pub fn as_str(&self) -> &'static str {
        match self {
            SurfaceMethod::Links => "links",
            SurfaceMethod::Immersed => "immersed",
        }
    }
}

/// The force a cut link books on the surface (docs/method.md, "Momentum exchange").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MomentumExchange {
    /// c_i (f_i* + f_ī): the fluid's own momentum change, so the coupled balance closes.
    Plain,
    /// Wen et al. (2014): (c_i − u_w) f_i* − (c_ī − u_w) f_ī on links, and the refill's
    /// momentum taken relative to the wall.
    Galilean,
}

impl MomentumExchange {
    /// The key's value as written in a spec.
    pub fn as_str(&self) -> &'static str {
        match self {
            MomentumExchange::Plain => "plain",
            MomentumExchange::Galilean => "galilean",
        }
    }
}

/// The body the standalone mode moves through the fluid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StandaloneBody {
    /// The undeformed `[swimmer]` plate (rectangle or trapezoid), leading edge at `position`.
    Plate,
    /// A closed triangulated sphere of `sphere_radius` centred at `position`.
    Sphere,
}

impl StandaloneBody {
    /// The key's value as written in a spec.
    pub fn as_str(&self) -> &'static str {
        match self {
            StandaloneBody::Plate => "plate",
            StandaloneBody::Sphere => "sphere",
        }
    }
}

/// How the standalone mode moves the body.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StandaloneMotion {
    /// Held still (a fixed body in the `free_stream`).
    Fixed,
    /// Rigid translation at constant `velocity`.
    Translate,
    /// Rigid plunge z(t) = A0 cos ωt of the whole undeformed body with the `[actuation]`
    /// amplitude and period, plus rotation α(t) = α0 cos(ωt + ψ) about the x axis through
    /// `position` when `actuation.rotation_amplitude` ≠ 0, plus `velocity` t.
    Plunge,
}

impl StandaloneMotion {
    /// The key's value as written in a spec.
    pub fn as_str(&self) -> &'static str {
        match self {
            StandaloneMotion::Fixed => "fixed",
            StandaloneMotion::Translate => "translate",
            StandaloneMotion::Plunge => "plunge",
        }
    }
}

/// `[fluid.standalone]`: the prescribed body of `fluid run` (the fluid tested alone).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StandaloneSpec {
    /// Plate or sphere.
    pub body: StandaloneBody,
    /// Fixed, translating or plunging.
    pub motion: StandaloneMotion,
    /// Reference point at t = 0 (plate: leading-edge centre; sphere: centre), fine units in
    /// the global frame. Absent: the seed's placement, 50 units behind the fine box's −x face,
    /// centred in y and z.
    pub position: Option<[f64; 3]>,
    /// Rigid translation velocity, fine units per fluid step.
    pub velocity: [f64; 3],
    /// Sphere radius, fine units.
    pub sphere_radius: f64,
    /// Fluid steps to run; absent: `run.periods × actuation.period`.
    pub steps: Option<u64>,
}

impl Default for StandaloneSpec {
    fn default() -> Self {
        StandaloneSpec {
            body: StandaloneBody::Plate,
            motion: StandaloneMotion::Plunge,
            position: None,
            velocity: [0.0; 3],
            sphere_radius: 5.0,
            steps: None,
        }
    }
}

/// `[fluid]` keys. Cell counts are node counts; lengths in fine lattice units.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FluidSpec {
    /// Coarse-grid node counts N_c (x, y, z); spacing Δc = 2.
    pub coarse_cells: [usize; 3],
    /// Fine-grid node counts N_f (x, y, z); spacing Δf = 1; each even.
    pub fine_cells: [usize; 3],
    /// Position of the fine box's lower faces in fine units from the coarse box's lower faces;
    /// even integers (whole coarse cells).
    pub fine_offset: [f64; 3],
    /// Grid levels: 2 (coarse box with the fine box inside, the seed's set-up) or 1 (the fine
    /// box alone, periodic).
    pub levels: u8,
    /// Dynamic viscosity μ (ρ = 1, so also ν) in fine lattice units; τ_LB = 3μ + ½ on the fine
    /// grid must exceed ½.
    pub viscosity: f64,
    /// Initial uniform velocity of the whole fluid, fine lattice units per fluid step.
    pub free_stream: [f64; 3],
    /// Uniform body-force density on the whole fluid (fine units), e.g. to drive a channel.
    pub body_force: [f64; 3],
    /// Population storage type.
    pub precision: Precision,
    /// Where the fluid runs.
    pub backend: Backend,
    /// Fluid steps between scans for NaN and Mach > 0.3 (0 disables).
    pub check_interval: u64,
    /// How the surface imposes its velocity: cut links or an immersed boundary.
    pub surface_method: SurfaceMethod,
    /// Multi-direct forcing sweeps per fluid step of the immersed boundary (1–50).
    pub immersed_iterations: u32,
    /// Refill of nodes the surface sweeps over.
    pub refill: Refill,
    /// Momentum exchange on cut links.
    pub momentum_exchange: MomentumExchange,
    /// Fluid steps over which a link the surface's edge newly covers is ramped in from
    /// streaming to bounce-back (0 or 1: at once).
    pub link_ramp: u32,
    /// Memory the fluid may use, GiB; absent: 90 % of what the machine reports available.
    pub memory_limit_gib: Option<f64>,
    /// The standalone mode's prescribed body.
    pub standalone: StandaloneSpec,
}

impl Default for FluidSpec {
    fn default() -> Self {
        FluidSpec {
            coarse_cells: [400, 150, 200],
            fine_cells: [200, 100, 150],
            // −x face 40 units in (seed §2.1.3); centred in y; z as near centre as an even
            // offset allows ((400 − 150)/2 = 125 → 124).
            fine_offset: [40.0, 100.0, 124.0],
            levels: 2,
            viscosity: std::f64::consts::PI / 1000.0,
            free_stream: [0.0; 3],
            body_force: [0.0; 3],
            precision: Precision::F32,
            backend: Backend::Cpu,
            check_interval: 50,
            surface_method: SurfaceMethod::Links,
            immersed_iterations: 4,
            refill: Refill::Extrapolation,
            momentum_exchange: MomentumExchange::Plain,
            link_ramp: 4,
            memory_limit_gib: None,
            standalone: StandaloneSpec::default(),
        }
    }
}

const AXES: [&str; 3] = ["x", "y", "z"];

/// The largest grid Reynolds number Re_Δ = u Δx / ν (lattice units of the level nearest
/// τ = ½) a run is allowed to start with. Why a ceiling of this form: the linear stability
/// analyses of the lattice BGK equation (Sterling & Chen 1996, J. Comput. Phys. 123) find
/// that the largest stable mean velocity falls to zero linearly as τ → ½, u_max ≈ C (τ − ½),
/// i.e. a bound on 3 u / (τ − ½) = u Δx / ν; the regularized TRT collision (method.md eqs.
/// 6–9) filters the non-hydrodynamic modes and raises C, but the bound keeps its form, and at
/// τ = ½ (ν → 0) no speed is stable. Why this value: it is 3.5 times the largest Re_Δ any
/// validated case runs at (71, the lightly damped free swimmer of the system tests; the
/// built-in default case runs at 39, the seed's grid at 10), so it refuses what cannot
/// survive (ν = 10⁻¹² gives Re_Δ ≈ 10¹⁰) without second-guessing what does. It is a
/// stability limit, not an accuracy check: resolution is the user's choice.
pub const MAX_GRID_REYNOLDS: f64 = 250.0;

/// The slowest reference speed (fine lattice units) the 1-4-11 storage format accepts
/// ([`FluidSpec::check_storage`]).
pub const F16C_MIN_SPEED: f64 = 1e-3;

/// The smallest τ (of any level) at which the 16-bit formats were validated on the Taylor–Green
/// decay (ν within 1 %); below it a run gets a warning ([`FluidSpec::warnings`]).
pub const STORAGE16_MIN_TAU: f64 = 0.6;

impl FluidSpec {
    /// The case's reference speed |U∞| + ω A0 (the free stream plus the leading edge's
    /// largest plunge velocity), fine lattice units per fluid step: its Mach number is this
    /// over c_s = 1/√3. Velocities are the same in both levels' lattice units (acoustic
    /// scaling).
    pub fn reference_speed(&self, spec: &Spec) -> f64 {
        let stream = self.free_stream.iter().map(|v| v * v).sum::<f64>().sqrt();
        let plunge =
            2.0 * std::f64::consts::PI * spec.actuation.amplitude.abs() / spec.actuation.period;
        stream + plunge
    }

    /// Refuses a viscosity whose τ is so close to ½ that the collision is unstable at the
    /// case's Mach number ([`MAX_GRID_REYNOLDS`]). With two levels the coarse one decides:
    /// its ν in its own lattice units is μ / 2 (Δx = Δt = 2 fine units), so τ_c − ½ = 3μ/2.
    fn check_grid_reynolds(&self, spec: &Spec) -> Result<(), SpecError> {
        let u = self.reference_speed(spec);
        if !(u.is_finite() && u > 0.0) {
            return Ok(());
        }
        let (level, nu) = if self.levels == 2 {
            ("coarse", self.viscosity / 2.0)
        } else {
            ("fine", self.viscosity)
        };
        let re = u / nu;
        if re <= MAX_GRID_REYNOLDS {
            return Ok(());
        }
        let scale = if self.levels == 2 { 2.0 } else { 1.0 };
        let min_mu = scale * u / MAX_GRID_REYNOLDS;
        Err(SpecError::invalid(
            "fluid.viscosity",
            format!(
                "{} gives τ = ½ + {:.3e} on the {level} level; at the case's reference speed \
                 |U∞| + ω A0 = {u:.4} (Mach {:.3}) its grid Reynolds number u Δx / ν is \
                 {re:.3e}, above the collision's stability limit {MAX_GRID_REYNOLDS} \
                 (docs/SPEC.md): use fluid.viscosity >= {min_mu:.3e} (τ_fine >= {:.5}), \
                 or a slower case",
                self.viscosity,
                3.0 * nu,
                u * 3f64.sqrt(),
                0.5 + 3.0 * min_mu
            ),
        ))
    }

    /// Refuses the 1-4-11 format for a slow case: below 6.1e-5 its spacing is absolute
    /// (2⁻²⁵), so the small deviations of a slow flow lose their relative precision
    /// (docs/method.md, "16-bit population storage": Taylor–Green at u0 = 1e-4, τ = 0.6
    /// gave ν 19 % low in f16c, 0.4 % in f16s; at u0 = 1e-3, 0.08 %).
    ///
    /// Refuses both 16-bit formats with a body force: a steady flow driven by one stops
    /// short of its steady state when the net change per step falls below half a storage
    /// ulp (Poiseuille at width 20: 3.5 % L2 error in f16s, 1.8 % in f16c, measured).
    fn check_storage(&self, spec: &Spec) -> Result<(), SpecError> {
        if self.precision.is_16_bit() && self.body_force != [0.0; 3] {
            return Err(SpecError::invalid(
                "fluid.body_force",
                format!(
                    "is not supported with fluid.precision = \"{}\": 16-bit storage freezes \
                     a body-force-driven flow short of its steady state (Poiseuille: 3.5 % \
                     error in f16s, 1.8 % in f16c; docs/method.md, \"16-bit population \
                     storage\"); use \"f32\"",
                    self.precision.as_str()
                ),
            ));
        }
        let u = self.reference_speed(spec);
        if self.precision == Precision::F16c && u < F16C_MIN_SPEED {
            return Err(SpecError::invalid(
                "fluid.precision",
                format!(
                    "\"f16c\" cannot resolve a case this slow: its reference speed |U∞| + ω A0 \
                     is {u:.3e}, below {F16C_MIN_SPEED:e} in fine lattice units, where the \
                     format's fixed spacing near zero makes the flow inaccurate; use \"f16s\" \
                     or \"f32\""
                ),
            ));
        }
        Ok(())
    }

    /// What a run should be told before it starts, without refusing it: the 16-bit formats
    /// close to τ = ½ (docs/method.md, "16-bit population storage").
    pub fn warnings(&self) -> Vec<String> {
        let mut out = Vec::new();
        // The coarse level's τ − ½ is half the fine one's (Δx = Δt = 2 fine units).
        let (level, tau) = if self.levels == 2 {
            ("coarse", 0.5 + 1.5 * self.viscosity / self.density())
        } else {
            ("fine", self.tau_fine())
        };
        if self.precision.is_16_bit() && tau < STORAGE16_MIN_TAU {
            out.push(format!(
                "fluid.precision = \"{}\" at τ = {tau:.4} on the {level} level: the 16-bit \
                 formats under-predict the viscous decay of flow away from surfaces below \
                 τ = {STORAGE16_MIN_TAU} (Taylor–Green at τ = 0.51: ν 18 % low in f16s, 4.5 % \
                 in f16c); the default swimmer's U/U0 agreed with f32 within 0.03 % \
                 (docs/method.md, \"16-bit population storage\")",
                self.precision.as_str()
            ));
        }
        out
    }

    /// Checks the fluid keys and that the fluid can hold the swimmer.
    pub fn validate(&self, spec: &Spec) -> Result<(), SpecError> {
        if self.viscosity.is_finite() && self.viscosity <= 0.0 {
            return Err(SpecError::invalid(
                "fluid.viscosity",
                format!(
                    "gives τ_LB = 3μ + ½ = {} on the fine grid, which must be > 0.5 (μ > 0)",
                    3.0 * self.viscosity + 0.5
                ),
            ));
        }
        check::positive("fluid.viscosity", self.viscosity)?;
        for (i, v) in self.free_stream.iter().enumerate() {
            check::finite(&format!("fluid.free_stream[{i}]"), *v)?;
        }
        for (i, v) in self.body_force.iter().enumerate() {
            check::finite(&format!("fluid.body_force[{i}]"), *v)?;
        }
        let speed = self.free_stream.iter().map(|v| v * v).sum::<f64>().sqrt();
        if speed * 3f64.sqrt() > 0.3 {
            return Err(SpecError::invalid(
                "fluid.free_stream",
                format!(
                    "Mach number |u|/c_s = {:.3} exceeds 0.3",
                    speed * 3f64.sqrt()
                ),
            ));
        }
        self.check_grid_reynolds(spec)?;
        self.check_storage(spec)?;
        if let Some(m) = self.memory_limit_gib {
            check::positive("fluid.memory_limit_gib", m)?;
        }
        if !(1..=50).contains(&self.immersed_iterations) {
            return Err(SpecError::invalid(
                "fluid.immersed_iterations",
                format!(
                    "must be 1 to 50 multi-direct forcing sweeps per step, got {}",
                    self.immersed_iterations
                ),
            ));
        }
        if self.levels != 1 && self.levels != 2 {
            return Err(SpecError::invalid(
                "fluid.levels",
                format!("must be 1 or 2, got {}", self.levels),
            ));
        }
        if self.backend == Backend::Gpu && self.levels != 1 {
            return Err(SpecError::invalid(
                "fluid.backend",
                "\"gpu\" runs a single level for now (the two-level interface is on the CPU \
                 only): set fluid.levels = 1, or keep fluid.backend = \"cpu\""
                    .to_string(),
            ));
        }
        if self.backend == Backend::Gpu
            && !matches!(self.precision, Precision::F32 | Precision::F16s)
        {
            return Err(SpecError::invalid(
                "fluid.backend",
                format!(
                    "\"gpu\" stores f32 or f16s (f64 and f16c are on the CPU only), got \
                     fluid.precision = \"{}\"",
                    self.precision.as_str()
                ),
            ));
        }
        for a in 0..3 {
            if self.fine_cells[a] < 4 || !self.fine_cells[a].is_multiple_of(2) {
                return Err(SpecError::invalid(
                    format!("fluid.fine_cells[{a}]"),
                    format!("must be even and >= 4, got {}", self.fine_cells[a]),
                ));
            }
            if self.levels == 2 && self.coarse_cells[a] < 4 {
                return Err(SpecError::invalid(
                    format!("fluid.coarse_cells[{a}]"),
                    format!("must be >= 4, got {}", self.coarse_cells[a]),
                ));
            }
        }
        if self.levels == 2 {
            for (a, axis) in AXES.iter().enumerate() {
                let off = self.fine_offset[a];
                let key = format!("fluid.fine_offset[{a}]");
                check::finite(&key, off)?;
                if off.fract() != 0.0 || (off as i64).rem_euclid(2) != 0 {
                    return Err(SpecError::invalid(
                        key,
                        format!("must be an even integer (whole coarse cells), got {off}"),
                    ));
                }
                let coarse_len = 2.0 * self.coarse_cells[a] as f64;
                let hi = off + self.fine_cells[a] as f64;
                if off < 4.0 || hi > coarse_len - 4.0 {
                    return Err(SpecError::invalid(
                        "fluid.fine_cells",
                        format!(
                            "fine box must lie inside the coarse box with 2 coarse cells to spare: along {} it spans {off}..{hi}, the coarse box 0..{coarse_len}",
                            axis
                        ),
                    ));
                }
            }
        }
        self.validate_standalone(spec)
    }

    /// The standalone body must lie inside the fine box, 2 nodes from its faces, over its whole
    /// motion envelope (plunge ± A0 and rotation included, translation over the run).
    fn validate_standalone(&self, spec: &Spec) -> Result<(), SpecError> {
        let s = &self.standalone;
        check::positive("fluid.standalone.sphere_radius", s.sphere_radius)?;
        for (i, v) in s.velocity.iter().enumerate() {
            check::finite(&format!("fluid.standalone.velocity[{i}]"), *v)?;
        }
        if let Some(p) = s.position {
            for (i, v) in p.iter().enumerate() {
                check::finite(&format!("fluid.standalone.position[{i}]"), *v)?;
            }
        }
        if s.steps == Some(0) {
            return Err(SpecError::invalid(
                "fluid.standalone.steps",
                "must be >= 1, got 0",
            ));
        }
        let (lo, hi) = self.standalone_envelope(spec);
        let box_lo = self.fine_origin();
        // With two levels the outer two fine layers are the interface's ghost layers.
        let spare = if self.levels == 2 { 4.0 } else { 2.0 };
        for a in 0..3 {
            let box_hi = box_lo[a] + self.fine_cells[a] as f64 - 1.0;
            if lo[a] < box_lo[a] + spare || hi[a] > box_hi - spare {
                return Err(SpecError::invalid(
                    "fluid.standalone.position",
                    format!(
                        "the {} must stay inside the fine box with {} nodes to spare: along {} it reaches {:.2}..{:.2}, the fine nodes span {:.2}..{:.2}",
                        s.body.as_str(),
                        spare,
                        AXES[a],
                        lo[a],
                        hi[a],
                        box_lo[a],
                        box_hi
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Global position of fine node (0, 0, 0).
    pub fn fine_origin(&self) -> [f64; 3] {
        [
            self.fine_offset[0] + 0.5,
            self.fine_offset[1] + 0.5,
            self.fine_offset[2] + 0.5,
        ]
    }

    /// The standalone body's reference point at t = 0 (see [`StandaloneSpec::position`]).
    pub fn standalone_position(&self) -> [f64; 3] {
        self.standalone.position.unwrap_or([
            self.fine_offset[0] + 50.0,
            self.fine_offset[1] + self.fine_cells[1] as f64 / 2.0,
            self.fine_offset[2] + self.fine_cells[2] as f64 / 2.0,
        ])
    }

    /// Fluid steps of a standalone run.
    pub fn standalone_steps(&self, spec: &Spec) -> u64 {
        self.standalone
            .steps
            .unwrap_or((spec.run.periods * spec.actuation.period).ceil() as u64)
    }

    /// Axis-aligned box the standalone body sweeps over the run (lower, upper corners).
    pub fn standalone_envelope(&self, spec: &Spec) -> ([f64; 3], [f64; 3]) {
        let s = &self.standalone;
        let p = self.standalone_position();
        let (mut lo, mut hi) = match s.body {
            StandaloneBody::Sphere => {
                let r = s.sphere_radius;
                (
                    [p[0] - r, p[1] - r, p[2] - r],
                    [p[0] + r, p[1] + r, p[2] + r],
                )
            }
            StandaloneBody::Plate => {
                let half = 0.5
                    * spec
                        .swimmer
                        .leading_width()
                        .max(spec.swimmer.trailing_width());
                // Rotation about x through p swings the half-width into z.
                let reach = if s.motion == StandaloneMotion::Plunge
                    && spec.actuation.rotation_amplitude != 0.0
                {
                    half
                } else {
                    0.0
                };
                (
                    [p[0], p[1] - half, p[2] - reach],
                    [p[0] + spec.swimmer.length, p[1] + half, p[2] + reach],
                )
            }
        };
        if s.motion == StandaloneMotion::Plunge {
            lo[2] -= spec.actuation.amplitude;
            hi[2] += spec.actuation.amplitude;
        }
        if s.motion != StandaloneMotion::Fixed {
            let t = self.standalone_steps(spec) as f64;
            for a in 0..3 {
                let d = s.velocity[a] * t;
                lo[a] += d.min(0.0);
                hi[a] += d.max(0.0);
            }
        }
        (lo, hi)
    }

    /// Fluid density (fixed to 1 in lattice units).
    pub fn density(&self) -> f64 {
        1.0
    }

    /// Fine-grid τ_LB = 3μ/ρ + ½ (eq. 8 with λ = −1/τ).
    pub fn tau_fine(&self) -> f64 {
        3.0 * self.viscosity / self.density() + 0.5
    }
}

#[cfg(test)]
mod tests {
    use crate::spec::Spec;

    fn err(set: &[&str]) -> String {
        let v: Vec<String> = set.iter().map(|s| s.to_string()).collect();
        Spec::from_overrides(&v).unwrap_err().to_string()
    }

    #[test]
    fn f16c_is_refused_for_a_slow_case_and_16_bit_warns_near_half() {
        let e = err(&[
            "fluid.precision=\"f16c\"",
            "fluid.free_stream=[0.0, 0.0, 0.0]",
            "actuation.amplitude=0.01",
        ]);
        assert!(e.contains("fluid.precision") && e.contains("f16c"), "{e}");
        let e = err(&[
            "fluid.precision=\"f16s\"",
            "fluid.body_force=[1e-6, 0.0, 0.0]",
        ]);
        assert!(e.contains("fluid.body_force") && e.contains("f16s"), "{e}");
        let ok = |set: &[&str]| {
            let v: Vec<String> = set.iter().map(|s| s.to_string()).collect();
            Spec::from_overrides(&v).unwrap()
        };
        // f16s keeps its relative precision down to 1.9e-9: the slow case is accepted.
        ok(&[
            "fluid.precision=\"f16s\"",
            "fluid.free_stream=[0.0, 0.0, 0.0]",
            "actuation.amplitude=0.01",
        ]);
        let w = ok(&["fluid.precision=\"f16s\""]).warnings();
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(w[0].contains("f16s") && w[0].contains("coarse"), "{w:?}");
        assert!(ok(&[]).warnings().is_empty());
        let thick = ok(&["fluid.precision=\"f16c\"", "fluid.viscosity=0.1"]);
        assert!(thick.warnings().is_empty());
    }

    #[test]
    fn default_fluid_is_valid_and_staggered() {
        let s = Spec::from_overrides(&[]).unwrap();
        assert_eq!(s.fluid.fine_origin(), [40.5, 100.5, 124.5]);
        assert!((s.fluid.tau_fine() - 0.50942).abs() < 1e-5);
    }

    #[test]
    fn bad_fluid_keys_are_named() {
        assert!(err(&["fluid.viscosity=0.0"]).contains("fluid.viscosity: gives τ_LB"));
        assert!(err(&["fluid.fine_offset=[41.0, 100.0, 124.0]"])
            .contains("fluid.fine_offset[0]: must be an even integer"));
        assert!(err(&["fluid.fine_offset=[760.0, 100.0, 124.0]"])
            .contains("fine box must lie inside the coarse box"));
        assert!(err(&["fluid.fine_cells=[201, 100, 150]"]).contains("fluid.fine_cells[0]"));
        assert!(err(&["fluid.levels=3"]).contains("fluid.levels"));
        let e = err(&["fluid.backend=\"gpu\""]);
        assert!(
            e.contains("fluid.backend") && e.contains("fluid.levels = 1"),
            "{e}"
        );
        let e = err(&[
            "fluid.backend=\"gpu\"",
            "fluid.levels=1",
            "fluid.precision=\"f64\"",
        ]);
        assert!(e.contains("fluid.backend") && e.contains("f64"), "{e}");
        assert!(err(&["fluid.backend=\"tpu\""]).contains("backend"));
        assert!(err(&["fluid.standalone.position=[20.0, 150.0, 199.0]"])
            .contains("must stay inside the fine box"));
        assert!(err(&["fluid.free_stream=[0.2, 0.0, 0.0]"]).contains("Mach"));
    }
}
