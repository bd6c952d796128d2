//! Unit tests of the world: kinematics, limits, collisions, odometry, laser, metrics.

use super::*;
use rand::SeedableRng;
use std::f64::consts::{FRAC_PI_2, PI};

/// A `w × h`-cell room of `res`-metre cells with a one-cell wall ring, origin at (0, 0).
fn room(w: u32, h: u32, res: f64) -> Grid<Cell> {
    let g = GridGeometry::new(w, h, res, [0.0, 0.0]);
    let mut grid = Grid::filled(g, Cell::Free);
    for x in 0..i64::from(w) {
        for y in 0..i64::from(h) {
            if x == 0 || y == 0 || x == i64::from(w) - 1 || y == i64::from(h) - 1 {
                set(&mut grid, x, y, Cell::Occupied);
            }
        }
    }
    grid
}

fn set(grid: &mut Grid<Cell>, x: i64, y: i64, c: Cell) {
    if let Some(cell) = grid.get_mut(x, y) {
        *cell = c;
    }
}

/// A vehicle that reaches any commanded speed in one step.
fn snappy() -> VehicleConfig {
    VehicleConfig {
        max_v: 50.0,
        max_w: 50.0,
        max_accel_v: 1e6,
        max_accel_w: 1e6,
        ..VehicleConfig::default()
    }
}

fn fixed(poses: &[[f64; 3]]) -> StartConfig {
    StartConfig::Fixed {
        poses: poses.to_vec(),
    }
}

fn world(map: Grid<Cell>, robots: usize, start: StartConfig, vehicle: VehicleConfig) -> World {
    let config = WorldConfig {
        robots,
        start,
        vehicle,
        ..WorldConfig::default()
    };
    match World::new(map, config) {
        Ok(w) => w,
        Err(e) => panic!("world: {e}"),
    }
}

fn ok<T>(r: Result<T, WorldError>) -> T {
    match r {
        Ok(v) => v,
        Err(e) => panic!("{e}"),
    }
}

#[test]
fn straight_line_and_pure_rotation() {
    let mut w = world(room(200, 200, 0.05), 1, fixed(&[[2.0, 5.0, 0.0]]), snappy());
    for _ in 0..10 {
        ok(w.step(0.1, &[VelocityCommand::new(0.5, 0.0)]));
    }
    let p = ok(w.true_pose(0));
    assert!((p.x - 2.5).abs() < 1e-12 && (p.y - 5.0).abs() < 1e-12 && p.yaw == 0.0);
    assert!((ok(w.distance_driven(0)) - 0.5).abs() < 1e-12);
    for _ in 0..10 {
        ok(w.step(0.1, &[VelocityCommand::new(0.0, 1.0)]));
    }
    let q = ok(w.true_pose(0));
    assert_eq!((q.x, q.y), (p.x, p.y));
    assert!((q.yaw - 1.0).abs() < 1e-12);
    assert!((w.time() - 2.0).abs() < 1e-12);
}

#[test]
fn arc_radius_is_v_over_w() {
    let mut w = world(room(200, 200, 0.05), 1, fixed(&[[5.0, 3.0, 0.0]]), snappy());
    let (v, om) = (0.6, 0.4);
    let radius = v / om;
    // Turning left from yaw 0, the centre of the circle is straight to the left.
    let centre = [5.0, 3.0 + radius];
    for _ in 0..40 {
        ok(w.step(0.1, &[VelocityCommand::new(v, om)]));
        let p = ok(w.true_pose(0));
        let d = (p.x - centre[0]).hypot(p.y - centre[1]);
        assert!((d - radius).abs() < 1e-9, "distance to centre {d}");
    }
    assert!((ok(w.true_pose(0)).yaw - wrap_angle(om * 4.0)).abs() < 1e-9);
}

#[test]
fn speed_and_acceleration_limits_hold() {
    let vehicle = VehicleConfig::default();
    let mut w = world(room(400, 400, 0.05), 1, fixed(&[[2.0, 10.0, 0.0]]), vehicle);
    let dt = 0.05;
    let mut prev = VelocityCommand::STOP;
    for k in 0..80 {
        let cmd = if k < 40 {
            VelocityCommand::new(9.0, 9.0)
        } else {
            VelocityCommand::new(-9.0, -9.0)
        };
        ok(w.step(dt, &[cmd]));
        let v = ok(w.state(0)).velocity;
        assert!(v.v.abs() <= vehicle.max_v + 1e-12 && v.w.abs() <= vehicle.max_w + 1e-12);
        assert!((v.v - prev.v).abs() <= vehicle.max_accel_v * dt + 1e-12);
        assert!((v.w - prev.w).abs() <= vehicle.max_accel_w * dt + 1e-12);
        prev = v;
    }
    assert_eq!(prev, VelocityCommand::new(-vehicle.max_v, -vehicle.max_w));
}

