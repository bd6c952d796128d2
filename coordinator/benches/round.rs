//! One coordination round over zenoh on loopback: from the last bid received to the assignment
//! received by every agent.
//!
//! Two sessions in this process, as two hosts would be: the coordinator's (an embedded router)
//! and the fleet's (a client holding one bid publisher per robot and one assignment subscriber
//! per robot). Each round, every robot publishes a `BidReport` with its own targets (100 robots ×
//! 50 targets = 5000 merged targets by default; the other robots' costs are estimated, as in
//! the daemon), the coordinator side decodes and validates each bid as the daemon does, runs the
//! round as soon as the last bid of the round is in, and publishes the assignment; the clock
//! stops when the last of the robots' subscribers has received it. Printed: p50, p99 and max,
//! and where the time goes (decode, logic, transfer).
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

    // Coordinator side: raw bytes to a channel, decoded on the loop as the daemon does.
    let (bid_tx, mut bid_rx) = mpsc::unbounded_channel::<(String, Vec<u8>, Instant)>();
    let _bids = coord_link
        .session()
        .declare_subscriber(keys::all_robots(&fleet, RobotTopic::Bid))
        .callback(move |s| {
            let _ = bid_tx.send((
                s.key_expr().as_str().to_owned(),
                s.payload().to_bytes().into_owned(),
                Instant::now(),
            ));
        })
        .await
        .unwrap();
    // Fleet side: one subscriber per robot; the last one to hear a round stops the clock.
    let heard = Arc::new(AtomicUsize::new(0));
    let (done_tx, mut done_rx) = mpsc::unbounded_channel::<Instant>();
    let mut subs = Vec::new();
    let probing = Arc::new(std::sync::atomic::AtomicBool::new(true));
    for _ in 0..robots {
        let heard = heard.clone();
        let probing = probing.clone();
        let done_tx = done_tx.clone();
        let key = keys::assignment(&fleet);
        subs.push(
            fleet_link
                .session()
                .declare_subscriber(&key)
                .callback(move |s| {
                    let k = s.key_expr().as_str().to_owned();
                    // Probes (no entries) count only while probing, rounds only after.
                    let counts =
                        cairn_proto::decode_at::<v1::Assignment>(&k, &s.payload().to_bytes())
                            .is_ok_and(|a| a.entries.is_empty() == probing.load(Ordering::SeqCst));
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
    probing.store(false, Ordering::SeqCst);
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
    let (mut total, mut decode, mut logic) = (Vec::new(), Vec::new(), Vec::new());
    let mut matrix = (0, 0);
    for round in 1..=rounds as u64 {
        let now = round as f64 * 10.0;
        heard.store(0, Ordering::SeqCst);
        for (r, key) in bid_keys.iter().enumerate() {
            let b = bid(r as u32, per as u32, round, now, 7);
            // One session stands in for 100 robots here, so its 100 bids leave in one burst;
            // with the key's `Drop` congestion control zenoh may drop part of such a burst
            // (100 real robots publish from 100 sessions). Block instead, so no bid is lost.
            fleet_link
                .session()
                .put(key, cairn_proto::encode_checked(&b).unwrap())
                .congestion_control(zenoh::qos::CongestionControl::Block)
                .await
                .unwrap();
        }
        // Coordinator loop: take the round's bids as they arrive.
        let mut got = 0;
        let mut last_bid = Instant::now();
        let mut dec = Duration::ZERO;
        while got < robots {
            let (key, bytes, at) = tokio::time::timeout(Duration::from_secs(10), bid_rx.recv())
                .await
                .expect("bids stopped arriving")
                .unwrap();
            let t0 = Instant::now();
            let b = cairn_proto::decode_at::<v1::BidReport>(&key, &bytes).unwrap();
            if b.header.as_ref().is_some_and(|h| h.seq == 0) {
                continue; // a late probe, not this round's bid
            }
            coord.on_bid(now, wire::bid_from_wire(&b));
            dec += t0.elapsed();
            got += 1;
            last_bid = at;
        }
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
        coord_link.put(&akey, &msg).await.unwrap();
        let done = tokio::time::timeout(Duration::from_secs(10), done_rx.recv())
            .await
            .expect("the assignment did not reach every robot")
            .unwrap();
        total.push(done.duration_since(last_bid).as_secs_f64() * 1e3);
        decode.push(dec.as_secs_f64() * 1e3);
    }
    let sorted = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v.clone()
    };
    let (t, d, l) = (sorted(&mut total), sorted(&mut decode), sorted(&mut logic));
    println!(
        "coordination round over zenoh, {robots} robots x {} targets ({per} reported per robot), {rounds} rounds",
        robots * per
    );
    println!("| stage | p50 ms | p99 ms | max ms |");
    println!("|---|---|---|---|");
    println!(
        "| last bid received -> assignment received by every robot | {:.2} | {:.2} | {:.2} |",
        pct(&t, 0.5),
        pct(&t, 0.99),
        t[t.len() - 1]
    );
    println!(
        "| of which: round (merge, cost matrix, exact assignment) | {:.2} | {:.2} | {:.2} |",
        pct(&l, 0.5),
        pct(&l, 0.99),
        l[l.len() - 1]
    );
    println!(
        "| (before it: decoding + validating all bids of the round) | {:.2} | {:.2} | {:.2} |",
        pct(&d, 0.5),
        pct(&d, 0.99),
        d[d.len() - 1]
    );
    println!(
        "assigned {} of {} robots in the last round",
        matrix.1, matrix.0
    );
    drop(subs);
}
