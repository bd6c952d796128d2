//! The agent's side of coordination: which assignments count, when to give up on the
//! coordinator, and what peers announced.
//!
//! Ordering rule: within an epoch, an assignment is accepted only if its round is greater than
//! the last one accepted from that epoch, so duplicated and reordered assignments are ignored. A
//! newer epoch (a restarted coordinator) takes over at once: round 1 of epoch 3 beats round 900
//! of epoch 2. But an epoch *holds* only while it is heard: one that has sent nothing accepted
//! for `lease` seconds no longer shuts out older epochs. So a single forged assignment with an
//! enormous epoch silences the real coordinator for one lease, not for good, and a coordinator
//! that is heard again after a newer one went quiet (a split brain healed the other way) is
//! followed again. The transport also refuses epochs beyond the wall clock plus a skew.
//!
//! Fallback rule: in `Coordinated` mode the agent counts time from the later of (its first
//! coordinated tick, the last accepted assignment). When more than `coordinator_timeout` passes,
//! it decides on its own (utility with intent discounting, announcing intents) until the next
//! accepted assignment.

use std::collections::BTreeMap;

use cairn_core::fleet::{Assignment, AssignmentEntry, Intent, RobotId};

/// What the last accepted assignment said about this robot.
#[derive(Debug, Clone, PartialEq)]
pub enum Assigned {
    /// No assignment accepted yet, or the last one is spent (target reached / explored).
    Nothing,
    /// Go here.
    Target(AssignmentEntry),
    /// The coordinator had nothing for this robot.
    Unassigned,
}

/// Result of offering an assignment.
#[derive(Debug, Clone, PartialEq)]
pub enum AssignmentOutcome {
    /// Accepted; what it says about this robot.
    Accepted(Assigned),
    /// Older than (or equal to) what was already accepted; ignored.
    Stale,
}

/// Most epochs remembered (the lowest is forgotten first).
pub const EPOCHS_KEPT: usize = 8;

/// When an epoch was last heard and its last accepted round.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Heard {
    at: f64,
    round: u64,
}

/// Assignment bookkeeping, fallback timer and peers' intents.
#[derive(Debug, Clone, Default)]
pub struct CoordState {
    last: Option<(u64, u64)>,
    heard: BTreeMap<u64, Heard>,
    last_accept_time: Option<f64>,
    coordinated_since: Option<f64>,
    assigned: Option<Assigned>,
    intents: BTreeMap<RobotId, Intent>,
}

impl CoordState {
    /// The `(epoch, round)` last accepted.
    pub fn last_seen(&self) -> Option<(u64, u64)> {
        self.last
    }

    /// The round to report in bids (0 if none).
    pub fn seen_round(&self) -> u64 {
        self.last.map_or(0, |(_, r)| r)
    }

    /// What the last accepted assignment said about this robot.
    pub fn assigned(&self) -> &Assigned {
        self.assigned.as_ref().unwrap_or(&Assigned::Nothing)
    }

    /// Marks the current assignment as spent (reached or explored); the agent waits for the next.
    pub fn clear_assigned(&mut self) {
        self.assigned = Some(Assigned::Nothing);
    }

    /// The highest epoch heard within `lease` seconds before `now`.
    fn holding(&self, now: f64, lease: f64) -> Option<u64> {
        self.heard
            .iter()
            .rev()
            .find(|(_, h)| now - h.at <= lease)
            .map(|(&e, _)| e)
    }

    /// Offers an assignment received at `now` (the agent's latest clock); epochs hold for
    /// `lease` seconds after they were last heard (the module docs).
    pub fn on_assignment(
        &mut self,
        now: f64,
        a: &Assignment,
        me: RobotId,
        lease: f64,
    ) -> AssignmentOutcome {
        if self.holding(now, lease).is_some_and(|e| a.epoch < e)
            || self.heard.get(&a.epoch).is_some_and(|h| a.round <= h.round)
        {
            return AssignmentOutcome::Stale;
        }
        self.heard.insert(
            a.epoch,
            Heard {
                at: now,
                round: a.round,
            },
        );
        while self.heard.len() > EPOCHS_KEPT {
            self.heard.pop_first();
        }
        self.last = Some((a.epoch, a.round));
        self.last_accept_time = Some(now);
        let mine = match a.entries.iter().find(|e| e.robot == me) {
            Some(e) => Assigned::Target(e.clone()),
            None => Assigned::Unassigned,
        };
        self.assigned = Some(mine.clone());
        AssignmentOutcome::Accepted(mine)
    }

    /// Called on every tick in `Coordinated` mode; starts the fallback timer on the first.
    pub fn note_coordinated_tick(&mut self, now: f64) {
        self.coordinated_since.get_or_insert(now);
    }

    /// Called when the agent leaves `Coordinated` mode, so a later return starts a fresh timer.
    pub fn leave_coordinated(&mut self) {
        self.coordinated_since = None;
    }

    /// Whether the coordinator counts as gone at `now`.
    pub fn timed_out(&self, now: f64, timeout: f64) -> bool {
        let since = match (self.last_accept_time, self.coordinated_since) {
            (Some(a), Some(c)) => a.max(c),
            (Some(a), None) => a,
            (None, Some(c)) => c,
            (None, None) => return false,
        };
        now - since > timeout
    }

