//! Closed-loop tests of the agent against the tiny ray-cast world in `testsim`.

use cairn_core::fleet::{Assignment, AssignmentEntry, RobotId};
use cairn_core::{Cell, Grid};

use super::testsim::{TestWorld, grid_from_rows, upsample};
use super::*;

const DT: f64 = 0.1;
const BEAMS: usize = 180;
const RANGE: f64 = 4.0;

/// Settings for the small test worlds: 0.1 m cells, 4 m laser.
fn test_config(mode: DecisionMode) -> AgentConfig {
    let mut c = AgentConfig {
        mode,
        resolution: 0.1,
        ..AgentConfig::default()
    };
    c.sensor.max_range = RANGE;
    c.objective.gain_range = RANGE;
    c.sensor.ig_beams = 60;
    c
}

/// Two 4 m × 3 m rooms joined by a 1 m wide, 2 m long corridor (0.2 m characters, upsampled
/// to 0.1 m cells).
fn rooms_and_corridor() -> Grid<Cell> {
    let mut rows: Vec<String> = Vec::new();
    let w = 52;
    rows.push("#".repeat(w));
    for y in 0..15 {
        let mut r = String::new();
        r.push('#');
        r.push_str(&".".repeat(20));
        let corridor = (5..10).contains(&y);
        r.push_str(&(if corridor { "." } else { "#" }).repeat(10));
        r.push_str(&".".repeat(20));
        r.push('#');
        rows.push(r);
    }
    rows.push("#".repeat(w));
    let refs: Vec<&str> = rows.iter().map(String::as_str).collect();
    upsample(&grid_from_rows(&refs, 0.2), 2)
}

/// Fraction of `world`'s free cells (connected to `from`) that the agent's map knows.
fn coverage(world: &TestWorld, agent: &Agent, from: [f64; 2]) -> f64 {
    let cells = world.connected_free(from);
    let Some(mirror) = agent.map().cells() else {
        return 0.0;
    };
    let g = world.map.geometry();
    let mg = mirror.geometry();
    let known = cells
        .iter()
        .filter(|&&(x, y)| {
            let c = g.cell_center(x, y);
            let (mx, my) = mg.world_to_cell(c[0], c[1]);
            mirror.get(mx, my).is_some_and(|v| *v != Cell::Unknown)
        })
        .count();
    known as f64 / cells.len() as f64
}

/// Feeds robot `i`'s sensors to `agent` and returns its outputs.
fn sense_and_tick(world: &TestWorld, i: usize, agent: &mut Agent, now: f64) -> Outputs {
    agent.on_pose(now, world.poses[i]);
    let scan = world.scan(i, BEAMS, RANGE);
    agent.on_scan(now, &scan);
    agent.tick(now)
}

/// Senses, ticks and moves robot 0 of `world` for at most `ticks` steps; the time at which its
/// true pose first satisfies `there`, if it does.
fn drive_until(
    world: &mut TestWorld,
    agent: &mut Agent,
    ticks: usize,
    there: impl Fn(Pose2) -> bool,
) -> Option<f64> {
    for k in 0..ticks {
        let now = k as f64 * DT;
        let out = sense_and_tick(world, 0, agent, now);
        world.step(DT, &[out.cmd]);
        if there(world.poses[0]) {
            return Some(now);
        }
    }
    None
}

fn explore_alone(mode: DecisionMode) -> (f64, usize, u32) {
    let start = Pose2::new(1.0, 1.5, 0.3);
    let mut world = TestWorld::new(rooms_and_corridor(), vec![start], 0.2);
    let mut agent = Agent::new(RobotId(0), test_config(mode)).expect("valid config");
    let mut done_ticks = 0;
    let mut ticks = 0;
    for k in 0..4000 {
        ticks = k;
        let now = k as f64 * DT;
        let out = sense_and_tick(&world, 0, &mut agent, now);
        assert!(out.cmd.v.abs() <= agent.config().motion.max_v + 1e-9);
        world.step(DT, &[out.cmd]);
        if out.status.phase == Phase::Done {
            done_ticks += 1;
            if done_ticks > 20 {
                break;
            }
        } else {
            done_ticks = 0;
        }
    }
    (
        coverage(&world, &agent, start.position()),
        ticks,
        world.collisions[0],
    )
}

