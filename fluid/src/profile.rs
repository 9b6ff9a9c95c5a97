//! Wall time per stage of the fluid step, for `fluid bench`'s breakdown of the two-level cases
//! (where a step's time goes outside the kernels). Off unless asked for: a stopped clock costs
//! one branch per stage.

use std::time::Instant;

/// The stages of one fluid step (docs/ARCHITECTURE.md: 2.1–2.7, and R1–R6 inside 2.3 and 2.6).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// 2.1 cut links, and the surface state's checks.
    Links,
    /// 2.2 refill of swept nodes.
    Refill,
    /// 2.2 the immersed boundary's forcing (instead of 2.1, 2.2 and 2.5).
    Immersed,
    /// R1 explode the coarse interface cells.
    Explode,
    /// R2 the coarse level's stream–collide.
    CoarseKernel,
    /// 2.4 the fine level's stream–collide.
    FineKernel,
    /// 2.5 bounce-back and momentum exchange.
    BounceBack,
    /// R3 the ghosts' post-collision populations.
    GhostPost,
    /// The restricted cells' first-step flux (eq. 62).
    FirstFlux,
    /// R5 coalesce.
    Coalesce,
    /// R6 restrict.
    Restrict,
    /// 2.7 the NaN / Mach check.
    Check,
}

impl Stage {
    /// Every stage, in step order.
    pub const ALL: [Stage; 12] = [
        Stage::Links,
        Stage::Refill,
        Stage::Immersed,
        Stage::Explode,
        Stage::CoarseKernel,
        Stage::FineKernel,
        Stage::BounceBack,
        Stage::GhostPost,
        Stage::FirstFlux,
        Stage::Coalesce,
        Stage::Restrict,
        Stage::Check,
    ];

    /// Name in reports: the stage number and what it does.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Links => "2.1 links",
            Stage::Refill => "2.2 refill",
            Stage::Immersed => "2.2 immersed forcing",
            Stage::Explode => "R1 explode",
            Stage::CoarseKernel => "R2 coarse kernel",
            Stage::FineKernel => "2.4 fine kernel",
            Stage::BounceBack => "2.5 bounce-back",
            Stage::GhostPost => "R3 ghost populations",
            Stage::FirstFlux => "R6a first-step flux",
            Stage::Coalesce => "R5 coalesce",
            Stage::Restrict => "R6 restrict",
            Stage::Check => "2.7 check",
        }
    }
}

/// Seconds spent per stage since the clock was switched on, measured lap by lap: each
/// [`StageClock::lap`] books the time since the previous lap (or [`StageClock::restart`]).
#[derive(Debug, Clone, Default)]
pub struct StageClock {
    on: bool,
    last: Option<Instant>,
    seconds: [f64; Stage::ALL.len()],
}

impl StageClock {
    /// Switches booking on (from zero) or off.
    pub fn set_on(&mut self, on: bool) {
        *self = StageClock {
            on,
            ..StageClock::default()
        };
    }

    /// Starts a lap without booking the time since the last one.
    #[inline]
    pub fn restart(&mut self) {
        if self.on {
            self.last = Some(Instant::now());
        }
    }

    /// Books the time since the last lap to `stage`.
    #[inline]
    pub fn lap(&mut self, stage: Stage) {
        if let Some(t) = self.last {
            let now = Instant::now();
            self.seconds[stage as usize] += (now - t).as_secs_f64();
            self.last = Some(now);
        }
    }

    /// Seconds booked to `stage`.
    pub fn seconds(&self, stage: Stage) -> f64 {
        self.seconds[stage as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn laps_book_their_own_stage_and_an_off_clock_books_nothing() {
        let mut clock = StageClock::default();
        clock.restart();
        std::thread::sleep(std::time::Duration::from_millis(2));
        clock.lap(Stage::Refill);
        assert_eq!(clock.seconds(Stage::Refill), 0.0);
        clock.set_on(true);
        clock.restart();
        std::thread::sleep(std::time::Duration::from_millis(2));
        clock.lap(Stage::Refill);
        clock.lap(Stage::Check);
        assert!(clock.seconds(Stage::Refill) >= 0.002);
        assert!(clock.seconds(Stage::Check) < clock.seconds(Stage::Refill));
        assert!(Stage::ALL.iter().enumerate().all(|(k, s)| *s as usize == k));
    }
}
