//! Static equilibrium under prescribed loads by dynamic relaxation: the plate's own substep
//! with the leading edge clamped (held in x, y, z), dashpots off and a global viscous damping
//! c = 2 ω1 (critical for the first bending mode, ω1 from [`crate::modal`]), run until the
//! largest out-of-balance force on a free node, F_s + F_b + F_M, is below `tolerance` × the
//! load scale (or the round-off floor 100 ε k_s L, whichever is larger; the result reports the
//! tolerance used).
//!
//! Loads: an end line load of total P = α EI̅ / L_f² spread over the trailing-edge nodes by
//! their edge share (α = P L²/EI̅ of seed eq. 37, with L the free length L_f beyond the clamp
//! line and EI̅ the mean of EI(x) over it), or a constant internal moment M = EI̅ / R on the
//! active section (seed §2.3.3).

use crate::actuation::{Kinematics, MomentLaw, Motion};
use crate::error::SolidError;
use crate::modal;
use crate::pipeline::Plate;
use serde::Serialize;

/// The result of a static solve.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StaticResult {
    /// Substeps taken.
    pub iterations: u64,
    /// Final residual: max out-of-balance force over free nodes ÷ the load scale.
    pub residual: f64,
    /// Tolerance asked for.
    pub tolerance: f64,
    /// Trailing-edge deflection (edge-share weighted z) ÷ L.
    pub tip_deflection_over_length: f64,
    /// Trailing-edge deflection ÷ L_f.
    pub tip_deflection_over_free_length: f64,
    /// Total tip load P (0 without one).
    pub tip_load: f64,
    /// Internal moment M (0 without one).
    pub moment: f64,
    /// EI̅ used.
    pub mean_rigidity: f64,
    /// L_f used.
    pub free_length: f64,
}

/// Mean of EI(x) = EI_lattice (b(x)/b̄)³ over the free part x_c ≤ x ≤ L (exact for eq. 28).
pub fn mean_free_rigidity(plate: &Plate) -> f64 {
    let l = plate.lattice();
    let ei = plate.constants().lattice_rigidity;
    let a = plate_taper(plate);
    let beta = |x: f64| 2.0 / (a + 1.0) * (a - (a - 1.0) * x / l.length);
    let (b0, b1) = (beta(l.clamp_x), beta(l.length));
    let mean_cube = if (b0 - b1).abs() < 1e-12 {
        b0.powi(3)
    } else {
        (b0.powi(4) - b1.powi(4)) / (4.0 * (b0 - b1))
    };
    ei * mean_cube
}

fn plate_taper(plate: &Plate) -> f64 {
    plate.lattice().taper_ratio
}

/// Solves for the static shape under a tip load α and/or a constant moment of radius
/// R = `moment_radius` × L_f, leaving the plate in equilibrium.
pub fn solve(
    plate: &mut Plate,
    alpha: f64,
    moment_radius: Option<f64>,
    tolerance: f64,
    max_iterations: u64,
) -> Result<StaticResult, SolidError> {
    let lf = plate.lattice().free_length();
    let ei_bar = mean_free_rigidity(plate);
    let p = alpha * ei_bar / (lf * lf);
    let n = plate.lattice().len();
    let mut loads = vec![[0.0; 3]; n];
    {
        let l = plate.lattice();
        for (&v, w) in l.trailing_edge.iter().zip(&l.trailing_weight) {
            loads[v as usize][2] = p * w;
        }
    }
    let moment = moment_radius.map(|r| ei_bar / (r * lf)).unwrap_or(0.0);
    let rows = plate.lattice().trailing_edge.len().max(1) as f64;
    // Force scale: the load per trailing-edge node, or the moment's force M/(N_r Δs).
    let scale = (p / rows)
        .abs()
        .max(moment.abs() / (rows * plate.lattice().spacing));
    let (iterations, residual, tolerance) =
        solve_loads(plate, &loads, moment, scale, tolerance, max_iterations)?;
    let tip = crate::diagnostics::trailing_edge_z(plate);
    let length = plate.lattice().length;
    Ok(StaticResult {
        iterations,
        residual,
        tolerance,
        tip_deflection_over_length: tip / length,
        tip_deflection_over_free_length: tip / lf,
        tip_load: p,
        moment,
        mean_rigidity: ei_bar,
        free_length: lf,
    })
}

