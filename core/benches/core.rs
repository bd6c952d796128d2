//! Criterion benchmarks for the pure core. Run with `cargo bench -p cairn-core`.
#![allow(clippy::unwrap_used)]

use std::hint::black_box;

use cairn_core::RobotId;
use cairn_core::occupancy::{OccupancyMap, Scan, TileDelta};
use cairn_core::raycast::traverse;
use criterion::measurement::{Measurement, ValueFormatter, WallTime};
use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};

/// CPU time of the benchmark thread (`CLOCK_THREAD_CPUTIME_ID`, nanoseconds).
///
/// The machines these benches run on are often shared with parallel builds; wall time then
/// counts the time other processes hold the core, CPU time does not. (An earlier version read
/// `/proc/thread-self/schedstat`, which some kernels update only at scheduler ticks: an
/// iteration under a tick then measured zero and criterion refused the benchmark.)
struct CpuTime;

/// Wall time's formatter, reused: both measure nanoseconds.
static WALL: WallTime = WallTime;

fn thread_cpu_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec for the duration of the call, and
    // CLOCK_THREAD_CPUTIME_ID is a clock every supported platform has.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    if rc != 0 {
        return 0;
    }
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

impl Measurement for CpuTime {
    type Intermediate = u64;
    type Value = u64;
    fn start(&self) -> u64 {
        thread_cpu_ns()
    }
    fn end(&self, i: u64) -> u64 {
        thread_cpu_ns().saturating_sub(i)
    }
    fn add(&self, a: &u64, b: &u64) -> u64 {
        a + b
    }
    fn zero(&self) -> u64 {
        0
    }
    fn to_f64(&self, v: &u64) -> f64 {
        *v as f64
    }
    fn formatter(&self) -> &dyn ValueFormatter {
        WALL.formatter()
    }
}

