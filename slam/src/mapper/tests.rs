//! The mapper on synthetic scans of a room: drift, kidnapping, bad input.
use super::*;

/// Walls of a 10 m × 6 m room with two boxes, as segments.
fn walls() -> Vec<[[f64; 2]; 2]> {
    let mut w = Vec::new();
    let mut rect = |x0: f64, y0: f64, x1: f64, y1: f64| {
        w.push([[x0, y0], [x1, y0]]);
        w.push([[x1, y0], [x1, y1]]);
        w.push([[x1, y1], [x0, y1]]);
        w.push([[x0, y1], [x0, y0]]);
    };
    // Off the cell boundaries of a 0.05 m grid, as real walls are.
    rect(-4.987, -3.013, 5.011, 2.991);
    rect(-2.017, -0.613, -1.009, 0.387);
    rect(1.513, 0.487, 2.311, 1.089);
    w
}

/// A 181-beam scan from `pose`: the nearest wall along each beam.
fn scan(pose: Pose2, walls: &[[[f64; 2]; 2]]) -> LaserScan {
    let n = 181;
    let inc = std::f64::consts::PI / (n - 1) as f64;
    let ranges = (0..n)
        .map(|i| {
            let a = pose.yaw - std::f64::consts::FRAC_PI_2 + i as f64 * inc;
            let (dx, dy) = (a.cos(), a.sin());
            let mut best = f64::INFINITY;
            for [p, q] in walls {
                let (ex, ey) = (q[0] - p[0], q[1] - p[1]);
                let den = dx * ey - dy * ex;
                if den.abs() < 1e-12 {
                    continue;
                }
                let (wx, wy) = (p[0] - pose.x, p[1] - pose.y);
                let t = (wx * ey - wy * ex) / den;
                let u = (wx * dy - wy * dx) / den;
                if t > 0.0 && (0.0..=1.0).contains(&u) {
                    best = best.min(t);
                }
            }
            best as f32
        })
        .collect();
    LaserScan {
        angle_min: -std::f64::consts::FRAC_PI_2,
        angle_increment: inc,
        range_max: 30.0,
        ranges,
    }
}

/// A loop around the room: out along y = -1.8, back along y = 1.9.
fn path() -> Vec<Pose2> {
    let mut p = Vec::new();
    for i in 0..70 {
        p.push(Pose2::new(-3.5 + 0.1 * i as f64, -1.8, 0.0));
    }
    for i in 0..16 {
        let a = -std::f64::consts::FRAC_PI_2 + std::f64::consts::PI * i as f64 / 16.0;
        p.push(Pose2::wrapped(
            3.5 + 1.85 * a.cos(),
            0.05 + 1.85 * a.sin(),
            a + std::f64::consts::FRAC_PI_2,
        ));
    }
    for i in 0..70 {
        p.push(Pose2::new(3.5 - 0.1 * i as f64, 1.9, std::f64::consts::PI));
    }
    p
}

#[test]
fn matching_beats_biased_odometry_around_a_room() {
    let walls = walls();
    let truth = path();
    let mut odom = truth[0];
    let mut slam = Slam::new(SlamConfig::default(), truth[0]).expect("valid");
    let mut worst_odom: f64 = 0.0;
    let mut worst: f64 = 0.0;
    for (i, t) in truth.iter().enumerate() {
        if i > 0 {
            let mut d = between(truth[i - 1], *t);
            d.x *= 1.03; // wheel scale error
            d.yaw += 0.004; // heading drift
            odom = compose(odom, d);
        }
        let out = slam
            .add_scan(i as f64 * 0.5, odom, &scan(*t, &walls))
            .expect("accepted");
        worst_odom = worst_odom.max(odom.distance(t));
        worst = worst.max(out.pose.distance(t));
    }
    slam.optimise();
    let graph_worst = slam
        .trajectory()
        .iter()
        .map(|(t, p)| p.distance(&truth[(t / 0.5).round() as usize]))
        .fold(0.0, f64::max);
    let c = slam.counters();
    assert!(worst_odom > 2.0, "the odometry drifts: {worst_odom}");
    // Measured: 0.076 m online and after optimisation (0.38 m before the field placed hits
    // within their cells), against the odometry's 2.46 m, with 3 % scale error and 0.004 rad
    // a step of heading drift over a 15 m loop. With perfect odometry the pose still strays
    // to 0.053 m online (0.046 m after optimisation; 0.17 and 0.20 m before): not zero yet
    // (docs/tuning.md#slam).
    assert!(
        worst < worst_odom / 20.0,
        "online {worst}, odometry {worst_odom}"
    );
    assert!(
        graph_worst < worst_odom / 20.0,
        "after optimisation {graph_worst}: {c:?}"
    );
    assert_eq!(c.match_failures, 0, "{c:?}");
    assert!(c.loops_accepted > 0, "{c:?}");
}

