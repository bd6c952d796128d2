//! The sensor clock: the time the agent runs on, taken from its sensors' stamps, which a broken
//! driver or a forged message must not be able to move far.
//!
//! A stamp within `max_jump` seconds of the clock (either way) is taken, and moves the clock
//! forward if it is newer. A stamp further away is refused (the message is dropped and counted
//! as `future`), unless it is *confirmed*: [`CONFIRM`] refused stamps in a row that agree with
//! each other (each within `max_jump` of the first) with no taken stamp between them. Then the
//! clock jumps there, forward or back: a driver that paused, a simulator that restarted. One
//! forged stamp, or a stream of them mixed with the robot's real ones, never moves the clock: the
//! real stamps break every run of confirmations.
//!
//! A confirmed jump *back* restarts the node's periods (ticks, status, digests), but the agent's
//! own timers (planning, bids) still wait until the new clock passes the old one: a simulator
//! restarted from 0 under a running agent wants the agent restarted too.

/// How many agreeing stamps in a row confirm a jump of the clock.
pub const CONFIRM: u32 = 3;

/// What [`SensorClock::observe`] made of a stamp.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Observed {
    /// Taken; the clock is at least this stamp's neighbourhood.
    Taken,
    /// Taken, and it confirmed a jump: the clock moved from `from` to the stamp.
    Jumped {
        /// The clock before.
        from: f64,
    },
    /// Too far from the clock, not (yet) confirmed: the message is dropped.
    Refused,
}

/// See the module docs.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorClock {
    now: Option<f64>,
    max_jump: f64,
    /// A jump being confirmed: the first refused stamp of the run, the newest, how many.
    pending: Option<(f64, f64, u32)>,
}

impl SensorClock {
    /// A clock that takes stamps within `max_jump` seconds of itself.
    pub fn new(max_jump: f64) -> Self {
        Self {
            now: None,
            max_jump,
            pending: None,
        }
    }

    /// The newest stamp taken.
    pub fn now(&self) -> Option<f64> {
        self.now
    }

    /// Judges one sensor stamp.
    pub fn observe(&mut self, stamp: f64) -> Observed {
        let Some(now) = self.now else {
            self.now = Some(stamp);
            return Observed::Taken;
        };
        if (stamp - now).abs() <= self.max_jump {
            self.pending = None;
            self.now = Some(now.max(stamp));
            return Observed::Taken;
        }
        match self.pending {
            Some((first, newest, n)) if (stamp - first).abs() <= self.max_jump => {
                if n + 1 >= CONFIRM {
                    self.pending = None;
                    self.now = Some(newest.max(stamp));
                    Observed::Jumped { from: now }
                } else {
                    self.pending = Some((first, newest.max(stamp), n + 1));
                    Observed::Refused
                }
            }
            _ => {
                self.pending = Some((stamp, stamp, 1));
                Observed::Refused
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_steps_are_taken_and_only_move_forward() {
        let mut c = SensorClock::new(1.0);
        assert_eq!(c.observe(10.0), Observed::Taken);
        assert_eq!(c.observe(10.05), Observed::Taken);
        assert_eq!(c.observe(9.9), Observed::Taken); // a slightly older scan
        assert_eq!(c.now(), Some(10.05));
    }

    #[test]
    fn one_forged_stamp_is_refused_and_the_robot_goes_on() {
        let mut c = SensorClock::new(1.0);
        c.observe(100.0);
        assert_eq!(c.observe(1e10), Observed::Refused);
        assert_eq!(c.now(), Some(100.0));
        assert_eq!(c.observe(100.1), Observed::Taken);
        // A steady stream of forgeries mixed with real stamps never confirms.
        for i in 0..50 {
            assert_eq!(c.observe(1e10 + f64::from(i)), Observed::Refused);
            assert_eq!(c.observe(100.2 + 0.1 * f64::from(i)), Observed::Taken);
        }
        assert!(c.now().is_some_and(|t| t < 200.0));
    }

    #[test]
    fn a_confirmed_jump_moves_the_clock_either_way() {
        let mut c = SensorClock::new(1.0);
        c.observe(100.0);
        // The driver paused for a minute.
        assert_eq!(c.observe(160.0), Observed::Refused);
        assert_eq!(c.observe(160.1), Observed::Refused);
        assert_eq!(c.observe(160.2), Observed::Jumped { from: 100.0 });
        assert_eq!(c.now(), Some(160.2));
        // A simulator restarted at 0 (or the first stamp was the forged one).
        for t in [0.0, 0.05, 0.1] {
            c.observe(t);
        }
        assert_eq!(c.now(), Some(0.1));
        // Stamps that disagree with each other do not confirm anything.
        assert_eq!(c.observe(50.0), Observed::Refused);
        assert_eq!(c.observe(90.0), Observed::Refused);
        assert_eq!(c.observe(130.0), Observed::Refused);
        assert_eq!(c.now(), Some(0.1));
    }
}
