//! The agent as a ROS 2 node (`--ros2`): the robot's own streams over rmw_zenoh instead of
//! Cairn's keys. The fleet's traffic (tiles, bids, assignments, intents, poses, digests) stays
//! on Cairn's keys; only what a ROS robot publishes and obeys changes.
//!
//! In: `<ns>/scan` (`sensor_msgs/msg/LaserScan`, sensor-data QoS), `<ns>/odom`
//! (`nav_msgs/msg/Odometry`, sensor-data QoS), `<ns>/tf` (for `map → odom` from AMCL or
//! slam_toolbox when `localization = external`, and the laser's mounting) and
//! `<ns>/tf_static` (transient local: the laser's mounting, `base_link → <scan frame>`); the
//! global `/tf` and `/tf_static` with `tf_in_namespace = false`.
//! Out: `<ns>/cmd_vel` (`Twist`, or `TwistStamped` with `cmd_vel_stamped`), `<ns>/map` (the
//! fleet's merged map, `nav_msgs/msg/OccupancyGrid`, transient local as map_server's),
//! `<ns>/cairn/goal` (`geometry_msgs/msg/PoseStamped`) and `<ns>/cairn/frontiers`
//! (`visualization_msgs/msg/MarkerArray`).
//!
//! [`Bridge`] is the pure part (ROS messages in, the node's inputs out); [`attach`] declares
//! the entities and feeds the bridge from zenoh's callbacks.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use cairn_core::geom::Pose2;
use cairn_proto::v1::{self, SenderKind};
use cairn_ros2::msg::geometry_msgs::{PoseStamped, TransformStamped, Twist, TwistStamped};
use cairn_ros2::msg::nav_msgs::{OccupancyGrid, Odometry};
use cairn_ros2::msg::sensor_msgs::LaserScan;
use cairn_ros2::msg::tf2_msgs::TFMessage;
use cairn_ros2::msg::visualization_msgs::MarkerArray;
use cairn_ros2::qos::Qos;
use cairn_transport::ros::{self, Ros2Settings};
use cairn_transport::rosnode::{RosError, RosNode, RosPublisher};
use cairn_transport::{Counters, Inbox};

use crate::logic::Localization;
use crate::node::Input;

/// ROS messages in, the node's inputs out: the robot's latest odometry, the `map → odom`
/// transform and the laser mountings it has heard of.
#[derive(Debug)]
pub struct Bridge {
    robot: u32,
    settings: Ros2Settings,
    localization: Localization,
    seq: u64,
    /// Stamp and pose of the latest odometry in the odometry frame.
    odom: Option<(f64, Pose2)>,
    map_odom: Option<Pose2>,
    /// Mountings `base_frame → frame` from tf.
    mounts: HashMap<String, Pose2>,
    start_sent: bool,
    /// Stamp of the first scan seen without its frame's mounting (see [`MOUNT_WAIT`]).
    unmounted_since: Option<f64>,
}

/// Seconds (scan stamps) scans from a laser frame whose mounting is unknown are held back,
/// waiting for its `tf_static`, which a late-joining subscriber receives after the first
/// scans: a map begun from the wrong sensor origin (and a SLAM that took it) stays that way.
/// After this long the laser is taken to sit at the body origin.
pub const MOUNT_WAIT: f64 = 3.0;

/// Frame ids as tf compares them: without a leading slash (tf2 strips it).
fn frame(id: &str) -> &str {
    id.strip_prefix('/').unwrap_or(id)
}

impl Bridge {
    /// A bridge for robot `robot`.
    pub fn new(robot: u32, settings: Ros2Settings, localization: Localization) -> Self {
        Self {
            robot,
            settings,
            localization,
            seq: 0,
            odom: None,
            map_odom: None,
            mounts: HashMap::new(),
            start_sent: false,
            unmounted_since: None,
        }
    }

    fn header(&mut self, stamp: f64) -> v1::Header {
        self.seq += 1;
        v1::Header::new(SenderKind::Robot, self.robot, self.seq, stamp)
    }

