//! Pose bookkeeping: the latest map-frame estimate, dead-reckoned with odometry in between.
//!
//! A pose estimate `E` arrives at some time; the odometry pose at that moment is `O_E`. A later
//! odometry reading `O` moved the robot by `O_E⁻¹ ⊕ O` in its odometry frame, so the current
//! map-frame pose is `E ⊕ (O_E⁻¹ ⊕ O)` (Siegwart, Nourbakhsh and Scaramuzza, *Introduction to Autonomous Mobile
//! Robots*, 2nd ed., MIT Press 2011, §5.2.4: odometry is good over short distances, its
//! error grows with travel, so each new estimate resets the chain). Without any estimate the
//! odometry frame is taken as the map frame.

use super::Pose2;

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
            (Some(e), Some(oe), Some(o)) => Some(e.compose(oe.between(o))),
            (Some(e), _, _) => Some(e),
            (None, _, Some(o)) => Some(o),
            (None, _, None) => None,
        }
    }

    /// The latest odometry reading (odometry frame).
    pub fn odometry(&self) -> Option<Pose2> {
        self.last_odom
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
        a.between(b).position().iter().all(|v| v.abs() < 1e-9) && a.between(b).yaw.abs() < 1e-9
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
