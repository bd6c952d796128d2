//! Shared pieces of Cairn's fuzz targets (see `README.md`): how an input becomes a key and a
//! payload, the checks every decoded message must pass, the tile conversions of
//! `cairn-transport`, and a checked occupancy map that compares an `OccupancyMap` with a
//! reference model after every operation.
//!
//! Nothing here depends on zenoh: the package needs only `cairn-proto` and `cairn-core`.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

pub mod checks;
pub mod input;
pub mod map;
pub mod wire;

/// Calls `$f::<M>($args)` with `M` the message type of `$kind` (a `cairn_proto::MessageKind`).
#[macro_export]
macro_rules! with_kind {
    ($kind:expr, $f:ident ( $($arg:expr),* $(,)? )) => {{
        use cairn_proto::{MessageKind as K, v1};
        match $kind {
            K::Odometry => $f::<v1::Odometry>($($arg),*),
            K::LaserScan => $f::<v1::LaserScan>($($arg),*),
            K::VelocityCommand => $f::<v1::VelocityCommand>($($arg),*),
            K::PoseEstimate => $f::<v1::PoseEstimate>($($arg),*),
            K::RobotStatus => $f::<v1::RobotStatus>($($arg),*),
            K::TileDelta => $f::<v1::TileDelta>($($arg),*),
            K::MapDigest => $f::<v1::MapDigest>($($arg),*),
            K::TileRequest => $f::<v1::TileRequest>($($arg),*),
            K::BidReport => $f::<v1::BidReport>($($arg),*),
            K::Assignment => $f::<v1::Assignment>($($arg),*),
            K::Intent => $f::<v1::Intent>($($arg),*),
            K::GroundTruth => $f::<v1::GroundTruth>($($arg),*),
        }
    }};
}