#[test]
fn no_tunnelling_through_a_one_cell_wall_at_high_speed() {
    let mut map = room(200, 60, 0.05);
    // A one-cell wall at x ∈ [5.0, 5.05).
    for y in 0..60 {
        set(&mut map, 100, y, Cell::Occupied);
    }
    let mut w = world(map, 1, fixed(&[[4.0, 1.5, 0.0]]), snappy());
    // 40 m/s × 0.1 s = 4 m in one step: the target would be far beyond the wall.
    ok(w.step(0.1, &[VelocityCommand::new(40.0, 0.0)]));
    let p = ok(w.true_pose(0));
    let contact = 5.0 - 0.2;
    assert!(
        p.x <= contact + 1e-9 && p.x > contact - 1e-3,
        "stopped at {}",
        p.x
    );
    assert_eq!(ok(w.collisions(0)), 1);
    assert_eq!(ok(w.state(0)).velocity, VelocityCommand::STOP);
    // Backing away is allowed and is not a collision.
    ok(w.step(0.1, &[VelocityCommand::new(-1.0, 0.0)]));
    assert!(ok(w.true_pose(0)).x < p.x);
    assert_eq!(ok(w.collisions(0)), 1);
}

#[test]
fn unknown_cells_stop_robots_like_walls() {
    let mut map = room(100, 40, 0.05);
    for y in 0..40 {
        set(&mut map, 60, y, Cell::Unknown);
    }
    let mut w = world(map, 1, fixed(&[[1.0, 1.0, 0.0]]), snappy());
    for _ in 0..20 {
        ok(w.step(0.1, &[VelocityCommand::new(2.0, 0.0)]));
    }
    assert!(ok(w.true_pose(0)).x <= 3.0 - 0.2 + 1e-9);
    assert!(ok(w.collisions(0)) >= 1);
}

#[test]
fn robots_never_overlap() {
    // Four robots driven at each other (and spinning) in a small room.
    let starts = [
        [1.0, 1.0, 0.0],
        [3.0, 1.0, PI],
        [2.0, 2.0, -FRAC_PI_2],
        [2.0, 0.4, FRAC_PI_2],
    ];
    let mut w = world(room(80, 60, 0.05), 4, fixed(&starts), snappy());
    let r = w.config().vehicle.radius;
    for k in 0..60 {
        let turn = if k % 10 < 5 { 0.3 } else { -0.3 };
        let cmds = [
            VelocityCommand::new(3.0, turn),
            VelocityCommand::new(3.0, -turn),
            VelocityCommand::new(2.0, turn),
            VelocityCommand::new(2.5, 0.0),
        ];
        ok(w.step(0.1, &cmds));
        for i in 0..4 {
            for j in i + 1..4 {
                let d = ok(w.true_pose(i)).distance(&ok(w.true_pose(j)));
                assert!(d >= 2.0 * r - 1e-9, "robots {i} and {j} overlap: {d}");
            }
        }
    }
    let total: u64 = (0..4).map(|i| ok(w.collisions(i))).sum();
    assert!(total > 0, "the scenario should have produced contacts");
}

#[test]
fn odometry_is_exact_without_noise() {
    let config = WorldConfig {
        robots: 1,
        start: fixed(&[[5.0, 5.0, 0.3]]),
        odometry: OdometryConfig { k_r: 0.0, k_l: 0.0 },
        ..WorldConfig::default()
    };
    let mut w = ok(World::new(room(200, 200, 0.05), config));
    for k in 0..100 {
        ok(w.step(
            0.1,
            &[VelocityCommand::new(0.8, if k < 50 { 0.5 } else { -0.7 })],
        ));
    }
    let s = ok(w.state(0));
    assert_eq!(s.true_pose, s.odom_pose);
    assert_eq!(ok(w.odometry(0)).covariance, [[0.0; 3]; 3]);
}

