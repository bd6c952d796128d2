//! ROS 2 robots as Cairn inputs and outputs: the `[ros2]` settings of a process that speaks to
//! ROS 2 nodes over rmw_zenoh, and the conversions between `cairn-ros2`'s messages and the wire
//! contract (`cairn_proto::v1`).
//!
//! Pure functions, no zenoh ([`crate::rosnode`] declares the entities). A converted message is
//! validated by the same rules as one that arrived on Cairn's own keys, so a ROS driver's
//! garbage is refused exactly where a Cairn publisher's would be.
//!
//! Conventions (REP 103, REP 105, REP 117): `map` → `odom` → `base_link` → the laser's frame;
//! planar poses are the x, y and yaw of the 3-D ones (roll and pitch dropped); a laser range
//! below `range_min` (drivers' 0.0 for "no reading") is an invalid beam, one at or above
//! `range_max` a beam with no return.

use cairn_core::geom::Pose2;
use cairn_core::grid::{Cell, Grid};
use cairn_proto::v1;
use cairn_proto::{ProtoError, WireMessage};
use cairn_ros2::msg::builtin_interfaces::{Duration as RosDuration, Time};
use cairn_ros2::msg::geometry_msgs::{
    Point, Pose, PoseStamped, Quaternion, Transform, Twist, TwistStamped, Vector3,
};
use cairn_ros2::msg::geometry_msgs::{PoseWithCovariance, TransformStamped, TwistWithCovariance};
use cairn_ros2::msg::nav_msgs::{MapMetaData, OccupancyGrid, Odometry};
use cairn_ros2::msg::sensor_msgs::LaserScan;
use cairn_ros2::msg::std_msgs::{ColorRGBA, Header};
use cairn_ros2::msg::tf2_msgs::TFMessage;
use cairn_ros2::msg::visualization_msgs::{Marker, MarkerArray};
use serde::{Deserialize, Serialize};

/// The `[ros2]` table of a config file: how a process appears on a ROS 2 (rmw_zenoh) network.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct Ros2Settings {
    /// Speak ROS 2 for the robot's own streams (scan, odometry, tf, cmd_vel) instead of
    /// Cairn's keys. The fleet's traffic (tiles, bids, assignments) stays on Cairn's keys.
    pub enabled: bool,
    /// `ROS_DOMAIN_ID`; `None` = the environment variable, else 0.
    pub domain_id: Option<u32>,
    /// The robot's namespace, e.g. `/robot1`; `None` = `/robot<id>`; `"/"` = none (topics
    /// `/scan`, `/odom`, `/cmd_vel` at the root, as a single robot's driver publishes them).
    pub namespace: Option<String>,
    /// The node's name in `ros2 node list`.
    pub node_name: String,
    /// The fleet frame's name (`/map`'s `frame_id`, the parent of `odom` in `/tf`).
    pub map_frame: String,
    /// The odometry frame (`/odom`'s `frame_id`).
    pub odom_frame: String,
    /// The robot's body frame (`/odom`'s `child_frame_id`, the parent of the laser's frame).
    pub base_frame: String,
    /// Publish `geometry_msgs/msg/TwistStamped` on `cmd_vel` (Nav2 on Kilted and later, and
    /// `ros2_control`'s diff drive with `use_stamped_vel`) instead of `Twist`.
    pub cmd_vel_stamped: bool,
    /// Seconds between publications of the merged `/map` (only when it changed).
    pub map_period: f64,
    /// The laser's pose in the body frame, `[x, y, yaw]` (m, m, rad), when the robot publishes
    /// no `/tf_static` for it; `None` = from `/tf_static` (the body origin until one arrives).
    pub laser_offset: Option<[f64; 3]>,
    /// With `localization = slam`: the robot's start pose in the fleet frame, `[x, y, yaw]`
    /// (robots released from one entry point in a known arrangement); `None` = the first
    /// `map → odom` on tf composed with the odometry then (a known start published as a
    /// static transform, e.g. `static_transform_publisher`).
    pub start_pose: Option<[f64; 3]>,
    /// `tf` and `tf_static` are the robot's own, in its namespace (`<ns>/tf`, as Nav2's
    /// multi-robot bringup remaps them, frames unprefixed); `false` = the global `/tf` and
    /// `/tf_static` (one robot, or frames prefixed per robot in `map_frame`, `odom_frame`, ...).
    pub tf_in_namespace: bool,
    /// Standard deviations `[x (m), y (m), yaw (rad)]` given to poses composed from `/tf`'s
    /// `map → odom` and `/odom` (tf carries no covariance).
    pub tf_pose_sigma: [f64; 3],
}

