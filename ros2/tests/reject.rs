//! Decoding refuses what it must, with the right error, and never panics on garbage.

mod support;

use cairn_ros2::msg::geometry_msgs::{Point, Pose, Quaternion, Twist, Vector3};
use cairn_ros2::msg::nav_msgs::{OccupancyGrid, Odometry};
use cairn_ros2::msg::sensor_msgs::LaserScan;
use cairn_ros2::msg::std_msgs::Header;
use cairn_ros2::msg::tf2_msgs::TFMessage;
use cairn_ros2::msg::visualization_msgs::{Marker, MarkerArray};
use cairn_ros2::msg::{builtin_interfaces, geometry_msgs, nav_msgs, sensor_msgs, std_msgs};
use cairn_ros2::{Error, Limits, Message, Problem, decode, encode, encode_checked};
use proptest::prelude::*;
use support::golden_dir;

fn fixture(name: &str) -> Vec<u8> {
    std::fs::read(golden_dir().join("cdr").join(format!("{name}.cdr"))).expect("fixture")
}

fn invalid_field(e: Error) -> (String, Problem) {
    match e {
        Error::Invalid { field, problem } => (field, problem),
        other => panic!("expected Invalid, got {other:?}"),
    }
}

/// Every type of the crate, by name, decoding `bytes`; `Err` names the error.
fn decode_as(type_name: &str, bytes: &[u8], limits: &Limits) -> Result<(), Error> {
    macro_rules! by_name {
        ($($t:ty),* $(,)?) => {
            $(if type_name == <$t as Message>::TYPE_NAME {
                return decode::<$t>(bytes, limits).map(drop);
            })*
        };
    }
    by_name!(
        builtin_interfaces::Time,
        builtin_interfaces::Duration,
        std_msgs::Header,
        std_msgs::ColorRGBA,
        geometry_msgs::Point,
        geometry_msgs::Vector3,
        geometry_msgs::Quaternion,
        geometry_msgs::Pose,
        geometry_msgs::PoseStamped,
        geometry_msgs::Twist,
        geometry_msgs::TwistStamped,
        geometry_msgs::Transform,
        geometry_msgs::TransformStamped,
        geometry_msgs::PoseWithCovariance,
        geometry_msgs::TwistWithCovariance,
        nav_msgs::Odometry,
        nav_msgs::MapMetaData,
        nav_msgs::OccupancyGrid,
        sensor_msgs::LaserScan,
        sensor_msgs::CompressedImage,
        TFMessage,
        Marker,
        MarkerArray,
        cairn_ros2::msg::visualization_msgs::MeshFile,
        cairn_ros2::msg::visualization_msgs::UVCoordinate,
    );
    panic!("no decoder for {type_name}")
}

#[test]
fn every_type_has_a_decoder_here() {
    for t in cairn_ros2::msg::ALL_TYPES {
        let _ = decode_as(t.type_name, &[], &Limits::default());
    }
}

#[test]
fn big_endian_payloads_decode_too() {
    let limits = Limits::default();
    let mut decoded = 0;
    for s in support::samples::all() {
        let path = golden_dir().join("cdr/be").join(format!("{}.cdr", s.name));
        let Ok(be) = std::fs::read(&path) else {
            continue;
        };
        assert_eq!(&be[..4], &[0, 0, 0, 0]);
        assert_eq!(
            (s.decode_debug)(&be, &limits).expect("decode"),
            s.debug,
            "{}",
            s.name
        );
        decoded += 1;
    }
    assert_eq!(decoded, 3, "gen.py writes 3 big-endian fixtures");
}

#[test]
fn every_truncation_of_every_fixture_is_refused() {
    let limits = Limits::default();
    for s in support::samples::all() {
        let bytes = fixture(s.name);
        for len in 0..bytes.len() {
            // Up to 3 zero bytes of padding may be cut off a message that ends in one.
            let cut = &bytes[..len];
            let result = decode_as(s.type_name, cut, &limits);
            let only_padding_lost = bytes[len..].iter().all(|&b| b == 0) && bytes.len() - len <= 3;
            if !only_padding_lost {
                assert!(result.is_err(), "{} cut to {len} bytes decoded", s.name);
            }
        }
    }
}

