//! `cairn-ros2`'s decoders on hostile bytes: the input as a CDR payload of each of the 25 ROS 2
//! message types, as a publication attachment, and as a liveliness token and QoS string.
#![no_main]

use cairn_ros2::keys::Token;
use cairn_ros2::msg::{
    builtin_interfaces, geometry_msgs, nav_msgs, sensor_msgs, std_msgs, tf2_msgs,
    visualization_msgs,
};
use cairn_ros2::qos::Qos;
use cairn_ros2::{Attachment, Limits, Message, decode, encode_checked};
use libfuzzer_sys::fuzz_target;

/// An accepted message is one a relay could send on: `encode_checked` takes it, and its
/// encoding decodes to the same message and encodes to the same bytes again.
fn check<M: Message + std::fmt::Debug>(data: &[u8], limits: &Limits) {
    let Ok(msg) = decode::<M>(data, limits) else {
        return;
    };
    let bytes = encode_checked(&msg, limits).expect("an accepted message re-encodes");
    let again: M = decode(&bytes, limits).expect("our own encoding decodes");
    assert_eq!(format!("{again:?}"), format!("{msg:?}"), "{}", M::TYPE_NAME);
    assert_eq!(encode_checked(&again, limits).expect("re-encodes"), bytes);
}

fuzz_target!(|data: &[u8]| {
    let limits = Limits::default();
    check::<builtin_interfaces::Time>(data, &limits);
    check::<builtin_interfaces::Duration>(data, &limits);
    check::<std_msgs::Header>(data, &limits);
    check::<std_msgs::ColorRGBA>(data, &limits);
    check::<geometry_msgs::Point>(data, &limits);
    check::<geometry_msgs::Vector3>(data, &limits);
    check::<geometry_msgs::Quaternion>(data, &limits);
    check::<geometry_msgs::Pose>(data, &limits);
    check::<geometry_msgs::PoseStamped>(data, &limits);
    check::<geometry_msgs::Twist>(data, &limits);
    check::<geometry_msgs::TwistStamped>(data, &limits);
    check::<geometry_msgs::Transform>(data, &limits);
    check::<geometry_msgs::TransformStamped>(data, &limits);
    check::<geometry_msgs::PoseWithCovariance>(data, &limits);
    check::<geometry_msgs::TwistWithCovariance>(data, &limits);
    check::<nav_msgs::Odometry>(data, &limits);
    check::<nav_msgs::MapMetaData>(data, &limits);
    check::<nav_msgs::OccupancyGrid>(data, &limits);
    check::<sensor_msgs::LaserScan>(data, &limits);
    check::<sensor_msgs::CompressedImage>(data, &limits);
    check::<tf2_msgs::TFMessage>(data, &limits);
    check::<visualization_msgs::Marker>(data, &limits);
    check::<visualization_msgs::MarkerArray>(data, &limits);
    check::<visualization_msgs::MeshFile>(data, &limits);
    check::<visualization_msgs::UVCoordinate>(data, &limits);

    if let Ok(a) = Attachment::decode(data) {
        assert_eq!(
            &a.encode()[..],
            data,
            "an accepted attachment is the exact layout"
        );
    }
    if let Ok(text) = std::str::from_utf8(data) {
        // A parsed token prints to a key that parses to the same token.
        if let Ok(t) = Token::parse(text) {
            assert_eq!(Token::parse(&t.key_expr()).expect("reparses"), t);
        }
        if let Ok(q) = Qos::from_keyexpr(text) {
            assert_eq!(Qos::from_keyexpr(&q.to_keyexpr()).expect("reparses"), q);
        }
    }
});