impl Default for Ros2Settings {
    fn default() -> Self {
        Self {
            enabled: false,
            domain_id: None,
            namespace: None,
            node_name: "cairn_agent".into(),
            map_frame: "map".into(),
            odom_frame: "odom".into(),
            base_frame: "base_link".into(),
            cmd_vel_stamped: false,
            map_period: 2.0,
            laser_offset: None,
            start_pose: None,
            tf_in_namespace: true,
            tf_pose_sigma: [0.05, 0.05, 0.02],
        }
    }
}

/// A `[ros2]` setting that cannot work.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("[ros2] {field}: {problem}")]
pub struct Ros2SettingsError {
    /// The setting.
    pub field: &'static str,
    /// What is wrong.
    pub problem: String,
}

impl Ros2Settings {
    /// The domain id: the setting, else `ROS_DOMAIN_ID` from the environment, else 0.
    pub fn domain(&self) -> Result<u32, Ros2SettingsError> {
        if let Some(d) = self.domain_id {
            return Ok(d);
        }
        match std::env::var("ROS_DOMAIN_ID") {
            Ok(s) if !s.trim().is_empty() => {
                s.trim().parse::<u32>().map_err(|_| Ros2SettingsError {
                    field: "domain_id",
                    problem: format!("ROS_DOMAIN_ID={s:?} is not a number"),
                })
            }
            _ => Ok(0),
        }
    }

    /// The namespace for robot `id`, `""` for the root.
    pub fn namespace_for(&self, id: u32) -> String {
        match self.namespace.as_deref() {
            None => format!("/robot{id}"),
            Some("/") | Some("") => String::new(),
            Some(ns) => format!("/{}", ns.trim_matches('/')),
        }
    }

    /// The fully qualified name of topic `name` (`"scan"`) for robot `id`.
    pub fn topic(&self, id: u32, name: &str) -> String {
        format!("{}/{name}", self.namespace_for(id))
    }

    /// The fully qualified name of tf topic `name` (`"tf"` or `"tf_static"`) for robot `id`.
    pub fn tf_topic(&self, id: u32, name: &str) -> String {
        if self.tf_in_namespace {
            self.topic(id, name)
        } else {
            format!("/{name}")
        }
    }

    /// Checks what can be checked without a network.
    pub fn validate(&self) -> Result<(), Ros2SettingsError> {
        let bad = |field, problem: &str| {
            Err(Ros2SettingsError {
                field,
                problem: problem.to_owned(),
            })
        };
        self.domain()?;
        if let Some(d) = self.domain_id
            && d > 232
        {
            return bad("domain_id", "ROS 2 domain ids are 0..=232");
        }
        for (field, frame) in [
            ("map_frame", &self.map_frame),
            ("odom_frame", &self.odom_frame),
            ("base_frame", &self.base_frame),
        ] {
            if frame.is_empty() || frame.contains(char::is_whitespace) {
                return bad(field, "a frame id is a non-empty name without spaces");
            }
        }
        if self.map_frame == self.odom_frame {
            return bad("odom_frame", "must differ from map_frame");
        }
        if !(self.map_period.is_finite() && self.map_period >= 0.1) {
            return bad("map_period", "seconds, at least 0.1");
        }
        let finite = |v: &[f64; 3]| v.iter().all(|x| x.is_finite());
        if self.laser_offset.is_some_and(|o| !finite(&o)) {
            return bad("laser_offset", "three finite numbers [x, y, yaw]");
        }
        if self.start_pose.is_some_and(|p| !finite(&p)) {
            return bad("start_pose", "three finite numbers [x, y, yaw]");
        }
        if !self.tf_pose_sigma.iter().all(|s| s.is_finite() && *s > 0.0) {
            return bad("tf_pose_sigma", "three positive standard deviations");
        }
        // Names ROS refuses are refused here, before a token is declared.
        let probe = self.topic(0, "scan");
        cairn_ros2::keys::check_fully_qualified("topic", &probe).map_err(|e| {
            Ros2SettingsError {
                field: "namespace",
                problem: e.to_string(),
            }
        })?;
        Ok(())
    }
}

