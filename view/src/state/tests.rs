#![allow(clippy::unwrap_used)]

use cairn_core::RobotId;
use cairn_core::occupancy::{TILE_CELLS, TileDelta, TileKey};
use cairn_proto::v1::{self, Header, SenderKind};

use super::*;

const CONFIG: ViewConfig = ViewConfig {
    resolution: 0.05,
    map_extent: 20.0,
};

fn header(id: u32) -> Header {
    Header::new(SenderKind::Robot, id, 1, 10.0)
}

/// A tile of robot `robot`'s layer whose first `free` cells are seen free.
fn tile(robot: u32, x: i32, y: i32, version: u64, free: usize) -> Vec<u8> {
    let mut cells = vec![0i16; TILE_CELLS];
    cells[..free].iter_mut().for_each(|c| *c = -2000);
    let d = TileDelta {
        robot: RobotId(robot),
        tile: TileKey { x, y },
        version,
        cells: cells.into_boxed_slice(),
    };
    let w = cairn_transport::wire::tile_to_wire(&d, header(robot), CONFIG.resolution);
    cairn_proto::encode_checked(&w).unwrap()
}

fn pose(robot: u32, x: f64, y: f64) -> Vec<u8> {
    let m = v1::PoseEstimate {
        header: Some(header(robot)),
        robot,
        pose: Some(v1::Pose2D { x, y, yaw: 0.5 }),
        covariance: Some(v1::Covariance3 {
            m: vec![0.01, 0.0, 0.0, 0.0, 0.01, 0.0, 0.0, 0.0, 0.01],
        }),
    };
    cairn_proto::encode_checked(&m).unwrap()
}

fn assignment(epoch: u64, round: u64, robots: &[u32]) -> Vec<u8> {
    let m = v1::Assignment {
        header: Some(Header::new(SenderKind::Coordinator, 0, round, 10.0)),
        coordinator: 0,
        epoch,
        round,
        entries: robots
            .iter()
            .map(|&r| v1::AssignmentEntry {
                robot: r,
                target_id: r,
                viewpoint: Some(v1::Point2D {
                    x: 1.0,
                    y: f64::from(r),
                }),
                centroid: Some(v1::Point2D {
                    x: 2.0,
                    y: f64::from(r),
                }),
            })
            .collect(),
        unassigned: vec![],
        released: vec![],
        targets: robots.len() as u32,
    };
    cairn_proto::encode_checked(&m).unwrap()
}

fn sample(key: &str, payload: Vec<u8>, time: f64) -> Input {
    Input::Sample {
        key: key.into(),
        payload,
        time,
    }
}

fn tiles_of(updates: &[Update]) -> Vec<(i32, i32)> {
    updates
        .iter()
        .filter_map(|u| match u {
            Update::Tile { tx, ty, .. } => Some((*tx, *ty)),
            _ => None,
        })
        .collect()
}

#[test]
fn tiles_merge_by_version_and_known_area_grows() {
    let mut s = ViewState::new(CONFIG).unwrap();
    let up = s.apply(sample(
        "cairn/f/robot/1/map/tiles",
        tile(1, 0, 0, 2, 100),
        1.0,
    ));
    assert_eq!(tiles_of(&up), vec![(0, 0)]);
    assert!((s.known_m2() - 100.0 * 0.0025).abs() < 1e-9);
    // An older version of the same layer tile changes nothing and sends nothing.
    let up = s.apply(sample(
        "cairn/f/robot/1/map/tiles",
        tile(1, 0, 0, 1, 4000),
        1.1,
    ));
    assert!(up.is_empty());
    // Another robot's layer over the same tile is fused: more known cells.
    let up = s.apply(sample(
        "cairn/f/robot/2/map/tiles",
        tile(2, 0, 0, 1, 300),
        1.2,
    ));
    assert_eq!(tiles_of(&up), vec![(0, 0)]);
    assert!((s.known_m2() - 300.0 * 0.0025).abs() < 1e-9);
    // The page's cells say free for the known ones.
    let Update::Tile { cells, .. } = &up[0] else {
        unreachable!()
    };
    let bytes = base64::engine::general_purpose::STANDARD
        .decode(cells)
        .unwrap();
    assert_eq!(bytes.len(), TILE_CELLS);
    assert_eq!(bytes.iter().filter(|&&c| c == 1).count(), 300);
    // A tick samples the curve with the time since the first input.
    let up = s.apply(Input::Tick { time: 3.0 });
    assert!(matches!(up[0], Update::Coverage(CoveragePoint { t, .. }) if (t - 2.0).abs() < 1e-9));
}

