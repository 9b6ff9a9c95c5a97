//! `fluid bench`: memory bandwidth and solver MLUPS measured in the same run, and the
//! roofline fraction MLUPS / (bandwidth / bytes moved per node update).
//!
//! Cases, each in f32, f64 and the two 16-bit storage formats (`f16s`, `f16c`):
//! - `periodic_box`: the bulk kernel alone on a 128³ periodic box;
//! - `field_sweep`: the field sweep alone ([`Level::field_stats`]: momentum, largest speed,
//!   NaN/Mach scan) over the same box, which the coupled run does every
//!   `run.diagnostics_interval` steps (rounded up to whole `run.output_interval`s). It reads
//!   each population once, so its bytes per node are 19 × the population's and its "MLUPS"
//!   count nodes swept;
//! - `plate_fine_box`: one periodic level (the seed's 200 × 100 × 150 fine box) with a
//!   plunging plate, through `SurfaceSolver::step`;
//! - `two_level_default` and `two_level_seed`: what `coordinator run` steps — the README's
//!   default case and the seed's Ch. 3 free-swimming grids (coarse box, fine box, plunging
//!   plate) through [`FluidSolver::step`], with the fluid slave's per-step far-field plane
//!   and its field sweep as often as the slave's
//!   ([`shared::spec::RunSpec::diagnostics_every`]). Their MLUPS count fine updates plus
//!   coarse updates per fine step, and `ratio_to_periodic_box` divides it by the
//!   periodic box's MLUPS of the same run and precision.
//!
//! Every case also reports `speedup_over_f32`: its MLUPS over the same case's f32 MLUPS of the
//! same run (the 16-bit formats' gain).
//!
//! Machines here are shared and noisy, so every case is timed `reps` times, the cases
//! interleaved (one round runs each case once), and medians are reported with the range.

use crate::api::FluidSolver;
use crate::bandwidth::{self, Bandwidth};
use crate::level::Level;
use crate::real::{F16c, F16s, Stored};
use crate::solver::{LevelConfig, SurfaceSolver};
use crate::standalone::PrescribedBody;
use serde::Serialize;
use shared::spec::Spec;
use std::time::Instant;

/// Bytes the AA scheme moves per node update: each of the 19 populations read once and
/// written once (the halo fill/fold of odd steps is not counted; it is < 3 % at 128³).
pub fn bytes_per_update<T: Stored>() -> usize {
    38 * T::BYTES
}

/// The README's default case (`coordinator run` without a spec; coordinator::cli::DEFAULT_CASE)
/// as far as the fluid sees it: grids, viscosity, free stream, plate and its plunge. A system
/// test checks these keys against the coordinator's list.
pub const DEFAULT_CASE_FLUID: [&str; 10] = [
    "swimmer.length=25.0",
    "swimmer.node_spacing=2.0",
    "actuation.period=1000.0",
    "actuation.amplitude=2.5",
    "fluid.viscosity=0.0015707963267948967",
    "fluid.coarse_cells=[160, 64, 80]",
    "fluid.fine_cells=[100, 40, 60]",
    "fluid.fine_offset=[40.0, 44.0, 50.0]",
    "fluid.standalone.position=[70.0, 64.0, 80.0]",
    "fluid.free_stream=[0.015, 0.0, 0.0]",
];

/// A small two-level grid for `--quick` (CI): the default case's layout at a fifth of its size.
const QUICK_TWO_LEVEL: [&str; 9] = [
    "swimmer.length=8.0",
    "swimmer.node_spacing=2.0",
    "actuation.period=400.0",
    "actuation.amplitude=1.0",
    "fluid.coarse_cells=[40, 20, 24]",
    "fluid.fine_cells=[32, 16, 20]",
    "fluid.fine_offset=[8.0, 12.0, 14.0]",
    "fluid.standalone.position=[14.0, 20.0, 24.0]",
    "fluid.free_stream=[0.015, 0.0, 0.0]",
];

