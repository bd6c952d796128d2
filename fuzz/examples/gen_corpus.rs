//! Writes the seed corpus of the byte-level fuzz targets (`fuzz/seeds/<target>/`) from real
//! messages: one or more valid messages of every kind, `cairn_proto::samples` (also written by
//! `proto/examples/dump_sample.rs`), and the tiles three agents would publish after laser scans
//! of the TurtleBot3 office map shipped in `maps/` (ray-marched against the map, inserted into
//! `OccupancyMap`s, converted with the transport's `tile_to_wire`).
//!
//! Usage (from `fuzz/`): `cargo run --release --example gen_corpus [-- <out dir>]`; the default
//! out dir is `seeds`. Deterministic: the same files every run.

use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::{env, fs};

use cairn_core::Cell;
use cairn_core::fleet::RobotId;
use cairn_core::occupancy::{OccupancyMap, Scan};
use cairn_fuzz::input::{keyed_own, keyed_raw, push_tile_record};
use cairn_fuzz::wire::{RESOLUTION, tile_to_wire};
use cairn_proto::v1::*;
use cairn_proto::{
    AnyMessage, HasHeader, MessageKind, RejectCounter, RejectReason, encode_checked, samples,
};

type Res<T = ()> = Result<T, Box<dyn std::error::Error>>;

fn header(kind: SenderKind, id: u32, seq: u64) -> Header {
    Header::new(kind, id, seq, 12.5 + seq as f64 * 0.1)
        .with_incarnation(0x5eed_0000 + u64::from(id))
}

/// One of the shared samples, with this corpus's header.
fn restamped<M: HasHeader>(mut m: M, kind: SenderKind, id: u32, seq: u64) -> M {
    m.set_header(header(kind, id, seq));
    m
}

fn pose(x: f64, y: f64, yaw: f64) -> Option<Pose2D> {
    Some(Pose2D { x, y, yaw })
}

fn pt(x: f64, y: f64) -> Option<Point2D> {
    Some(Point2D { x, y })
}

fn cov() -> Option<Covariance3> {
    Some(Covariance3 {
        m: vec![0.01, 0.001, 0.0, 0.001, 0.02, 0.0, 0.0, 0.0, 0.005],
    })
}

