//! `geometry_msgs`: points, orientations, poses, velocities and transforms. Units are metres,
//! radians, m/s and rad/s; frames are REP 103's (x forward, y left, z up).

use serde::{Deserialize, Serialize};

use super::ros_message;
use super::std_msgs::Header;
use crate::cdr::{all_finite64, finite64, fixed_array, string};

/// A position in space (m).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Point {
    /// x (m).
    pub x: f64,
    /// y (m).
    pub y: f64,
    /// z (m).
    pub z: f64,
}

/// A free vector (m, m/s, rad/s, … by context).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

/// An orientation as a quaternion (x, y, z, w); the default is the identity, as in ROS.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Self {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

impl Quaternion {
    /// The rotation by `yaw` radians about z.
    pub fn from_yaw(yaw: f64) -> Self {
        let (s, c) = (yaw * 0.5).sin_cos();
        Self {
            x: 0.0,
            y: 0.0,
            z: s,
            w: c,
        }
    }

    /// The rotation about z (rad, in [-π, π]) of this orientation, ignoring roll and pitch.
    pub fn yaw(&self) -> f64 {
        let siny_cosp = 2.0 * (self.w * self.z + self.x * self.y);
        let cosy_cosp = 1.0 - 2.0 * (self.y * self.y + self.z * self.z);
        siny_cosp.atan2(cosy_cosp)
    }
}

/// A position and an orientation.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Position (m).
    pub position: Point,
    /// Orientation.
    pub orientation: Quaternion,
}

/// A pose with its frame and time (RViz goals, Cairn's current goal).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseStamped {
    /// Frame and stamp.
    pub header: Header,
    /// The pose in `header.frame_id`.
    pub pose: Pose,
}

/// Linear (m/s) and angular (rad/s) velocity; a base's `cmd_vel` uses `linear.x` and
/// `angular.z`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Twist {
    /// Linear velocity (m/s).
    pub linear: Vector3,
    /// Angular velocity (rad/s).
    pub angular: Vector3,
}

/// A twist with its frame and time (`cmd_vel` where Nav2 is configured for stamped commands).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TwistStamped {
    /// Frame and stamp.
    pub header: Header,
    /// The velocity.
    pub twist: Twist,
}

/// A rigid transform: translation (m) then rotation.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Transform {
    /// Translation (m).
    pub translation: Vector3,
    /// Rotation.
    pub rotation: Quaternion,
}

/// The transform from `header.frame_id` (parent) to `child_frame_id`, at `header.stamp`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TransformStamped {
    /// Parent frame and stamp.
    pub header: Header,
    /// The child frame.
    pub child_frame_id: String,
    /// The child frame's pose in the parent frame.
    pub transform: Transform,
}

/// A pose with a 6 × 6 row-major covariance over (x, y, z, roll, pitch, yaw).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PoseWithCovariance {
    /// The pose.
    pub pose: Pose,
    /// Row-major covariance (m², rad²).
    #[serde(with = "fixed_array")]
    pub covariance: [f64; 36],
}

/// A twist with a 6 × 6 row-major covariance over (vx, vy, vz, wx, wy, wz).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TwistWithCovariance {
    /// The velocity.
    pub twist: Twist,
    /// Row-major covariance.
    #[serde(with = "fixed_array")]
    pub covariance: [f64; 36],
}

impl Default for PoseWithCovariance {
    fn default() -> Self {
        Self {
            pose: Pose::default(),
            covariance: [0.0; 36],
        }
    }
}

impl Default for TwistWithCovariance {
    fn default() -> Self {
        Self {
            twist: Twist::default(),
            covariance: [0.0; 36],
        }
    }
}

ros_message!(
    Point,
    "geometry_msgs",
    "RIHS01_6963084842a9b04494d6b2941d11444708d892da2f4b09843b9c43f42a7f6881",
    |self, path, _limits| {
        finite64(&path.field("x"), self.x)?;
        finite64(&path.field("y"), self.y)?;
        finite64(&path.field("z"), self.z)
    }
);

