//! Following a free swimmer with the grid frame, so that it stays in the fine box however fast
//! it swims (`coordinator.follow_swimmer`). The fluid box is periodic and its far field is only
//! an initial condition, so a Galilean change of frame — every fluid and solid velocity less dv,
//! positions and densities unchanged (`Slave::shift_frame`) — is the same flow seen from a frame
//! moving at +dv. At the end of every stroke period (the first even step from it: a fluid with
//! two grid levels shifts only between coarse steps) the coordinator shifts by
//!
//!   dv = ū − V + (x_c − x_c0) / (N τ),
//!
//! ū the swimmer's mean lab-frame velocity over the last period (centroid displacement over τ,
//! lab x = grid x + X), V the grid frame's velocity so far (ū − V is the swimmer's velocity in
//! the grid), x_c − x_c0 the centroid's offset from where it started in the grid and N =
//! `coordinator.recentre_periods`. After the shift the swimmer moves through the grid at about
//! −(x_c − x_c0)/(N τ), so the offset decays by (1 − 1/N) per period instead of growing by ū τ.
//!
//! U relative to the far field is measured in the grid frame, −(Δx_c/τ − ū_far) with ū_far
//! the far-field plane's mean velocity of each step: both change by −dv at a shift, so U is the
//! same in every frame and needs no correction.

/// Whether the frame is shifted after `done` steps, for a period of `period_steps` steps: at
/// each period end, or one step later when that end is odd.
pub fn is_shift_step(done: u64, period_steps: u64) -> bool {
    if done == 0 || !done.is_multiple_of(2) || period_steps == 0 {
        return false;
    }
    done.is_multiple_of(period_steps)
        || ((done - 1).is_multiple_of(period_steps) && !(done - 1).is_multiple_of(2))
}

/// The shift dv_x of the module doc from the lab-frame centroid now and one period of
/// `period_steps` steps ago, the grid-frame centroid now and at the start, the frame's
/// velocity V and N.
pub fn frame_shift(
    lab_now: f64,
    lab_before: f64,
    period_steps: u64,
    grid_now: f64,
    grid_start: f64,
    frame_velocity: f64,
    recentre_periods: f64,
) -> f64 {
    let tau = period_steps as f64;
    (lab_now - lab_before) / tau - frame_velocity
        + (grid_now - grid_start) / (recentre_periods * tau)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shifts_fall_on_even_steps_once_per_period() {
        let at = |p: u64| {
            (1..=4 * p + 2)
                .filter(|&d| is_shift_step(d, p))
                .collect::<Vec<_>>()
        };
        assert_eq!(at(40), vec![40, 80, 120, 160]);
        assert_eq!(at(25), vec![26, 50, 76, 100]);
        assert!(!is_shift_step(0, 40));
    }

    /// A swimmer at constant lab speed u: the loop of shift and motion brings its grid
    /// velocity to zero in one period and its offset back by (1 − 1/N) per period.
    #[test]
    fn the_loop_settles_on_the_swimmer() {
        let (u, p, n) = (-0.02, 100u64, 4.0);
        let (mut lab, mut frame_x, mut v) = (0.0f64, 0.0f64, 0.0f64);
        let mut offsets = Vec::new();
        for _ in 0..30 {
            let lab_before = lab;
            lab += u * p as f64;
            frame_x += v * p as f64;
            let grid = lab - frame_x;
            offsets.push(grid.abs());
            v += frame_shift(lab, lab_before, p, grid, 0.0, v, n);
        }
        assert!((v - u).abs() < 1e-3 * u.abs(), "V = {v}");
        // First period: it swam 2 units; then each period keeps 3/4 of the offset.
        assert!((offsets[0] - 2.0).abs() < 1e-12);
        for k in 1..offsets.len() {
            assert!(
                (offsets[k] - 0.75 * offsets[k - 1]).abs() < 1e-9,
                "{offsets:?}"
            );
        }
    }
}
