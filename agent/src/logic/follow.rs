//! Path following by pure pursuit (Coulter, *Implementation of the Pure Pursuit
//! Path Tracking Algorithm*, CMU-RI-TR-92-01, 1992: a differential drive moving on arcs).
//!
//! The follower holds a smoothed path in world metres and, each control tick, steers towards the
//! point one lookahead distance further along the path than the robot's projection onto it. It
//! turns in place when the heading error is large, and slows down near the goal and where the
//! arc is too tight for the angular speed limit.
//! Progress along the path is monotonic (the projection never moves backwards) so a path that
//! doubles back is followed in order.

use super::{Pose2, VelocityCommand};
use crate::logic::config::MotionConfig;

/// The lookahead of [`PathFollower::tight_command`], as a fraction of
/// `MotionConfig::lookahead`: a point a quarter as far along the path.
pub const TIGHT_LOOKAHEAD: f64 = 0.25;

/// What the follower asks for this tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Follow {
    /// Drive with this command.
    Drive(VelocityCommand),
    /// The end of the path is within the goal tolerance.
    Reached,
}

/// Follows one path.
#[derive(Debug, Clone)]
pub struct PathFollower {
    path: Vec<[f64; 2]>,
    /// Index of the segment `path[seg] → path[seg + 1]` the robot was last projected onto.
    seg: usize,
}