/// Runs `runs` seeds of a robot driving straight for `steps` steps of 0.1 s at 0.5 m/s; returns
/// per run the odometry error `(dx, dy, dyaw)` and the final predicted covariance.
fn straight_runs(runs: u64, steps: usize) -> (Vec<[f64; 3]>, [[f64; 3]; 3]) {
    let mut errors = Vec::new();
    let mut cov = [[0.0; 3]; 3];
    for seed in 0..runs {
        let config = WorldConfig {
            robots: 1,
            seed,
            start: fixed(&[[1.0, 5.0, 0.0]]),
            vehicle: snappy(),
            odometry: OdometryConfig {
                k_r: 1e-5,
                k_l: 1e-5,
            },
            ..WorldConfig::default()
        };
        let mut w = ok(World::new(room(500, 200, 0.05), config));
        for _ in 0..steps {
            ok(w.step(0.1, &[VelocityCommand::new(0.5, 0.0)]));
        }
        let s = ok(w.state(0));
        errors.push([
            s.odom_pose.x - s.true_pose.x,
            s.odom_pose.y - s.true_pose.y,
            wrap_angle(s.odom_pose.yaw - s.true_pose.yaw),
        ]);
        cov = ok(w.odometry(0)).covariance;
    }
    (errors, cov)
}

#[test]
fn odometry_drift_grows_with_distance_and_matches_the_covariance() {
    let mean_sq =
        |e: &[[f64; 3]], k: usize| e.iter().map(|v| v[k] * v[k]).sum::<f64>() / e.len() as f64;
    let (short, _) = straight_runs(200, 20);
    let (long, cov) = straight_runs(200, 160);
    let err = |e: &[[f64; 3]]| mean_sq(e, 0) + mean_sq(e, 1);
    assert!(
        err(&long) > 4.0 * err(&short),
        "drift {} vs {}",
        err(&long),
        err(&short)
    );
    // Empirical variances agree with the first-order propagated covariance (200 runs: ~10 %
    // sampling error on a variance; 30 % is about three standard errors). The heading error is
    // kept small (k = 1e-5) so the second-order terms the propagation drops stay negligible.
    let var = |e: &[[f64; 3]], k: usize| {
        let m = e.iter().map(|v| v[k]).sum::<f64>() / e.len() as f64;
        e.iter().map(|v| (v[k] - m) * (v[k] - m)).sum::<f64>() / (e.len() - 1) as f64
    };
    for (k, row) in cov.iter().enumerate() {
        let ratio = var(&long, k) / row[k];
        assert!(
            (0.7..1.3).contains(&ratio),
            "axis {k}: empirical/predicted = {ratio}"
        );
    }
    // Along a straight line lateral uncertainty outgrows longitudinal (the heading error
    // integrates), as the seed notes say.
    assert!(cov[1][1] > cov[0][0]);
}

/// Expected range from `(x, y)` at world angle `a` to the inner faces of a box `[x0, x1] × [y0, y1]`.
fn box_range(x: f64, y: f64, a: f64, b: [f64; 4]) -> f64 {
    let (s, c) = a.sin_cos();
    let mut t = f64::INFINITY;
    if c > 1e-12 {
        t = t.min((b[1] - x) / c);
    }
    if c < -1e-12 {
        t = t.min((b[0] - x) / c);
    }
    if s > 1e-12 {
        t = t.min((b[3] - y) / s);
    }
    if s < -1e-12 {
        t = t.min((b[2] - y) / s);
    }
    t
}

fn noiseless_laser() -> LaserConfig {
    LaserConfig {
        noise_sigma: 0.0,
        ..LaserConfig::default()
    }
}

#[test]
fn laser_ranges_are_exact_in_a_box() {
    // 3 m × 2 m interior: walls are the outer cells, so the inner faces are at 0.05 and 2.95 / 1.95.
    let config = WorldConfig {
        robots: 1,
        start: fixed(&[[1.23, 0.77, 0.4]]),
        laser: noiseless_laser(),
        ..WorldConfig::default()
    };
    let mut w = ok(World::new(room(60, 40, 0.05), config));
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let scan = ok(w.scan(0, &mut rng));
    assert_eq!(scan.ranges.len(), 360);
    for (i, r) in scan.ranges.iter().enumerate() {
        let expected = box_range(1.23, 0.77, 0.4 + scan.angle(i), [0.05, 2.95, 0.05, 1.95]);
        assert!(
            (f64::from(*r) - expected).abs() < 1e-5,
            "beam {i}: {r} vs {expected}"
        );
    }
}

