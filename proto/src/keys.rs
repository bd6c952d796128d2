//! Zenoh key expressions of the contract, as pure string builders and parsers (no zenoh
//! dependency).
//!
//! Everything of one fleet lives under `cairn/<fleet>/`. Whatever a robot publishes lives under
//! `cairn/<fleet>/robot/<id>/`, so access control can let a robot publish only as itself
//! (`cairn/<fleet>/robot/<its id>/**`) and only the coordinator on `cairn/<fleet>/coord/**`.
//!
//! - Fleet names: 1..=32 characters from `[a-z0-9_-]`, starting with a letter or digit.
//! - Robot and coordinator ids: decimal `0..=`[`MAX_ID`] without leading zeros (`robot/7`, not
//!   `robot/007`), so every id has exactly one key.
//!
//! [`KEY_SPECS`] lists every key with its publisher, subscribers, rate, payload and QoS; the
//! README's key table is a rendering of it, and a test keeps the two equal.

use std::fmt;

use thiserror::Error;

use crate::MessageKind;
use crate::limits::MAX_ID;

/// First chunk of every Cairn key.
pub const ROOT: &str = "cairn";

/// Longest fleet name, bytes.
pub const MAX_FLEET_LEN: usize = 32;

/// A key that is not a valid Cairn key.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum KeyError {
    /// The key does not start with `cairn/`.
    #[error("key {0:?} is not under cairn/")]
    NotCairn(String),
    /// The fleet name breaks the naming rule.
    #[error(
        "fleet name {0:?} must be 1..=32 characters of [a-z0-9_-], starting with a letter or digit"
    )]
    BadFleet(String),
    /// The id chunk is not a canonical decimal id within `0..=MAX_ID`.
    #[error("id {0:?} must be a decimal number 0..=65535 without leading zeros")]
    BadId(String),
    /// The key has a shape no Cairn key has.
    #[error("key {0:?} is not a known Cairn key")]
    Unknown(String),
}

/// A validated fleet name.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Fleet(String);

impl Fleet {
    /// Checks the naming rule.
    pub fn new(name: &str) -> Result<Fleet, KeyError> {
        let valid_char =
            |c: char| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_' || c == '-';
        let starts_ok = name
            .chars()
            .next()
            .is_some_and(|c| c.is_ascii_lowercase() || c.is_ascii_digit());
        if !starts_ok || name.len() > MAX_FLEET_LEN || !name.chars().all(valid_char) {
            return Err(KeyError::BadFleet(name.to_owned()));
        }
        Ok(Fleet(name.to_owned()))
    }

    /// The name.
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl fmt::Display for Fleet {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

/// The per-robot topics under `cairn/<fleet>/robot/<id>/`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum RobotTopic {
    /// `odom`: [`MessageKind::Odometry`].
    Odom,
    /// `scan`: [`MessageKind::LaserScan`].
    Scan,
    /// `cmd_vel`: [`MessageKind::VelocityCommand`].
    CmdVel,
    /// `pose`: [`MessageKind::PoseEstimate`], the agent's own estimate, for peers and viewers.
    Pose,
    /// `localization`: [`MessageKind::PoseEstimate`] from the robot's localisation system (or
    /// cairn-sim) to its agent.
    Localization,
    /// `status`: [`MessageKind::RobotStatus`].
    Status,
    /// `bid`: [`MessageKind::BidReport`].
    Bid,
    /// `intent`: [`MessageKind::Intent`].
    Intent,
    /// `map/tiles`: the robot's own layer, [`MessageKind::TileDelta`].
    MapTiles,
    /// `map/digest`: what the robot holds, [`MessageKind::MapDigest`].
    MapDigest,
    /// `map/pull`: the robot's queryable; queries carry a [`MessageKind::TileRequest`], replies
    /// are [`MessageKind::TileDelta`]s of any layer the robot holds.
    MapPull,
}

impl RobotTopic {
    /// Every topic, in a fixed order.
    pub const ALL: [RobotTopic; 11] = [
        RobotTopic::Odom,
        RobotTopic::Scan,
        RobotTopic::CmdVel,
        RobotTopic::Pose,
        RobotTopic::Localization,
        RobotTopic::Status,
        RobotTopic::Bid,
        RobotTopic::Intent,
        RobotTopic::MapTiles,
        RobotTopic::MapDigest,
        RobotTopic::MapPull,
    ];

