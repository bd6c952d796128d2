//! The driver's tests: ticks on the sensor clock, tile repair by digest and pull, own-layer
//! recovery after a restart.

use super::*;
use crate::logic::AgentConfig;
use cairn_core::occupancy::{TILE_CELLS, TileDelta};
use cairn_proto::v1::SenderKind;
use std::collections::BTreeSet;

fn node(id: u32) -> (Node, Counters) {
    let counters = Counters::default();
    let agent = Agent::new(RobotId(id), AgentConfig::default()).unwrap();
    let cfg = NodeConfig {
        control_rate: 10.0,
        status_period: 1.0,
        cmd_timeout: 0.5,
        digest_period: 2.0,
        max_clock_jump: 1.0,
    };
    (Node::new(agent, cfg, counters.clone()), counters)
}

fn header(t: f64) -> Option<v1::Header> {
    Some(v1::Header::new(SenderKind::Simulator, 0, 1, t))
}

fn feed(n: &mut Node, t: f64) -> Option<(f64, Vec<Output>)> {
    feed_at(n, t, [1.0, 1.0, 0.0], 3.0)
}

/// One localisation fix at `pose` and one scan with every range `range`, then a tick.
fn feed_at(n: &mut Node, t: f64, pose: [f64; 3], range: f32) -> Option<(f64, Vec<Output>)> {
    let id = n.id().0;
    let pose = Some(v1::Pose2D {
        x: pose[0],
        y: pose[1],
        yaw: pose[2],
    });
    n.handle(Input::Localization(v1::PoseEstimate {
        header: header(t),
        robot: id,
        pose,
        covariance: None,
    }));
    n.handle(Input::Scan(v1::LaserScan {
        header: header(t),
        robot: id,
        angle_min: -1.5,
        angle_increment: 0.01,
        range_min: 0.0,
        range_max: 8.0,
        ranges: vec![range; 300],
        sensor_offset: None,
    }));
    n.maybe_tick()
}

#[test]
fn ticks_follow_the_sensor_clock() {
    let (mut n, _) = node(0);
    let mut ticks = Vec::new();
    for k in 0..40 {
        // 20 Hz sensor stamps: the agent ticks at 10 Hz of that clock.
        if let Some((t, out)) = feed(&mut n, k as f64 * 0.05) {
            assert!(out.iter().any(|o| matches!(o, Output::Cmd(_))));
            ticks.push(t);
        }
    }
    assert_eq!(ticks.len(), 20, "{ticks:?}");
    let (_, first) = feed(&mut node(0).0, 0.0).unwrap();
    assert!(first.iter().any(|o| matches!(o, Output::Status(_))));
    assert!(first.iter().any(|o| matches!(o, Output::Digest(_))));
}

#[test]
fn a_forged_stamp_neither_stops_nor_skips_the_ticks() {
    let (mut n, counters) = node(0);
    let mut ticks = 0;
    for k in 0..40 {
        let t = 100.0 + k as f64 * 0.05;
        if k % 4 == 1 {
            // A hostile odometry message stamped far ahead, between the real ones.
            n.handle(Input::Odometry(v1::Odometry {
                header: header(1e10),
                robot: 0,
                pose: Some(v1::Pose2D::default()),
                ..Default::default()
            }));
        }
        if let Some((at, _)) = feed(&mut n, t) {
            assert!(at < 102.0, "ticked at {at}");
            ticks += 1;
        }
    }
    assert_eq!(ticks, 20);
    assert_eq!(counters.get("rejected.Odometry.future"), 10);
    assert_eq!(n.clock(), Some(100.0 + 39.0 * 0.05));
}

#[test]
fn a_confirmed_jump_back_restarts_the_periods() {
    let (mut n, _) = node(0);
    for k in 0..10 {
        feed(&mut n, 500.0 + k as f64 * 0.05);
    }
    // The simulator restarted from 0: after 3 agreeing stamps the agent ticks on the new clock.
    let ticks: Vec<f64> = (0..20)
        .filter_map(|k| feed(&mut n, k as f64 * 0.05).map(|(t, _)| t))
        .collect();
    assert_eq!(ticks.first().copied(), Some(0.05), "{ticks:?}");
    assert_eq!(ticks.len(), 10, "{ticks:?}");
}