/// Ray traversal throughput in cells: 720 rays of 240 cells (12 m at 5 cm) around a point.
fn bench_raycast<M: Measurement>(c: &mut Criterion<M>) {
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
fn bench_insert_scan<M: Measurement>(c: &mut Criterion<M>) {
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
fn bench_merge<M: Measurement>(c: &mut Criterion<M>) {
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
    // Steady state: newer versions of tiles the map already holds, alternating between two
    // contents so that cells really change.
    let mut later = OccupancyMap::new(0.05, [0.0, 0.0]).unwrap();
    for i in 0..16 {
        let pose = [(i % 4) as f64 * 4.0 + 0.3, (i / 4) as f64 * 4.0 - 0.2, 0.4];
        later.insert_scan(RobotId(7), pose, &room_scan()).unwrap();
    }
    let mut alt: Vec<TileDelta> = deltas
        .iter()
        .map(|d| {
            later
                .tile_delta(d.robot, d.tile)
                .unwrap_or_else(|| d.clone())
        })
        .collect();
    let mut cur = deltas.clone();
    let mut warm = OccupancyMap::new(0.05, [0.0, 0.0]).unwrap();
    let mut version = 1_000u64;
    g.bench_function("apply_64_tile_deltas_warm", |b| {
        b.iter(|| {
            std::mem::swap(&mut cur, &mut alt);
            version += 1;
            for d in cur.iter_mut() {
                d.version = version;
                warm.apply_delta(d).unwrap();
            }
        })
    });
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

// ---- frontiers, planning, information gain --------------------------------------------------

mod exploration {
    use std::hint::black_box;

    use cairn_core::frontier::{CellRect, FrontierConfig, FrontierMap, find_frontier_cells};
    use cairn_core::ig::{BeamFan, IgScratch, SensorSpec, information_gain, score_targets};
    use cairn_core::planning::{CostField, UnknownPolicy, astar, inflate};
    use cairn_core::{Cell, Grid, GridGeometry};
    use criterion::{BenchmarkId, Criterion};

    pub const SIDE: u32 = 2000;
    const RES: f64 = 0.05;
    /// Room pitch (cells), wall thickness, door width.
    const ROOM: u32 = 100;
    const WALL: u32 = 3;
    const DOOR: u32 = 24;

    /// Walls of a grid of rooms with a door in each wall: true where occupied.
    fn is_wall(x: u32, y: u32) -> bool {
        let (rx, ry) = (x % ROOM, y % ROOM);
        let (cx, cy) = (x / ROOM, y / ROOM);
        // Doors sit at a room-dependent offset so corridors do not line up perfectly.
        let door_x = 20 + (cx * 37 + cy * 11) % (ROOM - DOOR - 40);
        let door_y = 20 + (cx * 13 + cy * 29) % (ROOM - DOOR - 40);
        let h_wall = ry < WALL && !(rx >= door_x && rx < door_x + DOOR);
        let v_wall = rx < WALL && !(ry >= door_y && ry < door_y + DOOR);
        // Every fourth room has a pillar in the middle.
        let pillar =
            (cx + cy).is_multiple_of(4) && (45..55).contains(&rx) && (45..55).contains(&ry);
        h_wall || v_wall || pillar || x < WALL || y < WALL || x >= SIDE - WALL || y >= SIDE - WALL
    }

    /// Known region: left of a wavy boundary, minus a shadow patch in every fifth room.
    fn is_known(x: u32, y: u32, shift: i64) -> bool {
        let boundary = 1100.0 + 200.0 * (y as f64 / 150.0).sin() + shift as f64;
        let (rx, ry) = (x % ROOM, y % ROOM);
        let shadow = ((x / ROOM) * 3 + (y / ROOM)).is_multiple_of(5)
            && rx > 70
            && ry > 70
            && rx < 92
            && ry < 92;
        (x as f64) < boundary && !shadow
    }

    pub fn geometry() -> GridGeometry {
        GridGeometry::new(SIDE, SIDE, RES, [-50.0, -50.0])
    }

    /// The rooms map with the known region pushed right by `shift` cells inside `reveal`.
    pub fn snapshot(shift: i64, reveal: Option<CellRect>) -> Grid<Cell> {
        let g = geometry();
        let mut data = Vec::with_capacity(g.len());
        for y in 0..SIDE {
            for x in 0..SIDE {
                let inside = reveal.is_some_and(|r| {
                    (x as i64) >= r.x0
                        && (x as i64) < r.x1
                        && (y as i64) >= r.y0
                        && (y as i64) < r.y1
                });
                let known = is_known(x, y, if inside { shift } else { 0 });
                data.push(match (known, is_wall(x, y)) {
                    (false, _) => Cell::Unknown,
                    (true, true) => Cell::Occupied,
                    (true, false) => Cell::Free,
                });
            }
        }
        Grid::from_vec(g, data).unwrap()
    }

    pub fn logodds(grid: &Grid<Cell>) -> Grid<f32> {
        grid.map(|c| match c {
            Cell::Unknown => 0.0,
            Cell::Free => -4.0,
            Cell::Occupied => 4.0,
        })
    }

    /// A 12 m scan's dirty rectangle (480×480 cells) straddling the known/unknown boundary.
    pub fn scan_rect() -> CellRect {
        CellRect {
            x0: 900,
            y0: 760,
            x1: 1380,
            y1: 1240,
        }
    }

    pub fn bench(c: &mut Criterion) {
        let before = snapshot(0, None);
        let after = snapshot(120, Some(scan_rect()));
        let cfg = FrontierConfig::default();

        let mut group = c.benchmark_group("frontier");
        group.sample_size(20);
        group.bench_function("detect_full_2000", |b| {
            b.iter(|| black_box(find_frontier_cells(black_box(&before)).unwrap().len()))
        });
        group.bench_function("map_new_2000", |b| {
            b.iter(|| black_box(FrontierMap::new(black_box(&before)).unwrap().len()))
        });
        let mut map = FrontierMap::new(&before).unwrap();
        let mut flip = false;
        group.bench_function("update_incremental_480", |b| {
            // Alternate between the two snapshots so the scan really flips frontier cells.
            b.iter(|| {
                flip = !flip;
                let g = if flip { &after } else { &before };
                map.update(g, scan_rect()).unwrap();
            })
        });
        let map = FrontierMap::new(&before).unwrap();
        group.bench_function("targets_full_recluster_2000", |b| {
            b.iter(|| black_box(map.targets(&before, &cfg).unwrap().len()))
        });
        group.finish();

        let trav = inflate(&before, 0.2, UnknownPolicy::Blocked).unwrap();
        let start = (550, 530);
        let mut group = c.benchmark_group("planning");
        group.sample_size(10);
        group.bench_function("inflate_2000_r0.2", |b| {
            b.iter(|| black_box(inflate(&before, 0.2, UnknownPolicy::Blocked).unwrap()))
        });
        group.bench_function("cost_field_2000", |b| {
            b.iter(|| black_box(CostField::compute(&trav, start).unwrap().cost(1000, 1000)))
        });
        let field = CostField::compute(&trav, start).unwrap();
        let goal = (1030, 1430);
        group.bench_function("astar_2000_far", |b| {
            b.iter(|| black_box(astar(&trav, start, goal).unwrap().map(|p| p.cost)))
        });
        group.bench_function("path_extract", |b| {
            b.iter(|| black_box(field.path_to(goal).map(|p| p.cells.len())))
        });
        group.finish();

        let lo = logodds(&before);
        let targets = map.targets(&before, &cfg).unwrap();
        let viewpoints: Vec<[f64; 3]> = targets
            .iter()
            .filter_map(|t| t.viewpoint)
            .take(100)
            .map(|v| [v.world[0], v.world[1], 0.0])
            .collect();
        assert_eq!(
            viewpoints.len(),
            100,
            "the bench map must offer 100 viewpoints"
        );
        let mut group = c.benchmark_group("ig");
        group.sample_size(20);
        for skip in [false, true] {
            let sensor = SensorSpec {
                skip_shadowed: skip,
                ..SensorSpec::default()
            };
            let mut scratch = IgScratch::new();
            let name = if skip { "skip_shadowed" } else { "exact" };
            group.bench_with_input(
                BenchmarkId::new("100_viewpoints_360_beams_8m", name),
                &sensor,
                |b, s| {
                    b.iter(|| {
                        viewpoints
                            .iter()
                            .map(|p| information_gain(&lo, *p, s, &mut scratch).unwrap())
                            .sum::<f64>()
                    })
                },
            );
        }
        {
            let sensor = SensorSpec::default();
            let g = lo.geometry();
            let mut fan = BeamFan::new(&sensor, g.resolution).unwrap();
            fan.set_width(g.width);
            let cells: Vec<(i64, i64)> = viewpoints
                .iter()
                .map(|p| g.world_to_cell(p[0], p[1]))
                .collect();
            let mut scratch = IgScratch::new();
            group.bench_function(
                BenchmarkId::new("100_viewpoints_360_beams_8m", "fan"),
                |b| {
                    b.iter(|| {
                        cells
                            .iter()
                            .map(|&c| fan.gain(&lo, c, &mut scratch).unwrap())
                            .sum::<f64>()
                    })
                },
            );
        }
        let sensor = SensorSpec::default();
        let mut scratch = IgScratch::new();
        group.bench_function("score_all_targets", |b| {
            b.iter(|| {
                black_box(
                    score_targets(&targets, &field, &lo, &sensor, 0.5, &mut scratch)
                        .unwrap()
                        .len(),
                )
            })
        });
        group.finish();
    }

    /// CPU time this thread has run, from Linux's scheduler statistics; `None` elsewhere.
    fn thread_cpu_ns() -> Option<u64> {
        let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
        s.split_whitespace().next()?.parse().ok()
    }

    /// Mean on-CPU time of `f` over `iters` runs, milliseconds. Wall-clock figures from
    /// criterion are inflated when other builds share the cores; time spent on the CPU is not
    /// (beyond cache effects), so both are printed.
    fn cpu_ms(iters: u32, mut f: impl FnMut()) -> String {
        f();
        let Some(t0) = thread_cpu_ns() else {
            return "n/a".into();
        };
        for _ in 0..iters {
            f();
        }
        match thread_cpu_ns() {
            Some(t1) => format!("{:.3} ms", (t1 - t0) as f64 / iters as f64 / 1e6),
            None => "n/a".into(),
        }
    }

    /// Prints the sizes the benches work on and the accuracy of the beam-skipping speed-up, so
    /// the figures can be read in context.
    pub fn report() {
        let before = snapshot(0, None);
        let cells = find_frontier_cells(&before).unwrap();
        let map = FrontierMap::new(&before).unwrap();
        let targets = map.targets(&before, &FrontierConfig::default()).unwrap();
        let trav = inflate(&before, 0.2, UnknownPolicy::Blocked).unwrap();
        let field = CostField::compute(&trav, (550, 530)).unwrap();
        let g = before.geometry();
        let reachable = (0..g.len())
            .filter(|&i| {
                let (x, y) = g.coords(i);
                field.cost(x as i64, y as i64).is_finite()
            })
            .count();
        let lo = logodds(&before);
        let mut scratch = IgScratch::new();
        let (mut exact, mut skip, mut worst) = (0.0, 0.0, 0.0f64);
        for t in targets.iter().filter_map(|t| t.viewpoint).take(100) {
            let p = [t.world[0], t.world[1], 0.0];
            let e = information_gain(&lo, p, &SensorSpec::default(), &mut scratch).unwrap();
            let s = information_gain(
                &lo,
                p,
                &SensorSpec {
                    skip_shadowed: true,
                    ..SensorSpec::default()
                },
                &mut scratch,
            )
            .unwrap();
            exact += e;
            skip += s;
            worst = worst.max((e - s) / e.max(1e-9));
        }
        eprintln!(
            "bench map {SIDE}x{SIDE}: {} frontier cells, {} targets ({} with viewpoints), {} cells reachable from (550, 530); \
             IG over 100 viewpoints exact {exact:.0} bits, skip_shadowed {skip:.0} bits ({:.2}% less, worst viewpoint {:.2}% less)",
            cells.len(),
            targets.len(),
            targets.iter().filter(|t| t.viewpoint.is_some()).count(),
            reachable,
            100.0 * (exact - skip) / exact,
            100.0 * worst,
        );
        let after = snapshot(120, Some(scan_rect()));
        let mut fm = FrontierMap::new(&before).unwrap();
        let mut flip = false;
        let update = cpu_ms(200, || {
            flip = !flip;
            fm.update(if flip { &after } else { &before }, scan_rect())
                .unwrap();
        });
        let recluster = cpu_ms(20, || {
            black_box(map.targets(&before, &FrontierConfig::default()).unwrap());
        });
        let detect = cpu_ms(5, || {
            black_box(find_frontier_cells(&before).unwrap());
        });
        let field_ms = cpu_ms(3, || {
            black_box(CostField::compute(&trav, (550, 530)).unwrap());
        });
        let inflate_ms = cpu_ms(3, || {
            black_box(inflate(&before, 0.2, UnknownPolicy::Blocked).unwrap());
        });
        let vps: Vec<[f64; 3]> = targets
            .iter()
            .filter_map(|t| t.viewpoint)
            .take(100)
            .map(|v| [v.world[0], v.world[1], 0.0])
            .collect();
        let ig_ms = cpu_ms(3, || {
            for p in &vps {
                black_box(information_gain(&lo, *p, &SensorSpec::default(), &mut scratch).unwrap());
            }
        });
        eprintln!(
            "on-CPU time per operation: incremental update (480x480 dirty) {update}; full re-cluster {recluster}; \
             full detection {detect}; cost field {field_ms}; inflation {inflate_ms}; IG 100 viewpoints {ig_ms}"
        );
    }
}

fn bench_exploration(c: &mut Criterion) {
    // `--test` (CI's smoke run) only checks that each bench runs once; the report's timing
    // loops would just slow it down.
    if !std::env::args().any(|a| a == "--test") {
        exploration::report();
    }
    exploration::bench(c);
}

criterion_group!(exploration_benches, bench_exploration);
criterion_group! {
    name = occupancy_benches;
    config = Criterion::default().with_measurement(CpuTime);
    targets = bench_raycast, bench_insert_scan, bench_merge
}
criterion_main!(occupancy_benches, exploration_benches);
