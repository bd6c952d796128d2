use super::*;

fn fleet() -> Fleet {
    Fleet::new("alpha-1").expect("valid fleet name")
}

#[test]
fn every_spec_pattern_matches_its_builder_and_parses_back() {
    let f = fleet();
    for spec in KEY_SPECS {
        let built = spec.shape.build(&f, 42);
        let expected = spec
            .pattern
            .replace("<fleet>", "alpha-1")
            .replace("<id>", "42");
        assert_eq!(built, expected, "{spec:?}");
        let parsed = parse(&built).expect("built keys parse");
        assert_eq!(parsed.to_key_expr(), built);
        assert_eq!(parsed.payloads(), spec.payloads, "{spec:?}");
        assert_eq!(parsed.spec(), spec);
        assert_eq!(parsed.fleet(), &f);
    }
}

#[test]
fn every_key_shape_has_exactly_one_spec() {
    let mut shapes: Vec<KeyShape> = RobotTopic::ALL.into_iter().map(KeyShape::Robot).collect();
    shapes.extend([
        KeyShape::Assignment,
        KeyShape::RobotAlive,
        KeyShape::CoordinatorAlive,
        KeyShape::SimTruth,
    ]);
    for shape in shapes {
        let n = KEY_SPECS.iter().filter(|s| s.shape == shape).count();
        assert_eq!(n, 1, "{shape:?}");
    }
    assert_eq!(KEY_SPECS.len(), RobotTopic::ALL.len() + 4);
}

#[test]
fn radio_traffic_is_what_crosses_between_machines() {
    let radio: Vec<(KeyShape, Party)> = KEY_SPECS
        .iter()
        .filter_map(|s| s.radio().map(|p| (s.shape, p)))
        .collect();
    let robot = |t| (KeyShape::Robot(t), Party::OwnAgent);
    assert_eq!(
        radio,
        vec![
            robot(RobotTopic::Pose),
            robot(RobotTopic::Status),
            robot(RobotTopic::Bid),
            robot(RobotTopic::Intent),
            robot(RobotTopic::MapTiles),
            robot(RobotTopic::MapDigest),
            robot(RobotTopic::MapPull),
            (KeyShape::Assignment, Party::Coordinator),
        ]
    );
}

#[test]
fn every_row_has_a_publisher_and_tokens_carry_nothing() {
    for spec in KEY_SPECS {
        assert!(!spec.publishers.is_empty(), "{}", spec.pattern);
        assert_eq!(
            spec.access == Access::Token,
            spec.payloads.is_empty(),
            "{}",
            spec.pattern
        );
        assert_eq!(spec.access == Access::Token, spec.qos.is_none());
    }
}

#[test]
fn ids_must_be_canonical() {
    assert_eq!(parse_id("0"), Ok(0));
    assert_eq!(parse_id("65535"), Ok(65_535));
    for bad in [
        "", "007", "-1", "+1", "65536", "99999", "123456", "1a", " 1", "*", "1.0",
    ] {
        assert!(matches!(parse_id(bad), Err(KeyError::BadId(_))), "{bad:?}");
    }
}

#[test]
fn fleet_names_are_checked() {
    for good in [
        "a",
        "0",
        "alpha_1",
        "x-y",
        "abcdefghijklmnopqrstuvwxyz012345",
    ] {
        assert!(Fleet::new(good).is_ok(), "{good:?}");
    }
    for bad in [
        "",
        "-a",
        "_a",
        "A",
        "a/b",
        "a*",
        "a b",
        "abcdefghijklmnopqrstuvwxyz0123456",
        "ä",
    ] {
        assert!(
            matches!(Fleet::new(bad), Err(KeyError::BadFleet(_))),
            "{bad:?}"
        );
    }
}

#[test]
fn bad_keys_are_rejected_with_the_right_error() {
    assert!(matches!(
        parse("zenoh/x/robot/1/odom"),
        Err(KeyError::NotCairn(_))
    ));
    assert!(matches!(parse("cairn"), Err(KeyError::NotCairn(_))));
    assert!(matches!(
        parse("cairn/Fleet/robot/1/odom"),
        Err(KeyError::BadFleet(_))
    ));
    assert!(matches!(
        parse("cairn/f/robot/01/odom"),
        Err(KeyError::BadId(_))
    ));
    assert!(matches!(
        parse("cairn/f/robot/*/odom"),
        Err(KeyError::BadId(_))
    ));
    assert!(matches!(
        parse("cairn/f/alive/coord/70000"),
        Err(KeyError::BadId(_))
    ));
    for unknown in [
        "cairn/f",
        "cairn/f/robot/1",
        "cairn/f/robot/1/odometry",
        "cairn/f/robot/1/odom/extra",
        "cairn/f/robot/1/map",
        "cairn/f/coord/assignment/1",
        "cairn/f/sim",
        "cairn/f/alive/robot",
        "cairn/f/",
    ] {
        assert!(
            matches!(parse(unknown), Err(KeyError::Unknown(_))),
            "{unknown:?}"
        );
    }
}

#[test]
fn robot_of_extracts_the_id_only_on_the_right_topic() {
    let f = fleet();
    let key = robot(&f, 9, RobotTopic::Scan);
    assert_eq!(robot_of(&key, RobotTopic::Scan), Ok(9));
    assert!(robot_of(&key, RobotTopic::Odom).is_err());
    assert!(robot_of(&assignment(&f), RobotTopic::Scan).is_err());
}

#[test]
fn wildcards_cover_the_concrete_keys() {
    let f = fleet();
    assert_eq!(
        all_robots(&f, RobotTopic::MapTiles),
        "cairn/alpha-1/robot/*/map/tiles"
    );
    assert_eq!(all_robots_alive(&f), "cairn/alpha-1/alive/robot/*");
    assert_eq!(all_coordinators_alive(&f), "cairn/alpha-1/alive/coord/*");
    assert_eq!(robot_scope(&f, 3), "cairn/alpha-1/robot/3/**");
    assert_eq!(fleet_all(&f), "cairn/alpha-1/**");
    assert_eq!(fleet_prefix(&f), "cairn/alpha-1");
}
