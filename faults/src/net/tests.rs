//! Unit tests of the simulated network.

use super::*;

const C: Endpoint = Endpoint::Coordinator;
const R0: Endpoint = Endpoint::Robot(0);
const R1: Endpoint = Endpoint::Robot(1);
const R2: Endpoint = Endpoint::Robot(2);

fn net(config: NetConfig, seed: u64) -> Network<u32> {
    match Network::new(3, config, seed, |_: &u32| 100) {
        Ok(n) => n,
        Err(e) => panic!("{e}"),
    }
}

fn ok<T>(r: Result<T, NetError>) -> T {
    match r {
        Ok(v) => v,
        Err(e) => panic!("{e}"),
    }
}

fn with_default(link: LinkConfig) -> NetConfig {
    NetConfig {
        default: link,
        ..NetConfig::default()
    }
}

#[test]
fn default_is_lossless_zero_delay_and_fifo() {
    let mut n = net(NetConfig::default(), 1);
    for i in 0..100 {
        ok(n.send(1.0, R0, C, i));
    }
    let d = ok(n.deliver(1.0));
    assert_eq!(
        d.iter().map(|m| m.msg).collect::<Vec<_>>(),
        (0..100).collect::<Vec<_>>()
    );
    assert!(
        d.iter()
            .all(|m| m.to == C && m.from == R0 && m.arrived_at == 1.0)
    );
    assert_eq!(ok(n.counters(R0, C)).delivered, 100);
}

#[test]
fn broadcast_reaches_everyone_else_once() {
    let mut n = net(NetConfig::default(), 1);
    ok(n.send(0.0, R1, Destination::Broadcast, 7));
    let d = ok(n.deliver(0.0));
    assert_eq!(d.iter().map(|m| m.to).collect::<Vec<_>>(), vec![R0, R2, C]);
}

#[test]
fn loss_rate_matches_the_probability() {
    let mut n = net(
        with_default(LinkConfig {
            loss: 0.25,
            ..LinkConfig::default()
        }),
        2,
    );
    for i in 0..20_000 {
        ok(n.send(0.0, R0, R1, i));
    }
    let got = ok(n.deliver(0.0)).len() as f64;
    let rate = 1.0 - got / 20_000.0;
    // Binomial sd is 0.003; 0.015 is five of them.
    assert!((rate - 0.25).abs() < 0.015, "loss {rate}");
    let c = ok(n.counters(R0, R1));
    assert_eq!(c.sent, 20_000);
    assert_eq!(c.dropped_loss + c.delivered, 20_000);
}

#[test]
fn delay_and_uniform_jitter_stay_in_bounds_and_reorder() {
    let link = LinkConfig {
        delay: 0.1,
        jitter: Jitter::Uniform { max: 0.05 },
        ..LinkConfig::default()
    };
    let mut n = net(with_default(link), 3);
    for i in 0..1000 {
        ok(n.send(f64::from(i) * 0.001, R0, C, i));
    }
    let d = ok(n.deliver(10.0));
    assert_eq!(d.len(), 1000);
    let mut reordered = 0;
    for w in d.windows(2) {
        assert!(w[0].arrived_at <= w[1].arrived_at);
        if w[1].msg < w[0].msg {
            reordered += 1;
        }
    }
    for m in &d {
        let lat = m.arrived_at - m.sent_at;
        assert!((0.1 - 1e-12..0.15 + 1e-12).contains(&lat), "latency {lat}");
    }
    assert!(
        reordered > 0,
        "jitter larger than the send interval must reorder"
    );
}

#[test]
fn gaussian_jitter_never_arrives_before_sending() {
    let link = LinkConfig {
        delay: 0.01,
        jitter: Jitter::Gaussian { sigma: 0.05 },
        ..LinkConfig::default()
    };
    let mut n = net(with_default(link), 4);
    for i in 0..500 {
        ok(n.send(1.0, R2, R0, i));
    }
    let d = ok(n.deliver(5.0));
    assert_eq!(d.len(), 500);
    assert!(d.iter().all(|m| m.arrived_at >= m.sent_at));
    let mean = d.iter().map(|m| m.arrived_at - m.sent_at).sum::<f64>() / 500.0;
    // Clamping at zero lifts the mean above the fixed delay.
    assert!(mean > 0.01 && mean < 0.05, "mean latency {mean}");
}

