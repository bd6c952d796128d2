//! Writes a CARMEN laser log from the lockstep world, with its true trajectory as TUM: an input
//! for `cairn-sim slam` that the mapper was not tuned on (10 Hz scans a few centimetres apart,
//! the simulator's wheel-odometry noise). One robot wanders reactively (ahead where it is open,
//! turning away where it is not).
//!
//! ```sh
//! cargo run --release -p cairn-sim --example simlog -- maps/aws-robomaker-small-house-world/maps/turtlebot3_waffle_pi/map.yaml out/house 300 1
//! cargo run --release -p cairn-sim -- slam --log out/house.clf --reference out/house.truth.tum --range-max 10 --out out/house-slam
//! ```
#![allow(clippy::unwrap_used)]

use std::fmt::Write as _;

use cairn_core::VelocityCommand;
use cairn_lockstep::world::{LaserConfig, World, WorldConfig};
use cairn_slam::eval::{Stamped, format_tum};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let map = cairn_core::mapio::load_map(std::path::Path::new(&args[1]), None).unwrap();
    let out = &args[2];
    let duration: f64 = args.get(3).map_or(300.0, |s| s.parse().unwrap());
    let seed: u64 = args.get(4).map_or(1, |s| s.parse().unwrap());
    let config = WorldConfig {
        seed,
        laser: LaserConfig {
            beams: 181,
            fov: std::f64::consts::PI,
            ..LaserConfig::default()
        },
        ..WorldConfig::default()
    };
    let range_max = config.laser.range_max;
    let mut world = World::new(map.grid, config).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (dt, scan_every) = (0.05, 2);
    let mut cmd = VelocityCommand::new(0.0, 0.0);
    let mut log = String::from("# CARMEN log from cairn-lockstep (sim/examples/simlog.rs)\n");
    let mut truth = Vec::new();
    let mut turning = 0.0;
    for k in 0..(duration / dt) as u64 {
        if k % scan_every == 0 {
            let scan = world.scan(0, &mut rng).unwrap();
            let odom = world.odometry(0).unwrap().pose;
            let t = world.time();
            let n = scan.ranges.len();
            let _ = write!(log, "FLASER {n}");
            for r in &scan.ranges {
                let r = if r.is_finite() {
                    (*r as f64).min(range_max)
                } else {
                    range_max
                };
                let _ = write!(log, " {r:.3}");
            }
            let _ = writeln!(
                log,
                " {x:.6} {y:.6} {a:.6} {x:.6} {y:.6} {a:.6} {t:.6} sim {t:.6}",
                x = odom.x,
                y = odom.y,
                a = odom.yaw
            );
            truth.push(Stamped {
                t,
                pose: world.true_pose(0).unwrap(),
            });
            // Reactive wandering: the nearest return within ±35° ahead, and which side is open.
            let sector = |lo: f64, hi: f64| {
                (0..n)
                    .filter(|&i| (lo..=hi).contains(&scan.angle(i)))
                    .map(|i| {
                        if scan.ranges[i].is_finite() {
                            scan.ranges[i] as f64
                        } else {
                            range_max
                        }
                    })
                    .fold(range_max, f64::min)
            };
            let ahead = sector(-0.6, 0.6);
            let (left, right) = (sector(0.3, 1.5), sector(-1.5, -0.3));
            if turning > 0.0 {
                turning -= dt * scan_every as f64;
            } else if ahead < 0.7 {
                turning = rng.random_range(0.8..2.5);
                let w = if left > right { 0.8 } else { -0.8 };
                cmd = VelocityCommand::new(0.0, w);
            } else {
                let steer = 0.6 * (left - right) / (left + right).max(0.1);
                cmd = VelocityCommand::new(0.4, steer + rng.random_range(-0.2..0.2));
            }
        }
        world.step(dt, &[cmd]).unwrap();
    }
    std::fs::write(format!("{out}.clf"), log).unwrap();
    std::fs::write(format!("{out}.truth.tum"), format_tum(&truth)).unwrap();
    println!(
        "{} scans, {:.0} m driven, {} collisions",
        truth.len(),
        world.distance_driven(0).unwrap(),
        world.collisions(0).unwrap()
    );
}