    /// A laser scan; `Ok(None)` while it is held back waiting for the laser's mounting
    /// ([`MOUNT_WAIT`]); `Err` says why it was refused.
    pub fn scan(&mut self, msg: &LaserScan) -> Result<Option<Input>, String> {
        let stamp = ros::seconds(&msg.header.stamp);
        let laser = frame(&msg.header.frame_id);
        let offset = match self.settings.laser_offset {
            Some([x, y, yaw]) => Some(Pose2::new(x, y, yaw)),
            None if laser.is_empty() || laser == self.settings.base_frame => None,
            None => match self.mounts.get(laser) {
                Some(m) => Some(*m),
                None => {
                    let since = *self.unmounted_since.get_or_insert(stamp);
                    if stamp - since < MOUNT_WAIT {
                        return Ok(None);
                    }
                    if stamp - since < MOUNT_WAIT + 1.0 {
                        tracing::warn!(
                            frame = laser,
                            "no tf for the laser's frame after {MOUNT_WAIT} s: taking it at the body origin"
                        );
                    }
                    None
                }
            },
        };
        let header = self.header(stamp);
        ros::scan_from_ros(self.robot, msg, offset, header)
            .map(|s| Some(Input::Scan(s)))
            .map_err(|e| e.to_string())
    }

    /// An odometry message: the odometry input, then a pose in the fleet frame when one can be
    /// composed (`map → odom` known with `localization = external`; the configured start,
    /// once, with the own SLAM).
    pub fn odometry(&mut self, msg: &Odometry) -> Result<Vec<Input>, String> {
        let stamp = ros::seconds(&msg.header.stamp);
        let header = self.header(stamp);
        let odom = ros::odometry_from_ros(self.robot, msg, header).map_err(|e| e.to_string())?;
        let pose = ros::pose2(&msg.pose.pose);
        self.odom = Some((stamp, pose));
        let mut out = vec![Input::Odometry(odom)];
        out.extend(self.fleet_pose()?);
        Ok(out)
    }

    /// Transforms from `/tf` or `/tf_static`: `map → odom` (then a pose, if odometry is known)
    /// and mountings on the body.
    pub fn transforms(&mut self, msg: &TFMessage) -> Result<Vec<Input>, String> {
        let mut moved = false;
        for t in &msg.transforms {
            let p = ros::transform2(&t.transform);
            if !(p.x.is_finite() && p.y.is_finite() && p.yaw.is_finite()) {
                return Err(format!(
                    "transform {} → {} is not finite",
                    t.header.frame_id, t.child_frame_id
                ));
            }
            self.transform(t, p, &mut moved);
        }
        if moved {
            self.fleet_pose()
        } else {
            Ok(Vec::new())
        }
    }

    fn transform(&mut self, t: &TransformStamped, p: Pose2, moved: &mut bool) {
        let (parent, child) = (frame(&t.header.frame_id), frame(&t.child_frame_id));
        if parent == self.settings.map_frame && child == self.settings.odom_frame {
            self.map_odom = Some(p);
            *moved = true;
        } else if parent == self.settings.base_frame {
            self.mounts.insert(child.to_owned(), p);
        }
    }

    fn fleet_pose(&mut self) -> Result<Vec<Input>, String> {
        let Some((stamp, odom)) = self.odom else {
            return Ok(Vec::new());
        };
        let header = self.header(stamp);
        let sigma = self.settings.tf_pose_sigma;
        let estimate = match self.localization {
            Localization::External => match self.map_odom {
                Some(map_odom) => ros::pose_from_tf(self.robot, map_odom, odom, sigma, header),
                None => return Ok(Vec::new()),
            },
            // The own SLAM takes the first estimate as the start and tracks from there: the
            // configured start, else the first map → odom with the odometry then.
            Localization::Slam if !self.start_sent => {
                match (self.settings.start_pose, self.map_odom) {
                    (Some([x, y, yaw]), _) => ros::pose_from_tf(
                        self.robot,
                        Pose2::new(x, y, yaw),
                        Pose2::new(0.0, 0.0, 0.0),
                        sigma,
                        header,
                    ),
                    (None, Some(map_odom)) => {
                        ros::pose_from_tf(self.robot, map_odom, odom, sigma, header)
                    }
                    (None, None) => return Ok(Vec::new()),
                }
            }
            Localization::Slam => return Ok(Vec::new()),
        };
        self.start_sent = true;
        estimate
            .map(|e| vec![Input::Localization(e)])
            .map_err(|e| e.to_string())
    }
}