#[test]
fn fixed_delay_without_jitter_is_fifo() {
    let mut n = net(
        with_default(LinkConfig {
            delay: 0.2,
            loss: 0.1,
            ..LinkConfig::default()
        }),
        5,
    );
    for i in 0..300 {
        ok(n.send(f64::from(i) * 0.01, R1, R0, i));
    }
    let d = ok(n.deliver(100.0));
    assert!(d.windows(2).all(|w| w[0].msg < w[1].msg));
    assert!(
        d.iter()
            .all(|m| (m.arrived_at - m.sent_at - 0.2).abs() < 1e-12)
    );
}

#[test]
fn explicit_reordering_holds_messages_back() {
    let link = LinkConfig {
        reorder: 0.2,
        reorder_delay: 0.5,
        ..LinkConfig::default()
    };
    let mut n = net(with_default(link), 6);
    for i in 0..1000 {
        ok(n.send(f64::from(i) * 0.01, R0, R1, i));
    }
    let d = ok(n.deliver(100.0));
    let held = d.iter().filter(|m| m.arrived_at - m.sent_at > 0.4).count() as f64 / 1000.0;
    assert!((held - 0.2).abs() < 0.04, "held back {held}");
    assert!(d.windows(2).any(|w| w[1].msg < w[0].msg));
}

#[test]
fn duplication_delivers_extra_copies() {
    let mut n = net(
        with_default(LinkConfig {
            duplicate: 0.1,
            ..LinkConfig::default()
        }),
        7,
    );
    for i in 0..5000 {
        ok(n.send(0.0, C, R2, i));
    }
    let d = ok(n.deliver(0.0));
    let c = ok(n.counters(C, R2));
    assert_eq!(d.len() as u64, 5000 + c.duplicated);
    assert_eq!(c.delivered, d.len() as u64);
    let rate = c.duplicated as f64 / 5000.0;
    assert!((rate - 0.1).abs() < 0.015, "duplication {rate}");
}

#[test]
fn partitions_block_exactly_within_the_window() {
    let config = NetConfig {
        partitions: vec![Partition {
            start: 2.0,
            end: 4.0,
            groups: vec![vec![R0, R1]],
        }],
        ..NetConfig::default()
    };
    let mut n = net(config, 8);
    let times = [1.9, 1.999_999, 2.0, 3.0, 3.999_999, 4.0, 5.0];
    for (i, t) in times.iter().enumerate() {
        // Across the cut (robot0 → robot2), and inside one group (robot0 → robot1).
        ok(n.send(*t, R0, R2, i as u32));
        ok(n.send(*t, R0, R1, 100 + i as u32));
        let got: Vec<u32> = ok(n.deliver(*t)).iter().map(|m| m.msg).collect();
        let inside = (2.0..4.0).contains(t);
        if inside {
            assert_eq!(got, vec![100 + i as u32], "at {t}");
        } else {
            assert_eq!(got, vec![i as u32, 100 + i as u32], "at {t}");
        }
    }
    assert_eq!(ok(n.counters(R0, R2)).dropped_partition, 3);
    // The unlisted coordinator is in the "rest" group with robot 2.
    let c = NetConfig {
        partitions: vec![Partition {
            start: 0.0,
            end: 1.0,
            groups: vec![vec![R0]],
        }],
        ..NetConfig::default()
    };
    let mut n = net(c, 8);
    ok(n.send(0.5, R2, C, 1));
    ok(n.send(0.5, R0, C, 2));
    assert_eq!(
        ok(n.deliver(0.5)).iter().map(|m| m.msg).collect::<Vec<_>>(),
        vec![1]
    );
}

#[test]
fn a_partition_starting_in_flight_drops_on_arrival() {
    let config = NetConfig {
        default: LinkConfig {
            delay: 1.0,
            ..LinkConfig::default()
        },
        partitions: vec![Partition {
            start: 0.5,
            end: 2.0,
            groups: vec![vec![C]],
        }],
        ..NetConfig::default()
    };
    let mut n = net(config, 9);
    ok(n.send(0.0, R0, C, 1));
    assert!(ok(n.deliver(3.0)).is_empty());
    assert_eq!(ok(n.counters(R0, C)).dropped_partition, 1);
}