#[test]
fn single_agent_explores_rooms_and_corridor_nearest() {
    let (cov, ticks, collisions) = explore_alone(DecisionMode::Nearest);
    assert!(cov >= 0.99, "coverage {cov} after {ticks} ticks");
    assert!(ticks < 4000 - 1, "did not finish: coverage {cov}");
    assert_eq!(collisions, 0, "commanded into a wall");
}

#[test]
fn single_agent_explores_rooms_and_corridor_utility() {
    let (cov, ticks, collisions) = explore_alone(DecisionMode::Utility);
    assert!(cov >= 0.99, "coverage {cov} after {ticks} ticks");
    assert!(ticks < 4000 - 1, "did not finish: coverage {cov}");
    assert_eq!(collisions, 0, "commanded into a wall");
}

fn assignment(epoch: u64, round: u64, robot: u32, vp: [f64; 2]) -> Assignment {
    Assignment {
        round,
        epoch,
        entries: vec![AssignmentEntry {
            robot: RobotId(robot),
            target_id: round as u32,
            viewpoint: vp,
            centroid: vp,
        }],
        unassigned: vec![],
    }
}

#[test]
fn assignments_follow_epoch_and_round_and_fallback_returns() {
    let start = Pose2::new(1.0, 1.5, 0.0);
    let world = TestWorld::new(rooms_and_corridor(), vec![start], 0.2);
    let mut cfg = test_config(DecisionMode::Coordinated);
    cfg.coordinator_timeout = 3.0;
    let mut agent = Agent::new(RobotId(0), cfg).expect("valid config");
    let mut now = 0.0;
    // The robot stays put (commands are not applied) so the targets it bid stay valid.
    let step = |agent: &mut Agent, now: &mut f64| {
        let out = sense_and_tick(&world, 0, agent, *now);
        *now += DT;
        out
    };
    let out = step(&mut agent, &mut now);
    assert_eq!(out.status.active, ActiveMode::Coordinated);
    // No assignment yet: it heads for its own best target meanwhile (and no intent: the
    // coordinator is not known to be gone).
    assert_eq!(out.status.phase, Phase::Driving);
    assert!(out.status.goal.is_some());
    assert_eq!(out.status.assignment, None);
    assert!(out.intent.is_none());
    let bid = out.bid.expect("bids at once");
    assert!(!bid.targets.is_empty(), "sees frontiers from the start");
    assert!(bid.targets.len() <= agent.config().bid_targets);
    // Cheapest first (the coordinator needs exact costs for the near targets).
    assert!(
        bid.targets
            .windows(2)
            .all(|w| w[0].path_cost <= w[1].path_cost)
    );
    let vp_a = bid.targets[0].viewpoint;
    let vp_b = bid.targets[bid.targets.len() - 1].viewpoint;

    agent.on_assignment(&assignment(2, 5, 0, vp_a));
    let out = step(&mut agent, &mut now);
    assert_eq!(out.status.goal, Some(vp_a));
    assert_eq!(out.status.assignment, Some((2, 5)));
    // Duplicate, older round, older epoch: all ignored.
    agent.on_assignment(&assignment(2, 5, 0, [9.0, 2.0]));
    agent.on_assignment(&assignment(2, 4, 0, [9.0, 2.0]));
    agent.on_assignment(&assignment(1, 50, 0, [9.0, 2.0]));
    let out = step(&mut agent, &mut now);
    assert_eq!(out.status.goal, Some(vp_a));
    assert_eq!(out.status.stale_assignments, 3);
    assert_eq!(out.status.assignment, Some((2, 5)));
    // A newer epoch wins even with a small round.
    agent.on_assignment(&assignment(3, 1, 0, vp_b));
    let out = step(&mut agent, &mut now);
    assert_eq!(out.status.goal, Some(vp_b));
    assert_eq!(out.status.active, ActiveMode::Coordinated);
    // A round that leaves this robot out: it stops and waits. (Inputs between ticks carry the
    // clock of the last tick.)
    let accepted_at = now - DT;
    agent.on_assignment(&Assignment {
        round: 2,
        epoch: 3,
        entries: vec![],
        unassigned: vec![RobotId(0)],
    });
    let out = step(&mut agent, &mut now);
    assert_eq!(out.status.goal, None);
    assert_eq!(out.cmd, VelocityCommand::default());

    // Silence from the coordinator: fall back to own utility choices, announcing intents.
    let mut saw_intent = false;
    let mut fell_back_at = None;
    let mut bids = 0;
    for _ in 0..60 {
        let out = step(&mut agent, &mut now);
        bids += usize::from(out.bid.is_some());
        if out.status.active == ActiveMode::Fallback {
            fell_back_at.get_or_insert(now - DT);
            saw_intent |= out.intent.is_some();
        } else {
            assert!(out.intent.is_none(), "no intents while coordinated");
        }
    }
    let t = fell_back_at.expect("fell back after the timeout");
    assert!(t - accepted_at > 3.0, "fell back too early at {t}");
    assert!(t - accepted_at < 3.0 + 2.0 * DT, "fell back late at {t}");
    assert!(saw_intent, "announces intents in fallback");
    // Bids continue so a restarted coordinator can pick the robot up again.
    assert!(bids >= 2);
    // The coordinator comes back: the agent follows it again.
    agent.on_assignment(&assignment(4, 1, 0, vp_a));
    let out = step(&mut agent, &mut now);
    assert_eq!(out.status.active, ActiveMode::Coordinated);
    assert_eq!(out.status.goal, Some(vp_a));
    assert!(out.intent.is_none());
}