/// What the agent publishes to ROS.
#[derive(Debug)]
pub enum RosOutput {
    /// A velocity command.
    Cmd(v1::VelocityCommand),
    /// The merged map.
    Map(OccupancyGrid),
    /// The current goal, fleet frame.
    Goal([f64; 2]),
    /// The robot's latest bid, as frontier markers.
    Bid(v1::BidReport),
}

enum CmdPublisher {
    Plain(RosPublisher<Twist>),
    Stamped(RosPublisher<TwistStamped>),
}

/// The agent's ROS publishers.
pub struct RosSide {
    settings: Ros2Settings,
    cmd: CmdPublisher,
    map: RosPublisher<OccupancyGrid>,
    goal: RosPublisher<PoseStamped>,
    frontiers: RosPublisher<MarkerArray>,
    _node: Arc<RosNode>,
}

impl std::fmt::Debug for RosSide {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RosSide")
            .field("settings", &self.settings)
            .finish_non_exhaustive()
    }
}

/// The bridge's inputs to the sensor inbox, or the refusal counted on `topic`.
fn deliver(r: Result<Vec<Input>, String>, tx: &Inbox<Input>, c: &Counters, topic: &str) {
    match r {
        Ok(inputs) => {
            for i in inputs {
                tx.push(i);
            }
        }
        Err(why) => cairn_transport::rosnode::reject(c, topic, &why),
    }
}

/// Declares the agent's ROS node for robot `id` on `session`, its subscriptions feeding
/// `sensors`, and its publishers.
pub async fn attach(
    session: zenoh::Session,
    settings: &Ros2Settings,
    localization: Localization,
    id: u32,
    counters: Counters,
    sensors: Inbox<Input>,
) -> Result<RosSide, RosError> {
    let domain = settings
        .domain()
        .map_err(|e| RosError::Zenoh(e.to_string()))?;
    let ns = settings.namespace_for(id);
    let node = RosNode::new(session, domain, &ns, &settings.node_name, counters.clone()).await?;
    let bridge = Arc::new(Mutex::new(Bridge::new(id, settings.clone(), localization)));
    let topic = |name: &str| settings.topic(id, name);
    {
        let (b, tx, c, t) = (
            bridge.clone(),
            sensors.clone(),
            counters.clone(),
            topic("scan"),
        );
        node.subscribe::<LaserScan, _>(&t.clone(), Qos::sensor_data(), move |m, _| {
            let r = b.lock().unwrap_or_else(|p| p.into_inner()).scan(&m);
            deliver(r.map(|i| i.into_iter().collect()), &tx, &c, &t);
        })
        .await?;
    }
    {
        let (b, tx, c, t) = (
            bridge.clone(),
            sensors.clone(),
            counters.clone(),
            topic("odom"),
        );
        node.subscribe::<Odometry, _>(&t.clone(), Qos::sensor_data(), move |m, _| {
            let r = b.lock().unwrap_or_else(|p| p.into_inner()).odometry(&m);
            deliver(r, &tx, &c, &t);
        })
        .await?;
    }
    for (name, qos) in [("tf", Qos::tf()), ("tf_static", Qos::tf_static())] {
        let t = settings.tf_topic(id, name);
        let (b, tx, c) = (bridge.clone(), sensors.clone(), counters.clone());
        node.subscribe::<TFMessage, _>(&t.clone(), qos, move |m, _| {
            let r = b.lock().unwrap_or_else(|p| p.into_inner()).transforms(&m);
            deliver(r, &tx, &c, &t);
        })
        .await?;
    }
    let cmd_topic = topic("cmd_vel");
    let cmd = if settings.cmd_vel_stamped {
        CmdPublisher::Stamped(node.publisher(&cmd_topic, Qos::ros_default()).await?)
    } else {
        CmdPublisher::Plain(node.publisher(&cmd_topic, Qos::ros_default()).await?)
    };
    let map = node.publisher(&topic("map"), Qos::map()).await?;
    let goal = node
        .publisher(&topic("cairn/goal"), Qos::ros_default())
        .await?;
    let frontiers = node
        .publisher(&topic("cairn/frontiers"), Qos::ros_default())
        .await?;
    tracing::info!(
        robot = id,
        domain,
        namespace = ns,
        "ROS 2 interface up: scan, odom, tf in; cmd_vel, map, cairn/goal, cairn/frontiers out"
    );
    Ok(RosSide {
        settings: settings.clone(),
        cmd,
        map,
        goal,
        frontiers,
        _node: node,
    })
}

