//! The agent with its own SLAM, closed loop in the test world: it explores on an odometry that
//! drifts, from one start pose, and its pose and map stay right.

use cairn_core::fleet::RobotId;
use cairn_core::{Cell, Grid};

use super::super::testsim::{TestWorld, grid_from_rows, upsample};
use super::super::*;

const DT: f64 = 0.1;
const BEAMS: usize = 360;
const RANGE: f64 = 4.0;

/// Three rooms off a corridor, with a pillar and a cupboard to give the scans something to
/// hold on to (0.4 m characters, upsampled to 0.1 m cells: 13.6 m × 5.6 m).
fn rooms() -> Grid<Cell> {
    let rows = [
        "##################################",
        "#..........#..........#..........#",
        "#..........#..........#....###...#",
        "#...##.....#..........#....###...#",
        "#...##.....#....##....#..........#",
        "#..........#....##....#..........#",
        "#..........#..........#..........#",
        "####...#########...#########...###",
        "#................................#",
        "#................................#",
        "#.........##.....................#",
        "#.........##..............#......#",
        "#.........................#......#",
        "##################################",
    ];
    upsample(&grid_from_rows(&rows, 0.4), 4)
}

/// The odometry frame's motion for a true motion `d`, with a scale error and a heading bias
/// (wheel radii and a wheel base that are a little off: 3 % in distance, 4 % in turns and
/// 0.04 rad a metre of heading bias).
fn biased(d: Pose2) -> Pose2 {
    Pose2::new(1.03 * d.x, 1.03 * d.y, 1.04 * d.yaw + 0.04 * d.x.hypot(d.y))
}

struct Run {
    slam_error: f64,
    odometry_error: f64,
    coverage_wrong: f64,
    rebuilds: u64,
    lost: bool,
    done: bool,
}

/// Explores alone for `ticks` steps, given the start pose only; the largest pose errors seen
/// (the agent's, and odometry's alone) and the fraction of the map's known cells whose class is
/// wrong. With `External` localisation the agent dead-reckons from the start.
fn explore(ticks: usize, localization: Localization) -> Run {
    explore_mounted(ticks, localization, Pose2::new(0.0, 0.0, 0.0), true)
}

/// [`explore`] with the laser at `mount` on the body; `told`: the agent is given the mounting
/// (else it maps as if the laser were at the body origin).
fn explore_mounted(ticks: usize, localization: Localization, mount: Pose2, told: bool) -> Run {
    let map = rooms();
    let start = Pose2::new(1.4, 1.4, 0.2);
    let mut world = TestWorld::new(map.clone(), vec![start], 0.2);
    let mut cfg = AgentConfig {
        mode: DecisionMode::Nearest,
        resolution: 0.1,
        localization,
        ..AgentConfig::default()
    };
    cfg.sensor.max_range = RANGE;
    cfg.objective.gain_range = RANGE;
    cfg.sensor.ig_beams = 60;
    let mut agent = Agent::new(RobotId(0), cfg).expect("valid config");
    let mut odom = Pose2::new(5.0, -2.0, 1.0);
    let (mut slam_error, mut odometry_error) = (0.0f64, 0.0f64);
    let mut last = start;
    let mut done = false;
    for k in 0..ticks {
        let now = k as f64 * DT;
        let truth = world.poses[0];
        odom = odom.compose(biased(last.between(truth)));
        last = truth;
        agent.on_odometry(now, odom, 0.0, 0.0);
        // The start is the only pose it is ever given; later ones are ignored.
        agent.on_pose(
            now,
            if k == 0 {
                truth
            } else {
                Pose2::new(0.0, 0.0, 0.0)
            },
        );
        let scan = world.scan_mounted(0, mount, BEAMS, RANGE);
        if told {
            // Taken with the first scan, applied ever after: never reported as ignored.
            assert!(!agent.mount_ignored(mount), "tick {k}");
            agent.on_scan_mounted(now, &scan, mount);
        } else {
            agent.on_scan(now, &scan);
        }
        let out = agent.tick(now);
        let est = agent.pose().expect("a pose");
        slam_error = slam_error.max(est.distance(&truth));
        // Odometry alone from the same start.
        let dead = start.compose(Pose2::new(5.0, -2.0, 1.0).between(odom));
        odometry_error = odometry_error.max(dead.distance(&truth));
        done |= out.status.phase == Phase::Done;
        world.step(DT, &[out.cmd]);
    }
    let agreement = agent
        .map()
        .cells()
        .and_then(|cells| cells.agreement(&map))
        .expect("mapped");
    Run {
        slam_error,
        odometry_error,
        coverage_wrong: 1.0 - agreement,
        rebuilds: agent.status().map_rebuilds,
        lost: agent.status().localization_lost,
        done,
    }
}

#[test]
fn a_laser_off_the_body_origin_is_tracked_as_mounted() {
    // 25 cm behind and 10 cm left of the body origin, turned 0.1 rad.
    let mount = Pose2::new(-0.25, 0.1, 0.1);
    let told = explore_mounted(1500, Localization::Slam, mount, true);
    let ignored = explore_mounted(1500, Localization::Slam, mount, false);
    eprintln!(
        "mount applied: {:.3} m, {:.3} wrong; ignored: {:.3} m, {:.3} wrong",
        told.slam_error, told.coverage_wrong, ignored.slam_error, ignored.coverage_wrong
    );
    assert!(
        told.slam_error < 0.2 && told.coverage_wrong < 0.08 && !told.lost,
        "mounted: {:.3} m, {:.3} wrong",
        told.slam_error,
        told.coverage_wrong
    );
    assert!(
        ignored.slam_error > told.slam_error,
        "the mounting matters: {:.3} m ignored, {:.3} m applied",
        ignored.slam_error,
        told.slam_error
    );
}

#[test]
fn an_agent_with_its_own_slam_explores_on_drifting_odometry_and_stays_right() {
    let r = explore(1500, Localization::Slam);
    let dead = explore(1500, Localization::External);
    // Measured: 0.073 m largest error against 5.4 m of odometry, 4.1 % of the known cells
    // wrong (0.1 m cells, so a 5 cm error near a wall flips cells; over five start headings
    // 0.06-0.14 m and 1.4-6.4 %); dead reckoning from the same start: 4.5 m off, 76 % of its
    // known cells wrong.
    assert!(
        r.odometry_error > 4.0,
        "the odometry drifts: {:.2} m",
        r.odometry_error
    );
    assert!(
        r.slam_error < 0.2,
        "SLAM error {:.3} m (odometry alone {:.2} m)",
        r.slam_error,
        r.odometry_error
    );
    assert!(
        r.coverage_wrong < 0.08 && r.coverage_wrong < dead.coverage_wrong / 3.0,
        "{:.3} of the known cells wrong ({:.3} dead-reckoned)",
        r.coverage_wrong,
        dead.coverage_wrong
    );
    assert!(!r.lost);
    assert!(r.done, "explored to the end");
    assert_eq!(dead.rebuilds, 0, "no SLAM, no rebuilds");
}