/// One timed case.
#[derive(Debug, Clone, Serialize)]
pub struct CaseResult {
    /// What was run.
    pub case: String,
    /// `f32`, `f64`, `f16s` or `f16c`.
    pub precision: String,
    /// Node counts (the fine level for two-level cases).
    pub cells: [usize; 3],
    /// Coarse node counts of a two-level case.
    pub coarse_cells: Option<[usize; 3]>,
    /// Node updates per (fine) step: fine nodes plus half the coarse nodes.
    pub updates_per_step: f64,
    /// Steps timed per repetition.
    pub steps: u64,
    /// Median million node updates per second over the repetitions.
    pub mlups: f64,
    /// Slowest and fastest repetition.
    pub mlups_min: f64,
    /// Fastest repetition.
    pub mlups_max: f64,
    /// Bytes moved per node update by this scheme.
    pub bytes_per_cell_update: usize,
    /// MLUPS / (bandwidth / `bytes_per_cell_update`).
    pub roofline_fraction: f64,
    /// This case's median MLUPS over the periodic box's median of the same precision (`None`
    /// when `--only` left the periodic box out).
    pub ratio_to_periodic_box: Option<f64>,
    /// This case's median MLUPS over the same case's f32 median (`None` without an f32 run).
    pub speedup_over_f32: Option<f64>,
    /// Bytes of population storage the case streams through each step. Where this is below
    /// the last-level cache, part of the traffic is served from it and the fraction can
    /// exceed 1: the bandwidth probe's arrays are larger on purpose, so the denominator stays
    /// the DRAM figure.
    pub working_set_bytes: u64,
    /// Two-level cases: where the timed steps' wall time went, stage by stage
    /// ([`crate::profile::Stage`], then the slave's per-step sweeps); the shares leave out
    /// only the code between stages.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub stages: Vec<StageShare>,
}

/// One stage's part of a case's timed steps.
#[derive(Debug, Clone, Serialize)]
pub struct StageShare {
    /// The stage ([`crate::profile::Stage::name`], or `slave sweeps`).
    pub stage: String,
    /// Milliseconds per (fine) step, median-free: the mean over every timed step.
    pub ms_per_step: f64,
    /// Fraction of the timed wall time.
    pub share: f64,
}

/// The whole `fluid bench` report.
#[derive(Debug, Clone, Serialize)]
pub struct BenchReport {
    /// Rayon threads used.
    pub threads: usize,
    /// Whether the small CI sizes were used.
    pub quick: bool,
    /// Repetitions of every case.
    pub reps: usize,
    /// Best plain-copy bandwidth over the probes, B/s.
    pub copy_bytes_per_s: f64,
    /// Best copy with non-temporal stores, B/s.
    pub nt_copy_bytes_per_s: f64,
    /// Best in-place read-modify-write bandwidth over the probes, B/s.
    pub rmw_bytes_per_s: f64,
    /// The largest of the three: the denominator of the roofline fraction, B/s.
    pub bandwidth_bytes_per_s: f64,
    /// Which probe gave it (`copy`, `nt_copy` or `rmw`).
    pub bandwidth_probe: String,
    /// The timed cases.
    pub cases: Vec<CaseResult>,
}

/// A case that can be timed again and again (it keeps its state between repetitions).
trait Timed {
    /// Runs `steps` steps and returns the seconds they took.
    fn run(&mut self, steps: u64) -> f64;

    /// Starts booking time per stage (after the warm-up), where the case has stages.
    fn start_stage_clock(&mut self) {}

    /// Seconds booked per stage since [`Timed::start_stage_clock`] (none: no breakdown).
    fn stage_seconds(&self) -> Vec<(String, f64)> {
        Vec::new()
    }
}

struct PeriodicBox<T: Stored>(Level<T>);

impl<T: Stored> Timed for PeriodicBox<T> {
    fn run(&mut self, steps: u64) -> f64 {
        let t = Instant::now();
        for _ in 0..steps {
            self.0.stream_collide();
        }
        t.elapsed().as_secs_f64()
    }
}

/// The rigid plunge of [`PrescribedBody`], started a quarter period in (fastest plunge, so
/// the plate sweeps nodes from the first step).
pub(crate) struct Plunge {
    body: PrescribedBody,
    t: f64,
    pub(crate) pos: Vec<[f64; 3]>,
    pub(crate) vel: Vec<[f64; 3]>,
}

impl Plunge {
    pub(crate) fn new(spec: &Spec) -> Plunge {
        Plunge {
            body: PrescribedBody::from_spec(spec),
            t: spec.actuation.period / 4.0,
            pos: Vec::new(),
            vel: Vec::new(),
        }
    }

