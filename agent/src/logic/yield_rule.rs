//! The yield rule between robots meeting on the way (see [`Agent::yield_command`]): apart
//! from the motion code because it decides who gives way, not how to drive.

use super::agent::Agent;
use super::{Pose2, VelocityCommand};

/// A peer nearer than this, metres, is on top of the robot: it gives no bearing and is skipped.
const COINCIDENT: f64 = 1e-9;

/// A peer approaching at this speed or slower, m/s, is not taken as coming towards the robot.
const MIN_CLOSING_SPEED: f64 = 0.02;

/// A peer is very close (the yielding robot backs off) within two robot radii, the safety
/// margin and this gap, metres.
const CLOSE_GAP: f64 = 0.3;

/// A peer is ahead when the cosine of its bearing off the heading exceeds this (within about
/// 73° either side).
const AHEAD_COS: f64 = 0.3;

impl Agent {
    /// The yield rule: a robot gives way to a lower-id robot that is within `yield_distance`
    /// and coming towards it. While driving it yields to such a robot ahead of it: it stops,
    /// and backs off when very close. Standing still (no path), it backs away from one that
    /// comes very close. The lower id keeps going, planning around the yielding robot (nearby
    /// peers are obstacles in its planning grid) or, in a corridor too narrow to pass, pushing it
    /// back out slowly — the yielding robot keeps backing off while it is approached. Without
    /// this rule two robots meeting head-on would both stop in front of each other for good.
    pub(super) fn yield_command(
        &self,
        now: f64,
        pose: Pose2,
        driving: bool,
    ) -> Option<VelocityCommand> {
        let a = &self.cfg.avoid;
        for p in self.peers.range(..self.id).map(|(_, p)| p) {
            if now - p.stamp > a.peer_timeout {
                continue;
            }
            let rel = [p.pos[0] - pose.x, p.pos[1] - pose.y];
            let d = rel[0].hypot(rel[1]);
            if d >= a.yield_distance || d < COINCIDENT {
                continue;
            }
            let along = (rel[0] * pose.yaw.cos() + rel[1] * pose.yaw.sin()) / d;
            // The peer's speed towards us.
            let closing = -(p.vel[0] * rel[0] + p.vel[1] * rel[1]) / d;
            if closing <= MIN_CLOSING_SPEED {
                continue;
            }
            let close = d < 2.0 * self.cfg.robot_radius + a.safety_margin + CLOSE_GAP;
            let away = if along > 0.0 { -1.0 } else { 1.0 };
            if driving && along > AHEAD_COS {
                let v = if close { -a.back_off_speed } else { 0.0 };
                return Some(VelocityCommand { v, w: 0.0 });
            }
            if !driving && close {
                return Some(VelocityCommand {
                    v: away * a.back_off_speed,
                    w: 0.0,
                });
            }
        }
        None
    }
}