#[test]
fn laser_offset_and_max_range() {
    // A long corridor: beams along it see no wall within 2 m and report no return.
    let config = WorldConfig {
        robots: 1,
        start: fixed(&[[1.0, 0.5, 0.0]]),
        laser: LaserConfig {
            beams: 4,
            range_max: 2.0,
            offset: [0.1, 0.0, FRAC_PI_2],
            ..noiseless_laser()
        },
        ..WorldConfig::default()
    };
    let mut w = ok(World::new(room(200, 20, 0.05), config));
    let scan = ok(w.scan(0, &mut ChaCha8Rng::seed_from_u64(2)));
    // Sensor at (1.1, 0.5) facing +y; beams at -π, -π/2, 0, π/2 in the sensor frame map to world
    // angles -π/2 (down), 0 (along +x), π/2 (up), π (back along -x).
    assert!((f64::from(scan.ranges[0]) - 0.45).abs() < 1e-5);
    assert_eq!(scan.ranges[1], f32::INFINITY);
    assert!((f64::from(scan.ranges[2]) - 0.45).abs() < 1e-5);
    assert!((f64::from(scan.ranges[3]) - 1.05).abs() < 1e-5);
}

#[test]
fn laser_sees_other_robots_as_discs() {
    let config = WorldConfig {
        robots: 2,
        start: fixed(&[[1.0, 1.0, 0.0], [2.5, 1.0, 0.0]]),
        laser: LaserConfig {
            beams: 4,
            ..noiseless_laser()
        },
        ..WorldConfig::default()
    };
    let mut w = ok(World::new(room(100, 40, 0.05), config));
    let scan = ok(w.scan(0, &mut ChaCha8Rng::seed_from_u64(3)));
    // Beam 2 points along +x at the other robot: 1.5 m between centres minus its 0.2 m radius.
    assert!(
        (f64::from(scan.ranges[2]) - 1.3).abs() < 1e-6,
        "{}",
        scan.ranges[2]
    );
}

#[test]
fn dropout_and_noise_statistics() {
    let config = WorldConfig {
        robots: 1,
        start: fixed(&[[2.0, 2.0, 0.0]]),
        laser: LaserConfig {
            noise_sigma: 0.05,
            dropout: 0.3,
            ..LaserConfig::default()
        },
        ..WorldConfig::default()
    };
    let mut w = ok(World::new(room(80, 80, 0.05), config));
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let (mut dropped, mut total) = (0usize, 0usize);
    let (mut sum, mut sum2, mut n) = (0.0, 0.0, 0usize);
    for _ in 0..20 {
        let scan = ok(w.scan(0, &mut rng));
        for (i, r) in scan.ranges.iter().enumerate() {
            total += 1;
            if !r.is_finite() {
                dropped += 1;
                continue;
            }
            let e = f64::from(*r) - box_range(2.0, 2.0, scan.angle(i), [0.05, 3.95, 0.05, 3.95]);
            sum += e;
            sum2 += e * e;
            n += 1;
        }
    }
    let rate = dropped as f64 / total as f64;
    assert!((rate - 0.3).abs() < 0.02, "dropout rate {rate}");
    let mean = sum / n as f64;
    let sd = (sum2 / n as f64 - mean * mean).sqrt();
    assert!(mean.abs() < 0.003, "noise mean {mean}");
    assert!((sd - 0.05).abs() < 0.003, "noise sd {sd}");
}

fn run_bytes(seed: u64) -> Vec<u8> {
    let mut map = room(120, 120, 0.05);
    for y in 20..100 {
        set(&mut map, 60, y, Cell::Occupied);
    }
    let config = WorldConfig {
        robots: 3,
        seed,
        laser: LaserConfig {
            dropout: 0.05,
            ..LaserConfig::default()
        },
        ..WorldConfig::default()
    };
    let mut w = ok(World::new(map, config));
    let mut rngs: Vec<ChaCha8Rng> = (0..3)
        .map(|i| crate::rng::stream(seed, crate::rng::PURPOSE_LASER, i))
        .collect();
    let mut out = Vec::new();
    for k in 0..50 {
        let cmds: Vec<VelocityCommand> = (0..3)
            .map(|i| VelocityCommand::new(0.8, ((k + i) % 7) as f64 * 0.2 - 0.6))
            .collect();
        ok(w.step(0.1, &cmds));
        for (i, rng) in rngs.iter_mut().enumerate() {
            let s = ok(w.state(i));
            for v in [
                s.true_pose.x,
                s.true_pose.y,
                s.true_pose.yaw,
                s.odom_pose.x,
                s.odom_pose.y,
                s.odom_pose.yaw,
            ] {
                out.extend_from_slice(&v.to_le_bytes());
            }
            for r in ok(w.scan(i, rng)).ranges {
                out.extend_from_slice(&r.to_le_bytes());
            }
            let e = ok(w.pose_estimate(i, rng));
            out.extend_from_slice(&e.x.to_le_bytes());
        }
    }
    out
}