#[test]
fn bandwidth_serialises_and_tail_drops() {
    // 1000 B/s and 100-byte messages: one message per 0.1 s; the queue holds 300 bytes.
    let link = LinkConfig {
        bandwidth: Some(1000.0),
        queue_bytes: 300,
        ..LinkConfig::default()
    };
    let mut n = net(with_default(link), 10);
    for i in 0..10 {
        ok(n.send(0.0, R0, C, i));
    }
    let c = ok(n.counters(R0, C));
    assert_eq!(c.dropped_queue, 7);
    let d = ok(n.deliver(1.0));
    let arrivals: Vec<f64> = d.iter().map(|m| m.arrived_at).collect();
    assert_eq!(d.iter().map(|m| m.msg).collect::<Vec<_>>(), vec![0, 1, 2]);
    for (k, a) in arrivals.iter().enumerate() {
        assert!((a - 0.1 * (k + 1) as f64).abs() < 1e-12);
    }
    // After the queue drains it accepts again.
    ok(n.send(1.0, R0, C, 99));
    assert_eq!(ok(n.deliver(1.1)).len(), 1);
}

#[test]
fn overrides_apply_per_link_in_order() {
    let config = NetConfig {
        default: LinkConfig {
            delay: 0.1,
            ..LinkConfig::default()
        },
        links: vec![
            LinkOverride {
                to: Some(C),
                loss: Some(1.0),
                ..LinkOverride::default()
            },
            LinkOverride {
                from: Some(R1),
                to: Some(C),
                loss: Some(0.0),
                ..LinkOverride::default()
            },
        ],
        ..NetConfig::default()
    };
    assert_eq!(config.link(R0, C).loss, 1.0);
    assert_eq!(config.link(R1, C).loss, 0.0);
    assert_eq!(config.link(R1, C).delay, 0.1);
    assert_eq!(config.link(C, R0).loss, 0.0);
}

fn trace(seed: u64) -> Vec<(u32, u64)> {
    let link = LinkConfig {
        loss: 0.2,
        delay: 0.05,
        jitter: Jitter::Gaussian { sigma: 0.02 },
        duplicate: 0.1,
        reorder: 0.1,
        ..LinkConfig::default()
    };
    let mut n = net(with_default(link), seed);
    let mut out = Vec::new();
    for k in 0..200u32 {
        let t = f64::from(k) * 0.01;
        ok(n.send(t, Endpoint::Robot(k % 3), Destination::Broadcast, k));
        for m in ok(n.deliver(t)) {
            out.push((m.msg, m.arrived_at.to_bits()));
        }
    }
    out
}

#[test]
fn same_seed_same_trace() {
    assert_eq!(trace(3), trace(3));
    assert_ne!(trace(3), trace(4));
}

#[test]
fn bad_input_is_an_error() {
    let mut n = net(NetConfig::default(), 1);
    assert!(matches!(
        n.send(0.0, Endpoint::Robot(7), C, 1),
        Err(NetError::UnknownEndpoint(_))
    ));
    assert!(matches!(
        n.send(f64::NAN, R0, C, 1),
        Err(NetError::BadTime { .. })
    ));
    ok(n.send(2.0, R0, C, 1));
    assert!(matches!(n.deliver(1.0), Err(NetError::BadTime { .. })));
    let bad = with_default(LinkConfig {
        loss: 2.0,
        ..LinkConfig::default()
    });
    assert!(matches!(
        Network::new(3, bad, 0, |_: &u32| 1),
        Err(NetError::InvalidConfig(_))
    ));
    let unknown = NetConfig {
        partitions: vec![Partition {
            start: 0.0,
            end: 1.0,
            groups: vec![vec![Endpoint::Robot(3)]],
        }],
        ..NetConfig::default()
    };
    assert!(matches!(
        Network::new(3, unknown, 0, |_: &u32| 1),
        Err(NetError::UnknownEndpoint(_))
    ));
}

