//! What the agent reports: each tick's [`Outputs`] and [`Status`], and what became of a peer's
//! delta. Apart from [`Agent`](super::Agent) so its state machine reads without these
//! caller-facing types.

use cairn_core::fleet::{Bid, Intent, RobotId};
use cairn_core::occupancy::TileDelta;

use super::VelocityCommand;
use super::config::DecisionMode;

/// What [`Agent::on_peer_delta`](super::Agent::on_peer_delta) did with a delta.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PeerDelta {
    /// New or newer: merged into the map.
    Merged,
    /// The map already held this version or a newer one.
    Stale,
    /// Malformed (cells outside the clamping range, bad tile): dropped and counted.
    Rejected,
    /// The agent's own layer at a version this process made (relayed back), or a copy already
    /// merged: ignored.
    Own,
    /// A copy of the own layer made by an earlier start of this robot (a restart): merged
    /// with what this process observed since, so nothing shared before is lost. A tile this
    /// process had observed gets a new version above every one seen and is sent again.
    Recovered {
        /// Whether the tile got a new version and is queued for sending (`false`: taken as it
        /// is, at the version peers hold).
        resend: bool,
    },
}

/// How the agent is deciding right now (the configured mode, or the fallback).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ActiveMode {
    /// Following the coordinator's assignments.
    Coordinated,
    /// Configured `Coordinated`, but the coordinator timed out: deciding by utility on its own
    /// and announcing intents.
    Fallback,
    /// Nearest frontier (Yamauchi, *A frontier-based approach for autonomous exploration*, CIRA 1997).
    Nearest,
    /// Utility with intent discounting.
    Utility,
}

/// What the agent is doing this tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// No pose received yet; standing still.
    NoPose,
    /// Driving towards its goal.
    Driving,
    /// Standing by for an assignment (Coordinated mode).
    Waiting,
    /// Yielding to a lower-id robot coming the other way.
    Yielding,
    /// No reachable target worth visiting is left on the agent's map.
    Done,
}

/// A snapshot of the agent's state, for status messages and tests.
#[derive(Debug, Clone, PartialEq)]
pub struct Status {
    /// The robot.
    pub robot: RobotId,
    /// The configured decision mode.
    pub mode: DecisionMode,
    /// How it is deciding this tick.
    pub active: ActiveMode,
    /// What it is doing.
    pub phase: Phase,
    /// Current goal (a viewpoint), world metres.
    pub goal: Option<[f64; 2]>,
    /// The coordinator's target id when the current goal is an assignment; `None` for a goal
    /// of the robot's own choosing (or none).
    pub goal_target: Option<u32>,
    /// Reachable targets worth visiting in the last planning cycle.
    pub targets: usize,
    /// The `(epoch, round)` of the last accepted assignment.
    pub assignment: Option<(u64, u64)>,
    /// Peer deltas rejected as malformed.
    pub rejected_deltas: u64,
    /// Assignments ignored as stale (older epoch/round or duplicate).
    pub stale_assignments: u64,
    /// Inputs ignored because they were not finite (poses, odometry, scans, peer poses).
    pub rejected_inputs: u64,
    /// Planning decisions made: full cycles, and decisions on the last cycle's products (a new
    /// goal between cycles).
    pub plans: u64,
    /// Full planning cycles run (frontiers, cost field, gains).
    pub cycles: u64,
    /// Times progress stalled and the agent replanned around blocked cells.
    pub stalls: u64,
    /// Goals whose frontier vanished while the robot had them in close view (declined for
    /// `visited_ttl` should they come back).
    pub vanished_goals: u64,
    /// Ticks on which the safety envelope reduced or stopped the commanded motion.
    pub envelope_interventions: u64,
    /// With the own SLAM: whether it is lost (nothing goes into the map until it is found).
    pub localization_lost: bool,
    /// With the own SLAM: times the own layer was rebuilt after a correction.
    pub map_rebuilds: u64,
}

/// Everything a tick produces. The caller sends `deltas` to peers, `bid` to the coordinator,
/// `intent` to peers, and `cmd` to the robot.
#[derive(Debug, Clone, PartialEq)]
pub struct Outputs {
    /// The velocity command for the next control period.
    pub cmd: VelocityCommand,
    /// Tiles of the own layer that changed, at most one per tile per `delta_period`.
    pub deltas: Vec<TileDelta>,
    /// A bid for the coordinator (Coordinated mode, every `bid_period` and when a target is done).
    pub bid: Option<Bid>,
    /// The agent's own choice, announced in `Utility` mode and in fallback.
    pub intent: Option<Intent>,
    /// State snapshot.
    pub status: Status,
}