#[test]
fn peer_deltas_twice_or_reordered_give_the_same_map() {
    let world = TestWorld::new(
        rooms_and_corridor(),
        vec![Pose2::new(1.0, 1.5, 0.0), Pose2::new(8.0, 1.5, 3.0)],
        0.2,
    );
    let mut a = Agent::new(RobotId(1), test_config(DecisionMode::Nearest)).expect("config");
    let mut deltas = Vec::new();
    // Scans from a few poses so several tiles and versions exist.
    for (k, p) in [(1.0, 1.5), (2.5, 2.0), (4.0, 1.5), (5.5, 1.6)]
        .iter()
        .enumerate()
    {
        let mut w = TestWorld::new(world.map.clone(), vec![Pose2::new(p.0, p.1, 0.0)], 0.2);
        w.poses[0] = Pose2::new(p.0, p.1, 0.0);
        let now = k as f64;
        a.on_pose(now, w.poses[0]);
        a.on_scan(now, &w.scan(0, BEAMS, RANGE));
        deltas.extend(a.tick(now).deltas);
    }
    assert!(deltas.len() > 1, "several deltas");
    let receive = |order: &[usize]| {
        let mut b = Agent::new(RobotId(2), test_config(DecisionMode::Nearest)).expect("config");
        for &i in order {
            b.on_peer_delta(&deltas[i]);
        }
        b.tick(0.0);
        assert_eq!(b.status().rejected_deltas, 0);
        b.map().export_all().expect("received something")
    };
    let n = deltas.len();
    let forward: Vec<usize> = (0..n).collect();
    let reverse: Vec<usize> = (0..n).rev().collect();
    let twice: Vec<usize> = (0..n).chain(0..n).collect();
    let interleaved: Vec<usize> = (0..n).step_by(2).chain((1..n).step_by(2)).collect();
    let reference = receive(&forward);
    assert!(reference.data().iter().any(|c| *c != Cell::Unknown));
    assert_eq!(receive(&reverse), reference);
    assert_eq!(receive(&twice), reference);
    assert_eq!(receive(&interleaved), reference);
    // And the sender's own map agrees with what the receiver rebuilt.
    assert_eq!(a.map().export_all(), Some(reference));
}