#[test]
fn framing_errors_are_named() {
    let limits = Limits::default();
    let scan = fixture("laser_scan");
    assert_eq!(
        decode::<LaserScan>(&scan[..3], &limits).unwrap_err(),
        Error::NoEncapsulation { len: 3 }
    );
    let mut xcdr2 = scan.clone();
    xcdr2[1] = 0x07;
    assert_eq!(
        decode::<LaserScan>(&xcdr2, &limits).unwrap_err(),
        Error::Encapsulation([0x00, 0x07])
    );
    let small = Limits {
        max_payload_bytes: scan.len() - 1,
        ..Limits::default()
    };
    assert_eq!(
        decode::<LaserScan>(&scan, &small).unwrap_err(),
        Error::Oversized {
            len: scan.len(),
            max: scan.len() - 1
        }
    );
    let mut padded = scan.clone();
    padded.extend([0, 0, 0]);
    assert!(decode::<LaserScan>(&padded, &limits).is_ok());
    padded.push(0);
    assert_eq!(
        decode::<LaserScan>(&padded, &limits).unwrap_err(),
        Error::TrailingBytes { count: 4 }
    );
    let mut junk = scan.clone();
    junk.push(1);
    assert_eq!(
        decode::<LaserScan>(&junk, &limits).unwrap_err(),
        Error::TrailingBytes { count: 1 }
    );
}

#[test]
fn malformed_bodies_are_named() {
    let limits = Limits::default();
    // A boolean that is neither 0 nor 1: the marker's last byte.
    let mut marker = fixture("marker");
    *marker.last_mut().expect("byte") = 2;
    assert!(matches!(
        decode::<Marker>(&marker, &limits),
        Err(Error::Malformed(_))
    ));
    // A frame id that is not UTF-8: "laser" starts at byte 4 + 8 + 4.
    let mut header = fixture("header");
    header[16] = 0xff;
    assert!(matches!(
        decode::<Header>(&header, &limits),
        Err(Error::Malformed(_))
    ));
    // A sequence length far beyond the payload.
    let mut tf = fixture("tf_message");
    tf[4..8].copy_from_slice(&u32::MAX.to_le_bytes());
    assert!(matches!(
        decode::<TFMessage>(&tf, &limits),
        Err(Error::Malformed(_))
    ));
}

fn odometry() -> Odometry {
    Odometry {
        header: Header {
            frame_id: "odom".into(),
            ..Header::default()
        },
        child_frame_id: "base_link".into(),
        ..Odometry::default()
    }
}

#[test]
fn non_finite_values_are_refused_where_meaningless() {
    let limits = Limits::default();
    let mut odom = odometry();
    odom.pose.pose.position.x = f64::NAN;
    let (field, problem) = invalid_field(odom.validate(&limits).unwrap_err());
    assert_eq!(field, "Odometry.pose.pose.position.x");
    assert_eq!(problem, Problem::NonFinite);
    assert!(encode_checked(&odom, &limits).is_err());
    // What a careless peer could still send is refused on decode.
    let bytes = encode(&odom).expect("encode");
    assert!(matches!(
        decode::<Odometry>(&bytes, &limits),
        Err(Error::Invalid { .. })
    ));

    let mut odom = odometry();
    odom.twist.covariance[35] = f64::INFINITY;
    let (field, _) = invalid_field(odom.validate(&limits).unwrap_err());
    assert_eq!(field, "Odometry.twist.covariance");

    let twist = Twist {
        linear: Vector3 {
            x: f64::NEG_INFINITY,
            ..Vector3::default()
        },
        ..Twist::default()
    };
    assert_eq!(
        invalid_field(twist.validate(&limits).unwrap_err()).0,
        "Twist.linear.x"
    );

    let pose = Pose {
        position: Point::default(),
        orientation: Quaternion {
            w: f64::NAN,
            ..Quaternion::default()
        },
    };
    assert_eq!(
        invalid_field(pose.validate(&limits).unwrap_err()).0,
        "Pose.orientation.w"
    );
}

