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

/// [`round_trip`], and the decoded message equals the original (for messages without floats
/// that may be NaN).
fn decodes_equal<M: WireMessage + std::fmt::Debug>(msg: &M) -> Result<(), TestCaseError> {
    round_trip(msg)?;
    prop_assert_eq!(&decode::<M>(&encode(msg)).unwrap().into_inner(), msg);
    Ok(())
}

/// One property test per message kind, named after its strategy in `support`.
macro_rules! decodes_equal {
    ($($kind:ident),* $(,)?) => {
        proptest! {
            #![proptest_config(ProptestConfig::with_cases(48))]
            $(
                #[test]
                fn $kind(m in support::$kind()) {
                    decodes_equal(&m)?;
                }
            )*
        }
    };
}

decodes_equal!(
    odometry,
    velocity_command,
    pose_estimate,
    robot_status,
    map_digest,
    tile_request,
    bid_report,
    assignment,
    intent,
    ground_truth
);

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn laser_scan(m in support::laser_scan()) {
        round_trip(&m)?;
        let back = decode::<cairn_proto::v1::LaserScan>(&encode(&m)).unwrap().into_inner();
        let bits = |v: &[f32]| v.iter().map(|r| r.to_bits()).collect::<Vec<_>>();
        prop_assert_eq!(bits(&back.ranges), bits(&m.ranges));
    }

    #[test]
    fn tile_delta(m in support::tile_delta()) {
        round_trip(&m)?;
        let back = decode::<cairn_proto::v1::TileDelta>(&encode(&m)).unwrap().into_inner();
        prop_assert_eq!(back.cells_i8().unwrap(), m.cells_i8().unwrap());
        prop_assert_eq!(back, m);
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
