//! What the agent tells others about its choices: bids for the coordinator (the cheapest
//! targets with exact path costs, and those it declines reported as unreachable) and intents
//! for peers when it chooses on its own.

use cairn_core::fleet::{Bid, BidTarget, Intent};

use super::agent::Agent;
use super::config::DecisionMode;
use super::targets::Scored;
use super::{ActiveMode, Pose2};

/// At most `bid_targets / UNREACHABLE_SHARE` (integer division) of a bid's entries report
/// targets as unreachable; the rest are the cheapest reachable ones.
const UNREACHABLE_SHARE: usize = 2;

/// A scored target as a bid reports it.
fn bid_target(s: &Scored) -> BidTarget {
    BidTarget {
        local_id: s.id,
        centroid: s.centroid,
        viewpoint: s.viewpoint,
        size: s.size,
        information_gain: s.ig,
        path_cost: s.cost,
        utility: s.utility,
    }
}

impl Agent {
    /// A bid, when one is due (Coordinated mode, every `bid_period` and when asked for).
    pub(super) fn maybe_bid(&mut self, now: f64, pose: Pose2) -> Option<Bid> {
        if self.cfg.mode != DecisionMode::Coordinated {
            return None;
        }
        let due = self.last_bid.is_none_or(|t| now - t >= self.cfg.bid_period);
        if !(due || self.bid_now) {
            return None;
        }
        let plan = self.plan.as_ref()?;
        self.bid_now = false;
        self.last_bid = Some(now);
        // Targets given up on (unreachable on this map, stalled three times, or visited without
        // gaining anything) are reported as unreachable, first, so the coordinator cannot assign
        // them to this robot again through an estimate.
        let (mut refused, mut best): (Vec<&Scored>, Vec<&Scored>) = plan
            .scored
            .iter()
            .filter(|s| s.cost.is_finite() && s.ig >= self.cfg.ig_floor)
            .partition(|s| self.declined(s.viewpoint));
        refused.truncate(self.cfg.bid_targets / UNREACHABLE_SHARE);
        // Goals given up on that this robot's own frontiers no longer hold (beyond its reach on
        // its map): without a report the coordinator estimates a path to them and hands them
        // straight back, round after round, while the robot stands.
        let gone: Vec<BidTarget> = self
            .given_up
            .iter()
            .filter(|m| {
                !refused
                    .iter()
                    .any(|s| self.same_viewpoint(s.viewpoint, m.viewpoint))
            })
            .take((self.cfg.bid_targets / UNREACHABLE_SHARE).saturating_sub(refused.len()))
            .zip(0..)
            .map(|(m, k)| BidTarget {
                // Out of the range of a cycle's frontier ids.
                local_id: u32::MAX - k,
                centroid: m.centroid,
                viewpoint: m.viewpoint,
                size: 1,
                information_gain: 0.0,
                path_cost: f64::INFINITY,
                utility: f64::NEG_INFINITY,
            })
            .collect();
        // The cheapest targets: the coordinator weighs gains against path costs in metres, where
        // a far target cannot win against a near one by more than the gain weight, so the
        // near ones are the ones it needs exact costs for. (Ranking by `IG − α·cost` would
        // fill the bid with the largest frontiers anywhere on the map, gains in bits being
        // orders of magnitude above α·cost, and leave the near ones to estimates.)
        best.sort_by(|a, b| a.cost.total_cmp(&b.cost).then(a.id.cmp(&b.id)));
        best.truncate(self.cfg.bid_targets - refused.len() - gone.len());
        let unreachable = refused.into_iter().map(|s| BidTarget {
            path_cost: f64::INFINITY,
            utility: f64::NEG_INFINITY,
            ..bid_target(s)
        });
        Some(Bid {
            robot: self.id,
            seen_round: self.coord.seen_round(),
            stamp: now,
            position: pose.position(),
            targets: best
                .into_iter()
                .map(bid_target)
                .chain(unreachable)
                .chain(gone)
                .collect(),
        })
    }

    /// An intent for peers, when one is due (`Utility` mode and fallback).
    pub(super) fn maybe_intent(&mut self, now: f64, active: ActiveMode) -> Option<Intent> {
        if !matches!(active, ActiveMode::Utility | ActiveMode::Fallback) {
            return None;
        }
        let g = self.goal.as_ref()?;
        let due = self
            .last_intent
            .is_none_or(|t| now - t >= self.cfg.bid_period);
        if !(due || self.intent_now) {
            return None;
        }
        self.intent_now = false;
        self.last_intent = Some(now);
        Some(Intent {
            robot: self.id,
            stamp: now,
            viewpoint: g.viewpoint,
            centroid: g.centroid,
        })
    }
}
