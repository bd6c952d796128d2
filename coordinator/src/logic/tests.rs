use super::*;
use cairn_core::fleet::BidTarget;

use super::targets::tests::target;

fn bid(robot: u32, stamp: f64, position: [f64; 2], targets: Vec<BidTarget>) -> Bid {
    Bid {
        robot: RobotId(robot),
        seen_round: 0,
        stamp,
        position,
        targets,
    }
}

fn coordinator(strategy: Strategy) -> Coordinator {
    Coordinator::new(
        7,
        CoordinatorConfig {
            strategy,
            ..CoordinatorConfig::default()
        },
    )
    .unwrap()
}

/// Each robot reports both targets with its own path cost, from its own position.
fn two_by_two(c: &mut Coordinator, stamp: f64, costs: [[f64; 2]; 2]) {
    for (r, row) in costs.iter().enumerate() {
        c.on_bid(
            stamp,
            bid(
                r as u32,
                stamp,
                [r as f64, -5.0],
                vec![
                    target(0, [0.0, 0.0], 1000.0, row[0]),
                    target(1, [10.0, 0.0], 1000.0, row[1]),
                ],
            ),
        );
    }
}

#[test]
fn hungarian_finds_the_optimum_greedy_misses() {
    // Greedy by smallest cost gives robot 0 target 0 (cost 1), leaving robot 1 cost 10: total 11.
    // The optimum is 2 + 3 = 5.
    let mut c = coordinator(Strategy::Hungarian);
    two_by_two(&mut c, 0.0, [[1.0, 2.0], [3.0, 10.0]]);
    let a = c.tick(0.0).unwrap();
    assert_eq!((a.round, a.epoch), (1, 7));
    let got: Vec<(u32, u32)> = a.entries.iter().map(|e| (e.robot.0, e.target_id)).collect();
    assert_eq!(got, vec![(0, 1), (1, 0)]);
    assert!(a.unassigned.is_empty());
}

#[test]
fn seed_example_has_optimum_eight() {
    // The 4×4 example of Sturm's lecture (TU München 2013): robots a–d × targets W–Z, optimum 8 (b–W, c–X, d–Y, a–Z).
    let m = [
        [3.0, 2.0, 3.0, 2.0],
        [2.0, 5.0, 6.0, 3.0],
        [7.0, 1.0, 3.0, 5.0],
        [6.0, 2.0, 3.0, 5.0],
    ];
    let mut c = Coordinator::new(
        1,
        CoordinatorConfig {
            cost_model: CostModel::PathCost,
            ..CoordinatorConfig::default()
        },
    )
    .unwrap();
    for (r, row) in m.iter().enumerate() {
        let targets = row
            .iter()
            .enumerate()
            .map(|(j, &cost)| target(j as u32, [j as f64 * 10.0, 0.0], 1.0, cost))
            .collect();
        c.on_bid(0.0, bid(r as u32, 0.0, [0.0, 0.0], targets));
    }
    let a = c.tick(0.0).unwrap();
    let got: Vec<u32> = a.entries.iter().map(|e| e.target_id).collect();
    assert_eq!(got, vec![3, 0, 1, 2]);
    let total: f64 = a
        .entries
        .iter()
        .map(|e| m[e.robot.0 as usize][e.target_id as usize])
        .sum();
    assert_eq!(total, 8.0);
}

#[test]
fn robots_outnumbering_targets_share_them() {
    let mut c = coordinator(Strategy::Hungarian);
    for r in 0..3 {
        c.on_bid(
            0.0,
            bid(r, 0.0, [0.0, 0.0], vec![target(0, [1.0, 0.0], 5.0, 1.0)]),
        );
    }
    let a = c.tick(0.0).unwrap();
    assert_eq!(a.entries.len(), 3);
    assert!(a.entries.iter().all(|e| e.target_id == 0));
}

