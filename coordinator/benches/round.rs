//! One coordination round over zenoh on loopback: from the last bid received to the assignment
//! received by every agent.
//!
//! Two sessions in this process, as two hosts would be: the coordinator's (an embedded router)
//! and the fleet's (a client holding one bid publisher per robot and one assignment subscriber
//! per robot). Each round, every robot publishes a `BidReport` with its own targets (100 robots ×
//! 50 targets = 5000 merged targets by default; the other robots' costs are estimated, as in
//! the daemon). The coordinator side decodes and validates each bid in the subscriber callback
//! and takes it into the round as it arrives, as the daemon does; a bid counts as received when
//! its decode ends. The round runs as soon as the last bid of the round is in, and the
//! assignment is published. The clock stops when the last of the robots' subscribers has the
//! round's bytes, plus one robot's decode and validation of them, timed apart: the 100
//! subscribers share this one session's callback thread, where 100 robots would each decode
//! their own copy at the same time. Printed: p50, p99 and max, and where the time goes.
//!
//! `cargo bench -p cairn-coordinator --bench round` (100 × 5000, 40 rounds);
//! `-- ROBOTS TARGETS_PER_ROBOT ROUNDS` to change it. Under `cargo test --benches` it runs one
//! small round as a smoke test.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use cairn_coordinator::logic::{Coordinator, CoordinatorConfig};
use cairn_core::fleet::RobotId;
use cairn_proto::keys::{self, Fleet, RobotTopic};
use cairn_proto::v1::{self, SenderKind};
use cairn_transport::{Counters, Link, ZenohSettings, wire};
use tokio::sync::mpsc;

