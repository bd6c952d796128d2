//! Golden bytes: the wire form of fixed messages must never change within a protocol version
//! (field numbers, types and the header layout are the contract other languages rely on).
#![allow(clippy::unwrap_used)]

use cairn_proto::samples::odometry;
use cairn_proto::v1::*;
use cairn_proto::{MessageKind, decode_any, encode, samples};
use prost::Message;

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn assignment() -> Assignment {
    Assignment {
        header: Some(Header::new(SenderKind::Coordinator, 1, 3, 100.0)),
        coordinator: 1,
        epoch: 2,
        round: 5,
        entries: vec![AssignmentEntry {
            robot: 4,
            target_id: 9,
            viewpoint: Some(Point2D { x: 2.0, y: 0.0 }),
            centroid: Some(Point2D { x: 2.5, y: 0.5 }),
        }],
        unassigned: vec![6],
        released: vec![8, 300],
        targets: 0,
    }
}

/// The shared sample tile, on the log-odds scale its golden bytes were recorded with.
fn tile() -> TileDelta {
    let mut t = samples::tile();
    if let Some(g) = t.geometry.as_mut() {
        g.logodds_scale = 0.25;
    }
    t
}

/// Header(version 1, ROBOT, sender 7, seq 42, stamp 12.5), worked out by hand from the protobuf
/// encoding rules: 08 01 | 10 01 | 18 07 | 20 2a | 31 + 12.5 as little-endian f64.
const HEADER_ROBOT_7: &str = "080110011807202a310000000000002940";

#[test]
fn header_layout_is_fixed() {
    let h = VersionProbe {
        header: Some(Header::new(SenderKind::Robot, 7, 42, 12.5)),
    }
    .encode_to_vec();
    assert_eq!(hex(&h), format!("0a11{HEADER_ROBOT_7}"));
    // Every message starts with the same header bytes.
    assert!(hex(&encode(&odometry())).starts_with(&format!("0a11{HEADER_ROBOT_7}")));
}

#[test]
fn odometry_bytes_are_fixed() {
    assert_eq!(
        hex(&encode(&odometry())),
        "0a11080110011807202a31000000000000294010071a1b09000000000000f43f110000000000000cc01900000000\
         0000e83f219a9999999999d93f299a9999999999c9bf"
    );
}

#[test]
fn assignment_bytes_are_fixed() {
    // Packed robot lists at the end: unassigned [6] = 32 01 06, released [8, 300] = 3a 03 08 ac 02.
    assert_eq!(
        hex(&encode(&assignment())),
        "0a1108011002180120033100000000000059401001180220052a23080410091a0909000000000000004022120900\
         0000000000044011000000000000e03f3201063a0308ac02"
    );
}

#[test]
fn tile_bytes_are_fixed() {
    // tile_x -1 and tile_y 2 are zigzag varints (18 01, 20 04); the cells are RLE pairs
    // (8 × 0, 4 × -20, 2 × 40, 2 × 0) = 42 08 | 08 00 04 ec 02 28 02 00.
    assert_eq!(
        hex(&encode(&tile())),
        "0a11080110011807200931000000000000294010071801200428053210099a9999999999a93f10042d0000803e38\
         024208080004ec02280200"
    );
}

#[test]
fn decode_any_dispatches_on_kind() {
    let samples = [
        (MessageKind::Odometry, encode(&odometry())),
        (MessageKind::Assignment, encode(&assignment())),
        (MessageKind::TileDelta, encode(&tile())),
    ];
    for (kind, bytes) in samples {
        let any = decode_any(kind, &bytes).unwrap();
        assert_eq!(any.kind(), kind);
        assert_eq!(any.encode(), bytes);
    }
    // The wrong kind is rejected, not misread.
    assert!(decode_any(MessageKind::LaserScan, &encode(&odometry())).is_err());
}