#[test]
fn config_parses_from_toml() {
    let text = r#"
        [default]
        loss = 0.05
        delay = 0.02
        jitter = { kind = "uniform", max = 0.01 }

        [[links]]
        from = "robot1"
        to = "coordinator"
        bandwidth = 2000.0

        [[partitions]]
        start = 10.0
        end = 20.0
        groups = [["robot0", "robot1"], ["coordinator"]]
    "#;
    let c: NetConfig = match toml::from_str(text) {
        Ok(c) => c,
        Err(e) => panic!("{e}"),
    };
    assert_eq!(c.default.jitter, Jitter::Uniform { max: 0.01 });
    assert_eq!(c.link(R1, C).bandwidth, Some(2000.0));
    assert_eq!(c.link(R1, C).loss, 0.05);
    assert_eq!(c.partitions[0].groups[1], vec![C]);
    assert!(c.validate(2).is_ok());
    assert!(toml::from_str::<NetConfig>("[default]\nlos = 0.1").is_err());
    assert!(toml::from_str::<NetConfig>("[[links]]\nfrom = \"robotx\"").is_err());
}

#[test]
fn set_config_changes_links_and_keeps_counters() {
    let mut n = net(NetConfig::default(), 12);
    ok(n.send(0.0, R0, C, 1));
    ok(n.set_config(with_default(LinkConfig {
        loss: 1.0,
        ..LinkConfig::default()
    })));
    ok(n.send(0.0, R0, C, 2));
    assert_eq!(
        ok(n.deliver(0.0)).iter().map(|m| m.msg).collect::<Vec<_>>(),
        vec![1]
    );
    let c = ok(n.counters(R0, C));
    assert_eq!((c.sent, c.delivered, c.dropped_loss), (2, 1, 1));
    assert_eq!(n.totals().sent, 2);
    assert_eq!(n.in_flight(), 0);
}

#[test]
fn radio_range_and_walls_cut_links() {
    let cfg = NetConfig {
        radio: Some(Radio {
            range: 10.0,
            walls: true,
            base: Some([0.0, 0.0]),
        }),
        ..NetConfig::default()
    };
    let mut n = net(cfg, 1);
    // A wall along x = 5 between y = 2 and y = 4.
    n.set_line_of_sight(Box::new(|a: [f64; 2], b: [f64; 2]| {
        let crosses = (a[0] - 5.0) * (b[0] - 5.0) < 0.0;
        let y = a[1] + (b[1] - a[1]) * (5.0 - a[0]) / (b[0] - a[0]);
        !(crosses && (2.0..=4.0).contains(&y))
    }));
    n.set_positions(&[Some([1.0, 3.0]), Some([8.0, 3.0]), Some([30.0, 0.0])]);
    ok(n.send(0.0, R0, R1, 1)); // blocked by the wall
    ok(n.send(0.0, R0, C, 2)); // 3.2 m, clear
    ok(n.send(0.0, R2, C, 3)); // 30 m, out of range
    ok(n.send(0.0, R1, C, 4)); // 8.5 m, clear (below the wall)
    let got: Vec<u32> = ok(n.deliver(0.0)).iter().map(|d| d.msg).collect();
    assert_eq!(got, vec![2, 4]);
    assert_eq!(ok(n.counters(R0, R1)).dropped_radio, 1);
    assert_eq!(ok(n.counters(R2, C)).dropped_radio, 1);
    // Unknown positions are in range; moving closer restores the link.
    n.set_positions(&[Some([1.0, 3.0]), Some([4.0, 3.0]), None]);
    ok(n.send(0.0, R0, R1, 5));
    ok(n.send(0.0, R2, C, 6));
    let got: Vec<u32> = ok(n.deliver(0.0)).iter().map(|d| d.msg).collect();
    assert_eq!(got, vec![5, 6]);
}

#[test]
fn radio_without_base_leaves_the_coordinator_wired() {
    let cfg = NetConfig {
        radio: Some(Radio {
            range: 1.0,
            walls: false,
            base: None,
        }),
        ..NetConfig::default()
    };
    let mut n = net(cfg, 1);
    n.set_positions(&[Some([0.0, 0.0]), Some([50.0, 0.0]), None]);
    ok(n.send(0.0, R0, C, 1));
    ok(n.send(0.0, R0, R1, 2));
    let got: Vec<u32> = ok(n.deliver(0.0)).iter().map(|d| d.msg).collect();
    assert_eq!(got, vec![1]);
}
