//! Planar geometry and sensor types shared by the agent, the simulated world and the wire
//! conversions: poses, velocity commands, laser scans, angle wrapping and constant-curvature
//! motion. Defined once here so that the lockstep simulator hands the agent the very values a
//! live robot driver would, with no conversion between look-alike types.

use std::f64::consts::{PI, TAU};

/// A planar pose: position in metres, heading (yaw, counter-clockwise from +x) in radians.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose2 {
    /// x, metres.
    pub x: f64,
    /// y, metres.
    pub y: f64,
    /// Heading, radians.
    pub yaw: f64,
}

impl Pose2 {
    /// A pose from its parts, `yaw` as given.
    pub const fn new(x: f64, y: f64, yaw: f64) -> Self {
        Self { x, y, yaw }
    }

    /// A pose with `yaw` wrapped into `(-π, π]` ([`wrap_angle`]).
    pub fn wrapped(x: f64, y: f64, yaw: f64) -> Self {
        Self::new(x, y, wrap_angle(yaw))
    }

    /// The position, `[x, y]` in metres.
    pub fn position(&self) -> [f64; 2] {
        [self.x, self.y]
    }

    /// True when this is exactly the identity (`0, 0, 0`): composing with it changes nothing.
    pub fn is_identity(&self) -> bool {
        self.x == 0.0 && self.y == 0.0 && self.yaw == 0.0
    }

    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.yaw.is_finite()
    }

    /// Euclidean distance between the positions of two poses, metres.
    pub fn distance(&self, other: &Pose2) -> f64 {
        (self.x - other.x).hypot(self.y - other.y)
    }

    /// `self ⊕ b`: the pose `b`, given in this pose's frame, in the frame this pose is given in
    /// (yaw wrapped).
    pub fn compose(&self, b: Pose2) -> Pose2 {
        let [x, y] = self.transform([b.x, b.y]);
        Pose2::wrapped(x, y, self.yaw + b.yaw)
    }

    /// `self⁻¹ ⊕ b`: the pose `b` in this pose's frame (both given in the same frame; yaw
    /// wrapped).
    pub fn between(&self, b: Pose2) -> Pose2 {
        let (s, c) = self.yaw.sin_cos();
        let (dx, dy) = (b.x - self.x, b.y - self.y);
        Pose2::wrapped(c * dx + s * dy, -s * dx + c * dy, b.yaw - self.yaw)
    }

    /// `self⁻¹`.
    pub fn inverse(&self) -> Pose2 {
        self.between(Pose2::default())
    }

    /// A point given in this pose's frame, in the frame this pose is given in.
    #[inline]
    pub fn transform(&self, p: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.yaw.sin_cos();
        [self.x + c * p[0] - s * p[1], self.y + s * p[0] + c * p[1]]
    }

    /// The pose after driving a constant-curvature arc of signed length `ds` (metres, along the
    /// path) while turning by `dtheta` (radians), yaw wrapped. Exact for any curvature, including
    /// the straight line (`dtheta = 0`) and rotation on the spot (`ds = 0`).
    ///
    /// The chord of the arc is `ds · sinc(dθ/2)` at heading `θ + dθ/2`; for small `dθ` this is
    /// the textbook odometry update `Δs·cos(θ + Δθ/2)` (Siegwart, Nourbakhsh and Scaramuzza,
    /// *Introduction to Autonomous Mobile Robots*, MIT Press, 2nd ed. 2011, §5.2.4), which it
    /// refines.
    pub fn advance(&self, ds: f64, dtheta: f64) -> Pose2 {
        let half = 0.5 * dtheta;
        let chord = ds * sinc(half);
        let heading = self.yaw + half;
        Pose2::wrapped(
            self.x + chord * heading.cos(),
            self.y + chord * heading.sin(),
            self.yaw + dtheta,
        )
    }
}

/// A differential-drive command in the robot frame: forward speed and turn rate.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VelocityCommand {
    /// Forward speed, m/s (negative backs up).
    pub v: f64,
    /// Turn rate, rad/s, counter-clockwise positive.
    pub w: f64,
}

impl VelocityCommand {
    /// A command.
    pub const fn new(v: f64, w: f64) -> Self {
        Self { v, w }
    }

    /// Standing still.
    pub const STOP: VelocityCommand = VelocityCommand { v: 0.0, w: 0.0 };
}

/// A planar laser scan in the ROS `sensor_msgs/LaserScan` layout (sensor frame).
///
/// Beam `i` points at `angle_min + i·angle_increment` radians. A non-finite range (NaN or
/// infinity) is "no return": the beam clears up to the sensor model's max range and marks
/// nothing occupied; a range at or beyond `range_max` is treated the same way.
#[derive(Debug, Clone, PartialEq)]
pub struct LaserScan {
    /// Angle of the first beam relative to the sensor's x axis, radians.
    pub angle_min: f64,
    /// Angle between beams, radians (counter-clockwise).
    pub angle_increment: f64,
    /// Readings at or beyond this are "no return", metres.
    pub range_max: f64,
    /// One range per beam, metres.
    pub ranges: Vec<f32>,
}