#[test]
fn two_agents_meeting_in_a_corridor_do_not_deadlock() {
    // Two 6 m rooms joined by a 2 m wide, 4.4 m long corridor (0.2 m characters, upsampled to
    // 0.1 m cells). The robots start at opposite ends of the corridor on its centre line, facing
    // each other, and each is assigned a viewpoint in the room behind the other.
    let mut rows: Vec<String> = Vec::new();
    let w = 84;
    rows.push("#".repeat(w));
    for y in 0..16 {
        let mut r = String::from("#");
        r.push_str(&".".repeat(30));
        let corridor = (3..13).contains(&y);
        r.push_str(&(if corridor { "." } else { "#" }).repeat(22));
        r.push_str(&".".repeat(30));
        r.push('#');
        rows.push(r);
    }
    rows.push("#".repeat(w));
    let refs: Vec<&str> = rows.iter().map(String::as_str).collect();
    let map = upsample(&grid_from_rows(&refs, 0.2), 2);
    // Corridor: x in [6.2, 10.6), y in [0.8, 2.8).
    let y_mid = 1.8;
    let starts = vec![
        Pose2::new(6.6, y_mid, 0.0),
        Pose2::new(10.2, y_mid, std::f64::consts::PI),
    ];
    let goals = [[11.4, y_mid], [5.4, y_mid]];
    let mut world = TestWorld::new(map, starts, 0.2);
    let mut agents: Vec<Agent> = (0..2)
        .map(|i| Agent::new(RobotId(i), test_config(DecisionMode::Coordinated)).expect("config"))
        .collect();
    let mut passed = [false, false];
    let mut inbox: [Vec<cairn_core::occupancy::TileDelta>; 2] = [Vec::new(), Vec::new()];
    for k in 0..1500 {
        let now = k as f64 * DT;
        // One second of standing still and sharing maps, then the assignment, repeated every
        // two seconds as a coordinator does.
        if k >= 10 && k % 20 == 10 {
            for (i, a) in agents.iter_mut().enumerate() {
                a.on_assignment(&Assignment {
                    round: k as u64,
                    epoch: 1,
                    entries: vec![AssignmentEntry {
                        robot: RobotId(i as u32),
                        target_id: i as u32,
                        viewpoint: goals[i],
                        centroid: goals[i],
                    }],
                    unassigned: vec![],
                });
            }
        }
        let mut cmds = Vec::new();
        for i in 0..2 {
            let other = 1 - i;
            agents[i].on_peer_pose(now, RobotId(other as u32), world.poses[other].position());
            for d in inbox[i].drain(..) {
                agents[i].on_peer_delta(&d);
            }
            let out = sense_and_tick(&world, i, &mut agents[i], now);
            if k > 10 && k < 15 {
                assert!(out.status.goal.is_some(), "robot {i} took its assignment");
            }
            cmds.push(out.cmd);
            inbox[other].extend(out.deltas);
        }
        world.step(DT, &cmds);
        passed[0] |= world.poses[0].x > 10.6;
        passed[1] |= world.poses[1].x < 6.2;
        if passed[0] && passed[1] {
            break;
        }
    }
    assert!(
        passed[0] && passed[1],
        "passed {passed:?}, ended at {:?}",
        world.poses
    );
    assert_eq!(world.collisions, vec![0, 0]);
}

/// A 10 m × 3 m hall at 0.1 m cells; with `wall`, a one-cell-thin wall at x = 3 m from the floor
/// up to y = 2 m (a 1 m gap above it).
fn hall(wall: bool) -> Grid<Cell> {
    walled_hall(100, 30, |x, y| wall && x == 30 && y < 20)
}