/// A ROS time as seconds (the wire contract's stamps).
pub fn seconds(t: &Time) -> f64 {
    t.as_secs_f64()
}

/// Seconds as a ROS time; negative or non-finite stamps become 0.
pub fn ros_time(seconds: f64) -> Time {
    Time::from_secs_f64(seconds.max(0.0)).unwrap_or_default()
}

fn header(frame: &str, stamp: f64) -> Header {
    Header {
        stamp: ros_time(stamp),
        frame_id: frame.to_owned(),
    }
}

/// The planar pose of a 3-D pose.
pub fn pose2(p: &Pose) -> Pose2 {
    Pose2::new(p.position.x, p.position.y, p.orientation.yaw())
}

/// The planar pose of a transform (the child frame's pose in the parent frame).
pub fn transform2(t: &Transform) -> Pose2 {
    Pose2::new(t.translation.x, t.translation.y, t.rotation.yaw())
}

/// A planar pose as a 3-D pose in the plane.
pub fn ros_pose(p: Pose2) -> Pose {
    Pose {
        position: Point {
            x: p.x,
            y: p.y,
            z: 0.0,
        },
        orientation: Quaternion::from_yaw(p.yaw),
    }
}

/// A planar pose as a transform.
pub fn ros_transform(p: Pose2) -> Transform {
    Transform {
        translation: Vector3 {
            x: p.x,
            y: p.y,
            z: 0.0,
        },
        rotation: Quaternion::from_yaw(p.yaw),
    }
}

/// A ROS laser scan as a wire scan of robot `robot`, stamped with `header` (whose stamp is the
/// scan's), the laser at `offset` in the body frame. Ranges follow REP 117 where the driver
/// does; a finite range below `range_min` is an invalid beam (NaN), one at or above `range_max`
/// a beam without a return (+inf). Refused as the contract refuses a bad Cairn scan.
pub fn scan_from_ros(
    robot: u32,
    scan: &LaserScan,
    offset: Option<Pose2>,
    header: v1::Header,
) -> Result<v1::LaserScan, ProtoError> {
    let (rmin, rmax) = (f64::from(scan.range_min), f64::from(scan.range_max));
    let ranges = scan
        .ranges
        .iter()
        .map(|&r| {
            let d = f64::from(r);
            if !r.is_finite() {
                r
            } else if d < rmin || d <= 0.0 {
                f32::NAN
            } else if d >= rmax {
                f32::INFINITY
            } else {
                r
            }
        })
        .collect();
    let msg = v1::LaserScan {
        header: Some(header),
        robot,
        angle_min: f64::from(scan.angle_min),
        angle_increment: f64::from(scan.angle_increment),
        range_min: rmin,
        range_max: rmax,
        ranges,
        sensor_offset: offset.map(crate::wire::pose_to_wire),
    };
    msg.validate()?;
    Ok(msg)
}

/// ROS's row-major 6 × 6 covariance (x, y, z, roll, pitch, yaw) cut to x, y, yaw; `None` when
/// the driver left it all zero (unknown) or it is not a covariance.
pub fn covariance3(c: &[f64; 36]) -> Option<v1::Covariance3> {
    let idx = [0usize, 1, 5];
    let m: Vec<f64> = idx
        .iter()
        .flat_map(|&i| idx.iter().map(move |&j| c[i * 6 + j]))
        .collect();
    let usable = m.iter().all(|x| x.is_finite())
        && m.iter().any(|x| *x != 0.0)
        && (0..3).all(|i| m[4 * i] >= 0.0)
        && (0..3).all(|i| (0..3).all(|j| m[3 * i + j] == m[3 * j + i]));
    usable.then_some(v1::Covariance3 { m })
}

/// A ROS odometry message as wire odometry of robot `robot`: the body's pose in the odometry
/// frame, its forward speed and yaw rate (the twist is in the body frame).
pub fn odometry_from_ros(
    robot: u32,
    odom: &Odometry,
    header: v1::Header,
) -> Result<v1::Odometry, ProtoError> {
    let msg = v1::Odometry {
        header: Some(header),
        robot,
        pose: Some(crate::wire::pose_to_wire(pose2(&odom.pose.pose))),
        v: odom.twist.twist.linear.x,
        w: odom.twist.twist.angular.z,
        covariance: covariance3(&odom.pose.covariance),
    };
    msg.validate()?;
    Ok(msg)
}

