//! Criterion benchmarks for the assignment solver. Run with `cargo bench -p cairn-core --bench assign`.
//!
//! Shapes are those of the lapbench harness (square 1000/2000, rectangular 100×10000 and
//! 200×20000; uniform and spatial costs) plus exploration-like rounds: tens to hundreds of robots,
//! thousands of clustered frontier targets. `round_to_round` compares a cold solve of round k+1 with
//! a warm solve from round k's state, robots having moved a little.
#![allow(clippy::unwrap_used)]

use cairn_core::assign::{CostMatrix, Solver};
use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

type Pt = (f64, f64);

fn dist(a: Pt, b: Pt) -> f64 {
    ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt()
}

fn uniform(r: usize, c: usize, seed: u64) -> CostMatrix {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    CostMatrix::from_fn(r, c, |_, _| rng.random::<f64>()).unwrap()
}

fn points(n: usize, rng: &mut ChaCha8Rng) -> Vec<Pt> {
    (0..n).map(|_| (rng.random(), rng.random())).collect()
}

/// Targets in `k` tight clusters (frontier segments), as exploration produces them.
fn clustered(n: usize, k: usize, rng: &mut ChaCha8Rng) -> Vec<Pt> {
    let centres = points(k, rng);
    (0..n)
        .map(|_| {
            let c = centres[rng.random_range(0..k)];
            (
                c.0 + 0.02 * (rng.random::<f64>() - 0.5),
                c.1 + 0.02 * (rng.random::<f64>() - 0.5),
            )
        })
        .collect()
}

fn between(robots: &[Pt], targets: &[Pt]) -> CostMatrix {
    CostMatrix::from_fn(robots.len(), targets.len(), |i, j| {
        dist(robots[i], targets[j])
    })
    .unwrap()
}

fn geo(r: usize, c: usize, seed: u64) -> CostMatrix {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let robots = points(r, &mut rng);
    let targets = points(c, &mut rng);
    between(&robots, &targets)
}

fn exploration(r: usize, c: usize, seed: u64) -> CostMatrix {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let robots = points(r, &mut rng);
    let targets = clustered(c, (c / 60).max(3), &mut rng);
    between(&robots, &targets)
}

fn bench_cold(c: &mut Criterion) {
    let shapes: [(&str, usize, usize); 4] = [
        ("1000x1000", 1000, 1000),
        ("2000x2000", 2000, 2000),
        ("100x10000", 100, 10000),
        ("200x20000", 200, 20000),
    ];
    let mut g = c.benchmark_group("assign_cold");
    g.sample_size(10);
    for (name, r, cols) in shapes {
        let m = uniform(r, cols, 1);
        g.bench_function(format!("uniform_{name}"), |b| {
            let mut s = Solver::new();
            b.iter(|| s.solve(&m).unwrap())
        });
        let m = geo(r, cols, 2);
        g.bench_function(format!("geo_{name}"), |b| {
            let mut s = Solver::new();
            b.iter(|| s.solve(&m).unwrap())
        });
    }
    for (name, r, cols) in [
        ("20x2000", 20, 2000),
        ("100x5000", 100, 5000),
        ("300x3000", 300, 3000),
    ] {
        let m = exploration(r, cols, 3);
        g.bench_function(format!("exploration_{name}"), |b| {
            let mut s = Solver::new();
            b.iter(|| s.solve(&m).unwrap())
        });
    }
    g.finish();
}

fn bench_round_to_round(c: &mut Criterion) {
    let mut g = c.benchmark_group("round_to_round");
    g.sample_size(20);
    for (name, r, cols) in [
        ("100x5000", 100, 5000),
        ("300x3000", 300, 3000),
        ("1000x1000", 1000, 1000),
    ] {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let robots = points(r, &mut rng);
        let targets = if r == cols {
            points(cols, &mut rng)
        } else {
            clustered(cols, cols / 60, &mut rng)
        };
        let before = between(&robots, &targets);
        // Every robot moves a short step (a fraction of the target spacing) between rounds.
        let moved: Vec<Pt> = robots
            .iter()
            .map(|p| {
                (
                    p.0 + 0.002 * (rng.random::<f64>() - 0.5),
                    p.1 + 0.002 * (rng.random::<f64>() - 0.5),
                )
            })
            .collect();
        let after = between(&moved, &targets);
        let mut primed = Solver::new();
        primed.solve(&before).unwrap();
        g.bench_function(format!("cold_{name}"), |b| {
            let mut s = Solver::new();
            b.iter(|| s.solve(&after).unwrap())
        });
        g.bench_function(format!("warm_{name}"), |b| {
            b.iter_batched(
                || primed.clone(),
                |mut s| s.solve_warm(&after).unwrap(),
                BatchSize::LargeInput,
            )
        });
    }
    g.finish();
}

criterion_group!(benches, bench_cold, bench_round_to_round);
criterion_main!(benches);