/// A `w` × `h` hall of 0.1 m cells with a border wall and walls where `wall(x, y)`.
fn walled_hall(w: usize, h: usize, wall: impl Fn(usize, usize) -> bool) -> Grid<Cell> {
    let rows: Vec<String> = (0..h)
        .map(|r| {
            let y = h - 1 - r; // row 0 is the top
            (0..w)
                .map(|x| {
                    let border = x == 0 || x == w - 1 || y == 0 || y == h - 1;
                    if border || wall(x, y) { '#' } else { '.' }
                })
                .collect()
        })
        .collect();
    let refs: Vec<&str> = rows.iter().map(String::as_str).collect();
    grid_from_rows(&refs, 0.1)
}

#[test]
fn a_wall_the_merged_map_lost_is_planned_around_from_the_scan() {
    // Three peers mapped the hall without the wall (as a merged map loses a thin wall to peers'
    // long beams): their summed "free" outweighs anything one robot's own hits can add, so the
    // wall stays free in this robot's map however often it sees it.
    let mut robot = Agent::new(RobotId(0), test_config(DecisionMode::Nearest)).expect("config");
    let poses: Vec<Pose2> = [1.0, 2.0, 3.5, 4.5]
        .into_iter()
        .flat_map(|x| std::iter::repeat_n(Pose2::new(x, 1.0, 0.0), 5))
        .collect();
    for peer in 1..=3 {
        peer_map_for(&mut robot, RobotId(peer), hall(false), &poses);
    }
    // The robot starts left of the real wall; the only frontier lies beyond it, and the
    // straight way there runs through the wall its map does not have.
    let mut world = TestWorld::new(hall(true), vec![Pose2::new(1.5, 1.0, 0.0)], 0.2);
    let passed = drive_until(&mut world, &mut robot, 900, |p| p.x > 4.0);
    let cells = robot.map().cells().expect("map");
    let (wx, wy) = cells.geometry().world_to_cell(3.05, 1.0);
    assert_ne!(
        cells.get(wx, wy),
        Some(&Cell::Occupied),
        "the set-up must leave the wall out of the merged map"
    );
    assert!(
        passed.is_some(),
        "stuck at {:?} (stalls {})",
        world.poses[0],
        robot.status().stalls
    );
    assert_eq!(world.collisions[0], 0, "commanded into the wall");
}

/// An L-shaped corridor at 0.05 m cells (as the real maps): 0.75 m wide, east for 5 m from
/// the start, then north for 6 m, every corner square.
fn l_corridor() -> Grid<Cell> {
    let (w, h) = (130usize, 140usize);
    let (lo, hi) = (10usize, 25usize); // the east leg's free rows, and the north leg's columns
    let (x_turn, y_end) = (100usize, 130usize);
    let rows: Vec<String> = (0..h)
        .map(|r| {
            let y = h - 1 - r;
            (0..w)
                .map(|x| {
                    let east =
                        (lo..lo + hi - lo).contains(&y) && (lo..x_turn + (hi - lo)).contains(&x);
                    let north =
                        (x_turn..x_turn + (hi - lo)).contains(&x) && (lo..y_end).contains(&y);
                    if east || north { '.' } else { '#' }
                })
                .collect()
        })
        .collect();
    let refs: Vec<&str> = rows.iter().map(String::as_str).collect();
    grid_from_rows(&refs, 0.05)
}

#[test]
fn a_robot_follows_the_path_round_a_tight_corner_without_stalling() {
    // The only frontier lies up the north leg. Pure pursuit steering for a point 0.5 m ahead
    // cuts the inner corner by more than the corridor allows, which the safety envelope
    // refuses; the robot must follow the path round the corner instead of standing there
    // until the stall watchdog gives the corner up.
    let mut cfg = test_config(DecisionMode::Nearest);
    cfg.resolution = 0.05;
    let mut robot = Agent::new(RobotId(0), cfg).expect("config");
    let mut world = TestWorld::new(l_corridor(), vec![Pose2::new(1.0, 0.85, 0.0)], 0.2);
    let up = drive_until(&mut world, &mut robot, 600, |p| p.y > 3.0);
    assert!(
        up.is_some(),
        "stuck at {:?} (stalls {}, envelope {})",
        world.poses[0],
        robot.status().stalls,
        robot.status().envelope_interventions
    );
    assert_eq!(robot.status().stalls, 0);
    assert_eq!(world.collisions[0], 0);
}

