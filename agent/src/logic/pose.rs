//! Pose bookkeeping: the latest map-frame estimate, dead-reckoned with odometry in between.
//!
//! A pose estimate `E` arrives at some time; the odometry pose at that moment is `O_E`. A later
//! odometry reading `O` moved the robot by `O_E⁻¹ ⊕ O` in its odometry frame, so the current
//! map-frame pose is `E ⊕ (O_E⁻¹ ⊕ O)` (Siegwart, Nourbakhsh and Scaramuzza, *Introduction to Autonomous Mobile
//! Robots*, 2nd ed., MIT Press 2011, §5.2.4: odometry is good over short distances, its
//! error grows with travel, so each new estimate resets the chain). Without any estimate the
//! odometry frame is taken as the map frame.

use super::Pose2;
use super::follow::wrap_angle;

/// `a ⊕ b`: `b` expressed in `a`'s frame, composed onto `a`.
pub fn compose(a: Pose2, b: Pose2) -> Pose2 {
    let (s, c) = a.yaw.sin_cos();
    Pose2::new(
        a.x + c * b.x - s * b.y,
        a.y + s * b.x + c * b.y,
        wrap_angle(a.yaw + b.yaw),
    )
}

/// `a⁻¹ ⊕ b`: `b` relative to `a`.
pub fn relative(a: Pose2, b: Pose2) -> Pose2 {
    let (s, c) = a.yaw.sin_cos();
    let dx = b.x - a.x;
    let dy = b.y - a.y;
    Pose2::new(c * dx + s * dy, -s * dx + c * dy, wrap_angle(b.yaw - a.yaw))
}

/// The agent's view of where it is.
#[derive(Debug, Clone, Default)]
pub struct PoseTracker {
    estimate: Option<Pose2>,
    odom_at_estimate: Option<Pose2>,
    last_odom: Option<Pose2>,
    velocity: (f64, f64),
}

impl PoseTracker {
    /// A new map-frame estimate; the odometry chain restarts from it.
    pub fn on_pose(&mut self, pose: Pose2) {
        self.estimate = Some(pose);
        self.odom_at_estimate = self.last_odom;
    }

    /// A new odometry reading with body velocities (m/s, rad/s).
    pub fn on_odometry(&mut self, odom: Pose2, v: f64, w: f64) {
        if self.estimate.is_some() && self.odom_at_estimate.is_none() {
            self.odom_at_estimate = Some(odom);
        }
        self.last_odom = Some(odom);
        self.velocity = (v, w);
    }

    /// The current map-frame pose, if anything was received.
    pub fn current(&self) -> Option<Pose2> {
        match (self.estimate, self.odom_at_estimate, self.last_odom) {
            (Some(e), Some(oe), Some(o)) => Some(compose(e, relative(oe, o))),
            (Some(e), _, _) => Some(e),
            (None, _, Some(o)) => Some(o),
            (None, _, None) => None,
        }
    }

    /// The last reported body velocities (m/s, rad/s).
    pub fn velocity(&self) -> (f64, f64) {
        self.velocity
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: Pose2, b: Pose2) -> bool {
        (a.x - b.x).abs() < 1e-9
            && (a.y - b.y).abs() < 1e-9
            && wrap_angle(a.yaw - b.yaw).abs() < 1e-9
    }

    #[test]
    fn compose_and_relative_are_inverse() {
        let a = Pose2::new(1.0, -2.0, 0.7);
        let b = Pose2::new(-0.3, 4.0, -2.5);
        assert!(close(compose(a, relative(a, b)), b));
    }

    #[test]
    fn odometry_dead_reckons_from_the_last_estimate() {
        let mut t = PoseTracker::default();
        assert_eq!(t.current(), None);
        // Odometry frame rotated by 90° and shifted from the map frame.
        t.on_odometry(Pose2::new(5.0, 5.0, 0.0), 0.0, 0.0);
        t.on_pose(Pose2::new(1.0, 1.0, std::f64::consts::FRAC_PI_2));
        // Drive 1 m forward in odometry.
        t.on_odometry(Pose2::new(6.0, 5.0, 0.0), 1.0, 0.0);
        let c = t.current().expect("have a pose");
        assert!(
            close(c, Pose2::new(1.0, 2.0, std::f64::consts::FRAC_PI_2)),
            "{c:?}"
        );
        // A new estimate resets the chain.
        t.on_pose(Pose2::new(0.0, 0.0, 0.0));
        t.on_odometry(Pose2::new(6.0, 6.0, 0.0), 0.0, 0.0);
        assert!(close(t.current().expect("pose"), Pose2::new(0.0, 1.0, 0.0)));
    }
}
