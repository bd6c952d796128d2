//! CARMEN laser logs (`.clf`): the `FLASER` lines, each a front-laser scan with the robot's
//! odometry pose at its time (Montemerlo, Roy and Thrun, "Perspectives on Standardization in
//! Mobile Robot Programming: The Carnegie Mellon Navigation (CARMEN) Toolkit", IROS 2003).
//!
//! `FLASER n r₁ … rₙ x y θ odom_x odom_y odom_θ ipc_timestamp ipc_hostname logger_timestamp`:
//! the `n` beams span 180° from −90° to +90°, both ends included. Other lines (`ODOM`,
//! `PARAM`, comments) are counted and skipped: a `FLASER` line carries the odometry pose itself.

use cairn_core::{LaserScan, Pose2};
use thiserror::Error;

/// Most beams a line may claim.
const MAX_BEAMS: usize = 1 << 14;

/// One scan of a log.
#[derive(Debug, Clone, PartialEq)]
pub struct LogScan {
    /// The scan's time (the line's IPC timestamp), seconds.
    pub t: f64,
    /// The wheel odometry pose at the scan (the line's `odom_x odom_y odom_θ`).
    pub odom: Pose2,
    /// The scan, in the laser's frame.
    pub scan: LaserScan,
}

/// A log, and what it skipped.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Log {
    /// The scans in file order.
    pub scans: Vec<LogScan>,
    /// Lines that are neither `FLASER` nor comments nor blank.
    pub skipped: usize,
}

impl Log {
    /// The raw odometry as a trajectory: one pose per scan, at the scan's time.
    pub fn odometry(&self) -> Vec<crate::eval::Stamped> {
        self.scans
            .iter()
            .map(|s| crate::eval::Stamped {
                t: s.t,
                pose: s.odom,
            })
            .collect()
    }
}

/// A line that does not parse.
#[derive(Debug, Error, PartialEq)]
pub enum LogError {
    /// A `FLASER` line with a wrong field.
    #[error("line {line}: {reason}")]
    Line {
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// Timestamps that go backwards.
    #[error("line {line}: timestamp {t} is before the previous scan's {previous}")]
    Backwards {
        /// 1-based line number.
        line: usize,
        /// This line's time.
        t: f64,
        /// The previous scan's time.
        previous: f64,
    },
}

/// Parses a CARMEN log; readings at or beyond `range_max` are "no return" (SICK lasers write
/// 81.91 m).
pub fn parse(text: &str, range_max: f64) -> Result<Log, LogError> {
    let mut log = Log::default();
    for (k, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let mut fields = line.split_whitespace();
        if fields.next() != Some("FLASER") {
            log.skipped += 1;
            continue;
        }
        let bad = |reason: String| LogError::Line {
            line: k + 1,
            reason,
        };
        let mut number = |what: &str| -> Result<f64, LogError> {
            let t = fields
                .next()
                .ok_or_else(|| bad(format!("ends before {what}")))?;
            let v: f64 = t
                .parse()
                .map_err(|_| bad(format!("{what} is not a number: {t:?}")))?;
            if v.is_nan() {
                return Err(bad(format!("{what} is NaN")));
            }
            Ok(v)
        };
        let n = number("the beam count")?;
        if !(n >= 2.0 && n <= MAX_BEAMS as f64 && n.fract() == 0.0) {
            return Err(bad(format!("beam count {n} (want 2 to {MAX_BEAMS})")));
        }
        let n = n as usize;
        let mut ranges = Vec::with_capacity(n);
        for _ in 0..n {
            let r = number("a range")?;
            // Negative or non-finite readings are no return, as in the scan's own convention.
            ranges.push(if r.is_finite() && r >= 0.0 {
                r as f32
            } else {
                f32::INFINITY
            });
        }
        let mut pose = [0.0; 6];
        for (i, p) in pose.iter_mut().enumerate() {
            *p = number(["x", "y", "theta", "odom_x", "odom_y", "odom_theta"][i])?;
            if !p.is_finite() {
                return Err(bad("a pose value is not finite".into()));
            }
        }
        let t = number("the timestamp")?;
        if !t.is_finite() {
            return Err(bad("the timestamp is not finite".into()));
        }
        if let Some(prev) = log.scans.last()
            && t < prev.t
        {
            return Err(LogError::Backwards {
                line: k + 1,
                t,
                previous: prev.t,
            });
        }
        let fov = std::f64::consts::PI;
        log.scans.push(LogScan {
            t,
            odom: Pose2::wrapped(pose[3], pose[4], pose[5]),
            scan: LaserScan {
                angle_min: -0.5 * fov,
                angle_increment: fov / (n - 1) as f64,
                range_max,
                ranges,
            },
        });
    }
    Ok(log)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_flaser_line_parses_and_others_are_skipped() {
        let text = "# c\nPARAM robot_x 1\nFLASER 3 1.0 2.5 81.91 0.1 0.2 0.3 1.0 2.0 0.5 100.25 host 100.3\n";
        let log = parse(text, 81.9).expect("parses");
        assert_eq!(log.skipped, 1);
        let s = &log.scans[0];
        assert_eq!(s.t, 100.25);
        assert_eq!(s.odom, Pose2::new(1.0, 2.0, 0.5));
        assert_eq!(s.scan.ranges, vec![1.0, 2.5, 81.91]);
        assert!((s.scan.angle(2) - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }

    #[test]
    fn broken_lines_are_named() {
        for text in [
            "FLASER 3 1 2",
            "FLASER x",
            "FLASER 1 1 0 0 0 0 0 0 1",
            "FLASER 2 1 1 0 0 0 0 0 inf 1 h 1",
            "FLASER 2 1 1 0 0 0 0 0 0 NaN h 1",
            "FLASER 99999999 1",
        ] {
            assert!(
                matches!(parse(text, 80.0), Err(LogError::Line { line: 1, .. })),
                "{text}"
            );
        }
        let back = "FLASER 2 1 1 0 0 0 0 0 0 5 h 5\nFLASER 2 1 1 0 0 0 0 0 0 4 h 4";
        assert!(matches!(
            parse(back, 80.0),
            Err(LogError::Backwards { line: 2, .. })
        ));
    }
}
