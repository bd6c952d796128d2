//! Watching the path being followed: replanning when it runs into an obstacle, and the stall
//! watchdog that marks a stretch blocked or gives the goal up when progress along it stops.

use super::Pose2;
use super::agent::{Agent, dist};
use super::avoid::{self, Obstacles};

/// The path counts as blocked where its clearance falls below this fraction of the robot
/// radius.
const BLOCKED_CLEARANCE: f64 = 0.9;

/// How much of the path ahead, metres, is checked for obstacles.
const PATH_CHECK_LENGTH: f64 = 3.0;

/// Stalls on one goal after which it is given up.
const MAX_STALLS: u32 = 3;

/// Where along each remaining path segment (fractions of its length) blocked marks may go.
const MARK_SAMPLES: [f64; 3] = [0.0, 0.5, 1.0];

/// Blocked marks go on the path from just beyond the robot's diameter out to this much
/// further, metres.
const MARK_SPAN: f64 = 0.6;

/// A region temporarily kept out of planning (a stall).
#[derive(Debug, Clone, Copy)]
pub(super) struct Mark {
    pub(super) at: [f64; 2],
    pub(super) until: f64,
}

/// The shortest path length left to the goal so far (metres), and since when (seconds).
#[derive(Debug, Clone, Copy)]
pub(super) struct Progress {
    best: f64,
    since: f64,
}

impl Agent {
    /// Whether the path ahead now runs through an obstacle (a newly seen wall or a peer).
    pub(super) fn path_blocked(&self) -> bool {
        let Some(f) = &self.follower else {
            return false;
        };
        let Some(cells) = self.map.cells() else {
            return false;
        };
        let peers = self.fresh_peers(self.clock);
        let obs = Obstacles {
            points: &[],
            map: Some(cells),
            peers: &peers,
            peer_radius: self.cfg.avoid.peer_radius,
        };
        let r = self.cfg.robot_radius;
        let step = cells.resolution();
        let mut walked = 0.0;
        for w in f.remaining().windows(2) {
            let l = dist(w[0], w[1]);
            let n = (l / step).ceil().max(1.0) as usize;
            for k in 0..=n {
                let t = k as f64 / n as f64;
                let p = [
                    w[0][0] + t * (w[1][0] - w[0][0]),
                    w[0][1] + t * (w[1][1] - w[0][1]),
                ];
                if avoid::clearance(p[0], p[1], &obs, r) < r * BLOCKED_CLEARANCE {
                    return true;
                }
            }
            walked += l;
            // Only the stretch the robot will drive before the next planning cycle matters.
            if walked > PATH_CHECK_LENGTH {
                break;
            }
        }
        false
    }

    /// Progress watchdog: if the path left to the goal has not shrunk by `stall_distance` in
    /// `stall_time`, the path ahead is marked blocked for `blocked_ttl` and the agent replans;
    /// after [`MAX_STALLS`] stalls on one goal it gives the goal up.
    ///
    /// Progress is measured along the path, not as the straight distance to the goal: in a
    /// maze the way to a goal behind a wall first leads away from it, and the straight
    /// distance made the watchdog fire on robots driving at full speed, whose blocked marks
    /// then cut the only corridor there was (traced: the goal unreachable, given up, assigned
    /// again, given up again, the robot standing for the marks' 10 s).
    pub(super) fn check_stall(&mut self, now: f64, pose: Pose2, goal: [f64; 2]) {
        let Some(d) = self
            .follower
            .as_ref()
            .map(|f| f.remaining_length(pose.position()))
        else {
            return; // nothing being followed, nothing to stall on
        };
        let m = &self.cfg.motion;
        let p = self.progress.get_or_insert(Progress {
            best: d,
            since: now,
        });
        if d < p.best - m.stall_distance {
            *p = Progress {
                best: d,
                since: now,
            };
            return;
        }
        if now - p.since <= m.stall_time {
            return;
        }
        self.status.stalls += 1;
        self.progress = None;
        let stalls = self.goal.as_ref().map_or(0, |g| g.stalls) + 1;
        if stalls >= MAX_STALLS {
            self.give_up(goal, now + m.blocked_ttl);
            self.goal_done(now);
            return;
        }
        if let Some(g) = self.goal.as_mut() {
            g.stalls = stalls;
        }
        // Mark the stretch of path just ahead (not the robot's own spot, which must stay
        // plannable) as blocked.
        if let Some(f) = &self.follower {
            let r = self.cfg.robot_radius;
            for w in f.remaining().windows(2) {
                for t in MARK_SAMPLES {
                    let q = [
                        w[0][0] + t * (w[1][0] - w[0][0]),
                        w[0][1] + t * (w[1][1] - w[0][1]),
                    ];
                    let dq = dist(q, pose.position());
                    if dq > 2.0 * r && dq < 2.0 * r + MARK_SPAN {
                        self.blocked.push(Mark {
                            at: q,
                            until: now + m.blocked_ttl,
                        });
                    }
                }
            }
        }
        self.follower = None;
        self.replan = true;
    }
}
