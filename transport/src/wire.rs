//! Conversions between the wire contract (`cairn_proto::v1`) and `cairn-core`'s plain types.
//!
//! Pure functions, no zenoh: the binaries' transport modules call them after
//! `cairn_proto::decode_at` has validated a message, and before publishing one. What validation
//! cannot know (a tile grid that differs from the receiver's, cells outside the receiver's
//! clamping range) is checked here and reported as a [`WireError`].

use cairn_core::fleet::{Assignment, AssignmentEntry, Bid, BidTarget, Intent, RobotId};
use cairn_core::geom::{Pose2, wrap_angle};
use cairn_core::occupancy::{LOGODDS_SCALE, TILE_CELLS, TILE_SIZE, TileDelta, TileKey};
use cairn_proto::v1;
use cairn_proto::{ProtoError, RejectReason};

/// A validated message that does not fit the receiver.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WireError {
    /// The tile grid (resolution, tile size, origin or scale) is not the receiver's.
    #[error("tile geometry {got} differs from ours {want}")]
    Geometry {
        /// What arrived.
        got: String,
        /// What the receiver uses.
        want: String,
    },
    /// The cells could not be decoded.
    #[error(transparent)]
    Cells(#[from] ProtoError),
}

impl WireError {
    /// The reject reason to count it under.
    pub fn reason(&self) -> RejectReason {
        match self {
            WireError::Geometry { .. } => RejectReason::Inconsistent,
            WireError::Cells(e) => e.reason(),
        }
    }
}

fn point(p: [f64; 2]) -> Option<v1::Point2D> {
    Some(v1::Point2D { x: p[0], y: p[1] })
}

/// A pose on the wire, its yaw wrapped into `[-π, π]` as the contract wants.
pub fn pose_to_wire(p: Pose2) -> v1::Pose2D {
    v1::Pose2D {
        x: p.x,
        y: p.y,
        yaw: wrap_angle(p.yaw),
    }
}

/// The pose of a validated (hence present) wire pose; the origin if absent.
pub fn pose_from_wire(p: Option<&v1::Pose2D>) -> Pose2 {
    p.map_or(Pose2::new(0.0, 0.0, 0.0), |p| Pose2::new(p.x, p.y, p.yaw))
}

/// The coordinates of a validated (hence present) point; `[0, 0]` if absent.
pub fn xy(p: &Option<v1::Point2D>) -> [f64; 2] {
    p.as_ref().map_or([0.0, 0.0], |p| [p.x, p.y])
}

/// A bid on the wire. `epoch` is the epoch of the last assignment the robot accepted (0: none).
/// Its `objective` fingerprint is left 0 (not stated) for the caller, who knows the objective.
pub fn bid_to_wire(bid: &Bid, header: v1::Header, epoch: u64, map_stamp: f64) -> v1::BidReport {
    let (epoch, round) = if epoch == 0 || bid.seen_round == 0 {
        (0, 0)
    } else {
        (epoch, bid.seen_round)
    };
    v1::BidReport {
        header: Some(header),
        objective: 0,
        robot: bid.robot.0,
        epoch,
        round,
        map_stamp: map_stamp.max(0.0),
        position: point(bid.position),
        targets: bid
            .targets
            .iter()
            .map(|t| v1::BidTarget {
                id: t.local_id,
                centroid: point(t.centroid),
                viewpoint: point(t.viewpoint),
                size: t.size.max(1),
                information_gain: t.information_gain.max(0.0),
                path_cost: t.path_cost,
                utility: t.utility,
            })
            .collect(),
    }
}

/// A validated bid report as the coordinator logic's [`Bid`]; its stamp is the header's.
pub fn bid_from_wire(b: &v1::BidReport) -> Bid {
    Bid {
        robot: RobotId(b.robot),
        seen_round: b.round,
        stamp: b.header.as_ref().map_or(0.0, |h| h.stamp),
        position: xy(&b.position),
        targets: b
            .targets
            .iter()
            .map(|t| BidTarget {
                local_id: t.id,
                centroid: xy(&t.centroid),
                viewpoint: xy(&t.viewpoint),
                size: t.size,
                information_gain: t.information_gain,
                path_cost: t.path_cost,
                utility: t.utility,
            })
            .collect(),
    }
}

