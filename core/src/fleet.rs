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

/// The exploration objective that agents and the coordinator must share: how a robot weighs
/// information against travel, and how long a target found empty stays off the list. Both the
/// agent's and the coordinator's configs embed it (`[agent.objective]`, `[logic.objective]`), and
/// every bid carries its [`Objective::fingerprint`], so a coordinator can tell a bid scored under
/// other weights and refuse it rather than compare incomparable costs.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Objective {
    /// Information gain per metre of path, α in `U = IG − α·cost` (Burgard et al., IEEE T-RO
    /// 2005; Sturm, "Visual Navigation for Flying Robots", TU München lecture, 2013), bits/m.
    /// Default 5.0.
    pub alpha: f64,
    /// β: what the most informative target of a round (or of an agent's own planning cycle) is
    /// worth, metres of path: `β · IG / IG_max − cost`. Default 16.0 (`docs/tuning.md`).
    pub gain_weight: f64,
    /// Range of the sensor model the gains are computed with, metres: the agents' information
    /// gain and the coordinator's overlap discount. Default 6.0.
    pub gain_range: f64,
    /// Seconds a target stays declined after a robot reached it and saw nothing new: for that
    /// robot (agent) and for every robot (the coordinator's withholding). 0 = never. Default
    /// 120.
    pub visited_ttl: f64,
}

impl Default for Objective {
    fn default() -> Self {
        Self {
            alpha: 5.0,
            gain_weight: 16.0,
            gain_range: 6.0,
            visited_ttl: 120.0,
        }
    }
}

/// Why an [`Objective`] was refused: the key and the rule.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("objective.{key} = {value} {rule}")]
pub struct ObjectiveError {
    /// The key (`alpha`, `gain_weight`, `gain_range`, `visited_ttl`).
    pub key: &'static str,
    /// Its value.
    pub value: f64,
    /// What it must be.
    pub rule: &'static str,
}

impl Objective {
    /// Checks every value: all finite, `gain_range` > 0, the others >= 0.
    pub fn validate(&self) -> Result<(), ObjectiveError> {
        let check = |key, value: f64, positive: bool| {
            let ok = value.is_finite() && if positive { value > 0.0 } else { value >= 0.0 };
            if ok {
                Ok(())
            } else {
                Err(ObjectiveError {
                    key,
                    value,
                    rule: if positive {
                        "must be finite and > 0"
                    } else {
                        "must be finite and >= 0"
                    },
                })
            }
        };
        check("alpha", self.alpha, false)?;
        check("gain_weight", self.gain_weight, false)?;
        check("gain_range", self.gain_range, true)?;
        check("visited_ttl", self.visited_ttl, false)
    }

    /// A 64-bit fingerprint of the exact values (FNV-1a over their IEEE-754 bits), never 0:
    /// equal objectives give equal fingerprints on every platform.
    pub fn fingerprint(&self) -> u64 {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for v in [
            self.alpha,
            self.gain_weight,
            self.gain_range,
            self.visited_ttl,
        ] {
            for b in v.to_bits().to_le_bytes() {
                h ^= u64::from(b);
                h = h.wrapping_mul(0x0000_0100_0000_01b3);
            }
        }
        h.max(1)
    }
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
