//! The safety envelope: a dynamic-window style check of the commanded arc.
//!
//! Each tick the commanded `(v, ω)` is rolled out as an arc over a short horizon and the disc
//! footprint's clearance to three kinds of obstacles is measured along it: the points of the
//! latest laser scan (in world coordinates), occupied cells of the agent's merged map near the
//! robot, and peers' last known positions (discs). An arc is acceptable when, at every step,
//! the clearance stays above `robot_radius + safety_margin` *or* does not shrink below what the
//! robot already has now — the second clause lets a robot that is already too close move away.
//! A rejected arc is retried at half and a quarter of the speed, and finally replaced by turning
//! in place, which a disc footprint can always do safely. So the agent never commands motion
//! into a wall or a robot it has seen.

use super::{Pose2, VelocityCommand};
use cairn_core::{Cell, Grid};

/// What the envelope measures clearance against.
#[derive(Debug, Clone, Copy)]
pub struct Obstacles<'a> {
    /// Scan end points of the latest scan, world metres.
    pub points: &'a [[f64; 2]],
    /// The agent's ternary map; occupied cells are obstacles.
    pub map: Option<&'a Grid<Cell>>,
    /// Peers' positions, world metres.
    pub peers: &'a [[f64; 2]],
    /// Radius of a peer's footprint, metres.
    pub peer_radius: f64,
}

/// Footprint and rollout settings.
#[derive(Debug, Clone, Copy)]
pub struct Envelope {
    /// Robot footprint radius, metres.
    pub radius: f64,
    /// Clearance to keep beyond the footprint, metres.
    pub margin: f64,
    /// Rollout horizon, seconds.
    pub horizon: f64,
    /// Rollout step, seconds.
    pub step: f64,
}

/// How a command was changed by the envelope.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// The commanded arc is clear.
    Clear,
    /// The speed was reduced to keep clear.
    Slowed,
    /// Forward motion was stopped; only rotation remains.
    Stopped,
}

/// Unicycle motion over `t` seconds from `p` (exact arc).
pub fn roll(p: Pose2, c: VelocityCommand, t: f64) -> Pose2 {
    if c.w.abs() < 1e-9 {
        Pose2::new(
            p.x + c.v * t * p.yaw.cos(),
            p.y + c.v * t * p.yaw.sin(),
            p.yaw,
        )
    } else {
        let r = c.v / c.w;
        let yaw = p.yaw + c.w * t;
        Pose2::new(
            p.x + r * (yaw.sin() - p.yaw.sin()),
            p.y - r * (yaw.cos() - p.yaw.cos()),
            super::follow::wrap_angle(yaw),
        )
    }
}

/// Distance from the footprint centre at `(x, y)` to the nearest obstacle surface (a scan
/// point, the nearest point of an occupied cell, or a peer's disc), looked up to `reach` metres.
/// Returns `reach` when nothing is nearer.
pub fn clearance(x: f64, y: f64, obs: &Obstacles<'_>, reach: f64) -> f64 {
    let mut best = reach;
    for p in obs.points {
        if let Some(d) = nearer(p[0] - x, p[1] - y, best) {
            best = d;
        }
    }
    for p in obs.peers {
        let d = (p[0] - x).hypot(p[1] - y) - obs.peer_radius;
        if d < best {
            best = d.max(0.0);
        }
    }
    if let Some(map) = obs.map {
        let g = map.geometry();
        let res = g.resolution;
        let (cx, cy) = g.world_to_cell(x, y);
        let k = (reach / res).ceil() as i64 + 1;
        for j in cy - k..=cy + k {
            for i in cx - k..=cx + k {
                if map.get(i, j) != Some(&Cell::Occupied) {
                    continue;
                }
                // Distance to the cell's square, not its centre.
                let x0 = g.origin[0] + i as f64 * res;
                let y0 = g.origin[1] + j as f64 * res;
                let dx = (x0 - x).max(0.0).max(x - (x0 + res));
                let dy = (y0 - y).max(0.0).max(y - (y0 + res));
                if let Some(d) = nearer(dx, dy, best) {
                    best = d;
                }
            }
        }
    }
    best
}

/// `hypot(dx, dy)` if it is below `than`. The square is compared first, with a margin far
/// wider than its rounding error and hypot's, so the result is exactly what comparing the
/// hypot would give; only candidates near or below `than` pay for the hypot.
#[inline]
pub(crate) fn nearer(dx: f64, dy: f64, than: f64) -> Option<f64> {
    if dx * dx + dy * dy > than * than * (1.0 + 1e-9) {
        return None;
    }
    let d = dx.hypot(dy);
    (d < than).then_some(d)
}

