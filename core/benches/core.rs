//! Criterion benchmarks for the pure core. Run with `cargo bench -p cairn-core`.
#![allow(clippy::unwrap_used)]

use std::hint::black_box;

use cairn_core::RobotId;
use cairn_core::occupancy::{OccupancyMap, Scan, TileDelta};
use cairn_core::raycast::traverse;
use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};

/// Ray traversal throughput in cells: 720 rays of 240 cells (12 m at 5 cm) around a point.
fn bench_raycast(c: &mut Criterion) {
    let rays: Vec<([f64; 2], [f64; 2])> = (0..720)
        .map(|i| {
            let a = i as f64 * std::f64::consts::TAU / 720.0 + 0.001;
            let s = [1000.3, 2000.7];
            (s, [s[0] + 240.0 * a.cos(), s[1] + 240.0 * a.sin()])
        })
        .collect();
    let mut cells = 0u64;
    for (s, e) in &rays {
        traverse(*s, *e, |_, _| {
            cells += 1;
            true
        });
    }
    let mut g = c.benchmark_group("raycast");
    g.throughput(Throughput::Elements(cells));
    g.bench_function("traverse_720x240_cells", |b| {
        b.iter(|| {
            let mut acc = 0i64;
            for (s, e) in &rays {
                traverse(black_box(*s), black_box(*e), |x, y| {
                    acc = acc.wrapping_add(x ^ y);
                    true
                });
            }
            black_box(acc)
        })
    });
    g.finish();
}

/// A 720-beam scan whose ranges vary like a room: walls at 3–12 m, some max-range readings.
fn room_scan() -> Scan {
    let ranges = (0..720)
        .map(|i| {
            let a = i as f64 * std::f64::consts::TAU / 720.0;
            if i % 97 == 0 {
                f32::NAN
            } else {
                (7.5 + 4.5 * (3.0 * a).sin()) as f32
            }
        })
        .collect();
    Scan {
        angle_min: -std::f64::consts::PI,
        angle_increment: std::f64::consts::TAU / 720.0,
        range_min: 0.1,
        range_max: 12.0,
        ranges,
    }
}

/// 720 beams, 12 m, 0.05 m cells, into a map that already holds the area (the steady state of
/// an exploring robot), and into an empty map.
fn bench_insert_scan(c: &mut Criterion) {
    let full = Scan {
        ranges: vec![f32::INFINITY; 720],
        ..room_scan()
    };
    let room = room_scan();
    let mut g = c.benchmark_group("occupancy");
    g.throughput(Throughput::Elements(720));
    let mut map = OccupancyMap::new(0.05, [0.0, 0.0]).unwrap();
    let mut k = 0u32;
    g.bench_function("insert_scan_720_beams_12m_warm", |b| {
        b.iter(|| {
            // Small pose changes, as between consecutive scans.
            k = k.wrapping_add(1);
            let pose = [
                (k % 7) as f64 * 0.01,
                (k % 5) as f64 * 0.01,
                (k % 11) as f64 * 0.002,
            ];
            black_box(map.insert_scan(RobotId(0), pose, &room).unwrap())
        })
    });
    g.bench_function("insert_scan_720_beams_12m_maxrange_warm", |b| {
        b.iter(|| black_box(map.insert_scan(RobotId(0), [0.0, 0.0, 0.0], &full).unwrap()))
    });
    g.bench_function("insert_scan_720_beams_12m_cold", |b| {
        b.iter_batched(
            || OccupancyMap::new(0.05, [0.0, 0.0]).unwrap(),
            |mut m| black_box(m.insert_scan(RobotId(0), [0.0, 0.0, 0.0], &room).unwrap()),
            BatchSize::LargeInput,
        )
    });
    g.finish();
}

/// Applying 64 tile deltas (a robot's 12 m neighbourhood) from one peer into a fresh map.
fn bench_merge(c: &mut Criterion) {
    let mut src = OccupancyMap::new(0.05, [0.0, 0.0]).unwrap();
    for i in 0..16 {
        let pose = [(i % 4) as f64 * 4.0, (i / 4) as f64 * 4.0, 0.0];
        src.insert_scan(RobotId(7), pose, &room_scan()).unwrap();
    }
    let deltas: Vec<TileDelta> = src
        .deltas_since(RobotId(7), 0)
        .into_iter()
        .take(64)
        .collect();
    assert_eq!(deltas.len(), 64);
    let mut g = c.benchmark_group("merge");
    g.throughput(Throughput::Elements(64));
    g.bench_function("apply_64_tile_deltas", |b| {
        b.iter_batched(
            || OccupancyMap::new(0.05, [0.0, 0.0]).unwrap(),
            |mut m| {
                for d in &deltas {
                    m.apply_delta(d).unwrap();
                }
                m
            },
            BatchSize::LargeInput,
        )
    });
    g.finish();
}

criterion_group!(
    occupancy_benches,
    bench_raycast,
    bench_insert_scan,
    bench_merge
);
criterion_main!(occupancy_benches);