    /// The key chunks after `robot/<id>/`.
    pub fn suffix(self) -> &'static str {
        match self {
            RobotTopic::Odom => "odom",
            RobotTopic::Scan => "scan",
            RobotTopic::CmdVel => "cmd_vel",
            RobotTopic::Pose => "pose",
            RobotTopic::Localization => "localization",
            RobotTopic::Status => "status",
            RobotTopic::Bid => "bid",
            RobotTopic::Intent => "intent",
            RobotTopic::MapTiles => "map/tiles",
            RobotTopic::MapDigest => "map/digest",
            RobotTopic::MapPull => "map/pull",
        }
    }

    /// The message kinds that travel on this topic.
    pub fn payloads(self) -> &'static [MessageKind] {
        match self {
            RobotTopic::Odom => &[MessageKind::Odometry],
            RobotTopic::Scan => &[MessageKind::LaserScan],
            RobotTopic::CmdVel => &[MessageKind::VelocityCommand],
            RobotTopic::Pose | RobotTopic::Localization => &[MessageKind::PoseEstimate],
            RobotTopic::Status => &[MessageKind::RobotStatus],
            RobotTopic::Bid => &[MessageKind::BidReport],
            RobotTopic::Intent => &[MessageKind::Intent],
            RobotTopic::MapTiles => &[MessageKind::TileDelta],
            RobotTopic::MapDigest => &[MessageKind::MapDigest],
            RobotTopic::MapPull => &[MessageKind::TileRequest, MessageKind::TileDelta],
        }
    }

    /// Whether the message's subject (robot, layer or holder) must equal the key's robot id. Not
    /// on `map/pull`: requests come from other robots and replies relay other robots' layers.
    pub fn binds_subject(self) -> bool {
        self != RobotTopic::MapPull
    }
}

/// A parsed Cairn key.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Key {
    /// `cairn/<fleet>/robot/<id>/<topic>`.
    Robot {
        /// Fleet.
        fleet: Fleet,
        /// Robot id.
        robot: u32,
        /// Topic.
        topic: RobotTopic,
    },
    /// `cairn/<fleet>/coord/assignment`.
    Assignment {
        /// Fleet.
        fleet: Fleet,
    },
    /// `cairn/<fleet>/alive/robot/<id>` (liveliness token).
    RobotAlive {
        /// Fleet.
        fleet: Fleet,
        /// Robot id.
        robot: u32,
    },
    /// `cairn/<fleet>/alive/coord/<id>` (liveliness token).
    CoordinatorAlive {
        /// Fleet.
        fleet: Fleet,
        /// Coordinator id.
        coordinator: u32,
    },
    /// `cairn/<fleet>/sim/truth`.
    SimTruth {
        /// Fleet.
        fleet: Fleet,
    },
}

impl Key {
    /// The key's shape, which names its row of [`KEY_SPECS`].
    pub fn shape(&self) -> KeyShape {
        match self {
            Key::Robot { topic, .. } => KeyShape::Robot(*topic),
            Key::Assignment { .. } => KeyShape::Assignment,
            Key::RobotAlive { .. } => KeyShape::RobotAlive,
            Key::CoordinatorAlive { .. } => KeyShape::CoordinatorAlive,
            Key::SimTruth { .. } => KeyShape::SimTruth,
        }
    }

