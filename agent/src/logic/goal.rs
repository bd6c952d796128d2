//! Goal choice: the active decision mode, the planning cycle, and the goal a cycle's targets
//! give (assigned, interim, nearest or by utility) with the path to it. Apart from
//! [`Agent`]'s inputs and tick so the decision on a plan reads in one place.

use super::agent::{Agent, dist};
use super::config::DecisionMode;
use super::coord::Assigned;
use super::decline::{SAME_TARGET_TOLERANCES, Vanished};
use super::follow::PathFollower;
use super::targets::{self, Scored};
use super::{ActiveMode, Pose2};

/// Within this share of the gain range of its viewpoint a goal is in close view: the laser
/// has its frontier's cells at a few metres, where every beam of a sweep resolves them.
const CLOSE_VIEW: f64 = 0.5;

/// A target within this of a goal's viewpoint or centroid is still that goal, metres: a
/// frontier's viewpoint creeps by a metre or two between cycles as its cells are seen.
const SAME_PLACE_M: f64 = 2.0;

/// Where the agent is going and why.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Goal {
    pub(super) viewpoint: [f64; 2],
    pub(super) centroid: [f64; 2],
    /// Coordinator target id and `(epoch, round)` for assigned goals.
    pub(super) assigned: Option<(u32, (u64, u64))>,
    /// Stalls on this goal so far (see [`Agent::check_stall`]).
    pub(super) stalls: u32,
}

/// Whether `goal` is gone from a cycle's `usable` targets while the robot at `position` has it
/// in close view (within [`CLOSE_VIEW`] of `gain_range` of its viewpoint).
fn vanished_in_view(goal: &Goal, position: [f64; 2], usable: &[&Scored], gain_range: f64) -> bool {
    dist(position, goal.viewpoint) <= CLOSE_VIEW * gain_range
        && !usable.iter().any(|s| {
            dist(s.viewpoint, goal.viewpoint) <= SAME_PLACE_M
                || dist(s.centroid, goal.centroid) <= SAME_PLACE_M
        })
}

impl Agent {
    /// The mode deciding at `now`: the configured one, or the fallback once the coordinator
    /// has timed out.
    pub(super) fn active_mode(&mut self, now: f64) -> ActiveMode {
        let active = match self.cfg.mode {
            DecisionMode::Nearest => {
                self.coord.leave_coordinated();
                ActiveMode::Nearest
            }
            DecisionMode::Utility => {
                self.coord.leave_coordinated();
                ActiveMode::Utility
            }
            DecisionMode::Coordinated => {
                self.coord.note_coordinated_tick(now);
                if self.coord.timed_out(now, self.cfg.coordinator_timeout) {
                    ActiveMode::Fallback
                } else {
                    ActiveMode::Coordinated
                }
            }
        };
        if self.active != Some(active) {
            // Entering fallback keeps nothing from the coordinator; leaving it drops the own
            // choice so the next assignment (already accepted, or arriving) takes over.
            if self.active.is_some() {
                self.drop_goal();
                if active == ActiveMode::Coordinated
                    && let Assigned::Target(e) = self.coord.assigned().clone()
                {
                    let key = self.coord.last_seen().unwrap_or((0, 0));
                    self.set_goal(Goal {
                        viewpoint: e.viewpoint,
                        centroid: e.centroid,
                        assigned: Some((e.target_id, key)),
                        stalls: 0,
                    });
                }
            }
            self.active = Some(active);
            self.intent_now = matches!(active, ActiveMode::Fallback | ActiveMode::Utility);
        }
        active
    }

    pub(super) fn set_goal(&mut self, goal: Goal) {
        self.goal = Some(goal);
        self.follower = None;
        self.progress = None;
        self.replan = true;
        self.intent_now = true;
    }

    pub(super) fn drop_goal(&mut self) {
        self.goal = None;
        self.follower = None;
        self.progress = None;
        self.replan = true;
    }