fn scan() -> LaserScan {
    LaserScan {
        angle_min: -1.0,
        angle_max: 1.0,
        angle_increment: 1.0,
        scan_time: 0.1,
        range_min: 0.1,
        range_max: 10.0,
        ranges: vec![f32::NAN, f32::INFINITY, f32::NEG_INFINITY],
        ..LaserScan::default()
    }
}

#[test]
fn laser_scan_rules() {
    let limits = Limits::default();
    assert!(
        scan().validate(&limits).is_ok(),
        "REP 117 special ranges are data"
    );
    type Break = fn(&mut LaserScan);
    let cases: Vec<(Break, &str)> = vec![
        (|s| s.angle_min = f32::NAN, "LaserScan.angle_min"),
        (
            |s| s.angle_increment = f32::INFINITY,
            "LaserScan.angle_increment",
        ),
        (|s| s.range_min = -0.1, "LaserScan.range_min"),
        (|s| s.range_max = 0.05, "LaserScan.range_max"),
        (|s| s.intensities = vec![1.0], "LaserScan.intensities"),
        (
            |s| s.intensities = vec![1.0, f32::NAN, 2.0],
            "LaserScan.intensities",
        ),
        (
            |s| s.header.frame_id = "a\0b".into(),
            "LaserScan.header.frame_id",
        ),
        (
            |s| s.header.stamp.nanosec = 1_000_000_000,
            "LaserScan.header.stamp.nanosec",
        ),
    ];
    for (breaks, field) in cases {
        let mut s = scan();
        breaks(&mut s);
        let err = s.validate(&limits).unwrap_err();
        assert_eq!(invalid_field(err.clone()).0, field, "{err}");
        let bytes = encode(&s).expect("encode");
        assert_eq!(decode::<LaserScan>(&bytes, &limits).unwrap_err(), err);
    }
    let few = Limits {
        max_elements: 2,
        ..Limits::default()
    };
    let (field, problem) = invalid_field(scan().validate(&few).unwrap_err());
    assert_eq!(
        (field.as_str(), problem),
        ("LaserScan.ranges", Problem::TooLong { len: 3, max: 2 })
    );
    let short = Limits {
        max_string_bytes: 3,
        ..Limits::default()
    };
    let mut s = scan();
    s.header.frame_id = "laser".into();
    assert_eq!(
        invalid_field(s.validate(&short).unwrap_err()).1,
        Problem::TooLong { len: 5, max: 3 }
    );
}

#[test]
fn occupancy_grid_rules() {
    let limits = Limits::default();
    let grid = |w: u32, h: u32, data: Vec<i8>, resolution: f32| OccupancyGrid {
        info: nav_msgs::MapMetaData {
            resolution,
            width: w,
            height: h,
            ..Default::default()
        },
        data,
        ..Default::default()
    };
    assert!(
        grid(2, 2, vec![-1, 0, 100, 7], 0.05)
            .validate(&limits)
            .is_ok()
    );
    for (g, field) in [
        (grid(2, 2, vec![-1, 0, 100], 0.05), "OccupancyGrid.data"),
        (grid(2, 2, vec![-1, 0, 101, 0], 0.05), "OccupancyGrid.data"),
        (grid(2, 2, vec![-2, 0, 1, 0], 0.05), "OccupancyGrid.data"),
        (grid(u32::MAX, u32::MAX, vec![], 0.05), "OccupancyGrid.data"),
        (grid(1, 1, vec![0], 0.0), "OccupancyGrid.info.resolution"),
        (
            grid(1, 1, vec![0], f32::NAN),
            "OccupancyGrid.info.resolution",
        ),
    ] {
        assert_eq!(invalid_field(g.validate(&limits).unwrap_err()).0, field);
    }
}

#[test]
fn marker_rules_name_the_element() {
    let limits = Limits::default();
    let ok = Marker {
        type_: Marker::SPHERE,
        ..Marker::default()
    };
    assert!(ok.validate(&limits).is_ok());
    let bad_type = Marker {
        type_: 13,
        ..Marker::default()
    };
    assert_eq!(
        invalid_field(bad_type.validate(&limits).unwrap_err()).0,
        "Marker.type"
    );
    let bad_action = Marker {
        action: 1,
        ..Marker::default()
    };
    assert_eq!(
        invalid_field(bad_action.validate(&limits).unwrap_err()).0,
        "Marker.action"
    );
    let mut bad_point = ok.clone();
    bad_point.points = vec![
        Point::default(),
        Point {
            x: f64::NAN,
            y: 0.0,
            z: 0.0,
        },
    ];
    let array = MarkerArray {
        markers: vec![ok.clone(), ok, bad_point],
    };
    assert_eq!(
        invalid_field(array.validate(&limits).unwrap_err()).0,
        "MarkerArray.markers.2.points.1.x"
    );
}