    /// The key's row of the key table.
    pub fn spec(&self) -> &'static KeySpec {
        KeySpec::of(self.shape())
    }

    /// The fleet.
    pub fn fleet(&self) -> &Fleet {
        match self {
            Key::Robot { fleet, .. }
            | Key::Assignment { fleet }
            | Key::RobotAlive { fleet, .. }
            | Key::CoordinatorAlive { fleet, .. }
            | Key::SimTruth { fleet } => fleet,
        }
    }

    /// The robot id named by the key, if any.
    pub fn robot(&self) -> Option<u32> {
        match self {
            Key::Robot { robot, .. } | Key::RobotAlive { robot, .. } => Some(*robot),
            _ => None,
        }
    }

    /// The message kinds that travel on the key (none on liveliness keys).
    pub fn payloads(&self) -> &'static [MessageKind] {
        match self {
            Key::Robot { topic, .. } => topic.payloads(),
            Key::Assignment { .. } => &[MessageKind::Assignment],
            Key::SimTruth { .. } => &[MessageKind::GroundTruth],
            Key::RobotAlive { .. } | Key::CoordinatorAlive { .. } => &[],
        }
    }

    /// The key expression.
    pub fn to_key_expr(&self) -> String {
        match self {
            Key::Robot {
                fleet,
                robot: id,
                topic,
            } => robot(fleet, *id, *topic),
            Key::Assignment { fleet } => assignment(fleet),
            Key::RobotAlive { fleet, robot } => robot_alive(fleet, *robot),
            Key::CoordinatorAlive { fleet, coordinator } => coordinator_alive(fleet, *coordinator),
            Key::SimTruth { fleet } => sim_truth(fleet),
        }
    }
}

impl fmt::Display for Key {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.to_key_expr())
    }
}

/// `cairn/<fleet>`: the prefix of everything of one fleet.
pub fn fleet_prefix(fleet: &Fleet) -> String {
    format!("{ROOT}/{fleet}")
}

/// `cairn/<fleet>/**`: everything of one fleet (recorders, viewers).
pub fn fleet_all(fleet: &Fleet) -> String {
    format!("{ROOT}/{fleet}/**")
}

/// `cairn/<fleet>/robot/<id>/<topic>`.
pub fn robot(fleet: &Fleet, robot: u32, topic: RobotTopic) -> String {
    format!("{ROOT}/{fleet}/robot/{robot}/{}", topic.suffix())
}

/// `cairn/<fleet>/robot/*/<topic>`: one topic of every robot (e.g. all bids, all tiles).
pub fn all_robots(fleet: &Fleet, topic: RobotTopic) -> String {
    format!("{ROOT}/{fleet}/robot/*/{}", topic.suffix())
}

/// `cairn/<fleet>/robot/<id>/**`: everything robot `id` publishes (its access-control scope).
pub fn robot_scope(fleet: &Fleet, robot: u32) -> String {
    format!("{ROOT}/{fleet}/robot/{robot}/**")
}

/// `cairn/<fleet>/coord/assignment`.
pub fn assignment(fleet: &Fleet) -> String {
    format!("{ROOT}/{fleet}/coord/assignment")
}

/// `cairn/<fleet>/alive/robot/<id>`: the liveliness token a running agent declares.
pub fn robot_alive(fleet: &Fleet, robot: u32) -> String {
    format!("{ROOT}/{fleet}/alive/robot/{robot}")
}

/// `cairn/<fleet>/alive/robot/*`: the liveliness subscription that sees robots come and go.
pub fn all_robots_alive(fleet: &Fleet) -> String {
    format!("{ROOT}/{fleet}/alive/robot/*")
}

/// `cairn/<fleet>/alive/coord/<id>`: the liveliness token a running coordinator declares.
pub fn coordinator_alive(fleet: &Fleet, coordinator: u32) -> String {
    format!("{ROOT}/{fleet}/alive/coord/{coordinator}")
}

/// `cairn/<fleet>/alive/coord/*`: the liveliness subscription that sees coordinators.
pub fn all_coordinators_alive(fleet: &Fleet) -> String {
    format!("{ROOT}/{fleet}/alive/coord/*")
}

/// `cairn/<fleet>/sim/truth`.
pub fn sim_truth(fleet: &Fleet) -> String {
    format!("{ROOT}/{fleet}/sim/truth")
}