#[test]
fn digests_speed_up_when_a_silent_peer_is_heard_again() {
    let (mut n, _) = node(0);
    let peer = |holder| v1::MapDigest {
        header: None,
        holder,
        tiles: vec![],
    };
    let mut digests = Vec::new();
    for k in 0..300 {
        let t = k as f64 * 0.1;
        // Robot 1's digests every 2 s, except from 4 s to 16 s (a partition).
        if k % 20 == 5 && !(40..160).contains(&k) {
            n.handle(Input::Digest(peer(1)));
        }
        if let Some((at, out)) = feed(&mut n, t)
            && out.iter().any(|o| matches!(o, Output::Digest(_)))
        {
            digests.push((at * 10.0).round() as i32);
        }
    }
    // Every 2 s; on hearing robot 1 again at 16.5 s at once, then every 0.5 s for 6 s, then
    // every 2 s again.
    let heal: Vec<i32> = digests
        .iter()
        .copied()
        .filter(|&d| (161..240).contains(&d))
        .collect();
    assert_eq!(
        heal,
        (165..=220).step_by(5).collect::<Vec<_>>(),
        "{digests:?}"
    );
    let regular: Vec<i32> = digests
        .iter()
        .copied()
        .filter(|&d| d <= 160 || d >= 240)
        .collect();
    assert!(
        regular
            .windows(2)
            .all(|w| w[1] - w[0] == 20 || w == [160, 240]),
        "{regular:?}"
    );
}

#[test]
fn peer_tiles_merge_and_are_offered_and_pulled() {
    let (mut a, counters) = node(0);
    let (mut b, _) = node(1);
    // b maps something and publishes its tiles.
    let mut tiles = Vec::new();
    for k in 0..12 {
        if let Some((_, out)) = feed(&mut b, k as f64 * 0.1) {
            tiles.extend(out.into_iter().filter_map(|o| match o {
                Output::Tile(t) => Some(t),
                _ => None,
            }));
        }
    }
    assert!(!tiles.is_empty());
    // a missed them: b's digest makes a ask for exactly what b published.
    let digest = b.digest();
    assert!(!digest.tiles.is_empty());
    let Some(Output::Pull { holder, request }) = a.handle(Input::Digest(digest.clone())) else {
        panic!("no pull for a digest with unseen tiles");
    };
    assert_eq!(holder, 1);
    let replies = b.answer(&request);
    assert_eq!(replies.len(), request.wanted.len());
    // A tile the holder lacks does not shift the others' version checks.
    let mut with_gap = request.clone();
    with_gap.wanted.insert(
        0,
        v1::TileVersion {
            layer: 1,
            tile_x: 999,
            tile_y: 999,
            version: u64::MAX,
        },
    );
    assert_eq!(b.answer(&with_gap).len(), request.wanted.len());
    for t in replies {
        a.handle(Input::Tile(t));
    }
    assert!(a.stats().tiles_merged > 0);
    assert!(
        a.handle(Input::Digest(digest)).is_none(),
        "nothing left to pull"
    );
    // A tile of a different grid is refused and counted.
    let foreign = wire::tile_to_wire(
        &TileDelta {
            robot: RobotId(2),
            tile: TileKey { x: 0, y: 0 },
            version: 1,
            cells: vec![0; TILE_CELLS].into_boxed_slice(),
        },
        v1::Header::default(),
        0.1,
    );
    a.handle(Input::Tile(foreign));
    assert_eq!(counters.get("rejected.inconsistent"), 1);
}

#[test]
fn tiles_beyond_the_extent_are_refused_before_the_map_grows() {
    let (mut a, counters) = node(0);
    for k in 0..10 {
        feed(&mut a, k as f64 * 0.1);
    }
    let before = a.agent().map().occupancy().digest();
    // Two far corners (the default extent is ±1000 m: ±313 tiles of 3.2 m), valid on the wire.
    for (x, y) in [(400_000, -400_000), (-314, 0)] {
        let far = wire::tile_to_wire(
            &TileDelta {
                robot: RobotId(2),
                tile: TileKey { x, y },
                version: 1,
                cells: vec![-100; TILE_CELLS].into_boxed_slice(),
            },
            v1::Header::default(),
            0.05,
        );
        a.handle(Input::Tile(far));
    }
    assert_eq!(counters.get("rejected.TileDelta.out_of_range"), 2);
    assert_eq!(a.agent().map().occupancy().digest(), before);
    // One inside is taken.
    let near = wire::tile_to_wire(
        &TileDelta {
            robot: RobotId(2),
            tile: TileKey { x: 313, y: 0 },
            version: 1,
            cells: vec![-100; TILE_CELLS].into_boxed_slice(),
        },
        v1::Header::default(),
        0.05,
    );
    a.handle(Input::Tile(near));
    assert_eq!(a.stats().tiles_merged, 1);
}

