//! Agent benchmarks: scan insertion (`on_scan`) and one planning cycle (frontier update,
//! clustering, inflation, cost field, scoring) on a mid-size map.
//!
//! The map is a 25 m × 25 m office (500 × 500 cells at 0.05 m): a grid of 5 m rooms with
//! doors. The agent first maps most of it from a lattice of poses, so the planning cycle runs
//! on a realistic, partly explored map with many frontiers.

#![allow(clippy::unwrap_used)]

use std::hint::black_box;

use cairn_agent::logic::{Agent, AgentConfig, DecisionMode, Pose2};
use cairn_core::{Cell, Grid, GridGeometry, RobotId};
use criterion::{Criterion, criterion_group, criterion_main};

// The agent's test world, shared with the unit tests; it reaches these through `super::`.
use cairn_agent::logic::{LaserScan, VelocityCommand, avoid};
#[path = "../src/logic/testsim.rs"]
#[allow(dead_code)]
mod testsim;
use testsim::TestWorld;

const RES: f64 = 0.05;
const N: u32 = 500;

/// Rooms of 100 × 100 cells with 1-cell walls and 20-cell doors in the middle of every wall.
fn office() -> Grid<Cell> {
    let g = GridGeometry::new(N, N, RES, [0.0, 0.0]);
    let mut grid = Grid::filled(g, Cell::Free);
    for y in 0..N as i64 {
        for x in 0..N as i64 {
            let wall_x = x % 100 == 0 || x == N as i64 - 1;
            let wall_y = y % 100 == 0 || y == N as i64 - 1;
            let door_x = (y % 100 - 50).abs() < 10 && x != 0 && x != N as i64 - 1;
            let door_y = (x % 100 - 50).abs() < 10 && y != 0 && y != N as i64 - 1;
            if (wall_x && !door_x) || (wall_y && !door_y) {
                *grid.get_mut(x, y).unwrap() = Cell::Occupied;
            }
        }
    }
    grid
}

fn config() -> AgentConfig {
    let mut c = AgentConfig {
        mode: DecisionMode::Utility,
        resolution: RES,
        ..AgentConfig::default()
    };
    c.sensor.max_range = 10.0;
    c
}

fn bench_agent(c: &mut Criterion) {
    let map = office();
    let start = Pose2::new(12.3, 12.4, 0.2);
    let world = TestWorld::new(map.clone(), vec![start], 0.2);
    let scan = world.scan(0, 360, 10.0);

    let mut agent = Agent::new(RobotId(0), config()).unwrap();
    agent.on_pose(0.0, start);
    let mut t = 0.0;
    c.bench_function("agent/on_scan 360 beams 10 m at 0.05 m", |b| {
        b.iter(|| {
            t += 0.1;
            agent.on_scan(t, black_box(&scan));
        })
    });

    // A partly explored office: scans from the rooms of the lower 3 × 5 block.
    let mut agent = Agent::new(RobotId(0), config()).unwrap();
    let mut now = 0.0;
    for ry in 0..3 {
        for rx in 0..5 {
            let p = Pose2::new(2.6 + rx as f64 * 5.0, 2.4 + ry as f64 * 5.0, 0.0);
            let w = TestWorld::new(map.clone(), vec![p], 0.2);
            agent.on_pose(now, p);
            agent.on_scan(now, &w.scan(0, 360, 10.0));
            now += 0.1;
        }
    }
    agent.on_pose(now, start);
    agent.on_scan(now, &scan);
    agent.plan_now(now);
    let targets = agent.status().targets;
    assert!(targets > 0, "the bench map must have frontiers");
    c.bench_function("agent/planning cycle 500x500", |b| {
        b.iter(|| {
            now += 0.1;
            // A fresh scan dirties a region, so the frontier update is part of the cycle.
            agent.on_scan(now, &scan);
            agent.plan_now(black_box(now));
        })
    });
    c.bench_function("agent/tick amortised (planning every plan_period)", |b| {
        b.iter(|| {
            now += 0.01;
            black_box(agent.tick(now));
        })
    });
}

criterion_group!(benches, bench_agent);
criterion_main!(benches);