fn pct(sorted: &[f64], p: f64) -> f64 {
    let i = ((sorted.len() as f64 - 1.0) * p).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

fn bid(robot: u32, per: u32, round: u64, stamp: f64, seed: u64) -> v1::BidReport {
    // Robots on a 10 x 10 lattice, 20 m apart; each reports its own cluster of targets.
    let (rx, ry) = (f64::from(robot % 10) * 20.0, f64::from(robot / 10) * 20.0);
    let mut s = seed ^ (u64::from(robot) << 32) ^ round;
    let mut next = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let targets = (0..per)
        .map(|k| {
            let (x, y) = (rx + 15.0 * next() - 7.5, ry + 15.0 * next() - 7.5);
            let cost = (x - rx).hypot(y - ry) * 1.2;
            let ig = 5.0 + 50.0 * next();
            v1::BidTarget {
                id: k,
                centroid: Some(v1::Point2D { x, y }),
                viewpoint: Some(v1::Point2D { x: x - 0.3, y }),
                size: 10,
                information_gain: ig,
                path_cost: cost,
                utility: ig - 5.0 * cost,
            }
        })
        .collect();
    v1::BidReport {
        header: Some(v1::Header::new(SenderKind::Robot, robot, round, stamp)),
        objective: cairn_core::fleet::Objective::default().fingerprint(),
        robot,
        epoch: 0,
        round: 0,
        map_stamp: stamp,
        position: Some(v1::Point2D { x: rx, y: ry }),
        targets,
    }
}

#[tokio::main(flavor = "multi_thread", worker_threads = 2)]
async fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let bench_mode = std::env::args().any(|a| a == "--bench");
    let num = |i: usize, d: usize| args.get(i).and_then(|s| s.parse().ok()).unwrap_or(d);
    let (robots, per, rounds) = if bench_mode {
        (num(0, 100), num(1, 50), num(2, 40))
    } else {
        (4, 5, 2)
    };

    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let ep = format!("tcp/127.0.0.1:{port}");
    let fleet = Fleet::new("bench").unwrap();
    let coord_session = cairn_transport::open(&ZenohSettings {
        wait_for_router: false,
        ..ZenohSettings::router(ep.clone())
    })
    .await
    .unwrap();
    let coord_link = Link::new(
        coord_session,
        Counters::default(),
        SenderKind::Coordinator,
        0,
        1,
    );
    let fleet_session = cairn_transport::open(&ZenohSettings::client(ep))
        .await
        .unwrap();
    let fleet_link = Link::new(fleet_session, Counters::default(), SenderKind::Tool, 0, 1);

    // Coordinator side: each bid decoded and validated in the subscriber's callback, as the
    // daemon's transport does (`Link::subscribe`), then handed to the loop; "received" is when
    // its decode ends.
    let (bid_tx, mut bid_rx) = mpsc::unbounded_channel::<(v1::BidReport, Instant)>();
    let _bids = coord_link
        .session()
        .declare_subscriber(keys::all_robots(&fleet, RobotTopic::Bid))
        .callback(move |s| {
            let key = s.key_expr().as_str().to_owned();
            let b = cairn_proto::decode_at::<v1::BidReport>(&key, &s.payload().to_bytes())
                .expect("the bench's bids are valid")
                .into_inner();
            let _ = bid_tx.send((b, Instant::now()));
        })
        .await
        .unwrap();
    // Fleet side: one subscriber per robot; the last one to hear a round stops the clock. All
    // of them run in this one session's callback thread, one after another, where 100 robots
    // would each decode their own copy at the same time: so a subscriber only checks that the
    // bytes are the round's, and one agent's decode of them is timed on its own and added.
    let heard = Arc::new(AtomicUsize::new(0));
    let expected: Arc<std::sync::Mutex<Vec<u8>>> = Arc::default();
    let (done_tx, mut done_rx) = mpsc::unbounded_channel::<Instant>();
    let mut subs = Vec::new();
    for _ in 0..robots {
        let heard = heard.clone();
        let expected = expected.clone();
        let done_tx = done_tx.clone();
        let key = keys::assignment(&fleet);
        subs.push(
            fleet_link
                .session()
                .declare_subscriber(&key)
                .callback(move |s| {
                    let counts = *s.payload().to_bytes() == **expected.lock().unwrap();
                    if counts && heard.fetch_add(1, Ordering::SeqCst) + 1 == robots {
                        let _ = done_tx.send(Instant::now());
                    }
                })
                .await
                .unwrap(),
        );
    }
    // Wait until routing is in place both ways (declarations propagate asynchronously): probe
    // until a bid reaches the coordinator side and an assignment reaches every subscriber.
    let probe_bid = bid(0, 1, 0, 0.0, 1);
    let probe_key = keys::robot(&fleet, 0, RobotTopic::Bid);
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        fleet_link.put(&probe_key, &probe_bid).await.unwrap();
        if tokio::time::timeout(Duration::from_millis(100), bid_rx.recv())
            .await
            .is_ok()
        {
            break;
        }
        assert!(
            Instant::now() < deadline,
            "bids never reached the coordinator session"
        );
    }
    let probe = wire::assignment_to_wire(
        &cairn_core::fleet::Assignment {
            round: 1,
            epoch: 1,
            entries: Vec::new(),
            unassigned: Vec::new(),
        },
        v1::Header::new(SenderKind::Coordinator, 0, 1, 0.0),
        0,
        &[],
    );
    *expected.lock().unwrap() = cairn_proto::encode_checked(&probe).unwrap();
    loop {
        heard.store(0, Ordering::SeqCst);
        coord_link
            .put(&keys::assignment(&fleet), &probe)
            .await
            .unwrap();
        if tokio::time::timeout(Duration::from_millis(100), done_rx.recv())
            .await
            .is_ok()
        {
            break;
        }
        assert!(
            Instant::now() < deadline,
            "assignments never reached every subscriber"
        );
    }
    while done_rx.try_recv().is_ok() {}

    let cfg = CoordinatorConfig {
        max_targets: robots * per,
        round_period: 1.0,
        bid_staleness: 1e9,
        ..CoordinatorConfig::default()
    };
    let mut coord = Coordinator::new(1, cfg).unwrap();
    for r in 0..robots {
        coord.on_robot_up(0.0, RobotId(r as u32));
    }
    let bid_keys: Vec<String> = (0..robots)
        .map(|r| keys::robot(&fleet, r as u32, RobotTopic::Bid))
        .collect();
    let akey = keys::assignment(&fleet);
    let (mut total, mut decode, mut logic, mut after) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut matrix = (0, 0);
    let fleet_link = Arc::new(fleet_link);
    for round in 1..=rounds as u64 {
        let now = round as f64 * 10.0;
        heard.store(0, Ordering::SeqCst);
        // The robots publish from their own task while the coordinator loop takes bids as
        // they arrive, as the daemon's loop does.
        let publisher = {
            let (fleet_link, bid_keys) = (fleet_link.clone(), bid_keys.clone());
            tokio::spawn(async move {
                for (r, key) in bid_keys.iter().enumerate() {
                    let b = bid(r as u32, per as u32, round, now, 7);
                    // One session stands in for 100 robots here, so its 100 bids leave in one
                    // burst; with the key's `Drop` congestion control zenoh may drop part of
                    // such a burst (100 real robots publish from 100 sessions). Block instead,
                    // so no bid is lost.
                    fleet_link
                        .session()
                        .put(key, cairn_proto::encode_checked(&b).unwrap())
                        .congestion_control(zenoh::qos::CongestionControl::Block)
                        .await
                        .unwrap();
                }
            })
        };
        let mut got = 0;
        let mut last_bid = Instant::now();
        let mut tail = Duration::ZERO;
        while got < robots {
            let (b, at) = tokio::time::timeout(Duration::from_secs(10), bid_rx.recv())
                .await
                .expect("bids stopped arriving")
                .unwrap();
            if b.header.as_ref().is_some_and(|h| h.seq == 0) {
                continue; // a late probe, not this round's bid
            }
            coord.on_bid(now, wire::bid_from_wire(&b));
            got += 1;
            last_bid = at;
            tail = at.elapsed();
        }
        publisher.await.unwrap();
        let t0 = Instant::now();
        let a = coord.tick(now).expect("a round is due");
        logic.push(t0.elapsed().as_secs_f64() * 1e3);
        matrix = (robots, a.entries.len());
        let msg = wire::assignment_to_wire(
            &a,
            v1::Header::new(SenderKind::Coordinator, 0, round, now),
            0,
            &[],
        );
        let bytes = cairn_proto::encode_checked(&msg).unwrap();
        *expected.lock().unwrap() = bytes.clone();
        coord_link.put(&akey, &msg).await.unwrap();
        let done = tokio::time::timeout(Duration::from_secs(10), done_rx.recv())
            .await
            .expect("the assignment did not reach every robot")
            .unwrap();
        // One agent's decode and validation of what it received, timed apart (every robot
        // does its own at the same time).
        let t1 = Instant::now();
        let got = cairn_proto::decode_at::<v1::Assignment>(&akey, &bytes).unwrap();
        let dec = t1.elapsed();
        assert_eq!(got.entries.len(), a.entries.len());
        let total_ms = (done.duration_since(last_bid) + dec).as_secs_f64() * 1e3;
        total.push(total_ms);
        decode.push(dec.as_secs_f64() * 1e3);
        after.push(tail.as_secs_f64() * 1e3);
    }
    let sorted = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v.clone()
    };
    let (t, l) = (sorted(&mut total), sorted(&mut logic));
    let (d, w) = (sorted(&mut decode), sorted(&mut after));
    println!(
        "coordination round over zenoh, {robots} robots x {} targets ({per} reported per robot), {rounds} rounds",
        robots * per
    );
    println!("| stage | p50 ms | p99 ms | max ms |");
    println!("|---|---|---|---|");
    let row = |name: &str, v: &[f64]| {
        println!(
            "| {name} | {:.2} | {:.2} | {:.2} |",
            pct(v, 0.5),
            pct(v, 0.99),
            v[v.len() - 1]
        );
    };
    row(
        "last bid received -> assignment received by every robot",
        &t,
    );
    row(
        "of which: taking in the bids still queued at the last one",
        &w,
    );
    row("of which: round (merge, cost matrix, exact assignment)", &l);
    row(
        "of which: one robot decoding + validating the assignment",
        &d,
    );
    println!(
        "assigned {} of {} robots in the last round",
        matrix.1, matrix.0
    );
    drop(subs);
}