#[test]
fn a_kidnapped_robot_stops_mapping_and_is_found_again() {
    let walls = walls();
    let path = path();
    // At step 40 the robot is carried 1.1 m back and sideways and turned by 0.3 rad; the
    // odometry does not notice and goes on as if it had driven straight. It then drives the
    // rest of its way (straight ahead, in free space) from there.
    let at = 40;
    let carried = Pose2::new(-0.5, -1.3, 0.3);
    let truth: Vec<Pose2> = (0..70)
        .map(|i| match i < at {
            true => path[i],
            false => carried.compose(path[at].between(path[i])),
        })
        .collect();
    let mut slam = Slam::new(SlamConfig::default(), truth[0]).expect("valid");
    let mut odom = truth[0];
    let mut sources = Vec::new();
    let mut nodes_while_lost = 0;
    for (i, t) in truth.iter().enumerate() {
        if i > 0 {
            odom = odom.compose(path[i - 1].between(path[i]));
        }
        let before = slam.node_count();
        let out = slam
            .add_scan(i as f64 * 0.5, odom, &scan(*t, &walls))
            .expect("accepted");
        if slam.lost() || out.source == Source::MatchFailed {
            nodes_while_lost += slam.node_count() - before;
        }
        sources.push((out.source, out.pose.distance(t)));
    }
    let failed = sources
        .iter()
        .filter(|s| s.0 == Source::MatchFailed)
        .count();
    let found = sources.iter().position(|s| s.0 == Source::Relocalised);
    assert!(failed >= 3, "the kidnap is noticed: {sources:?}");
    assert_eq!(nodes_while_lost, 0, "nothing is inserted while lost");
    let found = found.expect("found again");
    assert!(found < at + 8, "found again soon: at scan {found}");
    // From then on the pose follows the truth again.
    let worst = sources[found..].iter().map(|s| s.1).fold(0.0, f64::max);
    assert!(worst < 0.15, "after relocalising: {worst} ({sources:?})");
    assert_eq!(slam.counters().relocalisations, 1);
}

#[test]
fn bad_input_is_refused_or_harmless() {
    let walls = walls();
    let mut slam = Slam::new(SlamConfig::default(), Pose2::default()).expect("valid");
    let good = scan(Pose2::default(), &walls);
    assert!(slam.add_scan(0.0, Pose2::default(), &good).is_ok());
    assert_eq!(
        slam.add_scan(1.0, Pose2::new(f64::NAN, 0.0, 0.0), &good),
        Err(Refused::NonFinite)
    );
    assert_eq!(
        slam.add_scan(f64::INFINITY, Pose2::default(), &good),
        Err(Refused::NonFinite)
    );
    assert_eq!(
        slam.add_scan(-1.0, Pose2::default(), &good),
        Err(Refused::Backwards)
    );
    assert_eq!(slam.counters().rejected, 3);
    // NaN, zero, infinite, negative and max ranges: no points to match, the pose is the
    // odometry's, nothing panics.
    for bad in [f32::NAN, 0.0, f32::INFINITY, -1.0, 30.0] {
        let mut s = good.clone();
        s.ranges.iter_mut().for_each(|r| *r = bad);
        let out = slam
            .add_scan(2.0, Pose2::new(0.2, 0.0, 0.0), &s)
            .expect("accepted");
        assert!(out.pose.is_finite());
        assert_ne!(out.source, Source::Matched);
    }
    assert_eq!(slam.node_count(), 1);
}
