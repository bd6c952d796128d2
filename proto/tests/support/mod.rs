//! Proptest strategies for arbitrary *valid* messages, shared by the integration tests.
#![allow(dead_code, clippy::unwrap_used)]

use std::f64::consts::PI;

use cairn_proto::limits::{MAX_COORD, MAX_ID, MAX_STAMP};
use cairn_proto::v1::*;
use proptest::prelude::*;

pub fn id() -> impl Strategy<Value = u32> {
    prop_oneof![0..=MAX_ID, Just(0), Just(MAX_ID)]
}

pub fn stamp() -> impl Strategy<Value = f64> {
    prop_oneof![0.0..=MAX_STAMP, 0.0..1.0e4, Just(0.0)]
}

pub fn header() -> impl Strategy<Value = Header> {
    (1..=4i32, id(), any::<u64>(), any::<u64>(), stamp()).prop_map(|(k, s, seq, inc, st)| Header {
        protocol_version: cairn_proto::PROTOCOL_VERSION,
        sender_kind: k,
        sender_id: s,
        seq,
        incarnation: inc,
        stamp: st,
    })
}

pub fn coord() -> impl Strategy<Value = f64> {
    prop_oneof![
        -MAX_COORD..=MAX_COORD,
        -100.0..100.0f64,
        Just(MAX_COORD),
        Just(-MAX_COORD)
    ]
}

pub fn point() -> impl Strategy<Value = Point2D> {
    (coord(), coord()).prop_map(|(x, y)| Point2D { x, y })
}

pub fn pose() -> impl Strategy<Value = Pose2D> {
    (coord(), coord(), prop_oneof![-PI..=PI, Just(PI), Just(-PI)]).prop_map(|(x, y, yaw)| Pose2D {
        x,
        y,
        yaw,
    })
}

pub fn covariance() -> impl Strategy<Value = Covariance3> {
    (
        prop::array::uniform3(0.0..10.0f64),
        prop::array::uniform3(-1.0..1.0f64),
    )
        .prop_map(|(d, o)| Covariance3 {
            m: vec![d[0], o[0], o[1], o[0], d[1], o[2], o[1], o[2], d[2]],
        })
}

pub fn speed() -> impl Strategy<Value = f64> {
    prop_oneof![-50.0..=50.0f64, Just(0.0)]
}

pub fn odometry() -> impl Strategy<Value = Odometry> {
    (
        header(),
        id(),
        pose(),
        speed(),
        speed(),
        prop::option::of(covariance()),
    )
        .prop_map(|(h, robot, pose, v, w, covariance)| Odometry {
            header: Some(h),
            robot,
            pose: Some(pose),
            v,
            w,
            covariance,
        })
}

pub fn range_value(range_min: f64, range_max: f64) -> impl Strategy<Value = f32> {
    prop_oneof![
        8 => (range_min..=range_max).prop_map(|r| r as f32),
        1 => Just(f32::INFINITY),
        1 => Just(f32::NEG_INFINITY),
        1 => Just(f32::NAN),
    ]
}

pub fn laser_scan() -> impl Strategy<Value = LaserScan> {
    (
        header(),
        id(),
        1usize..400,
        0.0..0.5f64,
        1.0..100.0f64,
        -PI..PI,
        prop::option::of(pose()),
    )
        .prop_flat_map(|(h, robot, n, rmin, rmax, amin, offset)| {
            let inc_max = std::f64::consts::TAU / n as f64;
            (
                Just((h, robot, rmin, rmax, amin, offset)),
                prop_oneof![(inc_max / 100.0)..inc_max, -inc_max..(-inc_max / 100.0)],
                prop::collection::vec(range_value(rmin, rmax), n),
            )
        })
        .prop_map(
            |(
                (h, robot, range_min, range_max, angle_min, sensor_offset),
                angle_increment,
                ranges,
            )| {
                LaserScan {
                    header: Some(h),
                    robot,
                    angle_min,
                    angle_increment,
                    range_min,
                    range_max,
                    ranges,
                    sensor_offset,
                }
            },
        )
}