/// Whether the arc of `c` from `pose` keeps clear (see the module docs for the rule).
pub fn arc_is_clear(pose: Pose2, c: VelocityCommand, env: &Envelope, obs: &Obstacles<'_>) -> bool {
    let need = env.radius + env.margin;
    let reach = need + 0.5;
    let now = clearance(pose.x, pose.y, obs, reach);
    let steps = (env.horizon / env.step).ceil().max(1.0) as usize;
    for k in 1..=steps {
        let t = (k as f64 * env.step).min(env.horizon);
        let p = roll(pose, c, t);
        let d = clearance(p.x, p.y, obs, reach);
        if d < need && d < now - 1e-9 {
            return false;
        }
    }
    true
}

/// The closest-to-`desired` command that keeps clear, and what was done to it.
pub fn safe_command(
    pose: Pose2,
    desired: VelocityCommand,
    env: &Envelope,
    obs: &Obstacles<'_>,
) -> (VelocityCommand, Verdict) {
    if desired.v == 0.0 || arc_is_clear(pose, desired, env, obs) {
        return (desired, Verdict::Clear);
    }
    for f in [0.5, 0.25] {
        let c = VelocityCommand {
            v: desired.v * f,
            w: desired.w,
        };
        if arc_is_clear(pose, c, env, obs) {
            return (c, Verdict::Slowed);
        }
    }
    // A disc turning in place sweeps no new area; keep turning so the robot can face away.
    (
        VelocityCommand {
            v: 0.0,
            w: desired.w,
        },
        Verdict::Stopped,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use cairn_core::GridGeometry;

    fn env() -> Envelope {
        Envelope {
            radius: 0.2,
            margin: 0.05,
            horizon: 1.0,
            step: 0.1,
        }
    }

    #[test]
    fn arc_roll_matches_straight_and_circle() {
        let p = roll(
            Pose2::new(0.0, 0.0, 0.0),
            VelocityCommand { v: 1.0, w: 0.0 },
            2.0,
        );
        assert!((p.x - 2.0).abs() < 1e-12 && p.y.abs() < 1e-12);
        // Quarter circle of radius 1.
        let q = roll(
            Pose2::new(0.0, 0.0, 0.0),
            VelocityCommand { v: 1.0, w: 1.0 },
            std::f64::consts::FRAC_PI_2,
        );
        assert!((q.x - 1.0).abs() < 1e-9 && (q.y - 1.0).abs() < 1e-9);
    }

    #[test]
    fn stops_before_a_scan_point_but_may_back_away() {
        let pts = [[0.3, 0.0]];
        let obs = Obstacles {
            points: &pts,
            map: None,
            peers: &[],
            peer_radius: 0.0,
        };
        let pose = Pose2::new(0.0, 0.0, 0.0);
        let (c, v) = safe_command(pose, VelocityCommand { v: 0.5, w: 0.0 }, &env(), &obs);
        assert_eq!(v, Verdict::Stopped);
        assert_eq!(c.v, 0.0);
        // Reversing increases clearance, so it is allowed.
        let (c, v) = safe_command(pose, VelocityCommand { v: -0.1, w: 0.0 }, &env(), &obs);
        assert_eq!((c.v, v), (-0.1, Verdict::Clear));
        // Far from everything, nothing changes.
        let far = Pose2::new(-5.0, 0.0, 0.0);
        let (c, v) = safe_command(far, VelocityCommand { v: 0.5, w: 0.1 }, &env(), &obs);
        assert_eq!((c.v, v), (0.5, Verdict::Clear));
    }

    #[test]
    fn occupied_cells_block_like_points() {
        let g = GridGeometry::new(20, 20, 0.1, [-1.0, -1.0]);
        let mut map = Grid::filled(g, Cell::Free);
        for y in 0..20 {
            *map.get_mut(14, y).expect("inside") = Cell::Occupied; // wall at x in [0.4, 0.5)
        }
        let obs = Obstacles {
            points: &[],
            map: Some(&map),
            peers: &[],
            peer_radius: 0.0,
        };
        let pose = Pose2::new(0.0, 0.0, 0.0);
        let (c, _) = safe_command(pose, VelocityCommand { v: 0.5, w: 0.0 }, &env(), &obs);
        // Whatever speed is allowed, a full horizon of it must keep the footprint off the wall.
        let end = roll(pose, c, 1.0);
        assert!(end.x + 0.2 < 0.4 + 1e-9, "would end at {end:?}");
        assert!((clearance(0.0, 0.0, &obs, 1.0) - 0.4).abs() < 1e-9);
    }
}
