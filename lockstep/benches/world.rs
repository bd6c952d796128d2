//! World stepping speed: 8 robots, 360-beam 10 m lasers scanned at 10 Hz, on a 500 × 500-cell
//! world at 0.05 m (25 m × 25 m).
//!
//! Each iteration simulates one second (10 steps of 0.1 s, every robot scanning after every
//! step), so criterion's throughput line "elem/s" reads directly as simulated seconds per wall
//! second. Two worlds: an office (5 m rooms with 1 m doors, typical beam lengths of a few metres)
//! and an empty hall (every beam runs its full 10 m or to the far wall: the worst case). The
//! office also on two threads, scanning as the lockstep runner does (`World::scan_all`): the most
//! the world alone allows a two-core machine, with agents that would cost nothing.

#![allow(clippy::unwrap_used)]

use cairn_core::{Cell, Grid, GridGeometry};
use cairn_lockstep::rng;
use cairn_lockstep::world::{StartConfig, VelocityCommand, World, WorldConfig};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand_chacha::ChaCha8Rng;

const SIZE: i64 = 500;

fn hall(rooms: bool) -> Grid<Cell> {
    let g = GridGeometry::new(SIZE as u32, SIZE as u32, 0.05, [0.0, 0.0]);
    let mut grid = Grid::filled(g, Cell::Free);
    for y in 0..SIZE {
        for x in 0..SIZE {
            let border = x == 0 || y == 0 || x == SIZE - 1 || y == SIZE - 1;
            // Walls every 100 cells (5 m), with a 20-cell (1 m) door in the middle of each.
            let wall_x = rooms && x % 100 == 0 && !(40..60).contains(&(y % 100));
            let wall_y = rooms && y % 100 == 0 && !(40..60).contains(&(x % 100));
            if border || wall_x || wall_y {
                *grid.get_mut(x, y).unwrap() = Cell::Occupied;
            }
        }
    }
    grid
}

struct Run {
    world: World,
    rngs: Vec<ChaCha8Rng>,
    commands: Vec<VelocityCommand>,
    /// Scan side by side on this pool; `None`: one robot after the other.
    pool: Option<rayon::ThreadPool>,
}

impl Run {
    fn new(rooms: bool, threads: usize) -> Self {
        let config = WorldConfig {
            robots: 8,
            seed: 1,
            start: StartConfig::Auto {
                near: Some([12.5, 12.5]),
                gap: None,
            },
            ..WorldConfig::default()
        };
        let world = World::new(hall(rooms), config).unwrap();
        let rngs = (0..8)
            .map(|i| rng::stream(1, rng::PURPOSE_LASER, i))
            .collect();
        let commands = (0..8)
            .map(|i| VelocityCommand::new(0.8, 0.1 * i as f64 - 0.4))
            .collect();
        let pool = (threads > 1).then(|| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
        });
        Self {
            world,
            rngs,
            commands,
            pool,
        }
    }

    /// One simulated second. A trivial reactive rule (turn away when the front is close) keeps
    /// the robots moving so scans come from changing places.
    fn second(&mut self) {
        for _ in 0..10 {
            self.world.step(0.1, &self.commands).unwrap();
            let scans = match &self.pool {
                Some(pool) => pool.install(|| self.world.scan_all(&mut self.rngs).unwrap()),
                None => (0..8)
                    .map(|i| self.world.scan(i, &mut self.rngs[i]).unwrap())
                    .collect(),
            };
            for (i, scan) in scans.iter().enumerate() {
                let front = scan.ranges[170..190]
                    .iter()
                    .copied()
                    .fold(f32::INFINITY, f32::min);
                self.commands[i] = if front < 1.0 {
                    VelocityCommand::new(0.0, 1.5)
                } else {
                    VelocityCommand::new(0.8, 0.0)
                };
            }
        }
    }
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("world_8_robots_360_beams_10hz");
    group.throughput(Throughput::Elements(1));
    group.sample_size(20);
    for (name, rooms, threads) in [
        ("office_500x500", true, 1),
        ("empty_hall_500x500", false, 1),
        ("office_500x500_2_threads", true, 2),
    ] {
        let mut run = Run::new(rooms, threads);
        group.bench_function(name, |b| b.iter(|| run.second()));
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