    pub(super) fn planning_cycle(&mut self, now: f64, pose: Pose2, active: ActiveMode) {
        self.last_plan = Some(now);
        self.replan = false;
        self.status.plans += 1;
        self.status.cycles += 1;
        let near = self.cfg.avoid.peer_plan_radius;
        let mut avoid_pts: Vec<[f64; 2]> = self.fresh_peers(now);
        // Far peers will have moved by the time the robot gets there.
        avoid_pts.retain(|p| dist(*p, pose.position()) < near);
        let peer_count = avoid_pts.len();
        avoid_pts.extend(self.blocked.iter().map(|m| m.at));
        // What the laser sees right now is an obstacle whatever the map says: merged maps can
        // lose a thin wall (peers' long beams, a cell off with their pose noise, sum to "free"
        // over one robot's close-up hits), and the safety envelope, which checks the scan, would
        // then stop the robot on a path planned through it, for good. Points on peers are left
        // out (`on_scan` sorts them; peers are planned around separately); far points are the
        // map's business.
        avoid_pts.extend(
            self.scan_walls
                .iter()
                .copied()
                .filter(|p| dist(*p, pose.position()) < near),
        );
        let plan = self
            .planner
            .plan_cycle(&mut self.map, pose, &avoid_pts, peer_count, &self.cfg);
        self.plan = plan;
        self.act_on_plan(now, active, true);
    }

    /// The decisions a planning cycle feeds: whether the goal is still worth it, a goal of the
    /// robot's own when it has none and may choose, and the path to the goal, on the last
    /// cycle's products; `fresh` when that cycle ran just now.
    pub(super) fn act_on_plan(&mut self, now: f64, active: ActiveMode, fresh: bool) {
        // Is the current goal still worth it?
        if let Some(g) = &self.goal {
            let ig = self
                .planner
                .information_gain_at(&self.map, g.viewpoint, &self.cfg);
            if ig < self.cfg.ig_floor {
                self.goal_done(now);
            }
        }
        let Some(plan) = self.plan.as_ref() else {
            return;
        };
        let owned: Vec<Scored> = plan
            .scored
            .iter()
            .filter(|s| {
                s.cost.is_finite() && s.ig >= self.cfg.ig_floor && !self.declined(s.viewpoint)
            })
            .cloned()
            .collect();
        let usable: Vec<&Scored> = owned.iter().collect();
        self.status.targets = usable.len();

        // A goal whose frontier is gone from a fresh cycle's targets while the robot has it in
        // close view was explored or cannot be observed. Should that happen twice at the same
        // viewpoint within `visited_ttl`, a target there is declined (`declined`) for the rest
        // of it: a frontier at the map's edge or behind a gap flickers, gone as its cells are
        // seen from near, back with a large gain as the robot turns away (traced on a city map:
        // a robot drove back and forth along a 10 m street for 500 s, sent to it and away
        // again). Once is not enough: a thick wall's crumbs come back once and are worth a
        // second look (declining at the first vanish made maze runs longer). The goal itself is
        // kept: a frontier that recedes down a corridor as the robot nears it also leaves its
        // viewpoint.
        if fresh
            && let (Some(g), Some(pose)) = (&self.goal, self.current_pose())
            && vanished_in_view(g, pose.position(), &usable, self.cfg.objective.gain_range)
        {
            self.status.vanished_goals += 1;
            let (viewpoint, until) = (g.viewpoint, now + self.cfg.objective.visited_ttl);
            let tolerance = self.cfg.motion.goal_tolerance * SAME_TARGET_TOLERANCES;
            match self
                .vanished
                .iter_mut()
                .find(|v| dist(v.at, viewpoint) < tolerance)
            {
                Some(v) => {
                    v.times += 1;
                    v.until = until;
                }
                None => self.vanished.push(Vanished {
                    at: viewpoint,
                    times: 1,
                    until,
                }),
            }
        }

        if self.goal.is_none() {
            let mut usable = usable;
            // On an earlier cycle's targets a pick may be spent already: what the robot saw
            // since (arriving at a frontier clears its neighbours too) is checked on the map as
            // it is now, and a spent target is struck off.
            let pick = loop {
                let pick = match active {
                    ActiveMode::Coordinated => {
                        // Between assignments (none yet, or the last one reached, explored or
                        // given up; the next is a round away) the robot heads for what the
                        // round will most likely give it rather than stand: standing was 8–11 %
                        // of a robot's time in the maze. The next assignment replaces it. A
                        // round that left this robot out on purpose is obeyed: it waits.
                        let between = matches!(self.coord.assigned(), Assigned::Nothing);
                        between
                            .then(|| targets::choose_interim(&usable, &self.cfg))
                            .flatten()
                    }
                    ActiveMode::Nearest => targets::choose_nearest(&usable),
                    ActiveMode::Utility | ActiveMode::Fallback => {
                        let intents: Vec<[[f64; 2]; 2]> = self
                            .coord
                            .live_intents(now, self.cfg.intent_timeout)
                            .map(|i| [i.viewpoint, i.centroid])
                            .collect();
                        targets::choose_utility(&usable, &intents, &self.cfg)
                    }
                }
                .map(|s| (s.viewpoint, s.centroid));
                match pick {
                    Some((viewpoint, _))
                        if !fresh
                            && self
                                .planner
                                .information_gain_at(&self.map, viewpoint, &self.cfg)
                                < self.cfg.ig_floor =>
                    {
                        usable.retain(|u| u.viewpoint != viewpoint);
                    }
                    pick => break pick,
                }
            };
            if let Some((viewpoint, centroid)) = pick {
                self.set_goal(Goal {
                    viewpoint,
                    centroid,
                    assigned: None,
                    stalls: 0,
                });
            }
        }

        // (Re)plan the path to the goal on this cycle's cost field.
        let Some(goal) = self.goal.clone() else {
            self.follower = None;
            return;
        };
        let Some(plan) = self.plan.as_ref() else {
            return;
        };
        let path = targets::path_to(plan, goal.viewpoint, &self.cfg).or_else(|| {
            // Peers block the way (a corridor too narrow to pass): plan through them; the
            // yield rule and the safety envelope sort out the meeting. (With no peer near, the
            // path above was already planned without them.)
            plan.peer_trav
                .is_some()
                .then(|| targets::path_through_peers(plan, goal.viewpoint, &self.cfg))
                .flatten()
        });
        match path {
            Some(path) => {
                self.follower = Some(PathFollower::new(path));
                self.replan = false;
            }
            None if !fresh => {
                // Unreachable on an earlier cycle's field, which may predate the way there:
                // decide on a fresh cycle, at the next tick.
                self.last_plan = None;
            }
            None => {
                // Unreachable on our map: give up on it for a while.
                self.give_up(goal.viewpoint, now + self.cfg.motion.blocked_ttl);
                self.goal_done(now);
                self.replan = true;
            }
        }
    }