fn tiles_of(out: Option<(f64, Vec<Output>)>) -> Vec<v1::TileDelta> {
    out.map(|(_, o)| o)
        .unwrap_or_default()
        .into_iter()
        .filter_map(|o| match o {
            Output::Tile(t) => Some(t),
            _ => None,
        })
        .collect()
}

/// Every tile of `robot`'s layer that `n` holds, with its version and cells.
fn layer(n: &Node, robot: u32) -> Vec<TileDelta> {
    let occ = n.agent().map().occupancy();
    occ.digest()
        .into_iter()
        .filter(|e| e.robot.0 == robot)
        .filter_map(|e| occ.tile_delta(e.robot, e.tile))
        .collect()
}

/// The cells only (versions differ between a restarted process and one that never died).
fn cells(layer: &[TileDelta]) -> Vec<(TileKey, Box<[i16]>)> {
    layer.iter().map(|d| (d.tile, d.cells.clone())).collect()
}

/// The scans of the robot's first life, then of its second one, both starting at `t0`.
const FIRST_LIFE: [([f64; 3], f32); 3] = [
    ([1.0, 1.0, 0.0], 3.0),
    ([1.0, 1.0, 0.0], 3.0),
    ([1.5, 1.2, 0.3], 2.5),
];
const SECOND_LIFE: [([f64; 3], f32); 3] = [
    ([2.0, 1.0, 0.5], 2.0),
    ([2.0, 1.0, 0.5], 2.0),
    ([2.5, 1.5, 1.2], 4.0),
];