/// Valid messages of every kind except tiles (which come from the map).
fn messages() -> Vec<AnyMessage> {
    let mut rejected = RejectCounter::new();
    rejected.add(RejectReason::Malformed, 3);
    rejected.add(RejectReason::Spoofed, 1);
    let mut digest_tiles = Vec::new();
    for layer in [0u32, 1, 2] {
        for (x, y) in [(-1, -1), (-1, 0), (0, 0), (0, 1), (1, 0)] {
            digest_tiles.push(TileVersion {
                layer,
                tile_x: x,
                tile_y: y,
                version: u64::from(layer) * 10 + 3,
            });
        }
    }
    vec![
        AnyMessage::Odometry(restamped(samples::odometry(), SenderKind::Robot, 7, 42)),
        AnyMessage::Odometry(Odometry {
            header: Some(header(SenderKind::Simulator, 0, 43)),
            robot: 2,
            pose: pose(-10.0, 4.0, -PI),
            v: -0.1,
            w: 1.5,
            covariance: cov(),
        }),
        AnyMessage::LaserScan(restamped(
            samples::laser_scan(),
            SenderKind::Simulator,
            0,
            3,
        )),
        AnyMessage::LaserScan(LaserScan {
            header: Some(header(SenderKind::Simulator, 0, 4)),
            robot: 1,
            angle_min: -PI,
            angle_increment: 2.0 * PI / 360.0,
            range_min: 0.12,
            range_max: 3.5,
            ranges: (0..360)
                .map(|i| match i % 17 {
                    0 => f32::INFINITY,
                    5 => f32::NAN,
                    _ => 0.5 + (i as f32 * 0.37) % 2.9,
                })
                .collect(),
            sensor_offset: pose(0.05, 0.0, 0.0),
        }),
        AnyMessage::VelocityCommand(VelocityCommand {
            header: Some(header(SenderKind::Robot, 3, 7)),
            robot: 3,
            v: 0.22,
            w: -0.5,
            timeout: 0.5,
        }),
        AnyMessage::PoseEstimate(PoseEstimate {
            header: Some(header(SenderKind::Robot, 4, 11)),
            robot: 4,
            pose: pose(3.0, 2.0, 0.1),
            covariance: cov(),
        }),
        AnyMessage::RobotStatus(RobotStatus {
            header: Some(header(SenderKind::Robot, 5, 2)),
            robot: 5,
            state: RobotState::Exploring as i32,
            mode: DecisionMode::Coordinated as i32,
            pose: pose(1.0, 1.0, 0.0),
            target: Some(TargetRef {
                target_id: 12,
                viewpoint: pt(2.0, 3.0),
                epoch: 1,
                round: 9,
            }),
            scans_inserted: 120,
            tiles_sent: 40,
            tiles_merged: 33,
            distance: 12.75,
            rejected: rejected.to_wire(),
            localization_lost: false,
            map_rebuilds: 2,
        }),
        AnyMessage::TileDelta(restamped(samples::tile(), SenderKind::Robot, 7, 9)),
        AnyMessage::MapDigest(MapDigest {
            header: Some(header(SenderKind::Robot, 1, 20)),
            holder: 1,
            tiles: digest_tiles.clone(),
        }),
        AnyMessage::TileRequest(TileRequest {
            header: Some(header(SenderKind::Robot, 2, 21)),
            requester: 2,
            wanted: digest_tiles[3..7].to_vec(),
        }),
        AnyMessage::BidReport(BidReport {
            header: Some(header(SenderKind::Robot, 1, 30)),
            objective: 0x5eed,
            robot: 1,
            epoch: 2,
            round: 14,
            map_stamp: 12.0,
            position: pt(1.0, -1.0),
            targets: (0..5)
                .map(|i| BidTarget {
                    id: i,
                    centroid: pt(f64::from(i), 2.0),
                    viewpoint: pt(f64::from(i) - 0.5, 1.5),
                    size: 10 + i,
                    information_gain: 30.0 * f64::from(i + 1),
                    path_cost: if i == 4 {
                        f64::INFINITY
                    } else {
                        2.0 * f64::from(i)
                    },
                    utility: if i == 4 {
                        f64::NEG_INFINITY
                    } else {
                        30.0 * f64::from(i + 1) - 2.0 * f64::from(i)
                    },
                })
                .collect(),
        }),
        AnyMessage::Assignment(Assignment {
            header: Some(header(SenderKind::Coordinator, 1, 14)),
            coordinator: 1,
            epoch: 2,
            round: 14,
            targets: 2,
            entries: vec![
                AssignmentEntry {
                    robot: 0,
                    target_id: 3,
                    viewpoint: pt(2.5, 1.5),
                    centroid: pt(3.0, 2.0),
                },
                AssignmentEntry {
                    robot: 2,
                    target_id: 1,
                    viewpoint: pt(-2.0, 0.5),
                    centroid: pt(-2.5, 1.0),
                },
            ],
            unassigned: vec![1],
            released: vec![5],
        }),
        AnyMessage::Intent(Intent {
            header: Some(header(SenderKind::Robot, 2, 5)),
            robot: 2,
            target_id: 0,
            viewpoint: pt(1.0, 2.0),
            centroid: pt(1.5, 2.5),
            valid_for: 5.0,
        }),
        AnyMessage::GroundTruth(GroundTruth {
            header: Some(header(SenderKind::Simulator, 0, 100)),
            sim_time: 10.0,
            robots: (0..3)
                .map(|r| RobotTruth {
                    robot: r,
                    pose: pose(f64::from(r), 0.5, 0.2),
                    v: 0.2,
                    w: 0.0,
                    alive: r != 2,
                })
                .collect(),
            coverage: 0.42,
            reachable_cells: 123_456,
        }),
    ]
}

/// The subject robot of a message (for its own key).
fn subject(m: &AnyMessage) -> u16 {
    let id = match m {
        AnyMessage::Odometry(m) => m.robot,
        AnyMessage::LaserScan(m) => m.robot,
        AnyMessage::VelocityCommand(m) => m.robot,
        AnyMessage::PoseEstimate(m) => m.robot,
        AnyMessage::RobotStatus(m) => m.robot,
        AnyMessage::TileDelta(m) => m.layer,
        AnyMessage::MapDigest(m) => m.holder,
        AnyMessage::TileRequest(m) => m.requester,
        AnyMessage::BidReport(m) => m.robot,
        AnyMessage::Intent(m) => m.robot,
        AnyMessage::Assignment(_) | AnyMessage::GroundTruth(_) => 0,
    };
    id as u16
}