impl LaserScan {
    /// Angle of beam `i` in the sensor frame, radians.
    pub fn angle(&self, i: usize) -> f64 {
        self.angle_min + i as f64 * self.angle_increment
    }
}

/// Wraps an angle into `(-π, π]`; a non-finite angle is returned as it is.
///
/// Angles already in range come back unchanged; others by the exact remainder (`%` is exact
/// on floats), then one shift by `2π`.
pub fn wrap_angle(a: f64) -> f64 {
    if !a.is_finite() || (a > -PI && a <= PI) {
        return a;
    }
    let mut r = a % TAU;
    if r > PI {
        r -= TAU;
    } else if r <= -PI {
        r += TAU;
    }
    r
}

/// `sin(x)/x`, with its Taylor series near zero where the quotient loses precision.
#[inline]
fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-4 {
        1.0 - x * x / 6.0
    } else {
        x.sin() / x
    }
}

/// A robot's body and the gap it keeps: the one model of where a robot can go, shared by the
/// agent's planner (which never plans through less), its safety envelope (which refuses commands
/// that would close the gap), and the simulator's reachability and coverage bound (which count
/// only what such a robot can reach).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Footprint {
    /// Radius of the disc the body fits in, metres.
    pub radius: f64,
    /// The least gap kept between the body and any obstacle surface while driving, metres.
    pub clearance: f64,
}

impl Footprint {
    /// A footprint; `None` unless `radius > 0` and `clearance >= 0`, both finite.
    pub fn new(radius: f64, clearance: f64) -> Option<Self> {
        (radius.is_finite() && radius > 0.0 && clearance.is_finite() && clearance >= 0.0)
            .then_some(Self { radius, clearance })
    }

    /// The least distance from the robot's centre to an obstacle surface: `radius + clearance`.
    pub fn keep_out(&self) -> f64 {
        self.radius + self.clearance
    }

    /// The narrowest opening between obstacle surfaces the robot drives through:
    /// `2 · keep_out`.
    pub fn narrowest_passage(&self) -> f64 {
        2.0 * self.keep_out()
    }

    /// The radius to inflate obstacle cells by, between cell centres, on a grid of `resolution`
    /// metres: [`Footprint::keep_out`] plus half a cell, since an obstacle cell's surface is half
    /// a cell nearer than its centre.
    pub fn inflation_radius(&self, resolution: f64) -> f64 {
        self.keep_out() + 0.5 * resolution
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_is_half_open_and_keeps_the_angle() {
        assert_eq!(wrap_angle(PI), PI);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(3.0 * PI + 0.5) - (-PI + 0.5)).abs() < 1e-12);
        assert_eq!(wrap_angle(-0.25), -0.25);
        assert!(wrap_angle(f64::NAN).is_nan());
        for k in -40..40 {
            let a = k as f64 * 0.77;
            let w = wrap_angle(a);
            assert!(w > -PI && w <= PI, "{a} -> {w}");
            let turns = (a - w) / TAU;
            assert!((turns - turns.round()).abs() < 1e-9, "{a} -> {w}");
        }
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
    fn compose_between_and_inverse_agree() {
        let a = Pose2::new(1.0, -2.0, 0.7);
        let b = Pose2::new(-0.3, 4.0, -2.5);
        let back = a.compose(a.between(b));
        assert!(back.distance(&b) < 1e-12 && wrap_angle(back.yaw - b.yaw).abs() < 1e-12);
        let id = a.compose(a.inverse());
        assert!(id.distance(&Pose2::default()) < 1e-12 && id.yaw.abs() < 1e-12);
        let p = a.transform([0.5, 0.25]);
        let q = a.between(Pose2::new(p[0], p[1], 0.0));
        assert!((q.x - 0.5).abs() < 1e-12 && (q.y - 0.25).abs() < 1e-12);
    }

    #[test]
    fn arcs_compose() {
        let p = Pose2::new(0.3, -0.2, 0.7);
        let once = p.advance(2.0, 1.3);
        let twice = p.advance(1.0, 0.65).advance(1.0, 0.65);
        assert!(once.distance(&twice) < 1e-12);
        assert!((once.yaw - twice.yaw).abs() < 1e-12);
    }

    #[test]
    fn a_footprint_keeps_its_clearance_from_surfaces() {
        let f = Footprint::new(0.2, 0.035).unwrap();
        assert!((f.keep_out() - 0.235).abs() < 1e-12);
        assert!((f.narrowest_passage() - 0.47).abs() < 1e-12);
        assert!((f.inflation_radius(0.05) - 0.26).abs() < 1e-12);
        for (r, c) in [
            (0.0, 0.1),
            (-1.0, 0.0),
            (0.2, -0.01),
            (f64::NAN, 0.0),
            (0.2, f64::INFINITY),
        ] {
            assert_eq!(Footprint::new(r, c), None, "{r} {c}");
        }
    }
}
