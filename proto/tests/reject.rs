//! Decoding rejects broken and hostile inputs with the right reason, and never panics.
#![allow(clippy::unwrap_used)]

mod support;

use cairn_proto::keys::{self, Fleet, RobotTopic};
use cairn_proto::v1::*;
use cairn_proto::{
    MessageKind, ProtoError, RejectReason, WireMessage, decode, decode_any, decode_at, encode,
    encode_checked, probe, samples,
};
use proptest::prelude::*;
use proptest::strategy::ValueTree;
use proptest::test_runner::TestRunner;
use prost::Message;

/// One valid example of a strategy (deterministic: proptest's default runner is seeded).
fn sample<S: Strategy>(s: S) -> S::Value {
    let mut runner = TestRunner::deterministic();
    s.new_tree(&mut runner).unwrap().current()
}

fn reason<M: WireMessage>(msg: &M) -> RejectReason {
    match decode::<M>(&encode(msg)) {
        Ok(_) => panic!("{:?} accepted", M::KIND),
        Err(e) => e.reason(),
    }
}

// The shared samples moved to robot 3 at stamp 10, with boundary ranges (exactly `range_min`
// and `range_max`) and a sensor offset that the tests below mutate.

fn odom() -> Odometry {
    Odometry {
        header: Some(Header::new(SenderKind::Robot, 3, 1, 10.0)),
        robot: 3,
        pose: Some(Pose2D {
            x: 1.0,
            y: 2.0,
            yaw: 0.5,
        }),
        v: 0.3,
        w: -0.1,
        ..samples::odometry()
    }
}

fn scan() -> LaserScan {
    LaserScan {
        header: Some(Header::new(SenderKind::Simulator, 0, 1, 10.0)),
        robot: 3,
        angle_increment: 0.01,
        ranges: vec![1.0, 12.0, f32::INFINITY, f32::NAN, f32::NEG_INFINITY, 0.1],
        sensor_offset: Some(Pose2D {
            x: 0.1,
            y: 0.0,
            yaw: 0.0,
        }),
        ..samples::laser_scan()
    }
}

fn tile() -> TileDelta {
    let mut t = samples::tile();
    t.header = Some(Header::new(SenderKind::Robot, 3, 1, 10.0));
    (t.layer, t.tile_x, t.tile_y, t.version) = (3, -2, 5, 7);
    t.set_cells(&[0, 0, 0, -40, 80, 0, 0, 0, 0, 0, 0, 0, 1, 2, 3, 4]);
    t
}

#[test]
fn the_samples_are_valid() {
    odom().validate().unwrap();
    scan().validate().unwrap();
    tile().validate().unwrap();
}

#[test]
fn reason_names_are_stable() {
    let names: Vec<&str> = RejectReason::ALL.iter().map(|r| r.as_str()).collect();
    assert_eq!(
        names,
        [
            "oversized",
            "malformed",
            "bad_version",
            "missing_field",
            "non_finite",
            "out_of_range",
            "unknown_enum",
            "too_many",
            "inconsistent",
            "bad_key",
            "wrong_key",
            "spoofed",
            "replayed",
            "future",
            "absent"
        ]
    );
    for r in RejectReason::ALL {
        assert_eq!(RejectReason::from_name(r.as_str()), Some(r));
    }
    assert_eq!(RejectReason::from_name("nope"), None);
}

#[test]
fn oversized_payloads_are_rejected_before_parsing() {
    for kind in MessageKind::ALL {
        let bytes = vec![0u8; kind.max_payload() + 1];
        // `decode_any` dispatches to `decode::<M>` of the kind's own message type.
        let err = decode_any(kind, &bytes).unwrap_err();
        assert_eq!(err.reason(), RejectReason::Oversized, "{kind}");
    }
    // encode_checked refuses to produce what receivers would refuse.
    let mut s = scan();
    s.header.as_mut().unwrap().stamp = 1.0;
    s.ranges = vec![1.0; 10_000];
    s.angle_increment = 0.0006;
    assert!(encode_checked(&s).unwrap().len() <= MessageKind::LaserScan.max_payload());
}

