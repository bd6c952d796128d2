//! Decline memory: goals given up on (unreachable, stalled on too often, or visited without
//! gaining anything), kept out of goal choice and reported to the coordinator as unreachable
//! until they expire, so the robot is not sent straight back to them.

use super::agent::{Agent, dist};

/// Viewpoints nearer to each other than this many `goal_tolerance`s are taken as the same
/// target's when declining it.
pub(super) const SAME_TARGET_TOLERANCES: f64 = 2.0;

/// Vanishes in close view at one viewpoint after which targets there are declined.
pub(super) const VANISHED_TIMES: u32 = 2;

/// Where goals vanished in close view lately (`Agent::act_on_plan`).
#[derive(Debug, Clone, Copy)]
pub(super) struct Vanished {
    /// The goals' viewpoint, world metres.
    pub(super) at: [f64; 2],
    /// How often.
    pub(super) times: u32,
    /// When the memory ends, seconds.
    pub(super) until: f64,
}

/// A goal given up on (unreachable, stalled on three times, or visited without gaining
/// anything), declined until `until`.
#[derive(Debug, Clone, Copy)]
pub(super) struct GivenUp {
    pub(super) viewpoint: [f64; 2],
    /// The goal's target centroid (the coordinator's, for an assignment): bids report it as
    /// unreachable even if this robot's own frontiers no longer hold it.
    pub(super) centroid: [f64; 2],
    pub(super) until: f64,
}

impl Agent {
    /// Declines the current goal, at `viewpoint`, until `until`.
    pub(super) fn give_up(&mut self, viewpoint: [f64; 2], until: f64) {
        let centroid = self.goal.as_ref().map_or(viewpoint, |g| g.centroid);
        self.given_up.push(GivenUp {
            viewpoint,
            centroid,
            until,
        });
    }

    /// Whether viewpoints `a` and `b` are the same target's for declining it.
    pub(super) fn same_viewpoint(&self, a: [f64; 2], b: [f64; 2]) -> bool {
        dist(a, b) < self.cfg.motion.goal_tolerance * SAME_TARGET_TOLERANCES
    }

    /// Whether a target at `viewpoint` was given up on lately (unreachable, stalled on three
    /// times, or visited without gaining anything), or is where goals vanished in close view
    /// [`VANISHED_TIMES`] times lately.
    pub(super) fn declined(&self, viewpoint: [f64; 2]) -> bool {
        self.given_up
            .iter()
            .any(|m| self.same_viewpoint(m.viewpoint, viewpoint))
            || self
                .vanished
                .iter()
                .any(|v| v.times >= VANISHED_TIMES && self.same_viewpoint(v.at, viewpoint))
    }
}