pub use cairn_core::geom::wrap_angle;

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Projection parameter (clamped to the segment) and distance of `p` onto `a → b`.
fn project(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> (f64, f64) {
    let d = [b[0] - a[0], b[1] - a[1]];
    let len2 = d[0] * d[0] + d[1] * d[1];
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let q = [a[0] + t * d[0], a[1] + t * d[1]];
    (t, dist(p, q))
}

impl PathFollower {
    /// A follower for `path` (world metres, first point near the robot). An empty path is
    /// treated as already reached.
    pub fn new(path: Vec<[f64; 2]>) -> Self {
        Self { path, seg: 0 }
    }

    /// The path being followed.
    pub fn path(&self) -> &[[f64; 2]] {
        &self.path
    }

    /// The part of the path still ahead, starting with the segment the robot is on.
    pub fn remaining(&self) -> &[[f64; 2]] {
        &self.path[self.seg.min(self.path.len())..]
    }

    /// Length of the path still ahead of `p`, metres: from `p` to the end of the segment the
    /// robot was last projected onto, then along the path. It shrinks as the robot drives the
    /// path, also where the path winds away from its end (a maze's corridors), where the
    /// straight distance to the end grows.
    pub fn remaining_length(&self, p: [f64; 2]) -> f64 {
        let rest = self.remaining();
        match rest {
            [] => 0.0,
            [only] => dist(p, *only),
            [_, next, ..] => {
                let along: f64 = rest[1..].windows(2).map(|w| dist(w[0], w[1])).sum();
                dist(p, *next) + along
            }
        }
    }

    /// The end of the path, if any.
    pub fn goal(&self) -> Option<[f64; 2]> {
        self.path.last().copied()
    }

    /// Advances the projection and returns the lookahead point.
    fn lookahead_point(&mut self, p: [f64; 2], lookahead: f64) -> [f64; 2] {
        let n = self.path.len();
        if n == 1 {
            return self.path[0];
        }
        // Only look a few segments ahead for the projection so a path passing near itself
        // later does not make the robot skip a loop.
        let mut best = (self.seg, 0.0, f64::INFINITY);
        // Path length from the best projection so far to the start of the segment examined.
        let mut ahead = 0.0;
        for i in self.seg..n - 1 {
            if ahead > 2.0 * lookahead + best.2 {
                break;
            }
            let (t, d) = project(p, self.path[i], self.path[i + 1]);
            let len = dist(self.path[i], self.path[i + 1]);
            if d < best.2 - 1e-9 {
                best = (i, t, d);
                ahead = (1.0 - t) * len;
            } else {
                ahead += len;
            }
        }
        self.seg = best.0;
        // Walk `lookahead` metres from the projection.
        let a = self.path[best.0];
        let b = self.path[best.0 + 1];
        let mut from = [a[0] + best.1 * (b[0] - a[0]), a[1] + best.1 * (b[1] - a[1])];
        let mut left = lookahead;
        for i in best.0..n - 1 {
            let to = self.path[i + 1];
            let l = dist(from, to);
            if l >= left {
                let f = left / l;
                return [
                    from[0] + f * (to[0] - from[0]),
                    from[1] + f * (to[1] - from[1]),
                ];
            }
            left -= l;
            from = to;
        }
        self.path[n - 1]
    }

    /// [`PathFollower::command`] for a point [`TIGHT_LOOKAHEAD`] as far along the path: the
    /// retry where the safety envelope stops the full pursuit arc (it cuts a corner by up to
    /// its lookahead), so the robot turns onto the path itself, whose cells keep the planner's
    /// clearance, instead of standing before the corner.
    pub fn tight_command(&mut self, pose: Pose2, cfg: &MotionConfig) -> Follow {
        let tight = MotionConfig {
            lookahead: TIGHT_LOOKAHEAD * cfg.lookahead,
            ..cfg.clone()
        };
        self.command(pose, &tight)
    }

    /// The command for this tick from the current pose.
    pub fn command(&mut self, pose: Pose2, cfg: &MotionConfig) -> Follow {
        let Some(goal) = self.goal() else {
            return Follow::Reached;
        };
        let p = [pose.x, pose.y];
        let to_goal = dist(p, goal);
        if to_goal <= cfg.goal_tolerance {
            return Follow::Reached;
        }
        let target = self.lookahead_point(p, cfg.lookahead);
        let dx = target[0] - p[0];
        let dy = target[1] - p[1];
        let ld = dx.hypot(dy);
        if ld < 1e-9 {
            return Follow::Reached;
        }
        let err = wrap_angle(dy.atan2(dx) - pose.yaw);
        if err.abs() > cfg.rotate_in_place {
            let w = (cfg.heading_gain * err).clamp(-cfg.max_w, cfg.max_w);
            return Follow::Drive(VelocityCommand { v: 0.0, w });
        }
        // Pure pursuit: an arc through the lookahead point at full speed, slower only near the
        // goal (to stop there without overshoot) and where the arc is too tight for `max_w`.
        // (Slowing with the heading error as well, down to 30 % at `rotate_in_place`, made every
        // strategy explore 8-20 % slower, with no collision fewer: t99 of 4 robots, 30 seeds of
        // the maze, 20 of the office, 10 of the house.)
        let curvature = 2.0 * err.sin() / ld;
        let approach = (to_goal / (2.0 * cfg.lookahead)).clamp(0.2, 1.0);
        let mut v = cfg.max_v * approach;
        let mut w = v * curvature;
        if w.abs() > cfg.max_w {
            // Keep the curvature, lower the speed.
            let s = cfg.max_w / w.abs();
            v *= s;
            w *= s;
        }
        Follow::Drive(VelocityCommand { v, w })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn integrate(pose: &mut Pose2, c: VelocityCommand, dt: f64) {
        pose.x += c.v * pose.yaw.cos() * dt;
        pose.y += c.v * pose.yaw.sin() * dt;
        pose.yaw = wrap_angle(pose.yaw + c.w * dt);
    }

    #[test]
    fn the_length_left_shrinks_along_a_path_that_leads_away_from_its_end() {
        // Up 4 m, across 1 m, down 4 m: the end is 1 m from the start.
        let path = vec![[0.0, 0.0], [0.0, 4.0], [1.0, 4.0], [1.0, 0.0]];
        let mut f = PathFollower::new(path);
        let cfg = MotionConfig::default();
        let mut last = f.remaining_length([0.0, 0.0]);
        assert!((last - 9.0).abs() < 1e-9, "{last}");
        let mut pose = Pose2::new(0.0, 0.0, std::f64::consts::FRAC_PI_2);
        for _ in 0..60 {
            if let Follow::Drive(c) = f.command(pose, &cfg) {
                integrate(&mut pose, c, 0.1);
            }
            let left = f.remaining_length(pose.position());
            assert!(left <= last + 0.05, "{left} after {last} at {pose:?}");
            last = left;
        }
        // 6 s at up to 0.5 m/s: still on the way up, farther from the end than at the start.
        assert!(pose.y > 1.5, "{pose:?}");
        assert!(last < 9.0 - 1.5, "{last}");
        assert!(dist(pose.position(), [1.0, 0.0]) > 1.0);
        assert_eq!(PathFollower::new(vec![]).remaining_length([3.0, 4.0]), 0.0);
        assert_eq!(
            PathFollower::new(vec![[0.0, 0.0]]).remaining_length([3.0, 4.0]),
            5.0
        );
    }

    fn run(path: Vec<[f64; 2]>, mut pose: Pose2, ticks: usize) -> (Pose2, bool, f64) {
        let cfg = MotionConfig::default();
        let mut f = PathFollower::new(path.clone());
        let mut max_dev: f64 = 0.0;
        for _ in 0..ticks {
            match f.command(pose, &cfg) {
                Follow::Reached => return (pose, true, max_dev),
                Follow::Drive(c) => {
                    assert!(c.v.abs() <= cfg.max_v + 1e-9 && c.w.abs() <= cfg.max_w + 1e-9);
                    integrate(&mut pose, c, 0.1);
                }
            }
            let d = path
                .windows(2)
                .map(|s| project([pose.x, pose.y], s[0], s[1]).1)
                .fold(f64::INFINITY, f64::min);
            max_dev = max_dev.max(d);
        }
        (pose, false, max_dev)
    }

    #[test]
    fn follows_an_l_shaped_path_to_its_end() {
        let path = vec![[0.0, 0.0], [3.0, 0.0], [3.0, 3.0]];
        let (pose, reached, dev) = run(path, Pose2::new(0.0, 0.0, 0.0), 500);
        assert!(reached, "did not reach, ended at {pose:?}");
        assert!(dist([pose.x, pose.y], [3.0, 3.0]) <= 0.25 + 1e-9);
        assert!(dev < 0.3, "deviated {dev} m from the path");
    }

    #[test]
    fn turns_in_place_when_facing_away() {
        let cfg = MotionConfig::default();
        let mut f = PathFollower::new(vec![[0.0, 0.0], [-2.0, 0.0]]);
        match f.command(Pose2::new(0.0, 0.0, 0.0), &cfg) {
            Follow::Drive(c) => {
                assert_eq!(c.v, 0.0);
                assert!(c.w.abs() > 0.0);
            }
            Follow::Reached => panic!("not reached yet"),
        }
    }
}