/// The tiles three agents publish while scanning the office map: per robot, in publish order,
/// `(robot, encoded TileDelta)`.
fn office_tiles(root: &Path) -> Res<Vec<(u8, Vec<u8>)>> {
    let loaded =
        cairn_core::mapio::load_map(&root.join("maps/turtlebot3/maps/map_office_raw.yaml"), None)?;
    let grid = loaded.grid;
    let g = *grid.geometry();
    let occupied = |wx: f64, wy: f64| -> Option<bool> {
        let (cx, cy) = g.world_to_cell(wx, wy);
        grid.get(cx, cy).map(|c| *c == Cell::Occupied)
    };
    let free_around = |wx: f64, wy: f64| -> bool {
        let (cx, cy) = g.world_to_cell(wx, wy);
        (-4..=4).all(|dx| (-4..=4).all(|dy| grid.get(cx + dx, cy + dy) == Some(&Cell::Free)))
    };
    // Starting points: free cells spread over the map, deterministic.
    let mut starts = Vec::new();
    let (w, h) = (f64::from(g.width), f64::from(g.height));
    'outer: for fy in [0.3, 0.5, 0.7, 0.4, 0.6] {
        for k in 0..200 {
            let fx = 0.2 + 0.003 * f64::from(k);
            let wx = g.origin[0] + fx * w * g.resolution;
            let wy = g.origin[1] + fy * h * g.resolution;
            if free_around(wx, wy) {
                starts.push([wx, wy]);
                if starts.len() == 3 {
                    break 'outer;
                }
                continue 'outer;
            }
        }
    }
    if starts.len() < 3 {
        return Err("too few free starting points on the office map".into());
    }
    let (range_min, range_max) = (0.12, 3.5);
    let beams = 360;
    let mut out = Vec::new();
    let mut map = OccupancyMap::new(RESOLUTION, [0.0, 0.0])?;
    for (r, start) in starts.iter().enumerate() {
        let robot = RobotId(r as u32);
        let mut seq = 0;
        for step in 0..4 {
            let yaw = 0.4 * f64::from(step) + r as f64;
            let x = start[0] + 0.3 * f64::from(step) * yaw.cos();
            let y = start[1] + 0.3 * f64::from(step) * yaw.sin();
            if occupied(x, y) != Some(false) {
                break;
            }
            let ranges = (0..beams)
                .map(|i| {
                    let a = yaw - PI + 2.0 * PI * f64::from(i) / f64::from(beams);
                    let mut d = range_min;
                    while d < range_max {
                        match occupied(x + d * a.cos(), y + d * a.sin()) {
                            Some(true) => return d as f32,
                            None => return f32::NAN,
                            Some(false) => d += g.resolution * 0.5,
                        }
                    }
                    f32::INFINITY
                })
                .collect();
            let scan = Scan {
                angle_min: -PI,
                angle_increment: 2.0 * PI / f64::from(beams),
                range_min,
                range_max,
                ranges,
            };
            let up = map.insert_scan(robot, [x, y, yaw], &scan)?;
            for t in up.tiles {
                let d = map.tile_delta(robot, t).ok_or("changed tile is held")?;
                seq += 1;
                let w = tile_to_wire(&d, header(SenderKind::Robot, robot.0, seq), RESOLUTION);
                out.push((r as u8, encode_checked(&w)?));
            }
        }
    }
    Ok(out)
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> Res {
    fs::create_dir_all(dir)?;
    fs::write(dir.join(name), bytes)?;
    Ok(())
}