#[test]
fn rounds_come_on_period_and_on_events() {
    let mut c = coordinator(Strategy::Hungarian);
    two_by_two(&mut c, 0.0, [[1.0, 2.0], [3.0, 10.0]]);
    assert!(c.tick(0.0).is_some());
    // Nothing happened: no round before the period.
    assert!(c.tick(1.0).is_none());
    two_by_two(&mut c, 1.5, [[1.0, 2.0], [3.0, 10.0]]);
    assert!(c.tick(1.9).is_none());
    assert_eq!(c.tick(2.0).map(|a| a.round), Some(2));
    // Robot 0 (assigned target 1 at x = 10) reaches its viewpoint: an early round.
    c.on_bid(
        2.5,
        bid(0, 2.5, [10.0, 0.0], vec![target(0, [0.0, 0.0], 10.0, 10.0)]),
    );
    assert!(c.tick(2.6).is_some());
    // A new robot is an event too, but not before the minimum interval.
    c.on_robot_up(2.7, RobotId(5));
    c.on_bid(
        2.7,
        bid(5, 2.7, [0.0, 0.0], vec![target(0, [0.0, 0.0], 1.0, 1.0)]),
    );
    assert!(c.tick(2.7).is_none());
    assert!(c.tick(3.0).is_some());
}

#[test]
fn stale_bids_and_lost_robots_release_targets() {
    let mut c = coordinator(Strategy::Hungarian);
    // Robot 0 is next to the near target; robot 1 can reach both. With the default α = 20
    // bits/m the gain term is 0.25 m for every target, so the costs are path costs − 0.25.
    c.on_bid(
        0.0,
        bid(0, 0.0, [0.0, 0.0], vec![target(0, [1.0, 0.0], 5.0, 0.5)]),
    );
    c.on_bid(
        0.0,
        bid(
            1,
            0.0,
            [0.0, 0.0],
            vec![
                target(0, [1.0, 0.0], 5.0, 1.5),
                target(1, [9.0, 0.0], 5.0, 6.0),
            ],
        ),
    );
    let a = c.tick(0.0).unwrap();
    assert_eq!(a.entries[0].target_id, 0);
    assert_eq!(a.entries[1].target_id, 1);
    // Robot 0 dies: robot 1 takes the near target in the next round (it saves 4.5 m, more than
    // the 3 m switching cost).
    c.on_robot_down(0.5, RobotId(0));
    let a = c.tick(0.5).unwrap();
    assert_eq!(a.entries.len(), 1);
    assert_eq!(
        (a.entries[0].robot, a.entries[0].target_id),
        (RobotId(1), 0)
    );
    // A late bid from before its death is ignored.
    c.on_bid(
        0.6,
        bid(0, 0.4, [0.0, 0.0], vec![target(0, [1.0, 0.0], 5.0, 1.0)]),
    );
    assert!(c.robots_up() == vec![RobotId(1)]);
    // Robot 1 stops bidding: after the staleness limit nobody bids, no rounds.
    assert!(c.tick(10.0).is_none());
    assert_eq!(c.stats().bids_stale, 1);
}

#[test]
fn unreachable_robots_are_listed_unassigned() {
    let mut c = coordinator(Strategy::Hungarian);
    c.on_bid(
        0.0,
        bid(0, 0.0, [0.0, 0.0], vec![target(0, [1.0, 0.0], 5.0, 1.0)]),
    );
    c.on_bid(
        0.0,
        bid(
            1,
            0.0,
            [0.0, 0.0],
            vec![target(0, [1.0, 0.0], 5.0, f64::INFINITY)],
        ),
    );
    let a = c.tick(0.0).unwrap();
    assert_eq!(a.entries.len(), 1);
    assert_eq!(a.unassigned, vec![RobotId(1)]);
}

#[test]
fn uncoordinated_strategies_never_round() {
    for s in [Strategy::Nearest, Strategy::Utility] {
        let mut c = coordinator(s);
        two_by_two(&mut c, 0.0, [[1.0, 2.0], [3.0, 10.0]]);
        assert!(c.tick(0.0).is_none());
    }
}

#[test]
fn burgard_strategy_assigns_everyone() {
    let mut c = coordinator(Strategy::Burgard);
    two_by_two(&mut c, 0.0, [[1.0, 2.0], [3.0, 4.0]]);
    let a = c.tick(0.0).unwrap();
    assert_eq!(a.entries.len(), 2);
    // Greedy: robot 0 takes target 0 first (best utility 6 − 1), which discounts target 0 to
    // nothing; robot 1 then prefers target 1 (6 − 4) over the shared one (0 − 3).
    assert_eq!(a.entries[0].target_id, 0);
    assert_eq!(a.entries[1].target_id, 1);
}

