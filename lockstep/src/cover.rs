//! Driving a fleet along coverage plans in the simulated world, with the agents' own pure
//! pursuit follower ([`cairn_agent::logic::follow::PathFollower`]) and safety envelope
//! ([`cairn_agent::logic::avoid::safe_command`]), on the world's virtual clock.
//!
//! What is simplified against a full agent: each robot knows its true pose (no localisation
//! noise), and the envelope checks the known map's occupied cells and the other robots' true
//! positions, not laser points (coverage runs on a known map, and casting a scan every tick
//! would add time, not obstacles). Everything else is the world's: acceleration limits,
//! sub-stepped arcs, contact stops and collision counts.
//!
//! A plan is fed to the follower in *legs*: the follower reports a path reached as soon as the
//! robot is within its goal tolerance of the path's end, so a leg ends where no earlier part of
//! the leg passes within twice that tolerance of its end (a lane pair's U-turn would otherwise
//! end the leg at its start). A robot that makes no progress for [`STALL_S`] seconds (two
//! robots blocking each other) gives up its current leg and goes on with the next; the count is
//! reported. A robot the envelope stops gives way by backing off slowly (the agents'
//! `back_off_speed`) when a lower-id robot is near or after a second of standing still.

use cairn_agent::logic::avoid::{Envelope, Obstacles, Verdict, safe_command};
use cairn_agent::logic::follow::{Follow, PathFollower};
use cairn_agent::logic::{AvoidConfig, MotionConfig};
use cairn_core::geom::{Pose2, VelocityCommand};
use cairn_core::{Cell, Grid};
use serde::Serialize;

use crate::world::{World, WorldError};

/// A robot that has not moved 5 cm for this long gives up its leg, seconds.
pub const STALL_S: f64 = 20.0;

/// Driving settings.
#[derive(Debug, Clone, PartialEq)]
pub struct DriveConfig {
    /// The follower's settings (the agents' defaults).
    pub motion: MotionConfig,
    /// The envelope's settings (the agents' defaults).
    pub avoid: AvoidConfig,
    /// Footprint radius the envelope keeps clear, metres.
    pub robot_radius: f64,
    /// Control period, seconds (the agents' 10 Hz).
    pub dt: f64,
    /// The run ends here even if robots are still driving, seconds.
    pub max_time: f64,
}

impl Default for DriveConfig {
    fn default() -> Self {
        Self {
            motion: MotionConfig::default(),
            avoid: AvoidConfig::default(),
            robot_radius: crate::world::VehicleConfig::default().radius,
            dt: 0.1,
            max_time: 3600.0,
        }
    }
}

/// What a drive produced.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Driven {
    /// Per robot, its true positions, one every ≥ 2 cm moved, world metres.
    pub paths: Vec<Vec<[f64; 2]>>,
    /// Per robot, when it finished its plan, seconds (`None`: not within `max_time`).
    pub finish_s: Vec<Option<f64>>,
    /// Per robot, legs given up after a stall.
    pub skipped_legs: Vec<usize>,
    /// Per robot, ticks the envelope changed the follower's command.
    pub envelope_interventions: Vec<u64>,
    /// Per robot, contacts with walls or robots (the world's count).
    pub collisions: Vec<u64>,
    /// Simulated time at the end, seconds.
    pub sim_s: f64,
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

fn seg_dist(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    dist(p, [a[0] + t * dx, a[1] + t * dy])
}

/// Cuts a plan into legs (each includes its first point, the previous leg's last).
pub fn legs(plan: &[[f64; 2]], tolerance: f64) -> Vec<Vec<[f64; 2]>> {
    let mut out = Vec::new();
    let mut a = 0;
    while a + 1 < plan.len() {
        let mut j = a + 1;
        while j + 1 < plan.len() && j - a < 64 {
            let end = plan[j + 1];
            // Every segment of the leg but the last must stay clear of the new end.
            let clear = (a..j).all(|k| seg_dist(end, plan[k], plan[k + 1]) > 2.0 * tolerance);
            if !clear {
                break;
            }
            j += 1;
        }
        out.push(plan[a..=j].to_vec());
        a = j;
    }
    out
}

struct Robot {
    legs: Vec<Vec<[f64; 2]>>,
    leg: usize,
    follower: Option<PathFollower>,
    path: Vec<[f64; 2]>,
    finish: Option<f64>,
    skipped: usize,
    interventions: u64,
    progress_at: (f64, [f64; 2]),
    /// Consecutive ticks the envelope stopped the robot.
    stopped_ticks: u64,
}