#[test]
fn same_seed_same_bytes() {
    let a = run_bytes(11);
    assert_eq!(a, run_bytes(11));
    assert_ne!(a, run_bytes(12));
}

#[test]
fn a_full_scan_covers_a_small_room() {
    let config = WorldConfig {
        robots: 1,
        start: fixed(&[[1.0, 1.0, 0.0]]),
        laser: noiseless_laser(),
        ..WorldConfig::default()
    };
    let mut w = ok(World::new(room(40, 40, 0.05), config));
    let reachable = ok(w.reachable_free_cells([1.0, 1.0]));
    let before = ok(w.coverage(&reachable));
    assert_eq!(before.observed, 0);
    assert_eq!(before.t50, None);
    ok(w.step(0.5, &[VelocityCommand::STOP]));
    ok(w.scan(0, &mut ChaCha8Rng::seed_from_u64(5)));
    let c = ok(w.coverage(&reachable));
    // Every interior cell but the corners a disc cannot reach into.
    let interior = 38 * 38;
    assert!(
        c.reachable < interior && c.reachable > interior * 9 / 10,
        "{}",
        c.reachable
    );
    assert!(c.fraction > 0.97, "coverage {}", c.fraction);
    assert_eq!(c.overlap, 0.0);
    assert_eq!(c.t50, Some(0.5));
}

#[test]
fn overlap_counts_cells_seen_by_more_than_one_robot() {
    // Two 2 m rooms joined by nothing: robot 0 in the left one, robot 1 in the right one. Each
    // sees only its own room, so no observed cell has two observers.
    let mut map = room(80, 40, 0.05);
    for y in 0..40 {
        set(&mut map, 40, y, Cell::Occupied);
    }
    let config = WorldConfig {
        robots: 2,
        start: fixed(&[[1.0, 1.0, 0.0], [3.0, 1.0, 0.0]]),
        laser: noiseless_laser(),
        ..WorldConfig::default()
    };
    let mut w = ok(World::new(map.clone(), config));
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    ok(w.scan(0, &mut rng));
    ok(w.scan(1, &mut rng));
    // The mask: both rooms' free cells.
    let Some(both) = Grid::from_vec(
        *map.geometry(),
        map.data().iter().map(|c| *c == Cell::Free).collect(),
    ) else {
        panic!("mask geometry");
    };
    let c = ok(w.coverage(&both));
    assert!(c.fraction > 0.9, "coverage {}", c.fraction);
    assert_eq!(c.overlap, 0.0);
    // Same two robots side by side in one room: most cells are seen by both.
    let config = WorldConfig {
        robots: 2,
        start: fixed(&[[1.0, 1.0, 0.0], [1.0, 1.5, 0.0]]),
        laser: noiseless_laser(),
        ..WorldConfig::default()
    };
    let mut w = ok(World::new(map, config));
    ok(w.scan(0, &mut rng));
    ok(w.scan(1, &mut rng));
    let c = ok(w.coverage(&both));
    // (Not all: each body hides part of the room from the other.)
    assert!(c.overlap > 0.5 && c.overlap <= 1.0, "overlap {}", c.overlap);
    assert_eq!(c.per_robot.len(), 2);
    // Overlap is shared / observed: with both robots seeing the whole left room, it is the
    // share of the observed cells the second robot saw too.
    let shared = c.per_robot[0] + c.per_robot[1] - c.observed;
    assert!((c.overlap - shared as f64 / c.observed as f64).abs() < 1e-12);
}

