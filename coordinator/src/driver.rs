//! [`Driver`]: the coordinator process's driver between wire messages and the [`Coordinator`]
//! state machine.
//!
//! Sans-IO like the logic it drives: validated wire messages and presence changes in, the
//! round's assignment as a wire message out, time passed in by the caller. The zenoh shell
//! ([`crate::daemon`], feature `live`) and the lockstep simulator both run the coordinator
//! through it, so a lockstep run exercises the same conversions, roster handling and release
//! list as the shipped daemon.

use std::collections::BTreeSet;

use cairn_core::fleet::RobotId;
use cairn_proto::v1;
use cairn_transport::wire;

use crate::logic::Coordinator;

/// The driver; see the module docs.
#[derive(Debug)]
pub struct Driver {
    coord: Coordinator,
    /// The sender id the assignments carry.
    id: u32,
    /// Robots whose liveliness token went away: named in every assignment until they return,
    /// so their peers know the targets they held are free.
    released: BTreeSet<RobotId>,
    /// The fingerprint every bid must carry.
    objective: u64,
}

/// Why a bid was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum BidRefused {
    /// Scored under another objective.
    #[error(transparent)]
    Objective(#[from] ObjectiveMismatch),
    /// From a robot that holds no liveliness token: one that does not exist (a forged bid) or
    /// one that went down. Its bid would be assigned a target nobody drives to.
    #[error("bid of robot {robot} refused: it holds no liveliness token")]
    Absent {
        /// The bidder.
        robot: u32,
    },
}

impl BidRefused {
    /// The name the refusal is counted under, `rejected.bid.<reason>` and `rejected.<reason>`.
    pub fn reason(&self) -> &'static str {
        match self {
            BidRefused::Objective(_) => "objective",
            BidRefused::Absent { .. } => cairn_proto::RejectReason::Absent.as_str(),
        }
    }
}

/// A bid scored under another objective than the coordinator's: its utilities and costs are
/// not comparable with the other robots' (a robot configured with another `alpha`, gain weight,
/// gain range or visited time).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error(
    "bid of robot {robot} refused: scored under objective {theirs:#018x}, the coordinator's is \
     {ours:#018x} (agents and coordinator must share one [objective] section)"
)]
pub struct ObjectiveMismatch {
    /// The bidder.
    pub robot: u32,
    /// The bid's fingerprint.
    pub theirs: u64,
    /// The coordinator's.
    pub ours: u64,
}

impl Driver {
    /// A driver for `coord`, publishing as coordinator `id`.
    pub fn new(coord: Coordinator, id: u32) -> Self {
        let objective = coord.config().objective.fingerprint();
        Self {
            coord,
            id,
            released: BTreeSet::new(),
            objective,
        }
    }

    /// The coordinator.
    pub fn coordinator(&self) -> &Coordinator {
        &self.coord
    }

    /// `robot`'s liveliness token appeared (or came back).
    pub fn robot_up(&mut self, now: f64, robot: RobotId) {
        tracing::info!(%robot, "robot up");
        self.released.remove(&robot);
        self.coord.on_robot_up(now, robot);
    }

    /// `robot`'s liveliness token went away: its target is released.
    pub fn robot_down(&mut self, now: f64, robot: RobotId) {
        tracing::warn!(%robot, "robot lost (liveliness token gone): releasing its target");
        self.released.insert(robot);
        self.coord.on_robot_down(now, robot);
    }

    /// A validated bid, taken if its robot is up (it holds a liveliness token: bids are refused
    /// before the logic could mark a robot up by one) and it was scored under this
    /// coordinator's objective (its fingerprint says so).
    pub fn bid(&mut self, now: f64, bid: &v1::BidReport) -> Result<(), BidRefused> {
        if !self.coord.is_up(RobotId(bid.robot)) {
            return Err(BidRefused::Absent { robot: bid.robot });
        }
        if bid.objective != self.objective {
            return Err(ObjectiveMismatch {
                robot: bid.robot,
                theirs: bid.objective,
                ours: self.objective,
            }
            .into());
        }
        self.coord.on_bid(now, wire::bid_from_wire(bid));
        Ok(())
    }

    /// Runs a round if one is due; the assignment to publish (the publisher fills the header).
    pub fn tick(&mut self, now: f64) -> Option<v1::Assignment> {
        let a = self.coord.tick(now)?;
        let released: Vec<RobotId> = self.released.iter().copied().collect();
        let mut msg = wire::assignment_to_wire(&a, v1::Header::default(), self.id, &released);
        msg.targets = u32::try_from(self.coord.stats().last_targets).unwrap_or(u32::MAX);
        tracing::debug!(
            round = a.round,
            entries = a.entries.len(),
            unassigned = a.unassigned.len(),
            "round"
        );
        Some(msg)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::logic::CoordinatorConfig;
    use cairn_core::fleet::{Bid, BidTarget};

    fn bid(d: &Driver, robot: u32) -> v1::BidReport {
        let b = Bid {
            robot: RobotId(robot),
            seen_round: 0,
            stamp: 1.0,
            position: [0.0, 0.0],
            targets: vec![BidTarget {
                local_id: 1,
                centroid: [2.0, 0.0],
                viewpoint: [1.5, 0.0],
                size: 10,
                information_gain: 20.0,
                path_cost: 1.5,
                utility: 10.0,
            }],
        };
        let mut w = wire::bid_to_wire(&b, v1::Header::default(), 0, 1.0);
        w.objective = d.objective;
        w
    }

    #[test]
    fn only_present_robots_bid() {
        let coord = Coordinator::new(7, CoordinatorConfig::default()).unwrap();
        let mut d = Driver::new(coord, 1);
        d.robot_up(0.0, RobotId(0));
        assert_eq!(d.bid(1.0, &bid(&d, 0)), Ok(()));
        // A robot nobody has seen: a forged bid.
        let e = d.bid(1.0, &bid(&d, 9)).unwrap_err();
        assert_eq!(e, BidRefused::Absent { robot: 9 });
        assert_eq!(e.reason(), "absent");
        // A robot that went down bids no more until it is back.
        d.robot_down(2.0, RobotId(0));
        assert!(d.bid(3.0, &bid(&d, 0)).is_err());
        d.robot_up(4.0, RobotId(0));
        assert_eq!(d.bid(5.0, &bid(&d, 0)), Ok(()));
        let mut other = bid(&d, 0);
        other.objective ^= 1;
        assert_eq!(d.bid(5.0, &other).unwrap_err().reason(), "objective");
    }
}
