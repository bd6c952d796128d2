//! The message kinds of the contract: names, content types and payload limits.

use std::fmt;

/// Calls `$m!` with every top-level message of the contract, in [`MessageKind::ALL`] order, each
/// with a short description, so that every per-kind table (this enum, [`crate::AnyMessage`], the
/// header accessors) is written from one list and a new message cannot be left out of one.
macro_rules! for_each_kind {
    ($m:ident) => {
        $m! {
            Odometry "An odometry message.",
            LaserScan "A laser scan.",
            VelocityCommand "A velocity command.",
            PoseEstimate "A pose estimate.",
            RobotStatus "A robot status.",
            TileDelta "A map tile.",
            MapDigest "A map digest.",
            TileRequest "A tile request.",
            BidReport "A bid report.",
            Assignment "An assignment.",
            Intent "An intent.",
            GroundTruth "Simulator ground truth.",
        }
    };
}
pub(crate) use for_each_kind;

macro_rules! message_kind {
    ($($k:ident $doc:literal),* $(,)?) => {
        /// One top-level message type of package `cairn.v1`.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum MessageKind {
            $(
                #[doc = concat!("[`crate::v1::", stringify!($k), "`]")]
                $k,
            )*
        }

        impl MessageKind {
            /// Every kind, in a fixed order.
            pub const ALL: [MessageKind; 12] = [$(MessageKind::$k),*];

            /// The message name in the `.proto` files.
            pub fn name(self) -> &'static str {
                match self {
                    $(MessageKind::$k => stringify!($k),)*
                }
            }
        }
    };
}

for_each_kind!(message_kind);

const KIB: usize = 1024;
const MIB: usize = 1024 * 1024;

impl MessageKind {
    /// Fully qualified protobuf name, e.g. `cairn.v1.Odometry` (the zenoh encoding's schema).
    pub fn full_name(self) -> String {
        format!("cairn.v1.{}", self.name())
    }

    /// The content type a publisher sets as the zenoh encoding:
    /// `application/protobuf;cairn.v1.<Name>`.
    pub fn content_type(self) -> String {
        format!("application/protobuf;cairn.v1.{}", self.name())
    }

    /// The kind whose [`content_type`](Self::content_type) or [`full_name`](Self::full_name) is
    /// `s`.
    pub fn from_content_type(s: &str) -> Option<MessageKind> {
        let name = s
            .strip_prefix("application/protobuf;")
            .unwrap_or(s)
            .strip_prefix("cairn.v1.")?;
        MessageKind::ALL.into_iter().find(|k| k.name() == name)
    }

    /// Largest accepted payload, bytes. Each limit admits the largest valid message of its kind
    /// (every repeated field at its element limit, every varint at its widest; a test checks this)
    /// and rejects anything bigger before parsing.
    pub fn max_payload(self) -> usize {
        match self {
            MessageKind::Odometry => 512,
            MessageKind::LaserScan => 48 * KIB,
            MessageKind::VelocityCommand => 256,
            MessageKind::PoseEstimate => 512,
            MessageKind::RobotStatus => 8 * KIB,
            MessageKind::TileDelta => 160 * KIB,
            MessageKind::MapDigest => 8 * MIB,
            MessageKind::TileRequest => 2 * MIB,
            MessageKind::BidReport => 12 * MIB,
            MessageKind::Assignment => 8 * MIB,
            MessageKind::Intent => 512,
            MessageKind::GroundTruth => 6 * MIB,
        }
    }
}

impl fmt::Display for MessageKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}