#[test]
fn reachable_stops_at_doors_narrower_than_the_robot() {
    // Two 2 m rooms split by a wall at x = 2.0 with a 0.3 m door: too narrow for a 0.4 m robot.
    let mut map = room(80, 40, 0.05);
    for y in 0..40 {
        if !(18..24).contains(&y) {
            set(&mut map, 40, y, Cell::Occupied);
        }
    }
    let w = world(
        map.clone(),
        1,
        fixed(&[[1.0, 1.0, 0.0]]),
        VehicleConfig::default(),
    );
    let reach = ok(w.reachable_free_cells([1.0, 1.0]));
    let g = *reach.geometry();
    let beyond = (0..g.len())
        .filter(|&i| reach.data()[i] && g.coords(i).0 > 40)
        .count();
    assert_eq!(beyond, 0);
    assert!(reach.get(20, 20).copied().unwrap_or(false));
    // The body never covers the corner cell.
    assert!(!reach.get(1, 1).copied().unwrap_or(true));
    // A smaller robot fits through and reaches the other side: 0.08 m and the 0.035 m
    // clearance make 0.23 m of the door's 0.3 m.
    let small = VehicleConfig {
        radius: 0.08,
        ..VehicleConfig::default()
    };
    let w = world(map, 1, fixed(&[[1.0, 1.0, 0.0]]), small);
    let reach = ok(w.reachable_free_cells([1.0, 1.0]));
    assert!(reach.get(60, 20).copied().unwrap_or(false));
    assert!(matches!(
        w.reachable_free_cells([2.02, 0.5]),
        Err(WorldError::PointBlocked { .. })
    ));
}

#[test]
fn automatic_start_places_a_compact_team_without_overlap() {
    let mut map = room(200, 200, 0.05);
    for y in 0..200 {
        if !(90..110).contains(&y) {
            set(&mut map, 100, y, Cell::Occupied);
        }
    }
    for seed in 0..4 {
        let config = WorldConfig {
            robots: 8,
            seed,
            ..WorldConfig::default()
        };
        let w = ok(World::new(map.clone(), config));
        let r = w.config().vehicle.radius;
        let poses: Vec<Pose2> = (0..8).map(|i| ok(w.true_pose(i))).collect();
        let reach = ok(w.reachable_free_cells(poses[0].position()));
        let g = *w.geometry();
        for (i, p) in poses.iter().enumerate() {
            let (cx, cy) = g.world_to_cell(p.x, p.y);
            assert!(
                reach.get(cx, cy).copied().unwrap_or(false),
                "robot {i} not connected"
            );
            for q in &poses[i + 1..] {
                // Bodies at least the default gap (one radius) apart, and close together.
                assert!(p.distance(q) >= 3.0 * r - 1e-9);
                assert!(p.distance(q) < 3.0);
            }
        }
    }
    let near = WorldConfig {
        robots: 3,
        start: StartConfig::Auto {
            near: Some([0.0, 0.0]),
            gap: None,
        },
        ..WorldConfig::default()
    };
    let w = ok(World::new(map.clone(), near));
    // Next to the entry point: the border walls end at 0.05 m and a body keeping its clearance
    // needs its centre 0.285 m out from them (0.40 m from the corner), the team a little more.
    let d0 = ok(w.true_pose(0)).distance(&Pose2::wrapped(0.0, 0.0, 0.0));
    assert!(d0 < 0.65, "{d0}");
    let tiny = WorldConfig {
        robots: 4,
        ..WorldConfig::default()
    };
    assert!(matches!(
        World::new(room(12, 12, 0.05), tiny),
        Err(WorldError::Placement { .. })
    ));
}

#[test]
fn automatic_start_is_in_the_largest_drivable_region() {
    // A 10 m room (x < 10) and, behind a closed wall, a 4 m pocket that fits the team too.
    let mut map = room(300, 200, 0.05);
    for y in 0..200 {
        set(&mut map, 200, y, Cell::Occupied);
    }
    for seed in 0..12 {
        let config = WorldConfig {
            robots: 4,
            seed,
            ..WorldConfig::default()
        };
        let w = ok(World::new(map.clone(), config));
        for i in 0..4 {
            assert!(
                ok(w.true_pose(i)).x < 10.0,
                "seed {seed}: robot {i} in the pocket"
            );
        }
    }
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let mut w = world(
        room(40, 40, 0.05),
        1,
        fixed(&[[1.0, 1.0, 0.0]]),
        VehicleConfig::default(),
    );
    assert!(matches!(
        w.step(0.0, &[VelocityCommand::STOP]),
        Err(WorldError::BadTimeStep(_))
    ));
    assert!(matches!(
        w.step(f64::NAN, &[VelocityCommand::STOP]),
        Err(WorldError::BadTimeStep(_))
    ));
    assert!(matches!(
        w.step(0.1, &[]),
        Err(WorldError::CommandCount { .. })
    ));
    assert!(matches!(w.state(3), Err(WorldError::NoSuchRobot { .. })));
    ok(w.step(0.1, &[VelocityCommand::new(f64::NAN, f64::INFINITY)]));
    assert!(ok(w.true_pose(0)).is_finite());
    let overlapping = WorldConfig {
        robots: 2,
        start: fixed(&[[1.0, 1.0, 0.0], [1.1, 1.0, 0.0]]),
        ..WorldConfig::default()
    };
    assert!(matches!(
        World::new(room(40, 40, 0.05), overlapping),
        Err(WorldError::StartBlocked { robot: 1 })
    ));
    let bad = WorldConfig {
        laser: LaserConfig {
            dropout: 1.5,
            ..LaserConfig::default()
        },
        ..WorldConfig::default()
    };
    assert!(matches!(
        World::new(room(40, 40, 0.05), bad),
        Err(WorldError::InvalidConfig(_))
    ));
}