#[test]
fn truncated_messages_are_malformed() {
    // The last field of the sample is a sub-message, so dropping bytes cuts it short.
    let bytes = encode(&scan());
    for cut in 1..4 {
        let r = decode::<LaserScan>(&bytes[..bytes.len() - cut]).unwrap_err();
        assert_eq!(r.reason(), RejectReason::Malformed, "cut {cut}");
    }
    let bytes = encode(&tile());
    let r = decode::<TileDelta>(&bytes[..bytes.len() - 1]).unwrap_err();
    assert_eq!(r.reason(), RejectReason::Malformed);
}

#[test]
fn garbage_is_malformed() {
    for garbage in [
        &[0xffu8; 12][..],
        &[0x0a, 0x80],
        &[0x0a, 0x05, 0x08],
        &[0x07],
    ] {
        assert_eq!(
            decode::<Odometry>(garbage).unwrap_err().reason(),
            RejectReason::Malformed,
            "{garbage:?}"
        );
    }
}

#[test]
fn a_message_of_another_type_is_rejected() {
    // Odometry.pose (field 3, a sub-message) collides with LaserScan.angle_min (a double).
    assert_eq!(
        decode::<LaserScan>(&encode(&odom())).unwrap_err().reason(),
        RejectReason::Malformed
    );
    let cmd = VelocityCommand {
        header: Some(Header::new(SenderKind::Robot, 3, 1, 1.0)),
        robot: 3,
        v: 0.5,
        w: 0.0,
        timeout: 0.5,
    };
    assert_eq!(
        decode::<Odometry>(&encode(&cmd)).unwrap_err().reason(),
        RejectReason::Malformed
    );
    // Where the wire types happen to agree (a standing robot: no v, w fields on the wire),
    // validation still catches the missing parts.
    let mut still = odom();
    still.v = 0.0;
    still.w = 0.0;
    assert_eq!(
        decode::<PoseEstimate>(&encode(&still))
            .unwrap_err()
            .reason(),
        RejectReason::MissingField
    );
}

#[test]
fn versions_outside_the_supported_range_are_rejected_first() {
    for version in [0, 2, u32::MAX] {
        let mut m = odom();
        m.header.as_mut().unwrap().protocol_version = version;
        assert_eq!(reason(&m), RejectReason::BadVersion, "v{version}");
    }
    let mut m = odom();
    m.header = None;
    assert_eq!(reason(&m), RejectReason::BadVersion);

    // A newer peer may change the body entirely: the answer is bad_version, not malformed.
    let mut bytes = VersionProbe {
        header: Some(Header {
            protocol_version: 2,
            ..Header::new(SenderKind::Robot, 3, 1, 1.0)
        }),
    }
    .encode_to_vec();
    bytes.extend([0x19, 1, 2, 3, 4, 5, 6, 7, 8]); // field 3 as a double: wrong type for Odometry.pose
    let err = decode::<Odometry>(&bytes).unwrap_err();
    assert_eq!(
        err,
        ProtoError::BadVersion {
            got: 2,
            min: 1,
            max: 1
        }
    );
    assert_eq!(
        probe(MessageKind::Odometry, &encode(&odom()))
            .unwrap()
            .sender_id,
        3
    );
}