pub fn velocity_command() -> impl Strategy<Value = VelocityCommand> {
    (
        header(),
        id(),
        speed(),
        speed(),
        prop_oneof![Just(0.0), 0.01..=60.0f64],
    )
        .prop_map(|(h, robot, v, w, timeout)| VelocityCommand {
            header: Some(h),
            robot,
            v,
            w,
            timeout,
        })
}

pub fn pose_estimate() -> impl Strategy<Value = PoseEstimate> {
    (header(), id(), pose(), covariance()).prop_map(|(h, robot, pose, c)| PoseEstimate {
        header: Some(h),
        robot,
        pose: Some(pose),
        covariance: Some(c),
    })
}

pub fn robot_status() -> impl Strategy<Value = RobotStatus> {
    let target = (any::<u32>(), point(), prop_oneof![Just(0u64), 1..100u64]).prop_map(
        |(target_id, vp, e)| TargetRef {
            target_id,
            viewpoint: Some(vp),
            epoch: e,
            round: e * 3,
        },
    );
    let rejected = prop::collection::btree_map("[a-z_][a-z0-9_]{0,31}", any::<u64>(), 0..8)
        .prop_map(|m| {
            m.into_iter()
                .map(|(reason, count)| RejectCount { reason, count })
                .collect::<Vec<_>>()
        });
    (
        header(),
        id(),
        1..=6i32,
        1..=4i32,
        pose(),
        prop::option::of(target),
        any::<(u64, u64, u64, bool, u64)>(),
        0.0..1e6f64,
        rejected,
    )
        .prop_map(
            |(
                h,
                robot,
                state,
                mode,
                pose,
                target,
                (a, b, c, lost, rebuilds),
                distance,
                rejected,
            )| RobotStatus {
                header: Some(h),
                robot,
                state,
                mode,
                pose: Some(pose),
                target,
                scans_inserted: a,
                tiles_sent: b,
                tiles_merged: c,
                distance,
                rejected,
                localization_lost: lost,
                map_rebuilds: rebuilds,
            },
        )
}

pub fn tile_geometry(tile_size: u32) -> impl Strategy<Value = TileGeometry> {
    (
        0.001..=100.0f64,
        coord(),
        coord(),
        prop_oneof![Just(0.05f32), 0.001f32..=10.0f32],
    )
        .prop_map(
            move |(resolution, origin_x, origin_y, logodds_scale)| TileGeometry {
                resolution,
                tile_size,
                origin_x,
                origin_y,
                logodds_scale,
            },
        )
}

pub fn tile_coord() -> impl Strategy<Value = i32> {
    prop_oneof![-(1 << 20)..=(1 << 20), -10..10i32]
}

pub fn tile_delta() -> impl Strategy<Value = TileDelta> {
    (1u32..=24)
        .prop_flat_map(|s| {
            let n = (s * s) as usize;
            (
                header(),
                id(),
                tile_coord(),
                tile_coord(),
                1..=u64::MAX,
                tile_geometry(s),
                prop::collection::vec(prop_oneof![Just(0i8), Just(-30i8), any::<i8>()], n),
                any::<bool>(),
            )
        })
        .prop_map(
            |(h, layer, tile_x, tile_y, version, geometry, cells, rle)| {
                let encoding = if rle {
                    CellEncoding::I8Rle
                } else {
                    CellEncoding::I8
                };
                TileDelta {
                    header: Some(h),
                    layer,
                    tile_x,
                    tile_y,
                    version,
                    geometry: Some(geometry),
                    encoding: encoding as i32,
                    cells: cairn_proto::cells::encode_cells(&cells, encoding),
                }
            },
        )
}

pub fn tile_versions(min: usize, max: usize) -> impl Strategy<Value = Vec<TileVersion>> {
    prop::collection::btree_map((id(), tile_coord(), tile_coord()), 1..=u64::MAX, min..max)
        .prop_map(|m| {
            m.into_iter()
                .map(|((layer, tile_x, tile_y), version)| TileVersion {
                    layer,
                    tile_x,
                    tile_y,
                    version,
                })
                .collect()
        })
}