#[test]
fn limits_are_a_config_table() {
    let l: Limits = serde_json::from_str(r#"{"max_elements": 10}"#).expect("parse");
    assert_eq!(l.max_elements, 10);
    assert_eq!(l.max_payload_bytes, Limits::default().max_payload_bytes);
    assert!(l.validate().is_ok());
    assert!(serde_json::from_str::<Limits>(r#"{"max_elemnts": 10}"#).is_err());
    for bad in [
        Limits {
            max_payload_bytes: 3,
            ..Limits::default()
        },
        Limits {
            max_elements: 0,
            ..Limits::default()
        },
        Limits {
            max_string_bytes: 0,
            ..Limits::default()
        },
    ] {
        assert!(bad.validate().is_err(), "{bad:?}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// Random bytes, with or without a valid encapsulation header, never panic any decoder.
    #[test]
    fn random_bytes_never_panic(mut bytes in proptest::collection::vec(any::<u8>(), 0..600), header in any::<bool>()) {
        if header && bytes.len() >= 4 {
            bytes[..4].copy_from_slice(&[0, 1, 0, 0]);
        }
        let limits = Limits::default();
        for t in cairn_ros2::msg::ALL_TYPES {
            let _ = decode_as(t.type_name, &bytes, &limits);
        }
    }

    /// Every fixture with a few bytes changed decodes or is refused, never panics.
    #[test]
    fn mutated_fixtures_never_panic(which in 0usize..28, flips in proptest::collection::vec((any::<usize>(), any::<u8>()), 1..6)) {
        let samples = support::samples::all();
        let s = &samples[which % samples.len()];
        let mut bytes = fixture(s.name);
        for (at, v) in flips {
            let i = at % bytes.len();
            bytes[i] = v;
        }
        let _ = decode_as(s.type_name, &bytes, &Limits::default());
    }

    /// Valid messages round-trip through CDR exactly.
    #[test]
    fn valid_messages_round_trip(
        frame in "[a-z_]{0,20}",
        sec in any::<i32>(),
        nanosec in 0u32..1_000_000_000,
        ranges in proptest::collection::vec(prop_oneof![any::<f32>(), Just(f32::NAN), Just(f32::INFINITY)], 0..50),
        xy in proptest::collection::vec((-1e6f64..1e6, -1e6f64..1e6), 0..5),
        cells in proptest::collection::vec(-1i8..=100, 0..40),
    ) {
        let limits = Limits::default();
        let header = Header { stamp: builtin_interfaces::Time { sec, nanosec }, frame_id: frame };
        let s = LaserScan { header: header.clone(), range_max: 5.0, ranges, ..LaserScan::default() };
        let back: LaserScan = decode(&encode(&s).expect("encode"), &limits).expect("decode");
        prop_assert_eq!(format!("{back:?}"), format!("{s:?}"));
        let tf = TFMessage { transforms: xy.iter().map(|&(x, y)| geometry_msgs::TransformStamped {
            header: header.clone(),
            child_frame_id: "c".into(),
            transform: geometry_msgs::Transform {
                translation: Vector3 { x, y, z: 0.0 },
                rotation: Quaternion::from_yaw(x.atan2(y)),
            },
        }).collect() };
        prop_assert_eq!(decode::<TFMessage>(&encode(&tf).expect("encode"), &limits).expect("decode"), tf);
        let width = cells.len() as u32;
        let g = OccupancyGrid { header, info: nav_msgs::MapMetaData { resolution: 0.05, width, height: 1, ..Default::default() }, data: cells };
        prop_assert_eq!(decode::<OccupancyGrid>(&encode(&g).expect("encode"), &limits).expect("decode"), g);
    }
}
