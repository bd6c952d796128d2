//! Every message round-trips: arbitrary valid messages encode, decode and validate to the same
//! message, byte for byte.
#![allow(clippy::unwrap_used)]

mod support;

use cairn_proto::{WireMessage, decode, encode, encode_checked};
use proptest::prelude::*;

/// Decoding gives back the message (compared by re-encoding, since scans may hold NaN, which is
/// never equal to itself), and a checked encoding agrees with the plain one.
fn round_trip<M: WireMessage + std::fmt::Debug>(msg: &M) -> Result<(), TestCaseError> {
    let bytes = encode_checked(msg).map_err(|e| TestCaseError::fail(format!("{e}: {msg:?}")))?;
    prop_assert_eq!(&bytes, &encode(msg));
    let back = decode::<M>(&bytes).map_err(|e| TestCaseError::fail(format!("{e}")))?;
    prop_assert_eq!(encode(&*back), bytes);
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn odometry(m in support::odometry()) {
        round_trip(&m)?;
        prop_assert_eq!(decode::<cairn_proto::v1::Odometry>(&encode(&m)).unwrap().into_inner(), m);
    }

    #[test]
    fn laser_scan(m in support::laser_scan()) {
        round_trip(&m)?;
        let back = decode::<cairn_proto::v1::LaserScan>(&encode(&m)).unwrap().into_inner();
        let bits = |v: &[f32]| v.iter().map(|r| r.to_bits()).collect::<Vec<_>>();
        prop_assert_eq!(bits(&back.ranges), bits(&m.ranges));
    }

    #[test]
    fn velocity_command(m in support::velocity_command()) {
        round_trip(&m)?;
        prop_assert_eq!(decode::<cairn_proto::v1::VelocityCommand>(&encode(&m)).unwrap().into_inner(), m);
    }

    #[test]
    fn pose_estimate(m in support::pose_estimate()) {
        round_trip(&m)?;
        prop_assert_eq!(decode::<cairn_proto::v1::PoseEstimate>(&encode(&m)).unwrap().into_inner(), m);
    }

    #[test]
    fn robot_status(m in support::robot_status()) {
        round_trip(&m)?;
        prop_assert_eq!(decode::<cairn_proto::v1::RobotStatus>(&encode(&m)).unwrap().into_inner(), m);
    }

    #[test]
    fn tile_delta(m in support::tile_delta()) {
        round_trip(&m)?;
        let back = decode::<cairn_proto::v1::TileDelta>(&encode(&m)).unwrap().into_inner();
        prop_assert_eq!(back.cells_i8().unwrap(), m.cells_i8().unwrap());
        prop_assert_eq!(back, m);
    }

    #[test]
    fn map_digest(m in support::map_digest()) {
        round_trip(&m)?;
        prop_assert_eq!(decode::<cairn_proto::v1::MapDigest>(&encode(&m)).unwrap().into_inner(), m);
    }

    #[test]
    fn tile_request(m in support::tile_request()) {
        round_trip(&m)?;
        prop_assert_eq!(decode::<cairn_proto::v1::TileRequest>(&encode(&m)).unwrap().into_inner(), m);
    }

    #[test]
    fn bid_report(m in support::bid_report()) {
        round_trip(&m)?;
        prop_assert_eq!(decode::<cairn_proto::v1::BidReport>(&encode(&m)).unwrap().into_inner(), m);
    }

    #[test]
    fn assignment(m in support::assignment()) {
        round_trip(&m)?;
        prop_assert_eq!(decode::<cairn_proto::v1::Assignment>(&encode(&m)).unwrap().into_inner(), m);
    }

    #[test]
    fn intent(m in support::intent()) {
        round_trip(&m)?;
        prop_assert_eq!(decode::<cairn_proto::v1::Intent>(&encode(&m)).unwrap().into_inner(), m);
    }

    #[test]
    fn ground_truth(m in support::ground_truth()) {
        round_trip(&m)?;
        prop_assert_eq!(decode::<cairn_proto::v1::GroundTruth>(&encode(&m)).unwrap().into_inner(), m);
    }

    /// Re-packing a tile's cells with the compact encoding keeps the cells and never grows them.
    #[test]
    fn set_cells_keeps_cells(mut m in support::tile_delta()) {
        let cells = m.cells_i8().unwrap();
        m.set_cells(&cells);
        prop_assert!(m.cells.len() <= cells.len());
        prop_assert_eq!(m.cells_i8().unwrap(), cells);
        m.validate().unwrap();
    }
}