#[test]
fn config_is_validated_and_strategies_parse() {
    let mut bad = CoordinatorConfig::default();
    bad.objective.alpha = 0.0;
    assert!(matches!(
        Coordinator::new(1, bad),
        Err(LogicError::InvalidConfig { field: "alpha", .. })
    ));
    for s in Strategy::ALL {
        assert_eq!(s.name().parse::<Strategy>(), Ok(s));
    }
    assert!(matches!(
        "greedy".parse::<Strategy>(),
        Err(LogicError::UnknownStrategy(_))
    ));
}

#[test]
fn same_inputs_same_rounds_whatever_the_bid_order() {
    let bids = [
        bid(
            2,
            0.0,
            [0.0, 0.0],
            vec![
                target(0, [1.0, 0.0], 5.0, 1.0),
                target(1, [4.0, 4.0], 9.0, 6.0),
            ],
        ),
        bid(0, 0.0, [3.0, 0.0], vec![target(3, [1.2, 0.1], 6.0, 2.0)]),
        bid(
            1,
            0.0,
            [5.0, 5.0],
            vec![
                target(0, [4.1, 4.0], 9.0, 1.0),
                target(1, [8.0, 0.0], 2.0, 5.0),
            ],
        ),
    ];
    let mut a = coordinator(Strategy::Hungarian);
    let mut b = coordinator(Strategy::Hungarian);
    for x in bids.iter() {
        a.on_bid(0.0, x.clone());
    }
    for x in bids.iter().rev() {
        b.on_bid(0.0, x.clone());
    }
    assert_eq!(a.tick(0.0), b.tick(0.0));
}

#[test]
fn normalized_gain_does_not_let_a_far_large_frontier_swamp_the_path_cost() {
    // Target 0: 2 m away, 1000 bits; target 1: 20 m away, 3000 bits. Raw bits per metre make
    // the far one look 80 m cheaper; normalised, the near one wins (2 − 2 < 20 − 6).
    let targets = vec![
        target(0, [2.0, 0.0], 1000.0, 2.0),
        target(1, [20.0, 0.0], 3000.0, 20.0),
    ];
    let mut c = coordinator(Strategy::Hungarian);
    c.on_bid(0.0, bid(0, 0.0, [0.0, 0.0], targets.clone()));
    assert_eq!(c.tick(0.0).unwrap().entries[0].target_id, 0);
    let mut raw = Coordinator::new(
        1,
        CoordinatorConfig {
            cost_model: CostModel::Utility,
            ..CoordinatorConfig::default()
        },
    )
    .unwrap();
    raw.on_bid(0.0, bid(0, 0.0, [0.0, 0.0], targets));
    assert_eq!(raw.tick(0.0).unwrap().entries[0].target_id, 1);
}

#[test]
fn a_robot_keeps_its_target_on_near_ties_and_switches_for_a_clear_gain() {
    let mut c = coordinator(Strategy::Hungarian);
    let round = |c: &mut Coordinator, t: f64, costs: [f64; 2]| {
        c.on_bid(
            t,
            bid(
                0,
                t,
                [0.0, 0.0],
                vec![
                    target(0, [5.0, 0.0], 100.0, costs[0]),
                    target(1, [-5.0, 0.0], 100.0, costs[1]),
                ],
            ),
        );
        c.tick(t).unwrap().entries[0].target_id
    };
    assert_eq!(round(&mut c, 0.0, [2.0, 3.0]), 0);
    // Target 1 became 0.5 m cheaper: not worth turning around for.
    assert_eq!(round(&mut c, 2.0, [3.0, 2.5]), 0);
    // Now 6 m cheaper: switch.
    assert_eq!(round(&mut c, 4.0, [8.0, 2.0]), 1);
}