#[test]
fn bad_input_is_counted_never_applied() {
    let mut s = ViewState::new(CONFIG).unwrap();
    // Garbage, a spoofed layer, a tile beyond the agents' extent, another grid, a foreign key.
    assert!(
        s.apply(sample("cairn/f/robot/1/map/tiles", vec![0xff; 7], 1.0))
            .is_empty()
    );
    assert!(
        s.apply(sample(
            "cairn/f/robot/1/map/tiles",
            tile(2, 0, 0, 1, 5),
            1.0
        ))
        .is_empty()
    );
    assert!(
        s.apply(sample(
            "cairn/f/robot/1/map/tiles",
            tile(1, 500, 0, 1, 5),
            1.0
        ))
        .is_empty()
    );
    let mut other = ViewState::new(ViewConfig {
        resolution: 0.1,
        ..CONFIG
    })
    .unwrap();
    assert!(
        other
            .apply(sample(
                "cairn/f/robot/1/map/tiles",
                tile(1, 0, 0, 1, 5),
                1.0
            ))
            .is_empty()
    );
    assert_eq!(other.counters()["rejected.inconsistent"], 1);
    assert!(
        s.apply(sample("elsewhere/robot/1/pose", pose(1, 0.0, 0.0), 1.0))
            .is_empty()
    );
    // A NaN pose fails validation.
    let mut nan = v1::PoseEstimate::decode(&pose(1, 0.0, 0.0)[..]).unwrap();
    nan.pose = Some(v1::Pose2D {
        x: f64::NAN,
        y: 0.0,
        yaw: 0.0,
    });
    use prost::Message;
    assert!(
        s.apply(sample("cairn/f/robot/1/pose", nan.encode_to_vec(), 1.0))
            .is_empty()
    );
    let c = s.counters();
    assert_eq!(c["rejected.TileDelta.malformed"], 1);
    assert_eq!(c["rejected.TileDelta.spoofed"], 1);
    assert_eq!(c["rejected.TileDelta.out_of_range"], 1);
    assert_eq!(c["rejected.bad_key"], 1);
    assert_eq!(c["rejected.PoseEstimate.non_finite"], 1);
    assert!(s.robots().is_empty());
    assert_eq!(s.known_m2(), 0.0);
}

#[test]
fn robots_poses_trails_liveliness_and_assignments() {
    let mut s = ViewState::new(CONFIG).unwrap();
    s.apply(Input::Alive {
        key: "cairn/f/alive/robot/3".into(),
        alive: true,
        time: 0.0,
    });
    let up = s.apply(sample("cairn/f/robot/3/pose", pose(3, 1.0, 2.0), 0.5));
    assert!(
        up.iter()
            .any(|u| matches!(u, Update::Trail { robot: 3, .. }))
    );
    // A move shorter than the trail spacing updates the pose, not the trail.
    let up = s.apply(sample("cairn/f/robot/3/pose", pose(3, 1.01, 2.0), 0.6));
    assert!(!up.iter().any(|u| matches!(u, Update::Trail { .. })));
    let r = &s.robots()[&3];
    assert!(r.alive);
    assert_eq!(r.pose, Some([1.01, 2.0, 0.5]));
    s.apply(Input::Alive {
        key: "cairn/f/alive/robot/3".into(),
        alive: false,
        time: 1.0,
    });
    assert!(!s.robots()[&3].alive);

    s.apply(sample(
        "cairn/f/coord/assignment",
        assignment(2, 5, &[3]),
        1.0,
    ));
    // An older round, or an older epoch, is not shown.
    assert!(
        s.apply(sample(
            "cairn/f/coord/assignment",
            assignment(2, 4, &[1]),
            1.1
        ))
        .is_empty()
    );
    assert!(
        s.apply(sample(
            "cairn/f/coord/assignment",
            assignment(1, 9, &[1]),
            1.1
        ))
        .is_empty()
    );
    let a = s.assignment().unwrap();
    assert_eq!((a.epoch, a.round, a.entries[0].robot), (2, 5, 3));
    // A new epoch (a restarted coordinator) replaces it even with a lower round.
    assert_eq!(
        s.apply(sample(
            "cairn/f/coord/assignment",
            assignment(3, 1, &[3]),
            1.2
        ))
        .len(),
        1
    );
}

#[test]
fn a_snapshot_rebuilds_what_the_updates_built() {
    let mut s = ViewState::new(CONFIG).unwrap();
    s.apply(sample(
        "cairn/f/robot/1/map/tiles",
        tile(1, 0, 0, 1, 10),
        0.0,
    ));
    s.apply(sample(
        "cairn/f/robot/1/map/tiles",
        tile(1, -1, 2, 1, 20),
        0.0,
    ));
    s.apply(sample("cairn/f/robot/1/pose", pose(1, 0.0, 0.0), 0.1));
    s.apply(sample("cairn/f/robot/1/pose", pose(1, 1.0, 0.0), 0.2));
    s.apply(sample(
        "cairn/f/coord/assignment",
        assignment(1, 1, &[1]),
        0.3,
    ));
    s.apply(Input::Tick { time: 1.0 });
    let snap = s.snapshot();
    assert!(matches!(snap[0], Update::Grid { tile_size: 64, .. }));
    assert_eq!(tiles_of(&snap), vec![(-1, 2), (0, 0)]);
    assert!(
        snap.iter()
            .any(|u| matches!(u, Update::Trails { robot: 1, points } if points.len() == 2))
    );
    assert!(snap.iter().any(|u| matches!(u, Update::Assignment(_))));
    assert_eq!(
        snap.iter()
            .filter(|u| matches!(u, Update::Coverage(_)))
            .count(),
        1
    );
    // The snapshot is deterministic.
    assert_eq!(snap, s.snapshot());
    // And JSON the page can read.
    let json = serde_json::to_value(&snap).unwrap();
    assert_eq!(json[0]["type"], "grid");
}

#[test]
fn robots_beyond_the_limit_are_refused() {
    let mut s = ViewState::new(CONFIG).unwrap();
    for id in 0..=MAX_ROBOTS as u32 {
        s.apply(Input::Alive {
            key: format!("cairn/f/alive/robot/{id}"),
            alive: true,
            time: 0.0,
        });
    }
    assert_eq!(s.robots().len(), MAX_ROBOTS);
    assert_eq!(s.counters()["rejected.too_many_robots"], 1);
}