    /// The goal was reached, explored, or given up on.
    pub(super) fn goal_done(&mut self, now: f64) {
        let assigned = self.goal.as_ref().is_some_and(|g| g.assigned.is_some());
        self.drop_goal();
        if assigned {
            self.coord.clear_assigned();
        }
        if self.cfg.mode == DecisionMode::Coordinated {
            // Ask for the next target right away.
            self.bid_now = true;
        }
        let _ = now;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn target(viewpoint: [f64; 2], centroid: [f64; 2]) -> Scored {
        Scored {
            id: 0,
            centroid,
            viewpoint,
            size: 20,
            ig: 500.0,
            cost: 3.0,
            utility: 0.0,
        }
    }

    #[test]
    fn a_goal_vanishes_only_when_gone_from_the_targets_and_in_close_view() {
        let goal = Goal {
            viewpoint: [10.0, 0.0],
            centroid: [11.0, 0.0],
            assigned: None,
            stalls: 0,
        };
        let crept = target([11.5, 0.5], [12.0, 0.0]);
        let elsewhere = target([20.0, 0.0], [21.0, 0.0]);
        // Gain range 6 m: close view is 3 m.
        assert!(vanished_in_view(&goal, [8.0, 0.0], &[&elsewhere], 6.0));
        assert!(vanished_in_view(&goal, [8.0, 0.0], &[], 6.0));
        // Still there, its viewpoint or centroid crept by under 2 m: not vanished.
        assert!(!vanished_in_view(
            &goal,
            [8.0, 0.0],
            &[&elsewhere, &crept],
            6.0
        ));
        // Gone, but seen from 5 m: the robot has not had it in close view; not for it to say.
        assert!(!vanished_in_view(&goal, [5.0, 0.0], &[&elsewhere], 6.0));
    }
}