#[test]
fn a_target_reported_unreachable_is_released_early_and_not_assigned_again() {
    let mut c = coordinator(Strategy::Hungarian);
    // Robot 0 is cheapest to target 0 (x = 0), robot 1 to target 1 (x = 10).
    two_by_two(&mut c, 0.0, [[1.0, 20.0], [20.0, 1.0]]);
    let first = c.tick(0.0).expect("first round");
    let of = |a: &Assignment, r: u32| {
        a.entries
            .iter()
            .find(|e| e.robot == RobotId(r))
            .map(|e| e.centroid)
    };
    assert_eq!(of(&first, 0), Some([0.0, 0.0]));
    // Robot 0 gives up on target 0 (say it got there and learned nothing): it still reports it,
    // with an infinite path cost. That is an event (its target is gone for it), and the next
    // round sends it elsewhere although its estimate via its own reports would be cheap and the
    // keep bonus favours the old target.
    c.on_bid(
        0.5,
        bid(
            0,
            0.5,
            [0.0, -5.0],
            vec![
                BidTarget {
                    path_cost: f64::INFINITY,
                    utility: f64::NEG_INFINITY,
                    ..target(0, [0.0, 0.0], 1000.0, 1.0)
                },
                target(1, [10.0, 0.0], 1000.0, 20.0),
            ],
        ),
    );
    let next = c.tick(0.5).expect("an early round");
    assert_eq!(next.round, first.round + 1);
    assert_ne!(of(&next, 0), Some([0.0, 0.0]));
    assert_eq!(
        of(&next, 1),
        Some([0.0, 0.0]),
        "robot 1 takes the released target"
    );
}

#[test]
fn an_exclusion_group_gets_one_robot_and_the_other_goes_elsewhere() {
    // Two robots side by side in front of a large frontier chopped into three pieces, and a
    // smaller room 12 m away. Without exclusion both take a piece; with it one takes the room.
    let report = |robot: u32, dx: f64| {
        bid(
            robot,
            0.0,
            [dx, -2.0],
            vec![
                target(0, [-1.0, 0.0], 900.0, 2.0 + dx.abs()),
                target(1, [0.0, 0.0], 1000.0, 2.0),
                target(2, [1.0, 0.0], 900.0, 2.0 + dx.abs()),
                target(3, [0.0, 12.0], 600.0, 14.0),
            ],
        )
    };
    let run = |radius: f64| {
        let mut c = Coordinator::new(
            1,
            CoordinatorConfig {
                exclusion_radius: radius,
                // Exclusion alone: the second solve would spread them too.
                spread_radius: 0.0,
                ..CoordinatorConfig::default()
            },
        )
        .unwrap();
        c.on_bid(0.0, report(0, -0.5));
        c.on_bid(0.0, report(1, 0.5));
        let a = c.tick(0.0).unwrap();
        let mut got: Vec<(u32, [f64; 2])> =
            a.entries.iter().map(|e| (e.robot.0, e.centroid)).collect();
        got.sort_by_key(|g| g.0);
        got
    };
    let near = |p: [f64; 2]| p[1].abs() < 1e-9;
    let apart = run(0.0);
    assert!(apart.iter().all(|(_, c)| near(*c)), "{apart:?}");
    let spread = run(3.0);
    assert_eq!(spread.len(), 2);
    assert_eq!(
        spread.iter().filter(|(_, c)| near(*c)).count(),
        1,
        "{spread:?}"
    );
    assert!(spread.iter().any(|(_, c)| c[1] == 12.0), "{spread:?}");
    let rejected = CoordinatorConfig {
        exclusion_radius: -1.0,
        ..CoordinatorConfig::default()
    };
    assert!(rejected.validate().is_err());
}

#[test]
fn a_robot_getting_nowhere_loses_its_keep_bonus() {
    // Robots 0 and 1 meet face to face in a corridor, robot 0 bound east past robot 1 and
    // robot 1 west past robot 0: neither gets any closer. The swap is 1.6 m cheaper, less than
    // the two keep bonuses, so the bonus alone holds them; `keep_patience` seconds without
    // progress, it is withdrawn and the round swaps them.
    let run = |keep_patience: f64, closing: f64| {
        let mut c = Coordinator::new(
            1,
            CoordinatorConfig {
                keep_patience,
                ..CoordinatorConfig::default()
            },
        )
        .unwrap();
        let send = |c: &mut Coordinator, t: f64, costs: [[f64; 2]; 2]| {
            for (r, [e, w]) in costs.into_iter().enumerate() {
                let p = [r as f64 * 0.4, 0.0];
                let targets = vec![
                    target(0, [10.0, 0.0], 1000.0, e),
                    target(1, [-10.0, 0.0], 1000.0, w),
                ];
                c.on_bid(t, bid(r as u32, t, p, targets));
            }
        };
        send(&mut c, 0.0, [[5.0, 9.0], [9.0, 5.0]]);
        let east = |a: &Assignment| {
            let e = a.entries.iter().find(|e| e.robot == RobotId(0)).unwrap();
            e.centroid == [10.0, 0.0]
        };
        assert!(east(&c.tick(0.0).unwrap()));
        let mut swapped_at = None;
        for k in 1..=30 {
            let t = f64::from(k);
            // Each robot's own target no closer (or `closing` m closer) every second.
            let own = 5.4 - closing * t;
            send(&mut c, t, [[own, 4.6], [4.6, own]]);
            if let Some(a) = c.tick(t)
                && !east(&a)
                && swapped_at.is_none()
            {
                swapped_at = Some(t);
            }
        }
        swapped_at
    };
    let swapped = run(10.0, 0.0).expect("swapped once stuck");
    assert!((11.0..=14.0).contains(&swapped), "swapped at {swapped}");
    // Never withdrawn, or while the robots get on: they stay.
    assert_eq!(run(0.0, 0.0), None);
    assert_eq!(run(10.0, 0.1), None);
    let bad = CoordinatorConfig {
        keep_patience: -1.0,
        ..CoordinatorConfig::default()
    };
    assert!(bad.validate().is_err());
}