ros_message!(
    Vector3,
    "geometry_msgs",
    "RIHS01_cc12fe83e4c02719f1ce8070bfd14aecd40f75a96696a67a2a1f37f7dbb0765d",
    |self, path, _limits| {
        finite64(&path.field("x"), self.x)?;
        finite64(&path.field("y"), self.y)?;
        finite64(&path.field("z"), self.z)
    }
);

ros_message!(
    Quaternion,
    "geometry_msgs",
    "RIHS01_8a765f66778c8ff7c8ab94afcc590a2ed5325a1d9a076ffff38fbce36f458684",
    |self, path, _limits| {
        finite64(&path.field("x"), self.x)?;
        finite64(&path.field("y"), self.y)?;
        finite64(&path.field("z"), self.z)?;
        finite64(&path.field("w"), self.w)
    }
);

ros_message!(
    Pose,
    "geometry_msgs",
    "RIHS01_d501954e9476cea2996984e812054b68026ae0bfae789d9a10b23daf35cc90fa",
    |self, path, limits| {
        self.position.validate_at(&path.field("position"), limits)?;
        self.orientation
            .validate_at(&path.field("orientation"), limits)
    }
);

ros_message!(
    PoseStamped,
    "geometry_msgs",
    "RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8",
    |self, path, limits| {
        self.header.validate_at(&path.field("header"), limits)?;
        self.pose.validate_at(&path.field("pose"), limits)
    }
);

ros_message!(
    Twist,
    "geometry_msgs",
    "RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a",
    |self, path, limits| {
        self.linear.validate_at(&path.field("linear"), limits)?;
        self.angular.validate_at(&path.field("angular"), limits)
    }
);

ros_message!(
    TwistStamped,
    "geometry_msgs",
    "RIHS01_5f0fcd4f81d5d06ad9b4c4c63e3ea51b82d6ae4d0558f1d475229b1121db6f64",
    |self, path, limits| {
        self.header.validate_at(&path.field("header"), limits)?;
        self.twist.validate_at(&path.field("twist"), limits)
    }
);

ros_message!(
    Transform,
    "geometry_msgs",
    "RIHS01_beb83fbe698636351461f6f35d1abb20010c43d55374d81bd041f1ba2581fddc",
    |self, path, limits| {
        self.translation
            .validate_at(&path.field("translation"), limits)?;
        self.rotation.validate_at(&path.field("rotation"), limits)
    }
);

ros_message!(
    TransformStamped,
    "geometry_msgs",
    "RIHS01_0a241f87d04668d94099cbb5ba11691d5ad32c2f29682e4eb5653424bd275206",
    |self, path, limits| {
        self.header.validate_at(&path.field("header"), limits)?;
        string(&path.field("child_frame_id"), &self.child_frame_id, limits)?;
        self.transform.validate_at(&path.field("transform"), limits)
    }
);

ros_message!(
    PoseWithCovariance,
    "geometry_msgs",
    "RIHS01_9a7c0fd234b7f45c6098745ecccd773ca1085670e64107135397aee31c02e1bb",
    |self, path, limits| {
        self.pose.validate_at(&path.field("pose"), limits)?;
        all_finite64(&path.field("covariance"), &self.covariance)
    }
);

ros_message!(
    TwistWithCovariance,
    "geometry_msgs",
    "RIHS01_49f574f033f095d8b6cd1beaca5ca7925e296e84af1716d16c89d38b059c8c18",
    |self, path, limits| {
        self.twist.validate_at(&path.field("twist"), limits)?;
        all_finite64(&path.field("covariance"), &self.covariance)
    }
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yaw_round_trips_through_a_quaternion() {
        for yaw in [-3.0, -1.0, 0.0, 0.5, 3.1] {
            let q = Quaternion::from_yaw(yaw);
            assert!((q.yaw() - yaw).abs() < 1e-12, "{yaw}");
        }
        assert_eq!(Quaternion::default().w, 1.0);
    }
}