/// The robot's pose in the fleet frame from `map → odom` (from `/tf`) and the body's pose in
/// `odom`, with the diagonal covariance of `sigma`.
pub fn pose_from_tf(
    robot: u32,
    map_odom: Pose2,
    odom_base: Pose2,
    sigma: [f64; 3],
    header: v1::Header,
) -> Result<v1::PoseEstimate, ProtoError> {
    let p = map_odom.compose(odom_base);
    let [sx, sy, st] = sigma;
    let msg = v1::PoseEstimate {
        header: Some(header),
        robot,
        pose: Some(crate::wire::pose_to_wire(p)),
        covariance: Some(v1::Covariance3 {
            m: vec![sx * sx, 0.0, 0.0, 0.0, sy * sy, 0.0, 0.0, 0.0, st * st],
        }),
    };
    msg.validate()?;
    Ok(msg)
}

/// The other direction, for a simulator serving its robots as ROS 2 drivers would: wire
/// odometry (stamped by its header) as `nav_msgs/msg/Odometry` from `odom_frame` to
/// `base_frame`, its 3 × 3 covariance spread into ROS's 6 × 6 (z, roll and pitch unknown: 0).
pub fn odometry_to_ros(o: &v1::Odometry, odom_frame: &str, base_frame: &str) -> Odometry {
    let stamp = o.header.as_ref().map_or(0.0, |h| h.stamp);
    let mut covariance = [0.0; 36];
    if let Some(c) = &o.covariance
        && c.m.len() == 9
    {
        let idx = [0usize, 1, 5];
        for (i, &ri) in idx.iter().enumerate() {
            for (j, &rj) in idx.iter().enumerate() {
                covariance[ri * 6 + rj] = c.m[3 * i + j];
            }
        }
    }
    Odometry {
        header: header(odom_frame, stamp),
        child_frame_id: base_frame.to_owned(),
        pose: PoseWithCovariance {
            pose: ros_pose(crate::wire::pose_from_wire(o.pose.as_ref())),
            covariance,
        },
        twist: TwistWithCovariance {
            twist: Twist {
                linear: Vector3 {
                    x: o.v,
                    y: 0.0,
                    z: 0.0,
                },
                angular: Vector3 {
                    x: 0.0,
                    y: 0.0,
                    z: o.w,
                },
            },
            covariance: [0.0; 36],
        },
    }
}

/// A wire scan (stamped by its header) as `sensor_msgs/msg/LaserScan` in `frame`, REP 117
/// values kept.
pub fn scan_to_ros(s: &v1::LaserScan, frame: &str) -> LaserScan {
    let stamp = s.header.as_ref().map_or(0.0, |h| h.stamp);
    let n = s.ranges.len().max(1) as f64;
    LaserScan {
        header: header(frame, stamp),
        angle_min: s.angle_min as f32,
        angle_max: (s.angle_min + (n - 1.0) * s.angle_increment) as f32,
        angle_increment: s.angle_increment as f32,
        time_increment: 0.0,
        scan_time: 0.0,
        range_min: s.range_min as f32,
        range_max: s.range_max as f32,
        ranges: s.ranges.clone(),
        intensities: Vec::new(),
    }
}

/// One transform `parent → child` at `stamp`, as a tf message.
pub fn tf_message(parent: &str, child: &str, pose: Pose2, stamp: f64) -> TFMessage {
    TFMessage {
        transforms: vec![TransformStamped {
            header: header(parent, stamp),
            child_frame_id: child.to_owned(),
            transform: ros_transform(pose),
        }],
    }
}

/// The `map → odom` transform that puts a body whose odometry pose is `odom_base` at `map_base`
/// (what a localisation node such as AMCL publishes).
pub fn map_to_odom(map_base: Pose2, odom_base: Pose2) -> Pose2 {
    map_base.compose(odom_base.inverse())
}

/// A wire velocity command as a ROS twist.
pub fn twist(cmd: &v1::VelocityCommand) -> Twist {
    Twist {
        linear: Vector3 {
            x: cmd.v,
            y: 0.0,
            z: 0.0,
        },
        angular: Vector3 {
            x: 0.0,
            y: 0.0,
            z: cmd.w,
        },
    }
}