#[test]
fn non_finite_floats_are_rejected() {
    let mut m = odom();
    m.v = f64::NAN;
    assert_eq!(reason(&m), RejectReason::NonFinite);
    let mut m = odom();
    m.pose.as_mut().unwrap().x = f64::INFINITY;
    assert_eq!(reason(&m), RejectReason::NonFinite);
    let mut m = odom();
    m.header.as_mut().unwrap().stamp = f64::NAN;
    assert_eq!(reason(&m), RejectReason::NonFinite);
    let mut m = odom();
    let mut c = vec![0.0; 9];
    c[4] = f64::NAN;
    m.covariance = Some(Covariance3 { m: c });
    assert_eq!(reason(&m), RejectReason::NonFinite);

    let mut s = scan();
    s.angle_increment = f64::NAN;
    assert_eq!(reason(&s), RejectReason::NonFinite);
    let mut t = tile();
    t.geometry.as_mut().unwrap().resolution = f64::NAN;
    assert_eq!(reason(&t), RejectReason::NonFinite);

    let with_targets =
        || sample(support::bid_report().prop_filter("has targets", |b| !b.targets.is_empty()));
    let mut b = with_targets();
    b.targets[0].information_gain = f64::NAN;
    assert_eq!(reason(&b), RejectReason::NonFinite);
    let mut b = with_targets();
    b.targets[0].path_cost = f64::NAN;
    assert_eq!(reason(&b), RejectReason::NonFinite);
    // -inf utility is only allowed for an unreachable (+inf cost) target.
    let mut b = with_targets();
    b.targets[0].path_cost = 3.0;
    b.targets[0].utility = f64::NEG_INFINITY;
    assert_eq!(reason(&b), RejectReason::NonFinite);
    let mut b = with_targets();
    b.targets[0].path_cost = f64::INFINITY;
    b.targets[0].utility = f64::NEG_INFINITY;
    assert!(decode::<BidReport>(&encode(&b)).is_ok());

    let mut i = sample(support::intent());
    i.viewpoint.as_mut().unwrap().y = f64::NAN;
    assert_eq!(reason(&i), RejectReason::NonFinite);
    let mut g = sample(support::ground_truth());
    g.sim_time = f64::INFINITY;
    assert_eq!(reason(&g), RejectReason::NonFinite);
}

