//! `builtin_interfaces`: time stamps and durations.

use serde::{Deserialize, Serialize};

use super::ros_message;
use crate::error::Problem;

/// A point in time: seconds and nanoseconds since the clock's epoch (the UNIX epoch for the
/// system clock, the simulation's start under `use_sim_time`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Time {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds, `0..1_000_000_000`.
    pub nanosec: u32,
}

/// A span of time: seconds and nanoseconds, nanoseconds always positive.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Duration {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds, `0..1_000_000_000`.
    pub nanosec: u32,
}

const NANOS: u32 = 1_000_000_000;

impl Time {
    /// The time `seconds` after the epoch, rounded down to the nanosecond; `None` when out of the
    /// `i32` seconds range or not finite.
    pub fn from_secs_f64(seconds: f64) -> Option<Self> {
        let (sec, nanosec) = split_seconds(seconds)?;
        Some(Self { sec, nanosec })
    }

    /// Seconds since the epoch.
    pub fn as_secs_f64(&self) -> f64 {
        f64::from(self.sec) + f64::from(self.nanosec) * 1e-9
    }

    /// Nanoseconds since the epoch.
    pub fn as_nanos(&self) -> i64 {
        i64::from(self.sec) * i64::from(NANOS) + i64::from(self.nanosec)
    }
}

impl Duration {
    /// A duration of `seconds`, rounded down to the nanosecond; `None` when out of range.
    pub fn from_secs_f64(seconds: f64) -> Option<Self> {
        let (sec, nanosec) = split_seconds(seconds)?;
        Some(Self { sec, nanosec })
    }

    /// The duration in seconds.
    pub fn as_secs_f64(&self) -> f64 {
        f64::from(self.sec) + f64::from(self.nanosec) * 1e-9
    }
}

fn split_seconds(seconds: f64) -> Option<(i32, u32)> {
    if !seconds.is_finite() {
        return None;
    }
    let whole = seconds.floor();
    if whole < f64::from(i32::MIN) || whole > f64::from(i32::MAX) {
        return None;
    }
    // `whole` is integral and in range, so the casts are exact.
    let nanos = ((seconds - whole) * 1e9).floor().clamp(0.0, 999_999_999.0);
    Some((whole as i32, nanos as u32))
}

fn nanosec_rule(path: &crate::error::Path<'_>, nanosec: u32) -> Result<(), crate::Error> {
    if nanosec < NANOS {
        Ok(())
    } else {
        Err(path
            .field("nanosec")
            .invalid(Problem::OutOfRange(format!("{nanosec} is not below 1e9"))))
    }
}

ros_message!(
    Time,
    "builtin_interfaces",
    "RIHS01_b106235e25a4c5ed35098aa0a61a3ee9c9b18d197f398b0e4206cea9acf9c197",
    |self, path, _limits| { nanosec_rule(path, self.nanosec) }
);

ros_message!(
    Duration,
    "builtin_interfaces",
    "RIHS01_e8d009f659816f758b75334ee1a9ca5b5c0b859843261f14c7f937349599d93b",
    |self, path, _limits| { nanosec_rule(path, self.nanosec) }
);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Limits, Message};

    #[test]
    fn seconds_split_into_sec_and_nanosec() {
        let t = Time::from_secs_f64(12.25).unwrap();
        assert_eq!((t.sec, t.nanosec), (12, 250_000_000));
        let t = Time::from_secs_f64(-0.5).unwrap();
        assert_eq!((t.sec, t.nanosec), (-1, 500_000_000));
        assert_eq!(t.as_nanos(), -500_000_000);
        assert!(Time::from_secs_f64(f64::NAN).is_none());
        assert!(Time::from_secs_f64(3e9).is_none());
    }

    #[test]
    fn nanoseconds_of_a_second_or_more_are_refused() {
        let limits = Limits::default();
        assert!(
            Time {
                sec: 1,
                nanosec: 999_999_999
            }
            .validate(&limits)
            .is_ok()
        );
        let err = Time {
            sec: 1,
            nanosec: 1_000_000_000,
        }
        .validate(&limits)
        .unwrap_err();
        assert!(
            err.to_string().starts_with("Time.nanosec: out of range"),
            "{err}"
        );
    }
}