/// Parses a concrete (wildcard-free) key expression.
pub fn parse(key: &str) -> Result<Key, KeyError> {
    let unknown = || KeyError::Unknown(key.to_owned());
    let rest = key
        .strip_prefix(ROOT)
        .and_then(|r| r.strip_prefix('/'))
        .ok_or_else(|| KeyError::NotCairn(key.to_owned()))?;
    let (fleet, rest) = rest.split_once('/').ok_or_else(unknown)?;
    let fleet = Fleet::new(fleet)?;
    let chunks: Vec<&str> = rest.split('/').collect();
    match chunks.as_slice() {
        ["coord", "assignment"] => Ok(Key::Assignment { fleet }),
        ["sim", "truth"] => Ok(Key::SimTruth { fleet }),
        ["alive", "robot", id] => Ok(Key::RobotAlive {
            fleet,
            robot: parse_id(id)?,
        }),
        ["alive", "coord", id] => Ok(Key::CoordinatorAlive {
            fleet,
            coordinator: parse_id(id)?,
        }),
        ["robot", id, topic @ ..] => {
            let robot = parse_id(id)?;
            let suffix = topic.join("/");
            let topic = RobotTopic::ALL
                .into_iter()
                .find(|t| t.suffix() == suffix)
                .ok_or_else(unknown)?;
            Ok(Key::Robot {
                fleet,
                robot,
                topic,
            })
        }
        _ => Err(unknown()),
    }
}

/// The robot id of a per-robot key on `topic` (e.g. to check a sample's key before decoding).
pub fn robot_of(key: &str, topic: RobotTopic) -> Result<u32, KeyError> {
    match parse(key)? {
        Key::Robot {
            robot, topic: t, ..
        } if t == topic => Ok(robot),
        _ => Err(KeyError::Unknown(key.to_owned())),
    }
}

/// Parses a canonical decimal id: digits only, no sign, no leading zero, at most [`MAX_ID`].
pub fn parse_id(s: &str) -> Result<u32, KeyError> {
    let bad = || KeyError::BadId(s.to_owned());
    let canonical = !s.is_empty() && s.len() <= 5 && s.bytes().all(|b| b.is_ascii_digit());
    if !canonical || (s.len() > 1 && s.starts_with('0')) {
        return Err(bad());
    }
    let id: u32 = s.parse().map_err(|_| bad())?;
    if id > MAX_ID {
        return Err(bad());
    }
    Ok(id)
}

/// Zenoh reliability, by the name of zenoh's `Reliability` variant.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reliability {
    /// Retransmitted on loss within a link.
    Reliable,
    /// Not retransmitted.
    BestEffort,
}

/// Zenoh congestion control, by the name of zenoh's `CongestionControl` variant.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Congestion {
    /// Drop the sample when queues are full (the publisher never waits).
    Drop,
    /// Wait for queue space.
    Block,
}

/// Zenoh priority, by the name of zenoh's `Priority` variant.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Priority {
    /// Highest.
    RealTime,
    /// Interactive, high.
    InteractiveHigh,
    /// Interactive, low.
    InteractiveLow,
    /// Data, high.
    DataHigh,
    /// zenoh's default.
    Data,
    /// Data, low.
    DataLow,
    /// Lowest.
    Background,
}

/// The QoS a publisher (or replier) uses on a key.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    /// Reliability.
    pub reliability: Reliability,
    /// Congestion control.
    pub congestion: Congestion,
    /// Priority.
    pub priority: Priority,
}

/// Which key builder a [`KeySpec`] describes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KeyShape {
    /// [`robot`] with a topic.
    Robot(RobotTopic),
    /// [`assignment`].
    Assignment,
    /// [`robot_alive`].
    RobotAlive,
    /// [`coordinator_alive`].
    CoordinatorAlive,
    /// [`sim_truth`].
    SimTruth,
}

impl KeyShape {
    /// The concrete key of this shape for `fleet` and `id` (the id is ignored by shapes without
    /// one).
    pub fn build(self, fleet: &Fleet, id: u32) -> String {
        match self {
            KeyShape::Robot(topic) => robot(fleet, id, topic),
            KeyShape::Assignment => assignment(fleet),
            KeyShape::RobotAlive => robot_alive(fleet, id),
            KeyShape::CoordinatorAlive => coordinator_alive(fleet, id),
            KeyShape::SimTruth => sim_truth(fleet),
        }
    }
}