/// Static equilibrium under constant nodal `loads` and a constant internal moment `moment`:
/// returns (substeps, residual ÷ `scale`, tolerance used). The plate is left relaxed.
pub fn solve_loads(
    plate: &mut Plate,
    loads: &[[f64; 3]],
    moment: f64,
    scale: f64,
    tolerance: f64,
    max_iterations: u64,
) -> Result<(u64, f64, f64), SolidError> {
    // Clamp: held in x, fixed in y and z.
    let mut config = plate.config().clone();
    config.kinematics = Kinematics {
        motion: Motion::Fixed,
        held_x: true,
    };
    config.dashpot = 0.0;
    config.moment = MomentLaw::Constant(moment);
    let omega1 = modal::bending_modes(plate.lattice(), 1).omega[0];
    config.damping = 2.0 * omega1;
    let mut relaxed = Plate::new(plate.lattice().clone(), *plate.constants(), config);
    relaxed.set_external_nodal_forces(loads)?;
    let scale = if scale > 0.0 { scale } else { 1.0 };
    // Positions are stored to a relative ε, so stiff springs leave out-of-balance forces of
    // order ε k_s L that no iteration removes: stop there if the tolerance asks for less.
    let floor = 100.0 * f64::EPSILON * plate.constants().stretch_stiffness * plate.lattice().length;
    let tolerance = tolerance.max(floor / scale);
    let check_every = 200;
    let mut residual = f64::INFINITY;
    let mut it = 0;
    while it < max_iterations {
        for _ in 0..check_every {
            relaxed.substep();
        }
        it += check_every;
        residual = out_of_balance(&relaxed) / scale;
        // Relaxation only shrinks the residual; growth by 10⁶ over the load means the explicit
        // step is unstable for these stiffnesses.
        if !residual.is_finite() || residual > 1e6 {
            return Err(SolidError::Unstable {
                substep: it,
                node: 0,
            });
        }
        if residual < tolerance {
            break;
        }
    }
    if residual >= tolerance {
        return Err(SolidError::NoConvergence {
            residual,
            iterations: it,
            tolerance,
        });
    }
    *plate = relaxed;
    Ok((it, residual, tolerance))
}

/// Nodal forces of a uniform pressure `p` in +z: p times each node's cell area in the plate.
pub fn pressure_loads(plate: &Plate, p: f64) -> Vec<[f64; 3]> {
    let l = plate.lattice();
    let sigma = plate.constants().areal_density;
    (0..l.len())
        .map(|v| {
            let area = l.mass[v] / (sigma * l.thickness[v]);
            [0.0, 0.0, p * area]
        })
        .collect()
}

/// Calibrates `swimmer.sloped_edge_factor` of a trapezoid (seed §2.2.2): the factor on the
/// sloped-edge bending units for which the centre-line tip deflection under a small end line
/// load (α = 0.03) equals the Kirchhoff plate's ([`crate::kirchhoff`], 14 × 7 trial
/// functions). Secant iteration on ln(factor) to 0.1 %; returns (factor, relative tip error
/// with the factor 1, relative tip error at the result).
pub fn calibrate_sloped_edges(spec: &shared::Spec) -> Result<(f64, f64, f64), SolidError> {
    let tip_error = |factor: f64| -> Result<f64, SolidError> {
        let mut s = spec.clone();
        s.swimmer.sloped_edge_factor = factor;
        s.actuation.kind = shared::spec::ActuationKind::None;
        let mut p = Plate::from_spec(&s)?;
        let r = solve(&mut p, 0.03, None, 1e-7, 5_000_000)?;
        let reference = crate::kirchhoff::TrapezoidPlate {
            length: s.swimmer.length,
            leading_width: s.swimmer.leading_width(),
            trailing_width: s.swimmer.trailing_width(),
            rigidity: p.constants().plate_rigidity,
            poisson: crate::pipeline::POISSON_RATIO,
        }
        .solve(r.tip_load, 0.0, 14, 7);
        let cl = crate::diagnostics::centreline(&p);
        let tip = cl.last().expect("a centre line");
        Ok(tip.z / reference.deflection(tip.x, 0.0) - 1.0)
    };
    let e_one = tip_error(1.0)?;
    let (mut x0, mut e0) = (0.0f64, e_one);
    let (mut x1, mut e1) = (4f64.ln(), tip_error(4.0)?);
    for _ in 0..12 {
        if e1.abs() < 1e-3 {
            break;
        }
        // Factors between 1/4 and 12 (beyond, the edge units would set the stable time step).
        let x2 = (x1 - e1 * (x1 - x0) / (e1 - e0)).clamp(-(4f64.ln()), 12f64.ln());
        (x0, e0) = (x1, e1);
        x1 = x2;
        e1 = tip_error(x1.exp())?;
    }
    Ok((x1.exp(), e_one, e1))
}

/// Largest |F_s + F_b + F_M| (without the relaxation damping) over the free nodes.
fn out_of_balance(plate: &Plate) -> f64 {
    let l = plate.lattice();
    let c = plate.config().damping;
    let mut worst: f64 = 0.0;
    for v in 0..l.len() {
        if l.prescribed[v] {
            continue;
        }
        let mut s = 0.0;
        for k in 0..3 {
            // internal includes −c m v; add it back.
            let f = plate.internal_forces()[v][k]
                + c * l.mass[v] * plate.velocities()[v][k]
                + plate.state().external[v][k]
                + plate.moment_forces()[v][k];
            s += f * f;
        }
        worst = worst.max(s.sqrt());
    }
    worst
}