#[test]
fn a_target_a_robot_went_to_and_declined_is_withheld_from_every_robot() {
    // Robot 0 is sent to P and, standing at its viewpoint, declines it (the cells it promised
    // cannot be seen from there). Robot 1 would be next to P (its own report is cheap); instead
    // P is withheld from both until `withhold_ttl` has passed.
    let mut c = coordinator(Strategy::Hungarian);
    let p = [0.0, 0.0];
    let q = [10.0, 0.0];
    let send = |c: &mut Coordinator, t: f64, at0: [f64; 2], declined: bool| {
        let mut mine = target(0, p, 1000.0, 1.0);
        if declined {
            mine.path_cost = f64::INFINITY;
            mine.utility = f64::NEG_INFINITY;
        }
        c.on_bid(t, bid(0, t, at0, vec![mine, target(1, q, 1000.0, 10.0)]));
        let theirs = vec![target(0, p, 1000.0, 2.0), target(1, q, 1000.0, 3.0)];
        c.on_bid(t, bid(1, t, [0.0, -2.0], theirs));
    };
    let has_p = |a: &Assignment| a.entries.iter().any(|e| e.centroid == p);
    send(&mut c, 0.0, [0.0, -1.0], false);
    let first = c.tick(0.0).unwrap();
    assert!(
        first
            .entries
            .iter()
            .any(|e| e.robot == RobotId(0) && e.centroid == p)
    );
    send(&mut c, 1.0, [0.3, 0.2], true);
    // Said twice before the round: one mark.
    send(&mut c, 1.1, [0.3, 0.2], true);
    let next = c.tick(1.1).expect("an early round: its target is gone");
    assert!(!has_p(&next), "{next:?}");
    assert_eq!(c.stats().withheld, 1);
    let mut t = 1.0;
    while t < 100.0 {
        t += 2.0;
        send(&mut c, t, [0.3, 0.2], true);
        if let Some(a) = c.tick(t) {
            assert!(!has_p(&a), "at {t}: {a:?}");
        }
    }
    // Long after, P is offered again (robot 1 still reports it).
    let later = 1.0 + CoordinatorConfig::default().objective.visited_ttl + 1.0;
    send(&mut c, later, [0.3, 0.2], true);
    let a = c.tick(later).unwrap();
    assert!(
        a.entries
            .iter()
            .any(|e| e.robot == RobotId(1) && e.centroid == p),
        "{a:?}"
    );
}

#[test]
fn the_second_solve_sends_one_robot_on_when_two_would_see_the_same_room() {
    // Two robots before two frontiers 3.5 m apart (two groups at the default 3 m), and a third
    // 10 m the other way. One solve sends both to the near pair (each robot's cheapest pair
    // of entries); discounted by what the other would see from its target, the second solve
    // sends robot 0 the other way.
    let report = |robot: u32, p: [f64; 2]| {
        let t = |id: u32, c: [f64; 2]| target(id, c, 1000.0, dist(p, c));
        bid(
            robot,
            0.0,
            p,
            vec![t(0, [4.0, 0.0]), t(1, [4.0, 3.5]), t(2, [-10.0, 0.0])],
        )
    };
    let run = |spread_radius: f64| {
        let mut c = Coordinator::new(
            1,
            CoordinatorConfig {
                spread_radius,
                ..CoordinatorConfig::default()
            },
        )
        .unwrap();
        c.on_bid(0.0, report(0, [0.0, 0.0]));
        c.on_bid(0.0, report(1, [1.0, 0.0]));
        let a = c.tick(0.0).unwrap();
        let got: Vec<(u32, [f64; 2])> = a.entries.iter().map(|e| (e.robot.0, e.centroid)).collect();
        (got, c.stats().second_solves)
    };
    let (one, second) = run(0.0);
    assert_eq!(second, 0);
    assert_eq!(one, vec![(0, [4.0, 3.5]), (1, [4.0, 0.0])]);
    let (two, second) = run(6.0);
    assert_eq!(second, 1);
    assert_eq!(two, vec![(0, [-10.0, 0.0]), (1, [4.0, 0.0])]);
}