    /// Remembers a peer's intent (the newest per robot by stamp; own intents are ignored).
    pub fn on_intent(&mut self, intent: &Intent, me: RobotId) {
        if intent.robot == me || !intent.stamp.is_finite() {
            return;
        }
        match self.intents.get(&intent.robot) {
            Some(old) if old.stamp >= intent.stamp => {}
            _ => {
                self.intents.insert(intent.robot, intent.clone());
            }
        }
    }

    /// Peers' intents no older than `timeout` at `now`, by robot id.
    pub fn live_intents(&self, now: f64, timeout: f64) -> impl Iterator<Item = &Intent> {
        self.intents
            .values()
            .filter(move |i| now - i.stamp <= timeout)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn assignment(epoch: u64, round: u64, robots: &[u32]) -> Assignment {
        Assignment {
            round,
            epoch,
            entries: robots
                .iter()
                .map(|&r| AssignmentEntry {
                    robot: RobotId(r),
                    target_id: r * 10 + round as u32,
                    viewpoint: [r as f64, round as f64],
                    centroid: [r as f64, round as f64],
                })
                .collect(),
            unassigned: vec![],
        }
    }

    #[test]
    fn epoch_and_round_rules() {
        let me = RobotId(1);
        let mut c = CoordState::default();
        assert!(matches!(
            c.on_assignment(0.0, &assignment(2, 5, &[0, 1]), me, 6.0),
            AssignmentOutcome::Accepted(Assigned::Target(ref e)) if e.target_id == 15
        ));
        // Same round again: duplicate, ignored.
        assert_eq!(
            c.on_assignment(0.1, &assignment(2, 5, &[1]), me, 6.0),
            AssignmentOutcome::Stale
        );
        // Older round in the same epoch.
        assert_eq!(
            c.on_assignment(0.2, &assignment(2, 4, &[1]), me, 6.0),
            AssignmentOutcome::Stale
        );
        // Older epoch, even with a higher round.
        assert_eq!(
            c.on_assignment(0.3, &assignment(1, 99, &[1]), me, 6.0),
            AssignmentOutcome::Stale
        );
        assert_eq!(c.last_seen(), Some((2, 5)));
        // Newer round without this robot: unassigned.
        assert_eq!(
            c.on_assignment(0.4, &assignment(2, 6, &[0]), me, 6.0),
            AssignmentOutcome::Accepted(Assigned::Unassigned)
        );
        // A restarted coordinator (newer epoch) starts again at round 1.
        assert!(matches!(
            c.on_assignment(0.5, &assignment(3, 1, &[1]), me, 6.0),
            AssignmentOutcome::Accepted(Assigned::Target(_))
        ));
        assert_eq!(c.seen_round(), 1);
    }

    #[test]
    fn a_forged_epoch_holds_for_one_lease_only() {
        let me = RobotId(1);
        let mut c = CoordState::default();
        let mut accepted = Vec::new();
        for k in 1..40u64 {
            let t = k as f64 * 0.5;
            if k == 5 {
                assert!(matches!(
                    c.on_assignment(t, &assignment(u64::MAX, 1, &[1]), me, 6.0),
                    AssignmentOutcome::Accepted(_)
                ));
            }
            if let AssignmentOutcome::Accepted(_) =
                c.on_assignment(t, &assignment(7, k, &[1]), me, 6.0)
            {
                accepted.push(k);
            }
        }
        // Rounds 5..=17 (2.5 s to 8.5 s) fall inside the forged epoch's lease of 6 s; the real
        // coordinator is followed again from round 18 on.
        let expect: Vec<u64> = (1..5).chain(18..40).collect();
        assert_eq!(accepted, expect);
        assert_eq!(c.last_seen(), Some((7, 39)));
        // Its old rounds are still refused.
        assert_eq!(
            c.on_assignment(20.0, &assignment(7, 30, &[1]), me, 6.0),
            AssignmentOutcome::Stale
        );
    }

    #[test]
    fn timeout_counts_from_last_accepted() {
        let mut c = CoordState::default();
        assert!(!c.timed_out(100.0, 5.0));
        c.note_coordinated_tick(10.0);
        assert!(!c.timed_out(15.0, 5.0));
        assert!(c.timed_out(15.1, 5.0));
        c.on_assignment(16.0, &assignment(1, 1, &[0]), RobotId(0), 6.0);
        assert!(!c.timed_out(20.0, 5.0));
        assert!(c.timed_out(21.5, 5.0));
        // A stale assignment does not reset the timer.
        c.on_assignment(21.0, &assignment(1, 1, &[0]), RobotId(0), 6.0);
        assert!(c.timed_out(21.5, 5.0));
    }

    #[test]
    fn intents_keep_newest_and_expire() {
        let mut c = CoordState::default();
        let mk = |r, stamp, x| Intent {
            robot: RobotId(r),
            stamp,
            viewpoint: [x, 0.0],
            centroid: [x, 0.0],
        };
        c.on_intent(&mk(2, 5.0, 1.0), RobotId(0));
        c.on_intent(&mk(2, 4.0, 9.0), RobotId(0)); // older: ignored
        c.on_intent(&mk(0, 5.0, 3.0), RobotId(0)); // own: ignored
        c.on_intent(&mk(1, 1.0, 2.0), RobotId(0));
        let live: Vec<_> = c
            .live_intents(6.0, 3.0)
            .map(|i| (i.robot, i.viewpoint[0]))
            .collect();
        assert_eq!(live, vec![(RobotId(2), 1.0)]);
    }
}