pub fn map_digest() -> impl Strategy<Value = MapDigest> {
    (header(), id(), tile_versions(0, 200)).prop_map(|(h, holder, tiles)| MapDigest {
        header: Some(h),
        holder,
        tiles,
    })
}

pub fn tile_request() -> impl Strategy<Value = TileRequest> {
    (header(), id(), tile_versions(1, 200)).prop_map(|(h, requester, wanted)| TileRequest {
        header: Some(h),
        requester,
        wanted,
    })
}

pub fn bid_target(id: u32) -> impl Strategy<Value = BidTarget> {
    (
        point(),
        point(),
        1..=u32::MAX,
        0.0..1e6f64,
        prop_oneof![4 => 0.0..1e4f64, 1 => Just(f64::INFINITY)],
        -1e4..1e4f64,
    )
        .prop_map(
            move |(centroid, viewpoint, size, information_gain, path_cost, u)| BidTarget {
                id,
                centroid: Some(centroid),
                viewpoint: Some(viewpoint),
                size,
                information_gain,
                path_cost,
                utility: if path_cost.is_finite() {
                    u
                } else {
                    f64::NEG_INFINITY
                },
            },
        )
}

pub fn bid_report() -> impl Strategy<Value = BidReport> {
    let targets = prop::collection::btree_set(any::<u32>(), 0..40)
        .prop_flat_map(|ids| ids.into_iter().map(bid_target).collect::<Vec<_>>());
    (
        header(),
        id(),
        prop_oneof![Just((0u64, 0u64)), (1..=u64::MAX, 1..=u64::MAX)],
        stamp(),
        point(),
        targets,
        any::<u64>(),
    )
        .prop_map(
            |(h, robot, (epoch, round), map_stamp, position, targets, objective)| BidReport {
                header: Some(h),
                objective,
                robot,
                epoch,
                round,
                map_stamp,
                position: Some(position),
                targets,
            },
        )
}

pub fn assignment() -> impl Strategy<Value = Assignment> {
    // Each robot lands in exactly one of the three lists (0 = entries, 1 = unassigned, 2 = released).
    let robots = prop::collection::btree_map(id(), (0..3u8, any::<u32>(), point(), point()), 0..40);
    (header(), id(), 1..=u64::MAX, 1..=u64::MAX, robots).prop_map(
        |(h, coordinator, epoch, round, robots)| {
            let mut a = Assignment {
                header: Some(h),
                coordinator,
                epoch,
                round,
                ..Default::default()
            };
            for (robot, (list, target_id, viewpoint, centroid)) in robots {
                match list {
                    0 => a.entries.push(AssignmentEntry {
                        robot,
                        target_id,
                        viewpoint: Some(viewpoint),
                        centroid: Some(centroid),
                    }),
                    1 => a.unassigned.push(robot),
                    _ => a.released.push(robot),
                }
            }
            a
        },
    )
}

pub fn intent() -> impl Strategy<Value = Intent> {
    (
        header(),
        id(),
        any::<u32>(),
        point(),
        point(),
        prop_oneof![0.001..=3600.0f64, Just(3600.0)],
    )
        .prop_map(|(h, robot, target_id, vp, c, valid_for)| Intent {
            header: Some(h),
            robot,
            target_id,
            viewpoint: Some(vp),
            centroid: Some(c),
            valid_for,
        })
}

pub fn ground_truth() -> impl Strategy<Value = GroundTruth> {
    let robots =
        prop::collection::btree_map(id(), (pose(), speed(), speed(), any::<bool>()), 0..40)
            .prop_map(|m| {
                m.into_iter()
                    .map(|(robot, (pose, v, w, alive))| RobotTruth {
                        robot,
                        pose: Some(pose),
                        v,
                        w,
                        alive,
                    })
                    .collect::<Vec<_>>()
            });
    (header(), 0.0..1e6f64, robots, 0.0..=1.0f64, any::<u64>()).prop_map(
        |(h, sim_time, robots, coverage, reachable_cells)| GroundTruth {
            header: Some(h),
            sim_time,
            robots,
            coverage,
            reachable_cells,
        },
    )
}
