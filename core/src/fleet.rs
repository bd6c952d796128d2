//! Plain types the agent and coordinator logic exchange: robot ids, bids, assignments, intents.
//!
//! These are the core's view of the messages; the wire forms live in `cairn-proto`, and the
//! conversions between the two live at the transport boundary of each binary.

use std::fmt;

/// A robot's identity within one fleet. Also names the robot's map layer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct RobotId(pub u32);

impl fmt::Display for RobotId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "robot{}", self.0)
    }
}

/// One candidate target as a robot sees it, reported to the coordinator.
#[derive(Debug, Clone, PartialEq)]
pub struct BidTarget {
    /// The robot's own id for the target, unique within one bid.
    pub local_id: u32,
    /// Frontier cluster centroid, world metres.
    pub centroid: [f64; 2],
    /// Where the robot would go to observe it, world metres.
    pub viewpoint: [f64; 2],
    /// Frontier size, cells.
    pub size: u32,
    /// Expected information gain at the viewpoint, bits.
    pub information_gain: f64,
    /// Path cost from the robot to the viewpoint, metres (`f64::INFINITY` if unreachable).
    pub path_cost: f64,
    /// `information_gain - alpha * path_cost`.
    pub utility: f64,
}

/// A robot's report for one coordination round: where it is and what it could do.
#[derive(Debug, Clone, PartialEq)]
pub struct Bid {
    /// Who bids.
    pub robot: RobotId,
    /// The latest assignment round the robot had seen when it bid (0 if none).
    pub seen_round: u64,
    /// Time the bid was made, seconds (sim or wall clock, as the caller's clock says).
    pub stamp: f64,
    /// The robot's position, world metres.
    pub position: [f64; 2],
    /// Candidate targets, in the robot's order.
    pub targets: Vec<BidTarget>,
}

/// Where one robot should go.
#[derive(Debug, Clone, PartialEq)]
pub struct AssignmentEntry {
    /// The robot.
    pub robot: RobotId,
    /// Coordinator-wide target id within this round.
    pub target_id: u32,
    /// The point to go to, world metres.
    pub viewpoint: [f64; 2],
    /// The frontier centroid the viewpoint serves, world metres.
    pub centroid: [f64; 2],
}

/// The coordinator's decision for one round.
#[derive(Debug, Clone, PartialEq)]
pub struct Assignment {
    /// Strictly increasing within one coordinator epoch.
    pub round: u64,
    /// Strictly increases each time a coordinator (re)starts; agents ignore older epochs.
    pub epoch: u64,
    /// One entry per assigned robot, sorted by robot id.
    pub entries: Vec<AssignmentEntry>,
    /// Robots that bid but got no target this round (nothing reachable), sorted.
    pub unassigned: Vec<RobotId>,
}

/// A robot's self-chosen target, announced when no coordinator is up so peers avoid it.
#[derive(Debug, Clone, PartialEq)]
pub struct Intent {
    /// Who intends.
    pub robot: RobotId,
    /// Time of the announcement, seconds.
    pub stamp: f64,
    /// The chosen viewpoint, world metres.
    pub viewpoint: [f64; 2],
    /// The frontier centroid it serves, world metres.
    pub centroid: [f64; 2],
}
