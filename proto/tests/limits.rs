//! The documented payload limits admit the largest valid message of each kind: every repeated
//! field at its element limit and every number at its widest encoding.
#![allow(clippy::unwrap_used)]

use cairn_proto::limits::*;
use cairn_proto::v1::*;
use cairn_proto::{MessageKind, WireMessage, cells, decode, encode_checked};

fn header() -> Option<Header> {
    Some(
        Header {
            stamp: MAX_STAMP,
            seq: u64::MAX,
            ..Header::new(SenderKind::Tool, MAX_ID, 1, 0.0)
        }
        .with_incarnation(u64::MAX),
    )
}

fn point() -> Option<Point2D> {
    Some(Point2D {
        x: -MAX_COORD,
        y: MAX_COORD,
    })
}

fn pose() -> Option<Pose2D> {
    Some(Pose2D {
        x: -MAX_COORD,
        y: MAX_COORD,
        yaw: -3.0,
    })
}

fn covariance() -> Option<Covariance3> {
    Some(Covariance3 { m: vec![1.5; 9] })
}

/// Encodes (validating), checks the size against the limit and decodes again.
fn fits<M: WireMessage>(msg: &M) -> usize {
    let bytes = encode_checked(msg).unwrap();
    assert!(
        bytes.len() <= M::KIND.max_payload(),
        "largest {} is {} bytes, limit {}",
        M::KIND,
        bytes.len(),
        M::KIND.max_payload()
    );
    decode::<M>(&bytes).unwrap();
    bytes.len()
}

#[test]
fn small_messages_fit() {
    fits(&Odometry {
        header: header(),
        robot: MAX_ID,
        pose: pose(),
        v: -MAX_SPEED,
        w: MAX_TURN_RATE,
        covariance: covariance(),
    });
    fits(&VelocityCommand {
        header: header(),
        robot: MAX_ID,
        v: -MAX_SPEED,
        w: -MAX_TURN_RATE,
        timeout: MAX_CMD_TIMEOUT,
    });
    fits(&PoseEstimate {
        header: header(),
        robot: MAX_ID,
        pose: pose(),
        covariance: covariance(),
    });
    fits(&Intent {
        header: header(),
        robot: MAX_ID,
        target_id: u32::MAX,
        viewpoint: point(),
        centroid: point(),
        valid_for: MAX_INTENT_VALIDITY,
    });
    fits(&RobotStatus {
        header: header(),
        robot: MAX_ID,
        state: RobotState::Fault as i32,
        mode: DecisionMode::Fallback as i32,
        pose: pose(),
        target: Some(TargetRef {
            target_id: u32::MAX,
            viewpoint: point(),
            epoch: u64::MAX,
            round: u64::MAX,
        }),
        scans_inserted: u64::MAX,
        tiles_sent: u64::MAX,
        tiles_merged: u64::MAX,
        distance: 1.0e300,
        rejected: (0..MAX_REJECT_ENTRIES)
            .map(|i| RejectCount {
                reason: format!("{i:0>32}"),
                count: u64::MAX,
            })
            .collect(),
        localization_lost: true,
        map_rebuilds: u64::MAX,
    });
}

#[test]
fn the_largest_scan_fits() {
    fits(&LaserScan {
        header: header(),
        robot: MAX_ID,
        angle_min: -3.0,
        angle_increment: std::f64::consts::TAU / MAX_BEAMS as f64,
        range_min: 0.5,
        range_max: MAX_RANGE,
        ranges: vec![999.0; MAX_BEAMS],
        sensor_offset: pose(),
    });
}

#[test]
fn the_largest_tile_fits() {
    let n = (MAX_TILE_SIZE * MAX_TILE_SIZE) as usize;
    // Alternating values are the RLE worst case: two bytes per cell.
    let worst: Vec<i8> = (0..n).map(|i| if i % 2 == 0 { 1 } else { -1 }).collect();
    let tile = TileDelta {
        header: header(),
        layer: MAX_ID,
        tile_x: -MAX_TILE_COORD,
        tile_y: MAX_TILE_COORD,
        version: u64::MAX,
        geometry: Some(TileGeometry {
            resolution: 0.05,
            tile_size: MAX_TILE_SIZE,
            origin_x: -MAX_COORD,
            origin_y: MAX_COORD,
            logodds_scale: MAX_LOGODDS_SCALE,
        }),
        encoding: CellEncoding::I8Rle as i32,
        cells: cells::encode_cells(&worst, CellEncoding::I8Rle),
    };
    assert_eq!(tile.cells.len(), 2 * n);
    fits(&tile);
}