#[test]
fn config_parses_from_toml_and_rejects_unknown_keys() {
    let text = r#"
        robots = 4
        seed = 9
        [vehicle]
        radius = 0.25
        [laser]
        beams = 180
        dropout = 0.01
        [start]
        mode = "auto"
        near = [1.0, 2.0]
    "#;
    let c: WorldConfig = match toml::from_str(text) {
        Ok(c) => c,
        Err(e) => panic!("{e}"),
    };
    assert_eq!(c.robots, 4);
    assert_eq!(c.vehicle.radius, 0.25);
    assert_eq!(c.vehicle.max_v, VehicleConfig::default().max_v);
    assert_eq!(
        c.start,
        StartConfig::Auto {
            near: Some([1.0, 2.0]),
            gap: None
        }
    );
    assert!(toml::from_str::<WorldConfig>("robts = 3").is_err());
    assert!(toml::from_str::<WorldConfig>("[laser]\nbeam = 3").is_err());
}

#[test]
fn trajectory_is_sampled_at_the_interval() {
    let mut w = world(room(200, 200, 0.05), 1, fixed(&[[2.0, 2.0, 0.0]]), snappy());
    for _ in 0..20 {
        ok(w.step(0.1, &[VelocityCommand::new(0.5, 0.0)]));
    }
    let t = ok(w.trajectory(0));
    let times: Vec<f64> = t.iter().map(|s| s.time).collect();
    assert_eq!(times.len(), 5, "{times:?}");
    for (k, s) in t.iter().enumerate() {
        assert!((s.time - 0.5 * k as f64).abs() < 1e-9);
        assert!((s.pose.x - (2.0 + 0.25 * k as f64)).abs() < 1e-9);
    }
}

mod properties {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

        /// Whatever the commands, bodies never overlap walls or each other.
        #[test]
        fn bodies_stay_legal(cmds in proptest::collection::vec((-60.0f64..60.0, -60.0f64..60.0), 3 * 30)) {
            let mut map = room(60, 60, 0.05);
            for y in 10..50 {
                set(&mut map, 30, y, Cell::Occupied);
            }
            let starts = [[0.6, 0.6, 0.0], [2.4, 0.6, 1.0], [0.6, 2.4, -2.0]];
            let mut w = world(map, 3, fixed(&starts), snappy());
            let blocked = w.blocked.clone();
            for chunk in cmds.chunks(3) {
                let c: Vec<VelocityCommand> = chunk.iter().map(|(v, om)| VelocityCommand::new(*v, *om)).collect();
                ok(w.step(0.1, &c));
                for i in 0..3 {
                    let p = ok(w.true_pose(i));
                    prop_assert!(!blocked.disc_hits(p.x, p.y, 0.2), "robot {} in a wall at {:?}", i, p);
                    for j in i + 1..3 {
                        prop_assert!(p.distance(&ok(w.true_pose(j))) >= 0.4 - 1e-9);
                    }
                }
            }
        }
    }
}