    pub(crate) fn advance(&mut self) {
        self.body.state_at(self.t, &mut self.pos, &mut self.vel);
        self.t += 1.0;
    }
}

struct FieldSweep<T: Stored>(Level<T>);

impl<T: Stored> Timed for FieldSweep<T> {
    fn run(&mut self, steps: u64) -> f64 {
        let t = Instant::now();
        for _ in 0..steps {
            std::hint::black_box(self.0.field_stats(crate::moments::Region::All));
        }
        t.elapsed().as_secs_f64()
    }
}

struct PlateBox<T: Stored> {
    solver: SurfaceSolver<T>,
    plunge: Plunge,
}

impl<T: Stored> Timed for PlateBox<T> {
    fn run(&mut self, steps: u64) -> f64 {
        let t = Instant::now();
        for _ in 0..steps {
            self.plunge.advance();
            let p = &self.plunge;
            self.solver
                .step(&p.pos, &p.vel)
                .expect("bench run stays stable");
        }
        t.elapsed().as_secs_f64()
    }
}

/// What the fluid slave does per step of a coupled run, minus the transport.
struct TwoLevelPlate {
    solver: FluidSolver,
    plunge: Plunge,
    /// Steps between the slave's field sweeps.
    diagnostics_every: u64,
    /// Seconds in the slave's sweeps (far-field velocity, field moments) while the clock runs.
    sweeps: Option<f64>,
}

impl Timed for TwoLevelPlate {
    fn run(&mut self, steps: u64) -> f64 {
        let t = Instant::now();
        for _ in 0..steps {
            self.plunge.advance();
            let p = &self.plunge;
            self.solver
                .step(&p.pos, &p.vel)
                .expect("bench run stays stable");
            let sweep = Instant::now();
            std::hint::black_box(self.solver.far_field_velocity().expect("CPU level"));
            if self.solver.steps().is_multiple_of(self.diagnostics_every) {
                std::hint::black_box(self.solver.field_moments().expect("CPU level"));
            }
            if let Some(s) = &mut self.sweeps {
                *s += sweep.elapsed().as_secs_f64();
            }
        }
        t.elapsed().as_secs_f64()
    }

    fn start_stage_clock(&mut self) {
        self.solver.set_stage_clock(true);
        self.sweeps = Some(0.0);
    }

    fn stage_seconds(&self) -> Vec<(String, f64)> {
        let mut v: Vec<(String, f64)> = self
            .solver
            .stage_seconds()
            .into_iter()
            .map(|(s, t)| (s.name().to_string(), t))
            .collect();
        v.push(("slave sweeps".to_string(), self.sweeps.unwrap_or(0.0)));
        v
    }
}

/// The cases `--only` keeps: a comma-separated list of case names and precisions; a case is
/// kept when its name is listed (or none is) and its precision is listed (or none is).
struct Selection {
    cases: Vec<String>,
    precisions: Vec<String>,
}

impl Selection {
    fn parse(only: Option<&str>) -> Selection {
        let terms: Vec<String> = only
            .unwrap_or("")
            .split(',')
            .map(|t| t.trim().to_string())
            .filter(|t| !t.is_empty())
            .collect();
        let is_precision =
            |t: &String| [f32::NAME, f64::NAME, F16s::NAME, F16c::NAME].contains(&t.as_str());
        Selection {
            precisions: terms.iter().filter(|t| is_precision(t)).cloned().collect(),
            cases: terms.into_iter().filter(|t| !is_precision(t)).collect(),
        }
    }

    fn keeps(&self, case: &str, precision: &str) -> bool {
        (self.cases.is_empty() || self.cases.iter().any(|c| c == case))
            && (self.precisions.is_empty() || self.precisions.iter().any(|p| p == precision))
    }
}

pub(crate) fn spec_with(overrides: &[&str], precision: &str) -> Spec {
    let mut o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    o.push(format!("fluid.precision=\"{precision}\""));
    Spec::from_overrides(&o).expect("bench spec is valid")
}

/// A case before timing: how to label it, and its state.
struct Case {
    result: CaseResult,
    timed: Box<dyn Timed>,
    seconds: Vec<f64>,
}