/// Strictly ascending entries whose every varint takes its widest form within the limits.
fn wide_tile_versions(count: usize) -> Vec<TileVersion> {
    // zigzag(±x) needs 3 bytes for 8192 <= |x| <= 2^20.
    let side = (count as f64).sqrt().ceil() as i32;
    let mut out = Vec::with_capacity(count);
    'outer: for tx in 0..side {
        for ty in 0..side {
            if out.len() == count {
                break 'outer;
            }
            out.push(TileVersion {
                layer: MAX_ID,
                tile_x: -MAX_TILE_COORD + tx,
                tile_y: -MAX_TILE_COORD + ty,
                version: u64::MAX,
            });
        }
    }
    assert_eq!(out.len(), count);
    out
}

#[test]
fn the_largest_digest_and_request_fit() {
    fits(&MapDigest {
        header: header(),
        holder: MAX_ID,
        tiles: wide_tile_versions(MAX_DIGEST_ENTRIES),
    });
    fits(&TileRequest {
        header: header(),
        requester: MAX_ID,
        wanted: wide_tile_versions(MAX_REQUEST_ENTRIES),
    });
}

#[test]
fn the_largest_bid_fits() {
    let targets = (0..MAX_TARGETS as u32)
        .map(|i| BidTarget {
            id: u32::MAX - i,
            centroid: point(),
            viewpoint: point(),
            size: u32::MAX,
            information_gain: 1.0e300,
            path_cost: 1.0e300,
            utility: -1.0e300,
        })
        .rev()
        .collect();
    fits(&BidReport {
        header: header(),
        objective: u64::MAX,
        robot: MAX_ID,
        epoch: u64::MAX,
        round: u64::MAX,
        map_stamp: MAX_STAMP,
        position: point(),
        targets,
    });
}

#[test]
fn the_largest_assignment_and_ground_truth_fit() {
    let entries = (0..=MAX_ID)
        .map(|robot| AssignmentEntry {
            robot,
            target_id: u32::MAX,
            viewpoint: point(),
            centroid: point(),
        })
        .collect();
    fits(&Assignment {
        header: header(),
        coordinator: MAX_ID,
        epoch: u64::MAX,
        round: u64::MAX,
        entries,
        unassigned: vec![],
        released: vec![],
        targets: 0,
    });
    let robots = (0..=MAX_ID)
        .map(|robot| RobotTruth {
            robot,
            pose: pose(),
            v: MAX_SPEED,
            w: -MAX_TURN_RATE,
            alive: true,
        })
        .collect();
    fits(&GroundTruth {
        header: header(),
        sim_time: MAX_STAMP,
        robots,
        coverage: 1.0,
        reachable_cells: u64::MAX,
    });
}

#[test]
fn content_types_name_the_message() {
    for kind in MessageKind::ALL {
        let ct = kind.content_type();
        assert_eq!(ct, format!("application/protobuf;cairn.v1.{}", kind.name()));
        assert_eq!(MessageKind::from_content_type(&ct), Some(kind));
        assert_eq!(
            MessageKind::from_content_type(&kind.full_name()),
            Some(kind)
        );
    }
    assert_eq!(
        MessageKind::from_content_type("application/protobuf;cairn.v1.Nope"),
        None
    );
    assert_eq!(MessageKind::from_content_type("text/plain"), None);
}

#[test]
fn a_typical_raw_tile_costs_little_beyond_its_cells() {
    // The README promises: a 64×64 raw tile is 4096 bytes of cells plus under 100 bytes.
    let tile = TileDelta {
        header: Some(Header::new(SenderKind::Robot, 12, 123_456, 1.7e9)),
        layer: 12,
        tile_x: -300,
        tile_y: 250,
        version: 100_000,
        geometry: Some(TileGeometry {
            resolution: 0.05,
            tile_size: 64,
            origin_x: -12.5,
            origin_y: 30.25,
            logodds_scale: 0.05,
        }),
        encoding: CellEncoding::I8 as i32,
        cells: vec![0x55; 64 * 64],
    };
    let n = fits(&tile);
    assert!(n > 4096 && n < 4096 + 100, "{n} bytes");
}