/// Drives every robot of `world` along its plan (`plans[i]` for robot `i`, world metres) on
/// `map` (the world's map, for the envelope) until all are done or `max_time`.
pub fn drive(
    world: &mut World,
    map: &Grid<Cell>,
    plans: &[Vec<[f64; 2]>],
    cfg: &DriveConfig,
) -> Result<Driven, WorldError> {
    let n = world.robot_count();
    if plans.len() != n {
        return Err(WorldError::CommandCount {
            expected: n,
            got: plans.len(),
        });
    }
    let env = Envelope {
        radius: cfg.robot_radius,
        margin: cfg.avoid.safety_margin,
        horizon: cfg.avoid.horizon,
        step: cfg.avoid.check_step,
    };
    // The world stops bodies at unknown cells too; the envelope sees only occupied ones.
    let walls = map.map(|c| match c {
        Cell::Free => Cell::Free,
        _ => Cell::Occupied,
    });
    let mut robots: Vec<Robot> = Vec::with_capacity(n);
    for (i, plan) in plans.iter().enumerate() {
        let p = world.true_pose(i)?.position();
        let legs = legs(plan, cfg.motion.goal_tolerance);
        robots.push(Robot {
            finish: legs.is_empty().then_some(0.0),
            follower: legs.first().map(|l| PathFollower::new(l.clone())),
            legs,
            leg: 0,
            path: vec![p],
            skipped: 0,
            interventions: 0,
            progress_at: (0.0, p),
            stopped_ticks: 0,
        });
    }
    while world.time() < cfg.max_time && robots.iter().any(|r| r.finish.is_none()) {
        let now = world.time();
        let poses: Vec<Pose2> = (0..n)
            .map(|i| world.true_pose(i))
            .collect::<Result<_, _>>()?;
        let mut cmds = vec![VelocityCommand::STOP; n];
        for (i, r) in robots.iter_mut().enumerate() {
            if r.finish.is_some() {
                continue;
            }
            let pose = poses[i];
            if dist(pose.position(), r.progress_at.1) > 0.05 {
                r.progress_at = (now, pose.position());
            } else if now - r.progress_at.0 > STALL_S {
                r.skipped += 1;
                r.progress_at = (now, pose.position());
                r.follower = None;
            }
            let desired = loop {
                let Some(f) = r.follower.as_mut() else {
                    r.leg += 1;
                    match r.legs.get(r.leg) {
                        Some(l) => {
                            r.follower = Some(PathFollower::new(l.clone()));
                            continue;
                        }
                        None => break None,
                    }
                };
                match f.command(pose, &cfg.motion) {
                    Follow::Drive(c) => break Some(c),
                    Follow::Reached => r.follower = None,
                }
            };
            let Some(desired) = desired else {
                r.finish = Some(now);
                continue;
            };
            let peers: Vec<[f64; 2]> = (0..n)
                .filter(|&j| j != i)
                .map(|j| poses[j].position())
                .filter(|p| dist(*p, pose.position()) < cfg.avoid.peer_plan_radius)
                .collect();
            let obs = Obstacles {
                points: &[],
                map: Some(&walls),
                peers: &peers,
                peer_radius: cfg.avoid.peer_radius,
            };
            let (mut cmd, verdict) = safe_command(pose, desired, &env, &obs);
            if verdict == Verdict::Stopped {
                // As the agent's motion does: where the pursuit arc would graze a corner, steer
                // for a point a quarter as far along the path, so the robot turns onto the path
                // itself (which keeps the planner's clearance) instead of standing still.
                if let Some(Follow::Drive(c)) = r
                    .follower
                    .as_mut()
                    .map(|f| f.tight_command(pose, &cfg.motion))
                {
                    let (c, v) = safe_command(pose, c, &env, &obs);
                    if v != Verdict::Stopped {
                        cmd = c;
                    }
                }
            }
            if cmd.v == 0.0 && verdict == Verdict::Stopped {
                // Two robots head on stop each other for good. The higher id gives way, as the
                // agents' yield rule has it: it backs off at the agents' back-off speed while a
                // lower-id robot is near, if backing is clear.
                let near_lower = (0..i).any(|j| {
                    dist(poses[j].position(), pose.position())
                        < 2.0 * (cfg.robot_radius + cfg.avoid.safety_margin) + 0.5
                });
                // A robot stopped beside a wall with its heading on the path (pure pursuit asks
                // for no turn, the envelope for no advance) backs off too, after a second.
                r.stopped_ticks += 1;
                if near_lower || r.stopped_ticks as f64 * cfg.dt >= 1.0 {
                    let back = VelocityCommand {
                        v: -cfg.avoid.back_off_speed,
                        w: 0.0,
                    };
                    let (c, v) = safe_command(pose, back, &env, &obs);
                    if v == Verdict::Clear {
                        cmd = c;
                    }
                }
            }
            if verdict != Verdict::Stopped {
                r.stopped_ticks = 0;
            }
            if verdict != Verdict::Clear {
                r.interventions += 1;
            }
            cmds[i] = cmd;
        }
        world.step(cfg.dt, &cmds)?;
        for (i, r) in robots.iter_mut().enumerate() {
            let p = world.true_pose(i)?.position();
            if r.path.last().is_none_or(|&l| dist(l, p) >= 0.02) {
                r.path.push(p);
            }
        }
    }
    Ok(Driven {
        collisions: (0..n)
            .map(|i| world.collisions(i))
            .collect::<Result<_, _>>()?,
        sim_s: world.time(),
        finish_s: robots.iter().map(|r| r.finish).collect(),
        skipped_legs: robots.iter().map(|r| r.skipped).collect(),
        envelope_interventions: robots.iter().map(|r| r.interventions).collect(),
        paths: robots.into_iter().map(|r| r.path).collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::{StartConfig, WorldConfig};
    use cairn_core::GridGeometry;

    /// A walled `w × h` m room at 0.05 m.
    fn room(w: f64, h: f64) -> Grid<Cell> {
        let (cw, ch) = ((w / 0.05) as u32, (h / 0.05) as u32);
        let g = GridGeometry::new(cw, ch, 0.05, [0.0, 0.0]);
        let mut grid = Grid::filled(g, Cell::Free);
        for (i, c) in grid.data_mut().iter_mut().enumerate() {
            let (x, y) = (i as u32 % cw, i as u32 / cw);
            if x == 0 || y == 0 || x == cw - 1 || y == ch - 1 {
                *c = Cell::Occupied;
            }
        }
        grid
    }

    #[test]
    fn two_robots_drive_their_lanes_to_the_end_without_touching() {
        let map = room(4.0, 3.0);
        let config = WorldConfig {
            robots: 2,
            start: StartConfig::Fixed {
                poses: vec![[0.5, 0.5, 0.0], [3.5, 2.5, std::f64::consts::PI]],
            },
            ..Default::default()
        };
        let mut world = World::new(map.clone(), config).unwrap();
        // Lanes with U-turns; the two robots meet in the middle of the room.
        let plans = vec![
            vec![
                [0.5, 0.5],
                [3.5, 0.5],
                [3.5, 0.8],
                [0.5, 0.8],
                [0.5, 1.1],
                [3.5, 1.1],
            ],
            vec![
                [3.5, 2.5],
                [0.5, 2.5],
                [0.5, 2.2],
                [3.5, 2.2],
                [3.5, 1.9],
                [0.5, 1.9],
            ],
        ];
        let cfg = DriveConfig {
            max_time: 200.0,
            ..Default::default()
        };
        let d = drive(&mut world, &map, &plans, &cfg).unwrap();
        assert!(d.finish_s.iter().all(Option::is_some), "{:?}", d.finish_s);
        assert_eq!(d.collisions, vec![0, 0]);
        assert_eq!(d.skipped_legs, vec![0, 0]);
        // Each ends near its plan's end, having driven about its plan's length.
        for (p, path) in plans.iter().zip(&d.paths) {
            let end = *path.last().unwrap();
            assert!(dist(end, *p.last().unwrap()) < 0.3, "{end:?}");
            let planned: f64 = p.windows(2).map(|w| dist(w[0], w[1])).sum();
            let driven: f64 = path.windows(2).map(|w| dist(w[0], w[1])).sum();
            assert!(
                driven > 0.8 * planned && driven < 1.2 * planned,
                "{driven} vs {planned}"
            );
        }
        // The same run again: the same bytes.
        let mut again = World::new(
            map.clone(),
            WorldConfig {
                robots: 2,
                start: StartConfig::Fixed {
                    poses: vec![[0.5, 0.5, 0.0], [3.5, 2.5, std::f64::consts::PI]],
                },
                ..Default::default()
            },
        )
        .unwrap();
        assert_eq!(drive(&mut again, &map, &plans, &cfg).unwrap(), d);
    }

    #[test]
    fn follower_turns_round_for_a_leg_behind() {
        let mut f = PathFollower::new(vec![[3.875, 0.825], [2.725, 0.875]]);
        let m = MotionConfig {
            lookahead: 0.3,
            ..Default::default()
        };
        let c = f.command(Pose2::new(3.875, 0.825, 0.0), &m);
        assert!(
            matches!(c, Follow::Drive(VelocityCommand { v, .. }) if v == 0.0),
            "{c:?}"
        );
    }

    #[test]
    fn legs_never_end_near_an_earlier_part_of_themselves() {
        // Two lanes 0.3 m apart joined by a U-turn: the second lane's end passes the first's
        // start, so it must be its own leg.
        let plan = vec![[0.0, 0.0], [3.0, 0.0], [3.0, 0.3], [0.0, 0.3]];
        let l = legs(&plan, 0.25);
        assert!(l.len() >= 2, "{l:?}");
        assert_eq!(l.first().and_then(|x| x.first()), Some(&[0.0, 0.0]));
        assert_eq!(l.last().and_then(|x| x.last()), Some(&[0.0, 0.3]));
        for leg in &l {
            let end = *leg.last().unwrap();
            for k in 0..leg.len().saturating_sub(2) {
                assert!(seg_dist(end, leg[k], leg[k + 1]) > 0.5);
            }
        }
        // Consecutive legs share their joint.
        for w in l.windows(2) {
            assert_eq!(w[0].last(), w[1].first());
        }
    }
}