/// A coordinator whose exclusion groups are `radius` wide.
fn grouping(radius: f64) -> Coordinator {
    Coordinator::new(
        1,
        CoordinatorConfig {
            exclusion_radius: radius,
            ..CoordinatorConfig::default()
        },
    )
    .unwrap()
}

/// Where each robot of round `a` is sent: (robot, centroid).
fn sent(a: &Assignment) -> Vec<(u32, [f64; 2])> {
    a.entries.iter().map(|e| (e.robot.0, e.centroid)).collect()
}

#[test]
fn robots_outnumbering_groups_take_the_groups_other_targets_before_sharing_one() {
    // Three robots, one group of three equally informative targets (frontiers of neighbouring
    // corridors, a wall apart). Robot 0 is the group's robot (cheapest, at t0); the spare
    // robots take t1 and t2, one each, rather than both following robot 0 to their own
    // cheapest member (t0 for both).
    let mut c = grouping(5.0);
    let t = [[0.0, 0.0], [2.0, 0.0], [0.0, 2.0]];
    for (r, costs) in [
        (0u32, [1.0, 4.0, 6.0]),
        (1, [2.0, 3.0, 7.0]),
        (2, [1.5, 5.0, 2.0]),
    ] {
        let reports = (0..3)
            .map(|j| target(j as u32, t[j], 100.0, costs[j]))
            .collect();
        c.on_bid(0.0, bid(r, 0.0, [0.0, -2.0], reports));
    }
    let a = c.tick(0.0).unwrap();
    assert_eq!(sent(&a), vec![(0, t[0]), (1, t[1]), (2, t[2])], "{a:?}");
}

#[test]
fn robots_outnumbering_targets_share_as_few_as_they_must() {
    // Five robots, three targets in two groups ({t0, t1} within the radius, t2 apart): one
    // robot per group, then a spare robot on t1, the one nobody has; the last two must share
    // and do, at most two robots on any target.
    let mut c = grouping(3.0);
    let t = [[0.0, 0.0], [2.0, 0.0], [20.0, 0.0]];
    for r in 0..5u32 {
        let x = f64::from(r);
        let reports = (0..3)
            .map(|j| target(j as u32, t[j], 100.0, 1.0 + (t[j][0] - x).abs()))
            .collect();
        c.on_bid(0.0, bid(r, 0.0, [x, -1.0], reports));
    }
    let a = c.tick(0.0).unwrap();
    assert_eq!(a.entries.len(), 5, "{a:?}");
    for target in t {
        let on = a.entries.iter().filter(|e| e.centroid == target).count();
        assert!((1..=2).contains(&on), "{target:?} has {on}: {a:?}");
    }
}

#[test]
fn a_spare_robot_that_reaches_only_taken_targets_swaps_for_it() {
    // Two robots, one group of two targets; robot 1 reports only t0 (t1 is unreachable for
    // it) and is cheaper there, so it is the group's robot; robot 0 reaches both and takes t1.
    // Swap the costs and robot 0 takes t0 first: robot 1, reaching nothing else, takes t0 and
    // robot 0 moves to t1, which nobody had. Distinct targets, as the contract says for a round
    // with as many targets as robots.
    let t = [[0.0, 0.0], [2.0, 0.0]];
    for (c0, c1, want) in [(5.0, 1.0, [t[1], t[0]]), (1.0, 5.0, [t[1], t[0]])] {
        let mut c = grouping(5.0);
        c.on_bid(
            0.0,
            bid(
                0,
                0.0,
                [0.0, -2.0],
                vec![target(0, t[0], 100.0, c0), target(1, t[1], 100.0, 6.0)],
            ),
        );
        c.on_bid(
            0.0,
            bid(
                1,
                0.0,
                [0.0, -2.0],
                vec![
                    target(0, t[0], 100.0, c1),
                    target(1, t[1], 100.0, f64::INFINITY),
                ],
            ),
        );
        let a = c.tick(0.0).unwrap();
        assert_eq!(sent(&a), vec![(0, want[0]), (1, want[1])], "{a:?}");
    }
}

