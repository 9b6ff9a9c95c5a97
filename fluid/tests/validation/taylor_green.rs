//! Taylor–Green vortex decay (issue 3 acceptance): u = u0 (−cos kx sin ky, sin kx cos ky, 0)
//! decays as exp(−ν (kx² + ky²) t), kinetic energy twice as fast; the fitted ν must be within
//! 1 % of the set value for τ_LB = 0.51, 0.6 and 1.0 in f32 and f64, and for τ_LB = 0.6 and
//! 1.0 in the 16-bit formats (issue 12), which fail it near τ = ½ (docs/method.md, "16-bit
//! population storage": ν 17.6 % low in f16s, 4.5 % in f16c at τ = 0.51, measured).

use crate::common::slope;
use fluid::level::Level;
use std::f64::consts::PI;

pub fn fitted_viscosity<T: fluid::real::Stored>(tau: f64) -> f64 {
    fitted_viscosity_at::<T>(tau, 0.01)
}

/// [`fitted_viscosity`] at amplitude `u0`.
pub fn fitted_viscosity_at<T: fluid::real::Stored>(tau: f64, u0: f64) -> f64 {
    let (mut lvl, decay) = taylor_green_start::<T>(tau, u0);
    decay.fitted_viscosity_of(
        &mut lvl,
        |l| kinetic_energy(l),
        |l, n| {
            for _ in 0..n {
                l.stream_collide();
            }
        },
    )
}

/// The sampling of one decay run: `steps` steps, the energy every `every` steps from a fifth
/// of the way on.
pub struct Decay {
    pub k: f64,
    pub steps: usize,
    pub every: usize,
}

impl Decay {
    /// Runs the decay on `state` (whatever holds the flow: a CPU level, a GPU level), taking
    /// `energy` at every sampled step and `advance`-ing it `n` steps between samples, and
    /// returns the fitted ν.
    pub fn fitted_viscosity_of<S>(
        &self,
        state: &mut S,
        energy: impl Fn(&S) -> f64,
        mut advance: impl FnMut(&mut S, usize),
    ) -> f64 {
        let mut samples = Vec::new();
        let mut s = 0;
        while s <= self.steps {
            if s >= self.steps / 5 {
                samples.push((s as f64, energy(state)));
            }
            advance(state, self.every);
            s += self.every;
        }
        self.fitted_viscosity(&samples)
    }

    /// ν from the slope of ln E against t: E ∝ exp(−2ν · 2k² t).
    pub fn fitted_viscosity(&self, samples: &[(f64, f64)]) -> f64 {
        let ts: Vec<f64> = samples.iter().map(|s| s.0).collect();
        let le: Vec<f64> = samples.iter().map(|s| s.1.ln()).collect();
        -slope(&ts, &le) / (2.0 * 2.0 * self.k * self.k)
    }
}

/// The 64² vortex at τ and amplitude `u0`, at equilibrium with its pressure, and the decay
/// run's sampling (until the amplitude has fallen to about e^-0.5).
pub fn taylor_green_start<T: fluid::real::Stored>(tau: f64, u0: f64) -> (Level<T>, Decay) {
    let n = 64usize;
    let nu = (tau - 0.5) / 3.0;
    let k = 2.0 * PI / n as f64;
    let mut lvl = Level::<T>::new([n, n, 1], nu, [0.0; 3]);
    lvl.init_equilibrium(|p| {
        let (x, y) = (p[0] as f64, p[1] as f64);
        let pressure = -u0 * u0 / 4.0 * ((2.0 * k * x).cos() + (2.0 * k * y).cos());
        (
            3.0 * pressure,
            [
                -u0 * (k * x).cos() * (k * y).sin(),
                u0 * (k * x).sin() * (k * y).cos(),
                0.0,
            ],
        )
    });
    let steps = (0.5 / (nu * 2.0 * k * k)) as usize;
    let every = (steps / 40).max(1);
    (lvl, Decay { k, steps, every })
}

/// Σ u² over the nodes (twice the kinetic energy at ρ ≈ 1).
pub fn kinetic_energy<T: fluid::real::Stored>(lvl: &Level<T>) -> f64 {
    let (_, u) = lvl.macroscopic();
    u.iter().map(|v| v[0] * v[0] + v[1] * v[1]).sum()
}

#[test]
fn taylor_green_viscosity_within_1_percent() {
    for tau in [0.51, 0.6, 1.0] {
        let nu = (tau - 0.5) / 3.0;
        for (name, fit) in [
            ("f64", fitted_viscosity::<f64>(tau)),
            ("f32", fitted_viscosity::<f32>(tau)),
        ] {
            let err = (fit - nu).abs() / nu;
            println!(
                "TGV τ = {tau} {name}: ν_fit = {fit:.6e}, ν = {nu:.6e}, error {:.3} %",
                100.0 * err
            );
            assert!(err < 0.01, "τ = {tau} {name}: relative error {err}");
        }
    }
}

/// Issue 12: both 16-bit formats within 1 % of the set ν and of the f32 fit, away from τ = ½.
#[test]
fn taylor_green_viscosity_16_bit_within_1_percent() {
    use fluid::real::{F16c, F16s};
    for tau in [0.6, 1.0] {
        let nu = (tau - 0.5) / 3.0;
        let f32_fit = fitted_viscosity::<f32>(tau);
        for (name, fit) in [
            ("f16s", fitted_viscosity::<F16s>(tau)),
            ("f16c", fitted_viscosity::<F16c>(tau)),
        ] {
            let err = (fit - nu).abs() / nu;
            let vs32 = (fit - f32_fit).abs() / f32_fit;
            println!(
                "TGV τ = {tau} {name}: ν_fit = {fit:.6e}, error {:.3} %, {:.3} % from f32",
                100.0 * err,
                100.0 * vs32
            );
            assert!(err < 0.01, "τ = {tau} {name}: relative error {err}");
            assert!(vs32 < 0.01, "τ = {tau} {name}: {vs32} from f32");
        }
    }
}
