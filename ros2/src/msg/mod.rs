//! The ROS 2 message types Cairn exchanges, one module per ROS package, with the field names and
//! field order of the ROS definitions (the order is the wire order) and ROS's defaults.
//!
//! Every type implements [`crate::Message`]: its ROS and DDS type names, its RIHS01 type hash
//! (Jazzy and Kilted agree on all of them; `tests/golden/hashes.json`, written by
//! `tests/golden/gen.py` with rosbags, is what the hashes are checked against) and its field
//! rules.

use crate::cdr::Limits;
use crate::error::{Error, Path};

pub mod builtin_interfaces;
pub mod geometry_msgs;
pub mod nav_msgs;
pub mod sensor_msgs;
pub mod std_msgs;
pub mod tf2_msgs;
pub mod visualization_msgs;

/// The names and hash of one message type, for tables and tests.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TypeInfo {
    /// `sensor_msgs/msg/LaserScan`.
    pub type_name: &'static str,
    /// `sensor_msgs::msg::dds_::LaserScan_`.
    pub dds_type_name: &'static str,
    /// `RIHS01_…`.
    pub type_hash: &'static str,
}

impl TypeInfo {
    /// The entry of message type `M`.
    pub const fn of<M: crate::Message>() -> Self {
        Self {
            type_name: M::TYPE_NAME,
            dds_type_name: M::DDS_TYPE_NAME,
            type_hash: M::TYPE_HASH,
        }
    }
}

/// Every message type of this crate, sorted by ROS type name.
pub const ALL_TYPES: &[TypeInfo] = &[
    TypeInfo::of::<builtin_interfaces::Duration>(),
    TypeInfo::of::<builtin_interfaces::Time>(),
    TypeInfo::of::<geometry_msgs::Point>(),
    TypeInfo::of::<geometry_msgs::Pose>(),
    TypeInfo::of::<geometry_msgs::PoseStamped>(),
    TypeInfo::of::<geometry_msgs::PoseWithCovariance>(),
    TypeInfo::of::<geometry_msgs::Quaternion>(),
    TypeInfo::of::<geometry_msgs::Transform>(),
    TypeInfo::of::<geometry_msgs::TransformStamped>(),
    TypeInfo::of::<geometry_msgs::Twist>(),
    TypeInfo::of::<geometry_msgs::TwistStamped>(),
    TypeInfo::of::<geometry_msgs::TwistWithCovariance>(),
    TypeInfo::of::<geometry_msgs::Vector3>(),
    TypeInfo::of::<nav_msgs::MapMetaData>(),
    TypeInfo::of::<nav_msgs::OccupancyGrid>(),
    TypeInfo::of::<nav_msgs::Odometry>(),
    TypeInfo::of::<sensor_msgs::CompressedImage>(),
    TypeInfo::of::<sensor_msgs::LaserScan>(),
    TypeInfo::of::<std_msgs::ColorRGBA>(),
    TypeInfo::of::<std_msgs::Header>(),
    TypeInfo::of::<tf2_msgs::TFMessage>(),
    TypeInfo::of::<visualization_msgs::Marker>(),
    TypeInfo::of::<visualization_msgs::MarkerArray>(),
    TypeInfo::of::<visualization_msgs::MeshFile>(),
    TypeInfo::of::<visualization_msgs::UVCoordinate>(),
];

/// Implements [`crate::Message`] for a struct named as its ROS type.
macro_rules! ros_message {
    ($ty:ident, $pkg:literal, $hash:literal, |$self:ident, $path:ident, $limits:ident| $body:block) => {
        impl crate::Message for $ty {
            const TYPE_NAME: &'static str = concat!($pkg, "/msg/", stringify!($ty));
            const DDS_TYPE_NAME: &'static str =
                concat!($pkg, "::msg::dds_::", stringify!($ty), "_");
            const TYPE_HASH: &'static str = $hash;
            const SHORT_NAME: &'static str = stringify!($ty);

            fn validate_at(
                &$self,
                $path: &crate::error::Path<'_>,
                $limits: &crate::Limits,
            ) -> Result<(), crate::Error> $body
        }
    };
}
pub(crate) use ros_message;

/// Validates every element of a sequence of messages, naming the failing element's index.
pub(crate) fn each<M: crate::Message>(
    path: &Path<'_>,
    items: &[M],
    limits: &Limits,
) -> Result<(), Error> {
    crate::cdr::elements(path, items.len(), limits)?;
    for (i, item) in items.iter().enumerate() {
        // Only the failing element pays for its name.
        if item.validate_at(path, limits).is_err() {
            let name = format!("{i}");
            return item.validate_at(&path.field(&name), limits);
        }
    }
    Ok(())
}