/// An assignment on the wire, from coordinator `coordinator`; `released` are robots whose
/// target was taken back because they went down.
pub fn assignment_to_wire(
    a: &Assignment,
    header: v1::Header,
    coordinator: u32,
    released: &[RobotId],
) -> v1::Assignment {
    let mut unassigned: Vec<u32> = a.unassigned.iter().map(|r| r.0).collect();
    unassigned.sort_unstable();
    unassigned.dedup();
    let mut released: Vec<u32> = released.iter().map(|r| r.0).collect();
    released.sort_unstable();
    released.dedup();
    let mut entries: Vec<v1::AssignmentEntry> = a
        .entries
        .iter()
        .map(|e| v1::AssignmentEntry {
            robot: e.robot.0,
            target_id: e.target_id,
            viewpoint: point(e.viewpoint),
            centroid: point(e.centroid),
        })
        .collect();
    entries.sort_by_key(|e| e.robot);
    v1::Assignment {
        header: Some(header),
        coordinator,
        epoch: a.epoch,
        round: a.round,
        entries,
        unassigned,
        released,
        targets: 0,
    }
}

/// A validated assignment as the agent logic's [`Assignment`].
pub fn assignment_from_wire(a: &v1::Assignment) -> Assignment {
    Assignment {
        round: a.round,
        epoch: a.epoch,
        entries: a
            .entries
            .iter()
            .map(|e| AssignmentEntry {
                robot: RobotId(e.robot),
                target_id: e.target_id,
                viewpoint: xy(&e.viewpoint),
                centroid: xy(&e.centroid),
            })
            .collect(),
        unassigned: a
            .unassigned
            .iter()
            .chain(&a.released)
            .map(|&r| RobotId(r))
            .collect(),
    }
}

/// An intent on the wire, valid for `valid_for` seconds after its stamp.
pub fn intent_to_wire(i: &Intent, header: v1::Header, valid_for: f64) -> v1::Intent {
    v1::Intent {
        header: Some(header),
        robot: i.robot.0,
        target_id: 0,
        viewpoint: point(i.viewpoint),
        centroid: point(i.centroid),
        valid_for,
    }
}

/// A validated intent as the agent logic's [`Intent`]; its stamp is the header's.
pub fn intent_from_wire(i: &v1::Intent) -> Intent {
    Intent {
        robot: RobotId(i.robot),
        stamp: i.header.as_ref().map_or(0.0, |h| h.stamp),
        viewpoint: xy(&i.viewpoint),
        centroid: xy(&i.centroid),
    }
}

/// The tile grid every Cairn agent of a fleet shares: `resolution` metres per cell, tiles of
/// [`TILE_SIZE`] cells, cell (0, 0) at the map-frame origin, fixed-point log-odds.
pub fn tile_geometry(resolution: f64) -> v1::TileGeometry {
    v1::TileGeometry {
        resolution,
        tile_size: TILE_SIZE as u32,
        origin_x: 0.0,
        origin_y: 0.0,
        logodds_scale: 1.0 / LOGODDS_SCALE,
    }
}

/// A tile of a layer on the wire: the fixed-point cells, bit-exact (int16 encodings).
pub fn tile_to_wire(d: &TileDelta, header: v1::Header, resolution: f64) -> v1::TileDelta {
    let mut t = v1::TileDelta {
        header: Some(header),
        layer: d.robot.0,
        tile_x: d.tile.x,
        tile_y: d.tile.y,
        version: d.version,
        geometry: Some(tile_geometry(resolution)),
        encoding: 0,
        cells: Vec::new(),
    };
    t.set_cells_i16(&d.cells);
    t
}

