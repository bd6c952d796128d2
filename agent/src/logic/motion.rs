//! The command for this tick: pure pursuit along the path, the yield rule, and the safety
//! envelope, with its retry on a shorter lookahead where the pursuit arc would graze a corner.

use super::agent::{Agent, dist};
use super::avoid::{self, Envelope, Obstacles, Verdict};
use super::follow::Follow;
use super::{ActiveMode, Phase, Pose2, VelocityCommand};

impl Agent {
    /// [`Agent::envelope_check`], counting an intervention in the status.
    fn envelope(
        &mut self,
        now: f64,
        pose: Pose2,
        desired: VelocityCommand,
    ) -> (VelocityCommand, Verdict) {
        let (cmd, verdict) = self.envelope_check(now, pose, desired);
        if verdict != Verdict::Clear {
            self.status.envelope_interventions += 1;
        }
        (cmd, verdict)
    }

    /// [`avoid::safe_command`] against the scan, the map and fresh peers, not counted.
    fn envelope_check(
        &self,
        now: f64,
        pose: Pose2,
        desired: VelocityCommand,
    ) -> (VelocityCommand, Verdict) {
        let mut peers = self.fresh_peers(now);
        peers.retain(|p| dist(*p, pose.position()) < self.cfg.avoid.peer_plan_radius);
        let env = Envelope {
            radius: self.cfg.robot_radius,
            margin: self.cfg.avoid.safety_margin,
            horizon: self.cfg.avoid.horizon,
            step: self.cfg.avoid.check_step,
        };
        let obs = Obstacles {
            points: &self.scan_points,
            map: self.map.cells(),
            peers: &peers,
            peer_radius: self.cfg.avoid.peer_radius,
        };
        avoid::safe_command(pose, desired, &env, &obs)
    }

    /// The command and phase for this tick: pure pursuit along the path, unless the yield
    /// rule gives way; either passes the safety envelope.
    pub(super) fn motion(
        &mut self,
        now: f64,
        pose: Pose2,
        active: ActiveMode,
    ) -> (VelocityCommand, Phase) {
        let idle_phase = |s: &Self| {
            if active != ActiveMode::Coordinated && s.status.targets == 0 && s.plan.is_some() {
                Phase::Done
            } else {
                Phase::Waiting
            }
        };
        let followed = self.follower.as_mut().map(|f| {
            (
                f.command(pose, &self.cfg.motion),
                f.goal().unwrap_or(pose.position()),
            )
        });
        let (desired, goal) = match followed {
            Some((Follow::Drive(c), goal)) => (c, goal),
            Some((Follow::Reached, _)) => {
                // Whatever can be seen from the viewpoint has been seen on arrival: a target still
                // worth visiting from here (an unobservable frontier: cells behind a gap the laser
                // cannot resolve) would only bring the robot straight back, so it is declined for
                // `visited_ttl`.
                if let Some(g) = &self.goal {
                    self.give_up(g.viewpoint, now + self.cfg.objective.visited_ttl);
                }
                self.goal_done(now);
                return (VelocityCommand::default(), idle_phase(self));
            }
            None => {
                // Idle: only get out of the way of a lower-id robot coming through.
                let phase = idle_phase(self);
                return match self.yield_command(now, pose, false) {
                    Some(c) => (self.envelope(now, pose, c).0, Phase::Yielding),
                    None => (VelocityCommand::default(), phase),
                };
            }
        };
        if let Some(c) = self.yield_command(now, pose, true) {
            // Yielding is not a stall: the watchdog restarts when the yield ends.
            self.progress = None;
            return (self.envelope(now, pose, c).0, Phase::Yielding);
        }
        let (mut cmd, verdict) = self.envelope(now, pose, desired);
        if verdict == Verdict::Stopped {
            // Pure pursuit cuts a corner by up to its lookahead. Where that arc would graze the
            // corner, steer for a point a quarter as far along the path instead: the robot
            // turns to follow the path itself (whose cells keep the planner's clearance)
            // rather than standing before the corner until the stall watchdog fires.
            let motion = &self.cfg.motion;
            let closer = self
                .follower
                .as_mut()
                .map(|f| f.tight_command(pose, motion));
            if let Some(Follow::Drive(c)) = closer {
                let (c, v) = self.envelope_check(now, pose, c);
                if v != Verdict::Stopped {
                    cmd = c;
                }
            }
        }
        self.check_stall(now, pose, goal);
        (cmd, Phase::Driving)
    }
}
