//! Planar poses, velocity commands and exact constant-curvature motion.

use std::f64::consts::PI;

/// A planar pose in the world frame: metres and radians, yaw counter-clockwise from +x, kept in
/// `(-π, π]`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose2 {
    /// World x, metres.
    pub x: f64,
    /// World y, metres.
    pub y: f64,
    /// Heading, radians in `(-π, π]`.
    pub yaw: f64,
}

impl Pose2 {
    /// A pose; `yaw` is wrapped into `(-π, π]`.
    pub fn new(x: f64, y: f64, yaw: f64) -> Self {
        Self {
            x,
            y,
            yaw: wrap_angle(yaw),
        }
    }

    /// Position as `[x, y]`.
    pub fn position(&self) -> [f64; 2] {
        [self.x, self.y]
    }

    /// Whether all three components are finite.
    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.yaw.is_finite()
    }

    /// Euclidean distance between the positions of two poses, metres.
    pub fn distance(&self, other: &Pose2) -> f64 {
        (self.x - other.x).hypot(self.y - other.y)
    }

    /// The pose after driving a constant-curvature arc of signed length `ds` (metres, along the
    /// path) while turning by `dtheta` (radians). Exact for any curvature, including the straight
    /// line (`dtheta = 0`) and rotation on the spot (`ds = 0`).
    ///
    /// The chord of the arc is `ds · sinc(dθ/2)` at heading `θ + dθ/2`; for small `dθ` this is
    /// the seed-003 odometry update `Δs·cos(θ + Δθ/2)`, which it refines.
    pub fn advance(&self, ds: f64, dtheta: f64) -> Pose2 {
        let half = 0.5 * dtheta;
        let chord = ds * sinc(half);
        let heading = self.yaw + half;
        Pose2::new(
            self.x + chord * heading.cos(),
            self.y + chord * heading.sin(),
            self.yaw + dtheta,
        )
    }
}

/// A velocity command for a differential-drive robot (robot frame).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VelocityCommand {
    /// Forward speed, m/s (negative drives backwards).
    pub v: f64,
    /// Yaw rate, rad/s, counter-clockwise positive.
    pub w: f64,
}

impl VelocityCommand {
    /// A command.
    pub fn new(v: f64, w: f64) -> Self {
        Self { v, w }
    }

    /// Standing still.
    pub const STOP: VelocityCommand = VelocityCommand { v: 0.0, w: 0.0 };
}

/// Wraps an angle into `(-π, π]`.
pub fn wrap_angle(a: f64) -> f64 {
    if !a.is_finite() {
        return a;
    }
    if a > -PI && a <= PI {
        return a;
    }
    let mut r = a.rem_euclid(2.0 * PI);
    if r > PI {
        r -= 2.0 * PI;
    }
    r
}

/// `sin(x)/x`, with its Taylor series near zero where the quotient loses precision.
#[inline]
pub(crate) fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-4 {
        1.0 - x * x / 6.0
    } else {
        x.sin() / x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_is_half_open() {
        assert_eq!(wrap_angle(PI), PI);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(3.0 * PI + 0.5) - (-PI + 0.5)).abs() < 1e-12);
        assert!((wrap_angle(-0.25) + 0.25).abs() < 1e-15);
    }

    #[test]
    fn straight_rotation_and_quarter_circle() {
        let p = Pose2::new(1.0, 2.0, 0.0);
        let q = p.advance(3.0, 0.0);
        assert!((q.x - 4.0).abs() < 1e-12 && (q.y - 2.0).abs() < 1e-12);
        let r = p.advance(0.0, 1.0);
        assert_eq!((r.x, r.y), (1.0, 2.0));
        assert!((r.yaw - 1.0).abs() < 1e-12);
        // A quarter circle of radius 2 turning left ends 2 ahead and 2 to the left.
        let s = Pose2::new(0.0, 0.0, 0.0).advance(PI, PI / 2.0);
        assert!((s.x - 2.0).abs() < 1e-12 && (s.y - 2.0).abs() < 1e-12);
    }

    #[test]
    fn arcs_compose() {
        let p = Pose2::new(0.3, -0.2, 0.7);
        let once = p.advance(2.0, 1.3);
        let twice = p.advance(1.0, 0.65).advance(1.0, 0.65);
        assert!(once.distance(&twice) < 1e-12);
        assert!((once.yaw - twice.yaw).abs() < 1e-12);
    }
}