/// A 12 m × 10 m hall at 0.1 m cells, split by a wall at x = 3 m from the floor up to 8.5 m:
/// from one side of the wall to the other the way leads 8 m away first.
fn hall_with_long_wall() -> Grid<Cell> {
    walled_hall(120, 100, |x, y| x == 30 && y < 85)
}

/// Peer `peer` scans `map` from each of `poses` in turn (one scan a second) and hands its map
/// to `robot`.
fn peer_map_for(robot: &mut Agent, peer: RobotId, map: Grid<Cell>, poses: &[Pose2]) {
    let mut p = Agent::new(peer, test_config(DecisionMode::Nearest)).expect("config");
    let mut world = TestWorld::new(map, vec![poses[0]], 0.2);
    for (k, pose) in poses.iter().enumerate() {
        world.poses[0] = *pose;
        let now = k as f64;
        p.on_pose(now, *pose);
        p.on_scan(now, &world.scan(0, BEAMS, RANGE));
    }
    for d in p.tick(1000.0).deltas {
        robot.on_peer_delta(&d);
    }
}

/// A peer's map of the hall (scans from both sides of the wall), for `robot`.
fn map_the_hall_for(robot: &mut Agent) {
    let mut poses = Vec::new();
    for y in [1.0, 2.5, 4.0, 5.5, 7.0, 9.0] {
        poses.push(Pose2::new(1.5, y, 0.0));
        poses.push(Pose2::new(4.5, y, 0.0));
    }
    poses.push(Pose2::new(3.0, 9.2, 0.0));
    peer_map_for(robot, RobotId(1), hall_with_long_wall(), &poses);
}

#[test]
fn a_way_that_leads_away_from_the_goal_is_not_a_stall() {
    // The goal is 2 m away beyond the wall; the way there runs 8 m up the wall, over it and
    // down again. The straight distance to the goal grows for the first 16 s of it: a
    // watchdog measuring that (as it once did) marked the way blocked while the robot drove
    // it at full speed.
    let mut cfg = test_config(DecisionMode::Coordinated);
    cfg.ig_floor = 0.0; // the goal must not count as explored before the robot is there
    cfg.coordinator_timeout = 1e6; // one assignment, never repeated
    let mut robot = Agent::new(RobotId(0), cfg).expect("config");
    map_the_hall_for(&mut robot);
    let goal = [4.0, 1.0];
    let mut world = TestWorld::new(hall_with_long_wall(), vec![Pose2::new(2.0, 1.0, 0.0)], 0.2);
    robot.on_assignment(&assignment(1, 1, 0, goal));
    let reached = drive_until(&mut world, &mut robot, 1200, |p| {
        (p.x - goal[0]).hypot(p.y - goal[1]) < 0.5
    });
    assert!(
        reached.is_some(),
        "stuck at {:?} (stalls {})",
        world.poses[0],
        robot.status().stalls
    );
    assert_eq!(robot.status().stalls, 0);
    assert_eq!(world.collisions[0], 0);
}