/// A wire velocity command as a stamped ROS twist in `base_frame`.
pub fn twist_stamped(cmd: &v1::VelocityCommand, base_frame: &str, stamp: f64) -> TwistStamped {
    TwistStamped {
        header: header(base_frame, stamp),
        twist: twist(cmd),
    }
}

/// A ROS twist (a robot driver's `cmd_vel`) as a wire command for robot `robot`.
pub fn command_from_twist(
    robot: u32,
    t: &Twist,
    timeout: f64,
    header: v1::Header,
) -> Result<v1::VelocityCommand, ProtoError> {
    let msg = v1::VelocityCommand {
        header: Some(header),
        robot,
        v: t.linear.x,
        w: t.angular.z,
        timeout,
    };
    msg.validate()?;
    Ok(msg)
}

/// A ternary map as `nav_msgs/msg/OccupancyGrid` in `frame`: row-major from the lower-left
/// cell, -1 unknown, 0 free, 100 occupied, as map_server publishes.
pub fn occupancy_grid(cells: &Grid<Cell>, frame: &str, stamp: f64) -> OccupancyGrid {
    let g = cells.geometry();
    // The grid is row-major from its lower-left cell too.
    let data = cells.data().iter().map(|c| c.to_ros()).collect();
    OccupancyGrid {
        header: header(frame, stamp),
        info: MapMetaData {
            map_load_time: ros_time(stamp),
            resolution: g.resolution as f32,
            width: g.width,
            height: g.height,
            origin: ros_pose(Pose2::new(g.origin[0], g.origin[1], 0.0)),
        },
        data,
    }
}

/// A goal point as a pose in `frame` (facing along x: a viewpoint has no heading).
pub fn goal_pose(goal: [f64; 2], frame: &str, stamp: f64) -> PoseStamped {
    PoseStamped {
        header: header(frame, stamp),
        pose: ros_pose(Pose2::new(goal[0], goal[1], 0.0)),
    }
}

fn color(r: f32, g: f32, b: f32) -> ColorRGBA {
    ColorRGBA { r, g, b, a: 1.0 }
}