/// A validated tile as a core [`TileDelta`], if its grid is the receiver's (`resolution`, tile
/// size, origin and scale). int8 tiles from other clients are rescaled to fixed point; the
/// occupancy map then checks the clamping range when it applies the delta.
pub fn tile_from_wire(t: &v1::TileDelta, resolution: f64) -> Result<TileDelta, WireError> {
    let want = tile_geometry(resolution);
    let got = t.geometry.unwrap_or_default();
    let same_grid = got.tile_size == want.tile_size
        && (got.resolution - want.resolution).abs() <= 1e-9 * want.resolution
        && got.origin_x == want.origin_x
        && got.origin_y == want.origin_y;
    let encoding = v1::CellEncoding::try_from(t.encoding).unwrap_or_default();
    let wide = matches!(encoding, v1::CellEncoding::I16 | v1::CellEncoding::I16Rle);
    // int16 cells must be in our fixed-point unit; int8 cells may use any scale.
    let same_scale = !wide || got.logodds_scale == want.logodds_scale;
    if !same_grid || !same_scale {
        return Err(WireError::Geometry {
            got: format!("{got:?}"),
            want: format!("{want:?}"),
        });
    }
    let cells: Vec<i16> = if wide {
        t.cells_i16()?
    } else {
        let per_q = f64::from(got.logodds_scale) * f64::from(LOGODDS_SCALE);
        t.cells_i8()?
            .into_iter()
            .map(|q| (f64::from(q) * per_q).round().clamp(-32767.0, 32767.0) as i16)
            .collect()
    };
    debug_assert_eq!(cells.len(), TILE_CELLS);
    Ok(TileDelta {
        robot: RobotId(t.layer),
        tile: TileKey {
            x: t.tile_x,
            y: t.tile_y,
        },
        version: t.version,
        cells: cells.into_boxed_slice(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use cairn_proto::v1::SenderKind;

    fn header() -> v1::Header {
        v1::Header::new(SenderKind::Robot, 3, 1, 12.5)
    }

    #[test]
    fn tiles_round_trip_bit_exact() {
        let cells: Vec<i16> = (0..TILE_CELLS)
            .map(|i| match i % 7 {
                0 => -2040,
                1 => 3559,
                2 => 0,
                _ => (i as i16 % 300) - 150,
            })
            .collect();
        let d = TileDelta {
            robot: RobotId(3),
            tile: TileKey { x: -2, y: 5 },
            version: 42,
            cells: cells.into_boxed_slice(),
        };
        let w = tile_to_wire(&d, header(), 0.05);
        let bytes = cairn_proto::encode_checked(&w).unwrap();
        let back =
            cairn_proto::decode_at::<v1::TileDelta>("cairn/f/robot/3/map/tiles", &bytes).unwrap();
        assert_eq!(tile_from_wire(&back, 0.05).unwrap(), d);
    }

    #[test]
    fn foreign_grids_are_refused() {
        let d = TileDelta {
            robot: RobotId(1),
            tile: TileKey { x: 0, y: 0 },
            version: 1,
            cells: vec![0; TILE_CELLS].into_boxed_slice(),
        };
        let w = tile_to_wire(&d, header(), 0.05);
        let e = tile_from_wire(&w, 0.1).unwrap_err();
        assert_eq!(e.reason(), RejectReason::Inconsistent);
    }

    #[test]
    fn int8_tiles_are_rescaled() {
        let mut w = tile_to_wire(
            &TileDelta {
                robot: RobotId(1),
                tile: TileKey { x: 0, y: 0 },
                version: 1,
                cells: vec![0; TILE_CELLS].into_boxed_slice(),
            },
            header(),
            0.05,
        );
        if let Some(g) = w.geometry.as_mut() {
            g.logodds_scale = 0.5;
        }
        let mut q = vec![0i8; TILE_CELLS];
        q[0] = 2;
        q[1] = -3;
        w.set_cells(&q);
        let d = tile_from_wire(&w, 0.05).unwrap();
        assert_eq!(d.cells[0], 1024);
        assert_eq!(d.cells[1], -1536);
    }

    #[test]
    fn bids_assignments_and_intents_round_trip() {
        let bid = Bid {
            robot: RobotId(2),
            seen_round: 7,
            stamp: 12.5,
            position: [1.0, -2.0],
            targets: vec![BidTarget {
                local_id: 4,
                centroid: [3.0, 4.0],
                viewpoint: [2.5, 3.5],
                size: 12,
                information_gain: 30.0,
                path_cost: f64::INFINITY,
                utility: f64::NEG_INFINITY,
            }],
        };
        let h = v1::Header::new(SenderKind::Robot, 2, 1, 12.5);
        let w = bid_to_wire(&bid, h, 9, 12.0);
        let bytes = cairn_proto::encode_checked(&w).unwrap();
        let back = cairn_proto::decode_at::<v1::BidReport>("cairn/f/robot/2/bid", &bytes).unwrap();
        assert_eq!(bid_from_wire(&back), bid);

        let a = Assignment {
            round: 3,
            epoch: 9,
            entries: vec![AssignmentEntry {
                robot: RobotId(2),
                target_id: 1,
                viewpoint: [1.0, 1.0],
                centroid: [2.0, 2.0],
            }],
            unassigned: vec![RobotId(5)],
        };
        let h = v1::Header::new(SenderKind::Coordinator, 1, 1, 13.0);
        let w = assignment_to_wire(&a, h, 1, &[RobotId(6)]);
        let bytes = cairn_proto::encode_checked(&w).unwrap();
        let back =
            cairn_proto::decode_at::<v1::Assignment>("cairn/f/coord/assignment", &bytes).unwrap();
        let got = assignment_from_wire(&back);
        assert_eq!(got.entries, a.entries);
        assert_eq!(got.unassigned, vec![RobotId(5), RobotId(6)]);

        let i = Intent {
            robot: RobotId(2),
            stamp: 12.5,
            viewpoint: [1.0, 2.0],
            centroid: [3.0, 4.0],
        };
        let w = intent_to_wire(&i, v1::Header::new(SenderKind::Robot, 2, 1, 12.5), 5.0);
        let bytes = cairn_proto::encode_checked(&w).unwrap();
        let back = cairn_proto::decode_at::<v1::Intent>("cairn/f/robot/2/intent", &bytes).unwrap();
        assert_eq!(intent_from_wire(&back), i);
    }
}