fn main() -> Res {
    let out = PathBuf::from(env::args().nth(1).unwrap_or_else(|| "seeds".into()));
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let msgs = messages();
    let tiles = office_tiles(&root)?;
    println!("{} office tiles", tiles.len());

    // decode: plain payloads.
    let dir = out.join("decode");
    for (i, m) in msgs.iter().enumerate() {
        write(
            &dir,
            &format!("{i:02}-{}.bin", m.kind().name()),
            &m.encode(),
        )?;
    }
    for (i, (_, t)) in tiles.iter().enumerate().step_by(7).take(6) {
        write(&dir, &format!("office-tile-{i:03}.bin"), t)?;
    }

    // decode_at: each message on its own key, some on other keys, some with raw keys.
    let dir = out.join("decode_at");
    for (i, m) in msgs.iter().enumerate() {
        let kind = m.kind();
        let payload = m.encode();
        let id = subject(m);
        write(
            &dir,
            &format!("{i:02}-{}-own.bin", kind.name()),
            &keyed_own(kind, id, false, &payload),
        )?;
        if matches!(kind, MessageKind::PoseEstimate | MessageKind::TileDelta) {
            write(
                &dir,
                &format!("{i:02}-{}-alt.bin", kind.name()),
                &keyed_own(kind, id, true, &payload),
            )?;
        }
        // Spoofed: another robot's key.
        write(
            &dir,
            &format!("{i:02}-{}-spoofed.bin", kind.name()),
            &keyed_own(kind, id.wrapping_add(1), false, &payload),
        )?;
    }
    for (name, kind, key, m) in [
        (
            "raw-odom",
            MessageKind::Odometry,
            "cairn/f/robot/7/odom",
            &msgs[0],
        ),
        (
            "raw-noncanonical",
            MessageKind::Odometry,
            "cairn/f/robot/007/odom",
            &msgs[0],
        ),
        (
            "raw-assignment",
            MessageKind::Assignment,
            "cairn/fleet-1/coord/assignment",
            &msgs[11],
        ),
        (
            "raw-wrong-key",
            MessageKind::Intent,
            "cairn/f/robot/2/bid",
            &msgs[12],
        ),
        (
            "raw-pull",
            MessageKind::TileDelta,
            "cairn/f/robot/3/map/pull",
            &msgs[7],
        ),
    ] {
        write(
            &dir,
            &format!("{name}.bin"),
            &keyed_raw(kind, key, &m.encode()),
        )?;
    }
    for (i, (r, t)) in tiles.iter().enumerate().step_by(11).take(3) {
        write(
            &dir,
            &format!("office-tile-{i:03}.bin"),
            &keyed_own(MessageKind::TileDelta, u16::from(*r), false, t),
        )?;
    }

    // tile_apply: small batches of the agents' tiles (fuzzing is per input: a few tiles keep
    // it fast): interleaved robots in publish order, each robot's first tiles, a reversed
    // replay on map/pull with duplicates, and the same under small limits (2 robots, 4 tiles).
    let dir = out.join("tile_apply");
    let mut mixed = vec![0x80];
    for (r, t) in tiles.iter().step_by(5).take(12) {
        push_tile_record(&mut mixed, *r, false, t);
    }
    write(&dir, "office-mixed.bin", &mixed)?;
    for robot in 0..3u8 {
        let mut one = vec![0x80];
        for (r, t) in tiles.iter().filter(|(r, _)| *r == robot).take(8) {
            push_tile_record(&mut one, *r, false, t);
        }
        write(&dir, &format!("office-robot-{robot}.bin"), &one)?;
    }
    let mut rev = vec![0x80];
    let some: Vec<_> = tiles.iter().step_by(9).collect();
    for (r, t) in some.iter().rev().chain(some.iter().step_by(2)) {
        push_tile_record(&mut rev, *r, true, t);
    }
    write(&dir, "office-reversed-pull.bin", &rev)?;
    let mut small = vec![0x0d];
    for (r, t) in tiles.iter().step_by(4).take(8) {
        push_tile_record(&mut small, *r, false, t);
    }
    write(&dir, "office-small-limits.bin", &small)?;
    // An int8 tile of another client on our grid (rescaled on receipt), and the 4x4 sample
    // (a foreign grid: refused).
    let mut t8 = TileDelta {
        header: Some(header(SenderKind::Tool, 7, 1)),
        layer: 7,
        tile_x: 0,
        tile_y: -1,
        version: 3,
        geometry: Some(TileGeometry {
            logodds_scale: 0.05,
            ..cairn_fuzz::wire::tile_geometry(RESOLUTION)
        }),
        ..Default::default()
    };
    let q: Vec<i8> = (0..64 * 64)
        .map(|i| [0, 0, -20, 30, 0, -5][i % 6])
        .collect();
    t8.set_cells(&q);
    let mut int8 = vec![0x80];
    push_tile_record(&mut int8, 7, false, &encode_checked(&t8)?);
    push_tile_record(&mut int8, 7, false, &msgs[7].encode());
    push_tile_record(&mut int8, 7, true, &msgs[7].encode());
    write(&dir, "int8-tile.bin", &int8)?;
    println!("wrote seeds to {}", out.display());
    Ok(())
}
