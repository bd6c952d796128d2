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
//! reported.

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
        });
    }
    while world.time() < cfg.max_time && robots.iter().any(|r| r.finish.is_none()) {
        let now = world.time();
        let poses: Vec<Pose2> = (0..n).map(|i| world.true_pose(i)).collect::<Result<_, _>>()?;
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
                map: Some(map),
                peers: &peers,
                peer_radius: cfg.avoid.peer_radius,
            };
            let (cmd, verdict) = safe_command(pose, desired, &env, &obs);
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
        collisions: (0..n).map(|i| world.collisions(i)).collect::<Result<_, _>>()?,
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