impl RosSide {
    /// Seconds between map publications.
    pub fn map_period(&self) -> f64 {
        self.settings.map_period
    }

    /// The fleet frame's name.
    pub fn map_frame(&self) -> &str {
        &self.settings.map_frame
    }

    /// Publishes one output stamped `stamp` (the sensor clock).
    pub async fn publish(&self, stamp: f64, out: RosOutput) -> Result<(), RosError> {
        let frame = &self.settings.map_frame;
        match out {
            RosOutput::Cmd(c) => match &self.cmd {
                CmdPublisher::Plain(p) => p.put(&ros::twist(&c)).await,
                CmdPublisher::Stamped(p) => {
                    p.put(&ros::twist_stamped(&c, &self.settings.base_frame, stamp))
                        .await
                }
            },
            RosOutput::Map(m) => self.map.put(&m).await,
            RosOutput::Goal(g) => self.goal.put(&ros::goal_pose(g, frame, stamp)).await,
            RosOutput::Bid(b) => {
                self.frontiers
                    .put(&ros::bid_markers(&b, frame, stamp))
                    .await
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cairn_ros2::msg::geometry_msgs::Transform;
    use cairn_ros2::msg::std_msgs::Header;

    fn settings() -> Ros2Settings {
        Ros2Settings {
            domain_id: Some(0),
            ..Ros2Settings::default()
        }
    }

    fn odom_at(t: f64, x: f64) -> Odometry {
        let mut o = Odometry::default();
        o.header.stamp = ros::ros_time(t);
        o.pose.pose = ros::ros_pose(Pose2::new(x, 0.0, 0.0));
        o
    }

    fn tf(parent: &str, child: &str, p: Pose2) -> TFMessage {
        TFMessage {
            transforms: vec![TransformStamped {
                header: Header {
                    frame_id: parent.into(),
                    ..Header::default()
                },
                child_frame_id: child.into(),
                transform: ros::ros_transform(p),
            }],
        }
    }

    fn pose_of(i: &Input) -> Option<v1::Pose2D> {
        match i {
            Input::Localization(p) => p.pose,
            _ => None,
        }
    }

    #[test]
    fn external_localisation_waits_for_map_to_odom_then_composes() {
        let mut b = Bridge::new(1, settings(), Localization::External);
        let out = b.odometry(&odom_at(1.0, 2.0)).unwrap();
        assert_eq!(out.len(), 1, "no map → odom yet: odometry only");
        let out = b
            .transforms(&tf("map", "odom", Pose2::new(10.0, 5.0, 0.0)))
            .unwrap();
        let p = pose_of(&out[0]).unwrap();
        assert!((p.x - 12.0).abs() < 1e-12 && (p.y - 5.0).abs() < 1e-12);
        let out = b.odometry(&odom_at(1.1, 3.0)).unwrap();
        assert_eq!(out.len(), 2);
        assert!((pose_of(&out[1]).unwrap().x - 13.0).abs() < 1e-12);
        // Unrelated transforms move nothing; a NaN one is refused.
        assert!(
            b.transforms(&tf("odom", "base_link", Pose2::new(0.0, 0.0, 0.0)))
                .unwrap()
                .is_empty()
        );
        let mut bad = tf("map", "odom", Pose2::new(0.0, 0.0, 0.0));
        bad.transforms[0].transform = Transform {
            translation: cairn_ros2::msg::geometry_msgs::Vector3 {
                x: f64::NAN,
                y: 0.0,
                z: 0.0,
            },
            ..Transform::default()
        };
        assert!(b.transforms(&bad).is_err());
    }

    #[test]
    fn own_slam_without_a_configured_start_takes_the_first_map_to_odom() {
        let mut b = Bridge::new(1, settings(), Localization::Slam);
        assert_eq!(b.odometry(&odom_at(1.0, 1.0)).unwrap().len(), 1);
        let out = b
            .transforms(&tf("map", "odom", Pose2::new(3.0, 0.0, 0.0)))
            .unwrap();
        assert!((pose_of(&out[0]).unwrap().x - 4.0).abs() < 1e-12);
        assert!(
            b.transforms(&tf("map", "odom", Pose2::new(9.0, 0.0, 0.0)))
                .unwrap()
                .is_empty()
        );
    }

    #[test]
    fn own_slam_gets_the_start_pose_once() {
        let s = Ros2Settings {
            start_pose: Some([1.0, 2.0, 0.5]),
            ..settings()
        };
        let mut b = Bridge::new(1, s, Localization::Slam);
        let out = b.odometry(&odom_at(1.0, 7.0)).unwrap();
        let p = pose_of(&out[1]).unwrap();
        assert_eq!((p.x, p.y, p.yaw), (1.0, 2.0, 0.5));
        assert_eq!(b.odometry(&odom_at(1.1, 7.1)).unwrap().len(), 1);
        // AMCL's map → odom is not the SLAM's business.
        assert!(
            b.transforms(&tf("map", "odom", Pose2::new(1.0, 0.0, 0.0)))
                .unwrap()
                .is_empty()
        );
    }

    #[test]
    fn the_laser_mounting_comes_from_tf_or_the_setting() {
        let mut b = Bridge::new(1, settings(), Localization::External);
        let mut scan = LaserScan {
            angle_min: -1.0,
            angle_max: 1.0,
            angle_increment: 0.5,
            range_min: 0.1,
            range_max: 10.0,
            ranges: vec![1.0; 5],
            ..LaserScan::default()
        };
        scan.header.frame_id = "base_scan".into();
        let offset = |i: Option<Input>| match i {
            Some(Input::Scan(s)) => s.sensor_offset,
            _ => None,
        };
        // Held back while the laser frame's mounting is unknown, then taken from tf.
        assert!(b.scan(&scan).unwrap().is_none(), "held for its tf_static");
        b.transforms(&tf("/base_link", "base_scan", Pose2::new(-0.064, 0.0, 0.0)))
            .unwrap();
        assert_eq!(offset(b.scan(&scan).unwrap()).unwrap().x, -0.064);
        // A frame that never gets one: held for MOUNT_WAIT, then at the body origin.
        scan.header.frame_id = "laser_without_tf".into();
        assert!(b.scan(&scan).unwrap().is_none());
        scan.header.stamp = ros::ros_time(MOUNT_WAIT - 0.1);
        assert!(b.scan(&scan).unwrap().is_none());
        scan.header.stamp = ros::ros_time(MOUNT_WAIT);
        let late = b.scan(&scan).unwrap();
        assert!(matches!(late, Some(Input::Scan(_))) && offset(late).is_none());
        // The body's own frame needs no mounting.
        let mut b = Bridge::new(1, settings(), Localization::External);
        scan.header.frame_id = "base_link".into();
        assert!(b.scan(&scan).unwrap().is_some());
        scan.header.frame_id = "base_scan".into();
        let fixed = Ros2Settings {
            laser_offset: Some([0.2, 0.0, 0.0]),
            ..settings()
        };
        let mut b = Bridge::new(1, fixed, Localization::External);
        assert_eq!(offset(b.scan(&scan).unwrap()).unwrap().x, 0.2);
        scan.range_min = f32::NAN;
        assert!(b.scan(&scan).is_err());
    }
}