#[test]
fn out_of_range_values_are_rejected() {
    let mut m = odom();
    m.pose.as_mut().unwrap().yaw = 4.0;
    assert_eq!(reason(&m), RejectReason::OutOfRange);
    let mut m = odom();
    m.robot = 70_000;
    assert_eq!(reason(&m), RejectReason::OutOfRange);
    let mut m = odom();
    m.v = 51.0;
    assert_eq!(reason(&m), RejectReason::OutOfRange);
    let mut m = odom();
    m.pose.as_mut().unwrap().x = 2.0e6;
    assert_eq!(reason(&m), RejectReason::OutOfRange);
    let mut m = odom();
    m.header.as_mut().unwrap().stamp = -1.0;
    assert_eq!(reason(&m), RejectReason::OutOfRange);
    let mut m = odom();
    m.covariance = Some(Covariance3 {
        m: vec![-1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
    });
    assert_eq!(reason(&m), RejectReason::OutOfRange);

    for bad_range in [-1.0f32, 0.05, 12.5, 1.0e9] {
        let mut s = scan();
        s.ranges[0] = bad_range;
        assert_eq!(reason(&s), RejectReason::OutOfRange, "range {bad_range}");
    }
    let mut s = scan();
    s.angle_increment = 0.0;
    assert_eq!(reason(&s), RejectReason::OutOfRange);
    let mut s = scan();
    s.range_max = 2000.0;
    assert_eq!(reason(&s), RejectReason::OutOfRange);

    let mut c = sample(support::velocity_command());
    c.timeout = 61.0;
    assert_eq!(reason(&c), RejectReason::OutOfRange);

    for size in [0, 257] {
        let mut t = tile();
        t.geometry.as_mut().unwrap().tile_size = size;
        assert_eq!(reason(&t), RejectReason::OutOfRange, "tile size {size}");
    }
    let mut t = tile();
    t.geometry.as_mut().unwrap().resolution = 0.0;
    assert_eq!(reason(&t), RejectReason::OutOfRange);
    let mut t = tile();
    t.geometry.as_mut().unwrap().logodds_scale = 0.0;
    assert_eq!(reason(&t), RejectReason::OutOfRange);
    let mut t = tile();
    t.tile_x = (1 << 20) + 1;
    assert_eq!(reason(&t), RejectReason::OutOfRange);
    let mut t = tile();
    t.version = 0;
    assert_eq!(reason(&t), RejectReason::OutOfRange);

    let mut a = sample(support::assignment());
    a.epoch = 0;
    assert_eq!(reason(&a), RejectReason::OutOfRange);
    let mut i = sample(support::intent());
    i.valid_for = 0.0;
    assert_eq!(reason(&i), RejectReason::OutOfRange);
    let mut st = sample(support::robot_status());
    st.rejected = vec![RejectCount {
        reason: "Bad Reason".into(),
        count: 1,
    }];
    assert_eq!(reason(&st), RejectReason::OutOfRange);
}

/// Found by `fuzz/` (tile_apply): `i32::MIN` tile coordinates overflowed `abs()`, panicking with
/// debug assertions and passing the bound without them.
#[test]
fn extreme_tile_coordinates_are_out_of_range() {
    let limit = cairn_proto::limits::MAX_TILE_COORD;
    for (x, y) in [
        (i32::MIN, 0),
        (0, i32::MIN),
        (i32::MAX, 0),
        (-limit - 1, 0),
        (0, limit + 1),
    ] {
        let mut t = tile();
        (t.tile_x, t.tile_y) = (x, y);
        assert_eq!(reason(&t), RejectReason::OutOfRange, "tile ({x}, {y})");
        let entry = TileVersion {
            layer: 1,
            tile_x: x,
            tile_y: y,
            version: 1,
        };
        let mut d = sample(support::map_digest());
        d.tiles = vec![entry];
        assert_eq!(reason(&d), RejectReason::OutOfRange, "digest ({x}, {y})");
        let mut r = sample(support::tile_request());
        r.wanted = vec![entry];
        assert_eq!(reason(&r), RejectReason::OutOfRange, "request ({x}, {y})");
    }
    for (x, y) in [(-limit, limit), (limit, -limit)] {
        let mut t = tile();
        (t.tile_x, t.tile_y) = (x, y);
        assert!(decode::<TileDelta>(&encode(&t)).is_ok(), "tile ({x}, {y})");
    }
}

#[test]
fn arrays_over_their_limit_are_too_many() {
    let mut s = scan();
    s.ranges = vec![1.0; 10_001];
    s.angle_increment = 0.0001;
    assert_eq!(reason(&s), RejectReason::TooMany);

    let mut b = sample(support::bid_report());
    let t = BidTarget {
        id: 0,
        centroid: Some(Point2D { x: 0.0, y: 0.0 }),
        viewpoint: Some(Point2D { x: 0.0, y: 0.0 }),
        size: 1,
        information_gain: 0.0,
        path_cost: 0.0,
        utility: 0.0,
    };
    b.targets = (0..100_001).map(|id| BidTarget { id, ..t }).collect();
    assert_eq!(reason(&b), RejectReason::TooMany);

    let mut st = sample(support::robot_status());
    st.rejected = (0..65)
        .map(|i| RejectCount {
            reason: format!("r{i}"),
            count: 1,
        })
        .collect();
    assert_eq!(reason(&st), RejectReason::TooMany);
}

#[test]
fn contradictions_are_inconsistent() {
    let mut t = tile();
    t.encoding = CellEncoding::I8 as i32;
    t.cells = vec![0; 15];
    assert_eq!(reason(&t), RejectReason::Inconsistent);
    let mut t = tile();
    t.encoding = CellEncoding::I8Rle as i32;
    t.cells = vec![15, 0];
    assert_eq!(reason(&t), RejectReason::Inconsistent);

    let mut m = odom();
    m.covariance = Some(Covariance3 { m: vec![1.0; 8] });
    assert_eq!(reason(&m), RejectReason::Inconsistent);
    let mut m = odom();
    m.covariance = Some(Covariance3 {
        m: vec![1.0, 0.5, 0.0, 0.4, 1.0, 0.0, 0.0, 0.0, 1.0],
    });
    assert_eq!(reason(&m), RejectReason::Inconsistent);

    let mut s = scan();
    s.range_max = s.range_min;
    assert_eq!(reason(&s), RejectReason::Inconsistent);
    let mut s = scan();
    s.ranges.clear();
    assert_eq!(reason(&s), RejectReason::Inconsistent);
    let mut s = scan();
    s.ranges = vec![1.0; 1000];
    s.angle_increment = 0.01; // 9.99 rad > a full turn
    assert_eq!(reason(&s), RejectReason::Inconsistent);

    let mut d = sample(support::map_digest().prop_filter("two tiles", |d| d.tiles.len() >= 2));
    d.tiles.swap(0, 1);
    assert_eq!(reason(&d), RejectReason::Inconsistent);
    let mut d = sample(support::map_digest().prop_filter("a tile", |d| !d.tiles.is_empty()));
    let first = d.tiles[0];
    d.tiles.insert(0, first);
    assert_eq!(reason(&d), RejectReason::Inconsistent);
    let mut r = sample(support::tile_request());
    r.wanted.clear();
    assert_eq!(reason(&r), RejectReason::Inconsistent);

    let mut b = sample(support::bid_report().prop_filter("two targets", |b| b.targets.len() >= 2));
    b.targets[1].id = b.targets[0].id;
    assert_eq!(reason(&b), RejectReason::Inconsistent);
    let mut b = sample(support::bid_report());
    b.epoch = 1;
    b.round = 0;
    assert_eq!(reason(&b), RejectReason::Inconsistent);

    let mut a = sample(support::assignment().prop_filter("an entry", |a| !a.entries.is_empty()));
    let robot = a.entries[0].robot;
    a.released.retain(|&r| r < robot);
    a.released.push(robot);
    assert_eq!(reason(&a), RejectReason::Inconsistent);
    let mut a = sample(support::assignment().prop_filter("two entries", |a| a.entries.len() >= 2));
    a.entries.swap(0, 1);
    assert_eq!(reason(&a), RejectReason::Inconsistent);

    let mut g = sample(support::ground_truth().prop_filter("two robots", |g| g.robots.len() >= 2));
    g.robots[1].robot = g.robots[0].robot;
    assert_eq!(reason(&g), RejectReason::Inconsistent);
}

#[test]
fn enum_values_are_checked() {
    let mut m = odom();
    m.header.as_mut().unwrap().sender_kind = 99;
    assert_eq!(reason(&m), RejectReason::UnknownEnum);
    let mut m = odom();
    m.header.as_mut().unwrap().sender_kind = 0;
    assert_eq!(reason(&m), RejectReason::MissingField);
    let mut st = sample(support::robot_status());
    st.state = 42;
    assert_eq!(reason(&st), RejectReason::UnknownEnum);
    let mut st = sample(support::robot_status());
    st.mode = 0;
    assert_eq!(reason(&st), RejectReason::MissingField);
    let mut t = tile();
    t.encoding = 7;
    assert_eq!(reason(&t), RejectReason::UnknownEnum);
    let mut t = tile();
    t.encoding = 0;
    assert_eq!(reason(&t), RejectReason::MissingField);
}

#[test]
fn required_sub_messages_are_checked() {
    let mut m = odom();
    m.pose = None;
    assert_eq!(reason(&m), RejectReason::MissingField);
    let mut t = tile();
    t.geometry = None;
    assert_eq!(reason(&t), RejectReason::MissingField);
    let mut p = sample(support::pose_estimate());
    p.covariance = None;
    assert_eq!(reason(&p), RejectReason::MissingField);
    let mut a = sample(support::assignment().prop_filter("an entry", |a| !a.entries.is_empty()));
    a.entries[0].viewpoint = None;
    assert_eq!(reason(&a), RejectReason::MissingField);
}

#[test]
fn keys_bind_messages_to_robots() {
    let fleet = Fleet::new("test").unwrap();
    let bytes = encode(&odom());
    let own = keys::robot(&fleet, 3, RobotTopic::Odom);
    assert_eq!(decode_at::<Odometry>(&own, &bytes).unwrap().robot, 3);

    let other = keys::robot(&fleet, 4, RobotTopic::Odom);
    assert_eq!(
        decode_at::<Odometry>(&other, &bytes).unwrap_err(),
        ProtoError::Spoofed {
            kind: MessageKind::Odometry,
            key_robot: 4,
            payload_robot: 3
        }
    );
    let scan_key = keys::robot(&fleet, 3, RobotTopic::Scan);
    assert_eq!(
        decode_at::<Odometry>(&scan_key, &bytes)
            .unwrap_err()
            .reason(),
        RejectReason::WrongKey
    );
    assert_eq!(
        decode_at::<Odometry>(&keys::assignment(&fleet), &bytes)
            .unwrap_err()
            .reason(),
        RejectReason::WrongKey
    );
    assert_eq!(
        decode_at::<Odometry>("not/cairn", &bytes)
            .unwrap_err()
            .reason(),
        RejectReason::BadKey
    );

    // Tiles on a robot's own key must be its layer; on its pull key it may relay any layer.
    let t = encode(&tile());
    assert_eq!(
        decode_at::<TileDelta>(&keys::robot(&fleet, 9, RobotTopic::MapTiles), &t)
            .unwrap_err()
            .reason(),
        RejectReason::Spoofed
    );
    assert!(decode_at::<TileDelta>(&keys::robot(&fleet, 3, RobotTopic::MapTiles), &t).is_ok());
    assert!(decode_at::<TileDelta>(&keys::robot(&fleet, 9, RobotTopic::MapPull), &t).is_ok());
    let req = encode(&sample(support::tile_request()));
    assert!(decode_at::<TileRequest>(&keys::robot(&fleet, 9, RobotTopic::MapPull), &req).is_ok());

    let a = encode(&sample(support::assignment()));
    assert!(decode_at::<Assignment>(&keys::assignment(&fleet), &a).is_ok());
    let g = encode(&sample(support::ground_truth()));
    assert!(decode_at::<GroundTruth>(&keys::sim_truth(&fleet), &g).is_ok());
    assert_eq!(
        decode_at::<GroundTruth>(&keys::robot_alive(&fleet, 1), &g)
            .unwrap_err()
            .reason(),
        RejectReason::WrongKey
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Random bytes never panic, and whatever they decode to is valid.
    #[test]
    fn random_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..300)) {
        if let Ok(m) = decode::<Odometry>(&bytes) { m.validate().unwrap(); }
        if let Ok(m) = decode::<LaserScan>(&bytes) { m.validate().unwrap(); }
        if let Ok(m) = decode::<TileDelta>(&bytes) { m.validate().unwrap(); }
        if let Ok(m) = decode::<BidReport>(&bytes) { m.validate().unwrap(); }
        if let Ok(m) = decode::<Assignment>(&bytes) { m.validate().unwrap(); }
        if let Ok(m) = decode::<RobotStatus>(&bytes) { m.validate().unwrap(); }
    }

    /// Flipping any byte of a valid message is either rejected or yields a valid message.
    #[test]
    fn corrupted_tiles_are_rejected_or_valid(t in support::tile_delta(), pos in any::<prop::sample::Index>(), bit in 0..8u8) {
        let mut bytes = encode(&t);
        let i = pos.index(bytes.len());
        bytes[i] ^= 1 << bit;
        if let Ok(m) = decode::<TileDelta>(&bytes) {
            m.validate().unwrap();
            prop_assert_eq!(m.cells_i8().unwrap().len(), m.cell_count());
        }
    }
}