/// A party to a key: a process, or a part of one, that publishes it or reads it. The key table
/// names every publisher and subscriber by these, and the code derives from them which traffic
/// crosses the radio ([`KeySpec::radio`]) and who counts a forged message as rejected
/// ([`Party::counts_rejections`]); `tests/tests/e2e.rs` compares them with what the processes
/// really declare.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Party {
    /// The robot's driver (or `cairn-sim world` standing in for it), on the key's robot.
    Driver,
    /// The robot's localisation system (or `cairn-sim world`), on the key's robot.
    Localizer,
    /// The `cairn-agent` of the key's robot.
    OwnAgent,
    /// The other robots' `cairn-agent`s (each declares the key for every robot, `robot/*/…`).
    PeerAgents,
    /// Every `cairn-agent`.
    EveryAgent,
    /// `cairn-coordinator` (for a publisher: the active one).
    Coordinator,
    /// `cairn-sim world`, the simulator's world server.
    SimWorld,
    /// `cairn-sim demo`, watching a run.
    Demo,
    /// `cairn-sim faults`, the fault runner and its referee.
    FaultRunner,
    /// The fault layer inside each process run under a fault plan.
    FaultLayers,
    /// Operators' tools: `cairn-view` (which records every key of a fleet and draws the ones
    /// its README lists).
    Operators,
}

/// Where a party runs, for telling radio traffic from wiring inside one machine.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Site {
    /// On the key's robot.
    Robot,
    /// On the other robots.
    OtherRobots,
    /// Off the robots: the coordinator's machine, an operator's.
    Base,
    /// Inside the simulation (its world, the fault layers): no radio of its own.
    Simulation,
}

impl Party {
    /// Where the party runs.
    pub fn site(self) -> Site {
        match self {
            Party::Driver | Party::Localizer | Party::OwnAgent => Site::Robot,
            Party::PeerAgents | Party::EveryAgent => Site::OtherRobots,
            Party::Coordinator | Party::Demo | Party::FaultRunner | Party::Operators => Site::Base,
            Party::SimWorld | Party::FaultLayers => Site::Simulation,
        }
    }

    /// Whether the party is a daemon that validates what it reads and counts every rejection
    /// in its metrics (what the fault runner reads to judge hostile input).
    pub fn counts_rejections(self) -> bool {
        matches!(
            self,
            Party::OwnAgent | Party::PeerAgents | Party::EveryAgent | Party::Coordinator
        )
    }

    /// The party as the README's key table names it.
    pub fn describe(self) -> &'static str {
        match self {
            Party::Driver => "robot driver or cairn-sim world",
            Party::Localizer => "robot's localisation system or cairn-sim world",
            Party::OwnAgent => "that robot's cairn-agent",
            Party::PeerAgents => "peers' cairn-agent",
            Party::EveryAgent => "every cairn-agent",
            Party::Coordinator => "cairn-coordinator",
            Party::SimWorld => "cairn-sim world",
            Party::Demo => "cairn-sim demo",
            Party::FaultRunner => "cairn-sim faults",
            Party::FaultLayers => "fault layers",
            Party::Operators => "operators' tools (cairn-view)",
        }
    }
}

/// How a key is used.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Access {
    /// Publishers put, subscribers subscribe.
    Topic,
    /// The publisher declares a queryable; subscribers query it and it replies.
    Queryable,
    /// The publisher declares a liveliness token; subscribers watch it.
    Token,
}

impl Access {
    /// The access as the README's key table names it.
    pub fn describe(self) -> &'static str {
        match self {
            Access::Topic => "put / subscribe",
            Access::Queryable => "queryable / get",
            Access::Token => "liveliness token",
        }
    }
}

/// One row of the key table: how a key is used.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct KeySpec {
    /// The key with `<fleet>` and `<id>` placeholders.
    pub pattern: &'static str,
    /// The builder.
    pub shape: KeyShape,
    /// Put and subscribe, queryable, or liveliness token.
    pub access: Access,
    /// Who publishes (or declares the token or the queryable).
    pub publishers: &'static [Party],
    /// Who subscribes (or queries, or watches the token).
    pub subscribers: &'static [Party],
    /// Nominal rate, and when it is sent.
    pub rate: &'static str,
    /// Payload messages; empty for liveliness tokens.
    pub payloads: &'static [MessageKind],
    /// QoS of the publisher; `None` for liveliness tokens.
    pub qos: Option<Qos>,
}