fn result<T: Stored>(
    name: &str,
    dims: [usize; 3],
    coarse: Option<[usize; 3]>,
    steps: u64,
) -> CaseResult {
    let fine = dims.iter().product::<usize>() as f64;
    let coarse_n = coarse.map_or(0.0, |c| c.iter().product::<usize>() as f64);
    let bytes = crate::field::Populations::<T>::bytes_for(dims)
        + coarse.map_or(0, crate::field::Populations::<T>::bytes_for);
    CaseResult {
        case: name.to_string(),
        precision: T::NAME.to_string(),
        cells: dims,
        coarse_cells: coarse,
        updates_per_step: fine + coarse_n / 2.0,
        steps,
        mlups: 0.0,
        mlups_min: 0.0,
        mlups_max: 0.0,
        bytes_per_cell_update: bytes_per_update::<T>(),
        roofline_fraction: 0.0,
        ratio_to_periodic_box: None,
        speedup_over_f32: None,
        working_set_bytes: bytes as u64,
        stages: Vec::new(),
    }
}

fn periodic_case<T: Stored>(n: usize, steps: u64) -> Case {
    let dims = [n; 3];
    let mut lvl = Level::<T>::new(dims, 0.01, [0.0; 3]);
    lvl.init_equilibrium(|p| (0.0, [0.02 * ((p[1] as f64) * 0.1).sin(), 0.0, 0.0]));
    Case {
        result: result::<T>("periodic_box", dims, None, steps),
        timed: Box::new(PeriodicBox(lvl)),
        seconds: Vec::new(),
    }
}

fn sweep_case<T: Stored>(n: usize, steps: u64) -> Case {
    let dims = [n; 3];
    let mut lvl = Level::<T>::new(dims, 0.01, [0.0; 3]);
    lvl.init_equilibrium(|p| (0.0, [0.02 * ((p[1] as f64) * 0.1).sin(), 0.0, 0.0]));
    // One kernel step, so the sweep reads the odd step's layout (the harder one) as well.
    lvl.stream_collide();
    let mut result = result::<T>("field_sweep", dims, None, steps);
    // Each population read once, none written.
    result.bytes_per_cell_update = crate::lattice::Q * T::BYTES;
    Case {
        result,
        timed: Box::new(FieldSweep(lvl)),
        seconds: Vec::new(),
    }
}

fn plate_case<T: Stored>(quick: bool, steps: u64) -> Case {
    let spec = if quick {
        spec_with(
            &[
                "fluid.levels=1",
                "fluid.fine_cells=[64, 32, 32]",
                "fluid.fine_offset=[0.0, 0.0, 0.0]",
                "swimmer.length=20.0",
                "actuation.amplitude=2.0",
                "fluid.standalone.position=[16.3, 16.2, 16.1]",
            ],
            T::NAME,
        )
    } else {
        spec_with(&["fluid.levels=1"], T::NAME)
    };
    let (solver, plunge) = plate_in_box::<T>(&spec);
    Case {
        result: result::<T>("plate_fine_box", spec.fluid.fine_cells, None, steps),
        timed: Box::new(PlateBox { solver, plunge }),
        seconds: Vec::new(),
    }
}

/// The fine box of `spec` alone (periodic, fluid at rest) with its plunging plate: the
/// `plate_fine_box` case here and the GPU bench's box with a plate.
pub(crate) fn plate_in_box<T: Stored>(spec: &Spec) -> (SurfaceSolver<T>, Plunge) {
    let plunge = Plunge::new(spec);
    let f = &spec.fluid;
    let config = LevelConfig {
        dims: f.fine_cells,
        viscosity: f.viscosity / f.density(),
        force: [0.0; 3],
        free_stream: [0.0; 3],
        origin: f.fine_origin(),
        memory_limit: None,
    };
    let mut solver = SurfaceSolver::<T>::with_config(
        &config,
        plunge.body.triangles.clone(),
        plunge.body.rest.len(),
    )
    .expect("bench grid fits");
    solver.set_check_interval(f.check_interval);
    (solver, plunge)
}