#[test]
fn a_spare_robot_with_no_free_target_in_reach_is_not_sent_to_a_taken_one() {
    // Robots 0 and 1 reach only t0; robot 2 reaches t1 and t2. Three targets for three
    // robots: one of robots 0 and 1 gets t0, the other nothing (not t0 as well).
    let inf = f64::INFINITY;
    let t = [[0.0, 0.0], [2.0, 0.0], [4.0, 0.0]];
    let mut c = grouping(5.0);
    for (r, costs) in [
        (0, [1.0, inf, inf]),
        (1, [5.0, inf, inf]),
        (2, [inf, 1.0, 2.0]),
    ] {
        let targets = (0..3)
            .map(|j| target(j as u32, t[j], 100.0, costs[j]))
            .collect();
        c.on_bid(0.0, bid(r, 0.0, [0.0, -2.0], targets));
    }
    let a = c.tick(0.0).unwrap();
    assert_eq!(c.stats().last_targets, 3);
    let mut ids: Vec<u32> = a.entries.iter().map(|e| e.target_id).collect();
    ids.sort_unstable();
    ids.dedup();
    assert_eq!(ids.len(), a.entries.len(), "{a:?}");
    assert_eq!(a.entries.len(), 2, "{a:?}");
    assert_eq!(a.unassigned.len(), 1, "{a:?}");
}

#[test]
fn short_rows_serve_spread_robots_and_crowded_ones_get_full_rows() {
    // Twelve robots 30 m apart, each with its own targets: rows of each robot's few cheapest
    // groups hold the optimum and the duals certify it (no full fill); every robot gets one of
    // its own targets.
    let mut c = coordinator(Strategy::Hungarian);
    for r in 0..12u32 {
        let p = [f64::from(r) * 30.0, 0.0];
        let own = (0..10u32)
            .map(|k| {
                let a = f64::from(k) * 0.6;
                let t = [p[0] + 6.0 * a.cos(), p[1] + 6.0 * a.sin()];
                target(k, t, 100.0 + f64::from(k), 6.6)
            })
            .collect();
        c.on_bid(0.0, bid(r, 0.0, p, own));
    }
    let a = c.tick(0.0).unwrap();
    assert_eq!(c.stats().full_fills, 0);
    assert_eq!(a.entries.len(), 12);
    for e in &a.entries {
        assert!(
            (e.centroid[0] - f64::from(e.robot.0) * 30.0).abs() < 7.0,
            "{e:?}"
        );
    }
    // Twelve robots in one spot that all report the same target, robot 0 eleven more in a
    // row 5 m apart: the eleven others rank every group alike, so their eight cheapest cannot
    // hold eleven robots, and the round falls back to rows of twelve. Everyone still gets a
    // target of their own.
    let mut c = coordinator(Strategy::Hungarian);
    let shared = target(0, [0.0, 10.0], 500.0, 10.0);
    for r in 0..12u32 {
        let p = [0.1 * f64::from(r), 0.0];
        let mut own = vec![shared.clone()];
        if r == 0 {
            own.extend((1..12u32).map(|k| {
                let t = [5.0 * f64::from(k), 10.0];
                target(k, t, 400.0, 10.0 + 5.0 * f64::from(k))
            }));
        }
        c.on_bid(0.0, bid(r, 0.0, p, own));
    }
    let a = c.tick(0.0).unwrap();
    // The second solve (its discount keeps the crowd crowded) needs full rows too.
    let stats = c.stats();
    assert_eq!(stats.second_solves, 1);
    assert_eq!(stats.full_fills, 2);
    assert_eq!(a.entries.len(), 12);
    let mut taken: Vec<u32> = a.entries.iter().map(|e| e.target_id).collect();
    taken.sort_unstable();
    taken.dedup();
    assert_eq!(taken.len(), 12, "{a:?}");
}