impl KeySpec {
    /// The row of `shape` (every shape has exactly one).
    pub fn of(shape: KeyShape) -> &'static KeySpec {
        KEY_SPECS
            .iter()
            .find(|s| s.shape == shape)
            .unwrap_or_else(|| unreachable!("every key shape has a row in KEY_SPECS"))
    }

    /// The publisher whose messages on this key cross the radio, or `None` if the key is
    /// wiring within one machine (sensors and commands on the robot), the simulation's own
    /// channel, or a liveliness token. A key is radio traffic when a robot's agent or the
    /// coordinator publishes it and someone at another site reads it.
    pub fn radio(&self) -> Option<Party> {
        if self.access == Access::Token {
            return None;
        }
        self.publishers.iter().copied().find(|p| {
            matches!(p, Party::OwnAgent | Party::Coordinator)
                && self
                    .subscribers
                    .iter()
                    .any(|s| s.site() != p.site() && s.site() != Site::Simulation)
        })
    }
}

const fn qos(reliability: Reliability, congestion: Congestion, priority: Priority) -> Option<Qos> {
    Some(Qos {
        reliability,
        congestion,
        priority,
    })
}

use Reliability::{BestEffort, Reliable};

/// Every key of the contract. Rationale for the QoS: sensor and command streams are best-effort
/// and dropped under congestion, because the next sample supersedes a lost one (the driver's
/// deadman timeout covers lost commands); map tiles are reliable but may be dropped, because the
/// digest/pull anti-entropy repairs any loss; only the assignment blocks, because it is rare and a
/// lost round delays every robot.
pub const KEY_SPECS: &[KeySpec] = &[
    KeySpec {
        pattern: "cairn/<fleet>/robot/<id>/odom",
        shape: KeyShape::Robot(RobotTopic::Odom),
        access: Access::Topic,
        publishers: &[Party::Driver],
        subscribers: &[Party::OwnAgent],
        rate: "20-50 Hz",
        payloads: &[MessageKind::Odometry],
        qos: qos(BestEffort, Congestion::Drop, Priority::InteractiveHigh),
    },
    KeySpec {
        pattern: "cairn/<fleet>/robot/<id>/scan",
        shape: KeyShape::Robot(RobotTopic::Scan),
        access: Access::Topic,
        publishers: &[Party::Driver],
        subscribers: &[Party::OwnAgent],
        rate: "5-15 Hz",
        payloads: &[MessageKind::LaserScan],
        qos: qos(BestEffort, Congestion::Drop, Priority::DataHigh),
    },
    KeySpec {
        pattern: "cairn/<fleet>/robot/<id>/cmd_vel",
        shape: KeyShape::Robot(RobotTopic::CmdVel),
        access: Access::Topic,
        publishers: &[Party::OwnAgent],
        subscribers: &[Party::Driver],
        rate: "10 Hz",
        payloads: &[MessageKind::VelocityCommand],
        qos: qos(BestEffort, Congestion::Drop, Priority::RealTime),
    },
    KeySpec {
        pattern: "cairn/<fleet>/robot/<id>/pose",
        shape: KeyShape::Robot(RobotTopic::Pose),
        access: Access::Topic,
        publishers: &[Party::OwnAgent],
        subscribers: &[Party::PeerAgents],
        rate: "every control tick (10 Hz)",
        payloads: &[MessageKind::PoseEstimate],
        qos: qos(BestEffort, Congestion::Drop, Priority::InteractiveLow),
    },
    KeySpec {
        pattern: "cairn/<fleet>/robot/<id>/localization",
        shape: KeyShape::Robot(RobotTopic::Localization),
        access: Access::Topic,
        publishers: &[Party::Localizer],
        subscribers: &[Party::OwnAgent],
        rate: "5-20 Hz",
        payloads: &[MessageKind::PoseEstimate],
        qos: qos(BestEffort, Congestion::Drop, Priority::InteractiveHigh),
    },
    KeySpec {
        pattern: "cairn/<fleet>/robot/<id>/status",
        shape: KeyShape::Robot(RobotTopic::Status),
        access: Access::Topic,
        publishers: &[Party::OwnAgent],
        subscribers: &[Party::Operators],
        rate: "1 Hz",
        payloads: &[MessageKind::RobotStatus],
        qos: qos(Reliable, Congestion::Drop, Priority::DataLow),
    },
    KeySpec {
        pattern: "cairn/<fleet>/robot/<id>/bid",
        shape: KeyShape::Robot(RobotTopic::Bid),
        access: Access::Topic,
        publishers: &[Party::OwnAgent],
        subscribers: &[Party::Coordinator],
        rate: "every bid_period (2 s)",
        payloads: &[MessageKind::BidReport],
        qos: qos(Reliable, Congestion::Drop, Priority::InteractiveLow),
    },
    KeySpec {
        pattern: "cairn/<fleet>/robot/<id>/intent",
        shape: KeyShape::Robot(RobotTopic::Intent),
        access: Access::Topic,
        publishers: &[Party::OwnAgent],
        subscribers: &[Party::PeerAgents],
        rate: "when deciding alone: on a new goal, and every bid_period (2 s)",
        payloads: &[MessageKind::Intent],
        qos: qos(Reliable, Congestion::Drop, Priority::InteractiveLow),
    },
    KeySpec {
        pattern: "cairn/<fleet>/robot/<id>/map/tiles",
        shape: KeyShape::Robot(RobotTopic::MapTiles),
        access: Access::Topic,
        publishers: &[Party::OwnAgent],
        subscribers: &[Party::PeerAgents],
        rate: "on change, each tile at most every delta_period (0.5 s)",
        payloads: &[MessageKind::TileDelta],
        qos: qos(Reliable, Congestion::Drop, Priority::Data),
    },
    KeySpec {
        pattern: "cairn/<fleet>/robot/<id>/map/digest",
        shape: KeyShape::Robot(RobotTopic::MapDigest),
        access: Access::Topic,
        publishers: &[Party::OwnAgent],
        subscribers: &[Party::PeerAgents, Party::FaultRunner],
        rate: "every digest_period (2 s)",
        payloads: &[MessageKind::MapDigest],
        qos: qos(BestEffort, Congestion::Drop, Priority::DataLow),
    },
    KeySpec {
        pattern: "cairn/<fleet>/robot/<id>/map/pull",
        shape: KeyShape::Robot(RobotTopic::MapPull),
        access: Access::Queryable,
        publishers: &[Party::OwnAgent],
        subscribers: &[Party::PeerAgents, Party::FaultRunner],
        rate: "on demand",
        payloads: &[MessageKind::TileRequest, MessageKind::TileDelta],
        qos: qos(Reliable, Congestion::Drop, Priority::DataLow),
    },
    KeySpec {
        pattern: "cairn/<fleet>/coord/assignment",
        shape: KeyShape::Assignment,
        access: Access::Topic,
        publishers: &[Party::Coordinator],
        subscribers: &[Party::EveryAgent, Party::SimWorld, Party::FaultRunner],
        rate: "every round_period (2 s), sooner on events",
        payloads: &[MessageKind::Assignment],
        qos: qos(Reliable, Congestion::Block, Priority::InteractiveHigh),
    },
    KeySpec {
        pattern: "cairn/<fleet>/alive/robot/<id>",
        shape: KeyShape::RobotAlive,
        access: Access::Token,
        publishers: &[Party::OwnAgent],
        subscribers: &[Party::Coordinator, Party::Demo, Party::FaultRunner],
        rate: "while running",
        payloads: &[],
        qos: None,
    },
    KeySpec {
        pattern: "cairn/<fleet>/alive/coord/<id>",
        shape: KeyShape::CoordinatorAlive,
        access: Access::Token,
        publishers: &[Party::Coordinator],
        subscribers: &[],
        rate: "while running",
        payloads: &[],
        qos: None,
    },
    KeySpec {
        pattern: "cairn/<fleet>/sim/truth",
        shape: KeyShape::SimTruth,
        access: Access::Topic,
        publishers: &[Party::SimWorld],
        subscribers: &[
            Party::Coordinator,
            Party::FaultLayers,
            Party::Demo,
            Party::FaultRunner,
        ],
        rate: "10 Hz (sim time)",
        payloads: &[MessageKind::GroundTruth],
        qos: qos(BestEffort, Congestion::Drop, Priority::DataLow),
    },
];

#[cfg(test)]
mod tests;