#[test]
fn an_assigned_target_given_up_on_is_refused_in_the_next_bid() {
    // The coordinator estimates a path to a target the robot did not report; if the robot
    // cannot get there it must say so, or the next round hands the target straight back.
    let world = TestWorld::new(rooms_and_corridor(), vec![Pose2::new(1.0, 1.5, 0.0)], 0.2);
    let mut agent = Agent::new(RobotId(0), test_config(DecisionMode::Coordinated)).expect("config");
    let mut now = 0.0;
    let _ = sense_and_tick(&world, 0, &mut agent, now);
    // Inside the unmapped far room: no path on this robot's map.
    let beyond = [9.0, 1.5];
    agent.on_assignment(&assignment(1, 1, 0, beyond));
    let mut refused = None;
    for _ in 0..40 {
        now += DT;
        let out = sense_and_tick(&world, 0, &mut agent, now);
        if let Some(bid) = out.bid {
            refused = bid
                .targets
                .iter()
                .find(|t| t.centroid == beyond)
                .map(|t| (t.path_cost, t.information_gain));
            if refused.is_some() {
                break;
            }
        }
    }
    let (cost, gain) = refused.expect("the given-up target is in a bid");
    assert_eq!(cost, f64::INFINITY);
    assert_eq!(gain, 0.0);
    assert_ne!(agent.status().goal, Some(beyond));
}

#[test]
fn a_new_goal_between_cycles_is_planned_on_the_last_one_and_given_up_only_on_a_fresh_one() {
    let world = TestWorld::new(rooms_and_corridor(), vec![Pose2::new(1.0, 1.5, 0.0)], 0.2);
    let mut cfg = test_config(DecisionMode::Coordinated);
    cfg.coordinator_timeout = 1e6;
    let mut agent = Agent::new(RobotId(0), cfg).expect("config");
    let mut now = 0.0;
    let first = sense_and_tick(&world, 0, &mut agent, now);
    assert_eq!(agent.status().cycles, 1);
    // A target of the robot's own first bid: the path to it comes from that cycle's field,
    // without a new cycle.
    let bid = first.bid.expect("a first bid");
    let target = bid
        .targets
        .iter()
        .find(|t| t.path_cost.is_finite() && t.path_cost > 1.0)
        .expect("a reachable target")
        .viewpoint;
    agent.on_assignment(&assignment(1, 1, 0, target));
    for _ in 0..3 {
        now += DT;
        let _ = sense_and_tick(&world, 0, &mut agent, now);
    }
    assert_eq!(agent.status().goal, Some(target));
    assert_eq!(agent.status().phase, Phase::Driving);
    assert_eq!(agent.status().cycles, 1, "planned on the first cycle");
    assert!(agent.status().plans >= 2);
    // Inside the unmapped far room: no path on the first cycle's field either, but that field
    // may be out of date, so only a fresh cycle gives it up.
    let beyond = [9.0, 1.5];
    agent.on_assignment(&assignment(1, 2, 0, beyond));
    let mut gave_up_at_cycle = None;
    for _ in 0..10 {
        now += DT;
        let _ = sense_and_tick(&world, 0, &mut agent, now);
        if agent.status().goal != Some(beyond) {
            gave_up_at_cycle = Some(agent.status().cycles);
            break;
        }
    }
    assert_eq!(gave_up_at_cycle, Some(2), "given up on the second cycle");
}