fn two_level_case<T: Stored>(name: &str, overrides: &[&str], steps: u64) -> Case {
    let spec = spec_with(overrides, T::NAME);
    let plunge = Plunge::new(&spec);
    let solver = FluidSolver::from_spec(&spec, &plunge.body.triangles, plunge.body.rest.len())
        .expect("bench grid fits");
    let f = &spec.fluid;
    Case {
        result: result::<T>(name, f.fine_cells, Some(f.coarse_cells), steps),
        timed: Box::new(TwoLevelPlate {
            solver,
            plunge,
            diagnostics_every: spec.run.diagnostics_every(),
            sweeps: None,
        }),
        seconds: Vec::new(),
    }
}

/// Roofline fraction for `mlups` at `bandwidth` B/s with `bytes` moved per node update.
pub fn roofline_fraction(mlups: f64, bandwidth: f64, bytes: usize) -> f64 {
    mlups * 1e6 / (bandwidth / bytes as f64)
}

/// Median of `v` (sorted in place): the middle value, or the mean of the two middle ones.
pub(crate) fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Runs the benchmark: a bandwidth probe, `reps` interleaved rounds over every case (a few
/// warm-up steps each first, so page faults are not timed), a second probe. The larger
/// bandwidth seen is the one fractions use, so noise can only lower the reported fraction.
pub fn run(quick: bool, reps: usize, only: Option<&str>) -> BenchReport {
    let reps = reps.max(1);
    // (box edge, box steps, plate steps, two-level steps, probe array bytes)
    let (n, box_steps, plate_steps, two_steps, bw_bytes) = if quick {
        (48, 20, 10, 10, 64usize << 20)
    } else {
        (128, 60, 20, 40, 1usize << 30)
    };
    let bw0 = bandwidth::measure(bw_bytes, 3);
    // Built lazily, so `only` does not allocate the grids it skips.
    type Build = Box<dyn Fn() -> Case>;
    let (two_name, grid): (&'static str, &'static [&'static str]) = if quick {
        ("two_level_quick", &QUICK_TWO_LEVEL)
    } else {
        ("two_level_default", &DEFAULT_CASE_FLUID)
    };
    let seed = "two_level_seed";
    let mut builds: Vec<(&str, &str, Build)> = Vec::new();
    macro_rules! every_precision {
        ($name:expr, $t:ident => $build:expr) => {{
            builds.push(($name, f32::NAME, {
                type $t = f32;
                Box::new(move || $build)
            }));
            builds.push(($name, f64::NAME, {
                type $t = f64;
                Box::new(move || $build)
            }));
            builds.push(($name, F16s::NAME, {
                type $t = F16s;
                Box::new(move || $build)
            }));
            builds.push(($name, F16c::NAME, {
                type $t = F16c;
                Box::new(move || $build)
            }));
        }};
    }
    every_precision!("periodic_box", T => periodic_case::<T>(n, box_steps));
    every_precision!("field_sweep", T => sweep_case::<T>(n, box_steps));
    every_precision!("plate_fine_box", T => plate_case::<T>(quick, plate_steps));
    every_precision!(two_name, T => two_level_case::<T>(two_name, grid, two_steps));
    if !quick {
        every_precision!(seed, T => two_level_case::<T>(seed, &[], two_steps / 2));
    }
    let wanted = Selection::parse(only);
    let mut cases: Vec<Case> = builds
        .iter()
        .filter(|(name, precision, _)| wanted.keeps(name, precision))
        .map(|(_, _, build)| build())
        .collect();
    for c in cases.iter_mut() {
        c.timed.run(2);
        c.timed.start_stage_clock();
    }
    for _ in 0..reps {
        for c in cases.iter_mut() {
            let s = c.timed.run(c.result.steps);
            c.seconds.push(s);
        }
    }
    let bw1 = bandwidth::measure(bw_bytes, 3);
    let best = Bandwidth::best_of(&bw0, &bw1);
    let (probe, bandwidth) = best.best();
    let mut results: Vec<CaseResult> = cases
        .into_iter()
        .map(|c| {
            let mut r = c.result;
            let mut m: Vec<f64> = c
                .seconds
                .iter()
                .map(|s| r.updates_per_step * r.steps as f64 / s / 1e6)
                .collect();
            r.mlups = median(&mut m);
            r.mlups_min = m[0];
            r.mlups_max = m[m.len() - 1];
            r.roofline_fraction = roofline_fraction(r.mlups, bandwidth, r.bytes_per_cell_update);
            let (wall, steps) = (
                c.seconds.iter().sum::<f64>(),
                (reps as u64 * r.steps) as f64,
            );
            r.stages = c
                .timed
                .stage_seconds()
                .into_iter()
                .map(|(stage, t)| StageShare {
                    stage,
                    ms_per_step: 1e3 * t / steps,
                    share: t / wall,
                })
                .collect();
            r
        })
        .collect();
    let periodic: Vec<(String, f64)> = results
        .iter()
        .filter(|r| r.case == "periodic_box")
        .map(|r| (r.precision.clone(), r.mlups))
        .collect();
    let f32_runs: Vec<(String, f64)> = results
        .iter()
        .filter(|r| r.precision == f32::NAME)
        .map(|r| (r.case.clone(), r.mlups))
        .collect();
    for r in results.iter_mut() {
        if let Some((_, m)) = periodic.iter().find(|(p, _)| *p == r.precision) {
            r.ratio_to_periodic_box = Some(r.mlups / m);
        }
        if let Some((_, m)) = f32_runs.iter().find(|(c, _)| *c == r.case) {
            r.speedup_over_f32 = Some(r.mlups / m);
        }
    }
    BenchReport {
        threads: rayon::current_num_threads(),
        quick,
        reps,
        copy_bytes_per_s: best.copy_bytes_per_s,
        nt_copy_bytes_per_s: best.nt_copy_bytes_per_s,
        rmw_bytes_per_s: best.rmw_bytes_per_s,
        bandwidth_bytes_per_s: bandwidth,
        bandwidth_probe: probe.to_string(),
        cases: results,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quick_bench_reports_every_case_with_ratios() {
        let r = run(true, 1, None);
        let names: Vec<&str> = r.cases.iter().map(|c| c.case.as_str()).collect();
        let each = |c: &'static str| [c; 4];
        let want: Vec<&str> = [
            each("periodic_box"),
            each("field_sweep"),
            each("plate_fine_box"),
            each("two_level_quick"),
        ]
        .concat();
        assert_eq!(names, want);
        let precisions: Vec<&str> = r.cases.iter().map(|c| c.precision.as_str()).collect();
        assert_eq!(&precisions[..4], ["f32", "f64", "f16s", "f16c"]);
        for c in &r.cases {
            assert!(c.mlups > 0.0 && c.roofline_fraction > 0.0, "{c:?}");
            if c.case == "periodic_box" {
                assert_eq!(c.ratio_to_periodic_box, Some(1.0));
            }
            if c.precision == "f32" {
                assert_eq!(c.speedup_over_f32, Some(1.0));
            }
            // Populations moved per node: read only in the sweep, read and written elsewhere.
            let moved = if c.case == "field_sweep" { 19 } else { 38 };
            if c.precision.starts_with("f16") {
                assert_eq!(c.bytes_per_cell_update, 2 * moved);
            }
        }
        let two = &r.cases[12];
        assert_eq!(two.coarse_cells, Some([40, 20, 24]));
        // The two-level breakdown names every stage, books time to the kernels, and its
        // shares (stages timed inside the steps' wall time) add up to at most the whole.
        assert_eq!(two.stages.len(), crate::profile::Stage::ALL.len() + 1);
        let share = |name: &str| two.stages.iter().find(|s| s.stage == name).unwrap().share;
        assert!(share("2.4 fine kernel") > 0.0 && share("R2 coarse kernel") > 0.0);
        let total: f64 = two.stages.iter().map(|s| s.share).sum();
        assert!(total > 0.5 && total <= 1.0, "{:?}", two.stages);
        assert!(r.cases[0].stages.is_empty());
        assert_eq!(
            two.updates_per_step,
            (32 * 16 * 20) as f64 + (40 * 20 * 24) as f64 / 2.0
        );
        assert!(r.bandwidth_bytes_per_s >= r.rmw_bytes_per_s.max(r.nt_copy_bytes_per_s));
        let only = run(true, 1, Some("periodic_box"));
        assert_eq!(only.cases.len(), 4);
        assert!(only.cases.iter().all(|c| c.case == "periodic_box"));
        let only = run(true, 1, Some("periodic_box, f16s,f32"));
        let got: Vec<&str> = only.cases.iter().map(|c| c.precision.as_str()).collect();
        assert_eq!(got, ["f32", "f16s"]);
    }
}