/// A robot's bid as markers for RViz in `frame`: its frontier viewpoints (spheres) and, from
/// each, a line to the frontier it observes. Markers live 3 s unless replaced.
pub fn bid_markers(bid: &v1::BidReport, frame: &str, stamp: f64) -> MarkerArray {
    let at = |p: &Option<v1::Point2D>| {
        let [x, y] = crate::wire::xy(p);
        Point { x, y, z: 0.0 }
    };
    let base = Marker {
        header: header(frame, stamp),
        ns: format!("cairn/robot{}/frontiers", bid.robot),
        action: Marker::ADD,
        pose: ros_pose(Pose2::new(0.0, 0.0, 0.0)),
        lifetime: RosDuration { sec: 3, nanosec: 0 },
        ..Marker::default()
    };
    let viewpoints = Marker {
        id: 0,
        type_: Marker::SPHERE_LIST,
        scale: Vector3 {
            x: 0.3,
            y: 0.3,
            z: 0.3,
        },
        color: color(0.1, 0.6, 1.0),
        points: bid.targets.iter().map(|t| at(&t.viewpoint)).collect(),
        ..base.clone()
    };
    let rays = Marker {
        id: 1,
        type_: Marker::LINE_LIST,
        scale: Vector3 {
            x: 0.05,
            y: 0.0,
            z: 0.0,
        },
        color: color(1.0, 0.6, 0.1),
        points: bid
            .targets
            .iter()
            .flat_map(|t| [at(&t.viewpoint), at(&t.centroid)])
            .collect(),
        ..base
    };
    MarkerArray {
        markers: vec![viewpoints, rays],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cairn_core::grid::GridGeometry;
    use cairn_proto::v1::SenderKind;

    fn hdr(stamp: f64) -> v1::Header {
        v1::Header::new(SenderKind::Robot, 3, 1, stamp)
    }

    fn scan(ranges: Vec<f32>) -> LaserScan {
        LaserScan {
            angle_min: -1.0,
            angle_max: 1.0,
            angle_increment: 0.5,
            range_min: 0.1,
            range_max: 10.0,
            ranges,
            ..LaserScan::default()
        }
    }

    #[test]
    fn laser_sentinels_become_rep_117_values() {
        let s = scan(vec![0.0, 0.05, 5.0, 10.0, 12.0, f32::INFINITY, f32::NAN]);
        let w = scan_from_ros(3, &s, None, hdr(1.0)).unwrap();
        let r = &w.ranges;
        assert!(r[0].is_nan() && r[1].is_nan());
        assert_eq!(r[2], 5.0);
        assert!(r[3] == f32::INFINITY && r[4] == f32::INFINITY && r[5] == f32::INFINITY);
        assert!(r[6].is_nan());
        assert_eq!((w.robot, w.angle_min, w.angle_increment), (3, -1.0, 0.5));
        assert!(w.sensor_offset.is_none());
    }

    #[test]
    fn a_scan_the_contract_refuses_is_refused() {
        let mut s = scan(vec![1.0; 4]);
        s.range_max = f32::NAN;
        assert!(scan_from_ros(3, &s, None, hdr(1.0)).is_err());
        let mut s = scan(vec![1.0; 4]);
        s.angle_increment = 0.0;
        assert!(scan_from_ros(3, &s, None, hdr(1.0)).is_err());
        assert!(scan_from_ros(3, &scan(vec![]), None, hdr(1.0)).is_err());
    }

    #[test]
    fn odometry_keeps_the_planar_pose_speed_and_known_covariance() {
        let mut o = Odometry::default();
        o.pose.pose = ros_pose(Pose2::new(1.0, -2.0, 0.5));
        o.twist.twist.linear.x = 0.3;
        o.twist.twist.angular.z = -0.2;
        let w = odometry_from_ros(3, &o, hdr(2.0)).unwrap();
        let p = w.pose.unwrap();
        assert!((p.x - 1.0).abs() < 1e-12 && (p.y + 2.0).abs() < 1e-12);
        assert!((p.yaw - 0.5).abs() < 1e-12);
        assert_eq!((w.v, w.w), (0.3, -0.2));
        assert!(w.covariance.is_none(), "all-zero covariance means unknown");
        o.pose.covariance[0] = 0.01;
        o.pose.covariance[7] = 0.02;
        o.pose.covariance[35] = 0.03;
        let c = odometry_from_ros(3, &o, hdr(2.0))
            .unwrap()
            .covariance
            .unwrap();
        assert_eq!(c.m, vec![0.01, 0.0, 0.0, 0.0, 0.02, 0.0, 0.0, 0.0, 0.03]);
        o.pose.pose.position.x = f64::NAN;
        assert!(odometry_from_ros(3, &o, hdr(2.0)).is_err());
    }

    #[test]
    fn tf_composition_puts_the_body_in_the_map() {
        let map_odom = Pose2::new(10.0, 0.0, std::f64::consts::FRAC_PI_2);
        let odom_base = Pose2::new(1.0, 0.0, 0.0);
        let e = pose_from_tf(3, map_odom, odom_base, [0.1, 0.1, 0.1], hdr(1.0)).unwrap();
        let p = e.pose.unwrap();
        assert!((p.x - 10.0).abs() < 1e-12 && (p.y - 1.0).abs() < 1e-12);
        assert!((p.yaw - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!((transform2(&ros_transform(map_odom)).yaw - map_odom.yaw).abs() < 1e-12);
    }

    #[test]
    fn the_simulator_side_round_trips_through_the_agent_side() {
        let odom = v1::Odometry {
            header: Some(hdr(4.5)),
            robot: 3,
            pose: Some(crate::wire::pose_to_wire(Pose2::new(1.0, 2.0, 0.3))),
            v: 0.4,
            w: -0.1,
            covariance: Some(v1::Covariance3 {
                m: vec![0.01, 0.0, 0.001, 0.0, 0.02, 0.0, 0.001, 0.0, 0.03],
            }),
        };
        let ros = odometry_to_ros(&odom, "odom", "base_link");
        assert_eq!(ros.pose.covariance[5], 0.001);
        assert_eq!(ros.pose.covariance[35], 0.03);
        let back = odometry_from_ros(3, &ros, hdr(4.5)).unwrap();
        let (a, b) = (back.pose.unwrap(), odom.pose.unwrap());
        assert!((a.x - b.x).abs() < 1e-12 && (a.yaw - b.yaw).abs() < 1e-12);
        assert_eq!(
            (back.v, back.w, back.covariance),
            (0.4, -0.1, odom.covariance)
        );
        assert!((seconds(&ros.header.stamp) - 4.5).abs() < 1e-9);

        let scan = v1::LaserScan {
            header: Some(hdr(1.0)),
            robot: 3,
            angle_min: -1.0,
            angle_increment: 0.5,
            range_min: 0.1,
            range_max: 10.0,
            ranges: vec![1.0, f32::INFINITY, f32::NAN, f32::NEG_INFINITY, 2.0],
            sensor_offset: None,
        };
        let ros = scan_to_ros(&scan, "base_scan");
        assert_eq!(ros.angle_max, 1.0);
        let back = scan_from_ros(3, &ros, None, hdr(1.0)).unwrap();
        assert_eq!(back.ranges[0], 1.0);
        assert!(back.ranges[1] == f32::INFINITY && back.ranges[2].is_nan());
        assert_eq!(
            back.ranges[3],
            f32::NEG_INFINITY,
            "REP 117's too-close value is kept"
        );

        let (map_base, odom_base) = (Pose2::new(5.0, -1.0, 1.0), Pose2::new(0.5, 0.2, -0.4));
        let m = map_to_odom(map_base, odom_base);
        let p = m.compose(odom_base);
        assert!(
            (p.x - 5.0).abs() < 1e-12 && (p.y + 1.0).abs() < 1e-12 && (p.yaw - 1.0).abs() < 1e-12
        );
    }

    #[test]
    fn the_map_is_row_major_from_the_lower_left_in_ros_values() {
        let g = GridGeometry::new(3, 2, 0.1, [-1.0, 2.0]);
        let mut cells = Grid::filled(g, Cell::Unknown);
        *cells.get_mut(0, 0).unwrap() = Cell::Free;
        *cells.get_mut(2, 1).unwrap() = Cell::Occupied;
        let m = occupancy_grid(&cells, "map", 5.0);
        assert_eq!(m.data, vec![0, -1, -1, -1, -1, 100]);
        assert_eq!((m.info.width, m.info.height), (3, 2));
        assert_eq!(m.info.origin.position.x, -1.0);
        assert_eq!(m.header.frame_id, "map");
        let bytes = cairn_ros2::encode_checked(&m, &cairn_ros2::Limits::default()).unwrap();
        let back: OccupancyGrid =
            cairn_ros2::decode(&bytes, &cairn_ros2::Limits::default()).unwrap();
        assert_eq!(back, m);
    }

    #[test]
    fn settings_name_topics_and_refuse_mistakes() {
        let s = Ros2Settings {
            domain_id: Some(7),
            ..Ros2Settings::default()
        };
        assert_eq!(s.topic(2, "scan"), "/robot2/scan");
        assert_eq!(s.domain().unwrap(), 7);
        let root = Ros2Settings {
            namespace: Some("/".into()),
            ..s.clone()
        };
        assert_eq!(root.topic(2, "cmd_vel"), "/cmd_vel");
        assert_eq!(root.tf_topic(2, "tf"), "/tf");
        assert_eq!(s.tf_topic(2, "tf_static"), "/robot2/tf_static");
        let global = Ros2Settings {
            tf_in_namespace: false,
            ..s.clone()
        };
        assert_eq!(global.tf_topic(2, "tf"), "/tf");
        let named = Ros2Settings {
            namespace: Some("tb3_0/".into()),
            ..s.clone()
        };
        assert_eq!(named.topic(2, "odom"), "/tb3_0/odom");
        assert!(s.validate().is_ok());
        for bad in [
            Ros2Settings {
                domain_id: Some(300),
                ..s.clone()
            },
            Ros2Settings {
                odom_frame: "map".into(),
                ..s.clone()
            },
            Ros2Settings {
                map_period: 0.0,
                ..s.clone()
            },
            Ros2Settings {
                namespace: Some("/robot one".into()),
                ..s.clone()
            },
            Ros2Settings {
                laser_offset: Some([f64::NAN, 0.0, 0.0]),
                ..s.clone()
            },
        ] {
            assert!(bad.validate().is_err(), "{bad:?}");
        }
    }
}