#[test]
fn scan_all_gives_what_scanning_in_turn_gives() {
    // Three robots with the default (noisy, dropping) laser; a wall part-way across the room so
    // that they see different cells. Two scans with motion between, on two threads.
    let mut map = room(120, 80, 0.05);
    for y in 0..50 {
        set(&mut map, 60, y, Cell::Occupied);
    }
    let config = WorldConfig {
        robots: 3,
        start: fixed(&[[1.0, 1.0, 0.0], [4.5, 1.0, 1.0], [3.0, 3.5, -2.0]]),
        ..WorldConfig::default()
    };
    let mut one = ok(World::new(map.clone(), config.clone()));
    let mut all = ok(World::new(map, config));
    let rngs = || -> Vec<ChaCha8Rng> { (0..3).map(ChaCha8Rng::seed_from_u64).collect() };
    let (mut r1, mut r2) = (rngs(), rngs());
    let pool = match rayon::ThreadPoolBuilder::new().num_threads(2).build() {
        Ok(p) => p,
        Err(e) => panic!("pool: {e}"),
    };
    let cmds = [VelocityCommand::new(0.3, 0.2); 3];
    for _ in 0..2 {
        let expected: Vec<LaserScan> = (0..3).map(|i| ok(one.scan(i, &mut r1[i]))).collect();
        let got = ok(pool.install(|| all.scan_all(&mut r2)));
        assert_eq!(got, expected);
        ok(one.step(0.5, &cmds));
        ok(all.step(0.5, &cmds));
    }
    let (a, b) = (one.observations(), all.observations());
    assert_eq!(a.observers(), b.observers());
    assert_eq!(a.first_seen(), b.first_seen());
    for cell in 0..a.observers().len() {
        for robot in 0..3 {
            assert_eq!(a.seen_by(robot, cell), b.seen_by(robot, cell));
        }
    }
    assert!(a.observers().contains(&1) && a.observers().iter().any(|&n| n > 1));
}

#[test]
fn the_coverage_bound_of_a_corridor_is_the_drive_to_within_laser_range_of_its_end() {
    // A 30 m × 1 m corridor at 0.1 m, the robot at its west end, a 10 m laser, 0.5 m/s.
    let w = world(
        room(302, 12, 0.1),
        1,
        fixed(&[[0.5, 0.6, 0.0]]),
        VehicleConfig::default(),
    );
    let reachable = ok(w.reachable_free_cells([0.5, 0.6]));
    // All 3000 free cells: a body with its clearance overlaps even the corner cells.
    assert_eq!(reachable.data().iter().filter(|&&r| r).count(), 3000);
    let b = ok(w.coverage_bound(&reachable, 0.5));
    let t = |v: Option<f64>| v.unwrap_or(f64::NAN);
    // Half the cells lie west of x ≈ 15.1 m: seen from x ≈ 5.1 m, 4.5 m along (9 s).
    assert!((8.6..9.6).contains(&t(b.t50)), "{b:?}");
    // 99 % of them west of x ≈ 29.8 m: seen from x ≈ 19.8 m, 19.2 m along (38.5 s).
    assert!((37.8..39.2).contains(&t(b.t99)), "{b:?}");
    assert!(t(b.t50) < t(b.t90) && t(b.t90) < t(b.t99), "{b:?}");
    // Twice the speed, half the time.
    let fast = ok(w.coverage_bound(&reachable, 1.0));
    assert!((t(fast.t99) - t(b.t99) / 2.0).abs() < 1e-9);
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(w.coverage_bound(&reachable, bad).is_err(), "{bad}");
    }
    let other = ok(
        world(room(40, 40, 0.1), 1, fixed(&[[1.0, 1.0, 0.0]]), snappy())
            .reachable_free_cells([1.0, 1.0]),
    );
    assert!(matches!(
        w.coverage_bound(&other, 0.5),
        Err(WorldError::GeometryMismatch)
    ));
}

#[test]
fn the_coverage_bound_does_not_see_through_walls() {
    // Two 11 m × 1 m arms side by side, a wall between them open only at the far end: the
    // bottom of the second arm is 1.1 m from the start through the wall, but cannot be seen
    // before the robot has driven up the first arm, across, and down the second to within
    // 10 m of the bottom: about 10.7 + 0.6 + 1.0 m, 24.6 s.
    let mut map = room(23, 122, 0.1);
    for y in 0..111 {
        set(&mut map, 11, y, Cell::Occupied);
    }
    let w = world(map, 1, fixed(&[[0.6, 0.6, 0.0]]), VehicleConfig::default());
    let reachable = ok(w.reachable_free_cells([0.6, 0.6]));
    let b = ok(w.coverage_bound(&reachable, 0.5));
    let t99 = b.t99.unwrap_or(f64::NAN);
    assert!((24.0..25.5).contains(&t99), "{b:?}");
    // The first arm and the passage are more than half of it, and seen from the first arm.
    assert!(b.t50.is_some_and(|t| t < 5.0), "{b:?}");
}