#[test]
fn a_restarted_agent_recovers_its_layer_from_a_peer_and_its_new_tiles_are_accepted() {
    let (mut a, _) = node(0);
    let (mut b, _) = node(1);
    // The reference: the same robot, never restarted, making the same observations.
    let (mut never_died, _) = node(0);
    let mut t = 0.0;
    // First life: a shares its layer with b.
    for (pose, range) in FIRST_LIFE {
        for tile in tiles_of(feed_at(&mut a, t, pose, range)) {
            b.handle(Input::Tile(tile));
        }
        feed_at(&mut never_died, t, pose, range);
        t += 1.0;
    }
    let before_death = layer(&a, 0);
    assert!(!before_death.is_empty());
    assert_eq!(layer(&b, 0), before_death, "b holds a's layer");

    // a dies; a new process with the same id starts with an empty layer and maps on, before
    // it has heard any peer. Its small versions are stale to b where b holds the earlier
    // tiles, so b keeps them.
    let (mut a, _) = node(0);
    let mut early = Vec::new();
    let (pose, range) = SECOND_LIFE[0];
    early.extend(tiles_of(feed_at(&mut a, t, pose, range)));
    feed_at(&mut never_died, t, pose, range);
    t += 1.0;
    assert!(!early.is_empty());
    let overlapping: Vec<TileKey> = early
        .iter()
        .map(|d| TileKey {
            x: d.tile_x,
            y: d.tile_y,
        })
        .filter(|k| before_death.iter().any(|d| d.tile == *k))
        .collect();
    assert!(
        !overlapping.is_empty(),
        "the second life sees the first's tiles"
    );
    for tile in early {
        b.handle(Input::Tile(tile));
    }
    for d in &before_death {
        if overlapping.contains(&d.tile) {
            let held = b.agent().map().occupancy().tile_delta(RobotId(0), d.tile);
            assert_eq!(held.as_ref(), Some(d), "b kept the earlier copy");
        }
    }

    // b's digest lists a's earlier tiles at versions a did not make: a pulls them...
    let Some(Output::Pull { holder, request }) = a.handle(Input::Digest(b.digest())) else {
        panic!("the restarted agent does not pull its earlier layer");
    };
    assert_eq!(holder, 1);
    assert!(request.wanted.iter().all(|w| w.layer == 0));
    let wanted: BTreeSet<TileKey> = request
        .wanted
        .iter()
        .map(|w| TileKey {
            x: w.tile_x,
            y: w.tile_y,
        })
        .collect();
    let earlier: BTreeSet<TileKey> = before_death.iter().map(|d| d.tile).collect();
    assert_eq!(
        wanted, earlier,
        "every tile of the first life, nothing else"
    );
    // ... and merges them, keeping what it observed since.
    for tile in b.answer(&request) {
        a.handle(Input::Tile(tile));
    }
    assert_eq!(a.stats().tiles_recovered, earlier.len() as u64);
    assert!(
        a.handle(Input::Digest(b.digest())).is_none(),
        "nothing left to pull"
    );
    // Nothing lost, nothing counted twice: exactly the layer of a robot that never died.
    assert_eq!(cells(&layer(&a, 0)), cells(&layer(&never_died, 0)));
    // Duplicates of the copies change nothing.
    for tile in b.answer(&request) {
        a.handle(Input::Tile(tile));
    }
    assert_eq!(a.stats().tiles_recovered, earlier.len() as u64);

    // a maps on and publishes: b accepts its tiles (above every version b has seen).
    let max_before = before_death.iter().map(|d| d.version).max().unwrap();
    let mut sent = 0;
    for (pose, range) in SECOND_LIFE[1..].iter().copied().chain([SECOND_LIFE[2]; 4]) {
        for tile in tiles_of(feed_at(&mut a, t, pose, range)) {
            sent += 1;
            let key = TileKey {
                x: tile.tile_x,
                y: tile.tile_y,
            };
            if earlier.contains(&key) {
                assert!(tile.version > max_before, "{key:?} at {}", tile.version);
            }
            b.handle(Input::Tile(tile));
        }
        feed_at(&mut never_died, t, pose, range);
        t += 1.0;
    }
    assert!(sent > 0);
    let now = layer(&a, 0);
    assert_eq!(
        layer(&b, 0),
        now,
        "b holds a's whole layer, versions and cells"
    );
    assert_eq!(cells(&now), cells(&layer(&never_died, 0)));
    assert_eq!(
        b.agent().map().export_all(),
        a.agent().map().export_all(),
        "b's map equals a's"
    );
    // a's digest advertises what b holds: neither pulls from the other.
    let digest = a.digest();
    assert_eq!(
        digest.tiles.len(),
        now.len(),
        "every own tile is advertised"
    );
    assert!(b.handle(Input::Digest(digest)).is_none());
    assert!(a.handle(Input::Digest(b.digest())).is_none());
}

#[test]
fn a_restarted_agent_that_saw_nothing_yet_adopts_its_earlier_tiles_as_they_are() {
    let (mut a, _) = node(0);
    let (mut b, _) = node(1);
    for k in 0..5 {
        for tile in tiles_of(feed(&mut a, k as f64 * 0.1)) {
            b.handle(Input::Tile(tile));
        }
    }
    // What b holds of a's layer (a's newest versions may not all have been sent).
    let earlier = layer(&b, 0);
    assert!(!earlier.is_empty());
    let (mut a, _) = node(0);
    let Some(Output::Pull { request, .. }) = a.handle(Input::Digest(b.digest())) else {
        panic!("no pull");
    };
    for tile in b.answer(&request) {
        a.handle(Input::Tile(tile));
    }
    // Same tiles, same versions: nothing to send, and the digest says so.
    assert!(layer(&a, 0) == earlier, "a holds exactly b's copy");
    assert_eq!(a.digest().tiles, b.digest().tiles);
    let own_tiles = |d: &v1::MapDigest| d.tiles.iter().filter(|t| t.layer == 0).count();
    assert_eq!(own_tiles(&a.digest()), earlier.len());
    // A relay of the own layer back to its owner is ignored.
    for tile in b.answer(&request) {
        a.handle(Input::Tile(tile));
    }
    assert_eq!(a.stats().tiles_recovered, earlier.len() as u64);
}