#[test]
fn scans_go_into_the_map_by_travel_turn_or_time_and_every_one_feeds_the_envelope() {
    let id = RobotId(0);
    let mut cfg = test_config(DecisionMode::Nearest);
    cfg.sensor.insert_travel = 0.1;
    let s = cfg.sensor.clone();
    assert!(s.insert_turn > 0.0 && s.insert_interval > 0.0);
    let decimating = cfg.clone();
    let mut agent = Agent::new(id, cfg).unwrap();
    let mut world = TestWorld::new(hall(false), vec![Pose2::new(2.0, 1.5, 0.0)], 0.2);
    let clock = |a: &Agent| a.map().occupancy().layer_clock(id);
    let sense = |agent: &mut Agent, world: &TestWorld, now: f64| {
        agent.on_pose(now, world.poses[0]);
        agent.on_scan(now, &world.scan(0, BEAMS, RANGE));
    };
    sense(&mut agent, &world, 0.0);
    assert_eq!(clock(&agent), 1, "the first scan goes in");
    // Standing still: the next scans are skipped until `insert_interval` has passed.
    for k in 1..10 {
        sense(&mut agent, &world, f64::from(k) * 0.1);
    }
    assert_eq!(clock(&agent), 1);
    sense(&mut agent, &world, s.insert_interval);
    assert_eq!(clock(&agent), 2, "a standing robot still refreshes its map");
    // Short of the travel threshold: skipped; beyond it: inserted.
    let t = s.insert_interval;
    world.poses[0].x += 0.6 * s.insert_travel;
    sense(&mut agent, &world, t + 0.1);
    assert_eq!(clock(&agent), 2);
    world.poses[0].x += 0.6 * s.insert_travel;
    sense(&mut agent, &world, t + 0.2);
    assert_eq!(clock(&agent), 3, "moved {} m", 1.2 * s.insert_travel);
    // Turning on the spot, across ±π.
    world.poses[0].yaw = std::f64::consts::PI - 0.01;
    sense(&mut agent, &world, t + 0.3);
    assert_eq!(clock(&agent), 4);
    world.poses[0].yaw = -std::f64::consts::PI + 0.5 * s.insert_turn - 0.01;
    sense(&mut agent, &world, t + 0.4);
    assert_eq!(clock(&agent), 4, "a turn of half the threshold across ±π");
    world.poses[0].yaw += s.insert_turn;
    sense(&mut agent, &world, t + 0.5);
    assert_eq!(clock(&agent), 5);
    // By default every scan goes in.
    let mut every = Agent::new(id, test_config(DecisionMode::Nearest)).unwrap();
    let world = TestWorld::new(hall(false), vec![Pose2::new(2.0, 1.5, 0.0)], 0.2);
    for k in 0..5 {
        sense(&mut every, &world, f64::from(k) * 0.1);
    }
    assert_eq!(clock(&every), 5);

    // A skipped scan still reaches the safety envelope: a wall that appears right in front of
    // the robot (the map has open hall there) stops it on the same tick.
    let mut world = TestWorld::new(hall(false), vec![Pose2::new(2.0, 1.5, 0.0)], 0.2);
    let mut agent = Agent::new(id, decimating).unwrap();
    let mut now = 0.0;
    let mut moving = false;
    for _ in 0..40 {
        let out = sense_and_tick(&world, 0, &mut agent, now);
        world.step(DT, &[out.cmd]);
        now += DT;
        if out.cmd.v > 0.1 && (world.poses[0].x - 2.0).abs() < 1.0 {
            moving = true;
            break;
        }
    }
    assert!(moving, "the robot sets off");
    // Sensed once more where it stands (this scan may or may not go in), then again, with the
    // wall there, at the same time and pose: that one is skipped by the map.
    agent.on_pose(now, world.poses[0]);
    agent.on_scan(now, &world.scan(0, BEAMS, RANGE));
    let v_before = agent.tick(now).cmd.v;
    let inserted = clock(&agent);
    let p = world.poses[0];
    let (c, sn) = (p.yaw.cos(), p.yaw.sin());
    let g = *world.map.geometry();
    for i in 0..=6 {
        for j in -16..=16 {
            let (along, across) = (0.35 + 0.05 * f64::from(i), 0.05 * f64::from(j));
            let (x, y) = (p.x + along * c - across * sn, p.y + along * sn + across * c);
            let (cx, cy) = g.world_to_cell(x, y);
            if let Some(cell) = world.map.get_mut(cx, cy) {
                *cell = Cell::Occupied;
            }
        }
    }
    agent.on_pose(now, world.poses[0]);
    agent.on_scan(now, &world.scan(0, BEAMS, RANGE));
    assert_eq!(clock(&agent), inserted, "this scan is skipped by the map");
    let out = agent.tick(now);
    assert!(
        out.cmd.v < 0.5 * v_before,
        "the envelope saw the wall: {:?}, {v_before} m/s before",
        out.cmd
    );
}
