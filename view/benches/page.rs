//! The page under load, measured in headless Chromium (a bench that prints a table, not a
//! timed test): `cargo bench -p cairn-view --features browser --bench page`.
//!
//! - latency: 4 robots each publish a new tile every 100 ms for 20 s, stamped with the UNIX time
//!   of publication; the page records, for each tile, the time from that stamp to the frame
//!   that drew it (`window.cairnLatency`). p50, p99, max.
//! - scale: 100 robots on 2000 × 2000 cells (0.05 m: 32 × 32 tiles, all mapped first), each
//!   publishing its pose at 10 Hz, a changed tile every 0.5 s, a status every 1 s, a bid of 20
//!   targets every 2 s; an assignment of 100 entries every 2 s. The page redraws every frame
//!   (`?animate`): frames per second over 10 s, and the view process's CPU over the same time.
//!
//! Figures and the machine they were taken on: `docs/view.md`.
#![allow(clippy::unwrap_used)]

#[path = "../tests/support/mod.rs"]
mod support;

use std::time::{Duration, Instant};

use cairn_core::RobotId;
use cairn_core::occupancy::{TILE_CELLS, TileDelta, TileKey};
use cairn_proto::keys::{self, RobotTopic};
use cairn_proto::v1;
use cairn_transport::unix_now;
use support::chromium::Browser;
use support::{ScriptedFleet, ViewProcess};

fn tile(fleet: &ScriptedFleet, robot: u32, x: i32, y: i32, version: u64) -> v1::TileDelta {
    let mut cells = vec![-2000i16; TILE_CELLS];
    // Some walls, so a tile is not one run.
    for (i, c) in cells.iter_mut().enumerate() {
        if (i + version as usize).is_multiple_of(97) {
            *c = 3000;
        }
    }
    let d = TileDelta {
        robot: RobotId(robot),
        tile: TileKey { x, y },
        version,
        cells: cells.into_boxed_slice(),
    };
    cairn_transport::wire::tile_to_wire(&d, fleet.link().header("x", unix_now()), 0.05)
}

/// CPU seconds (user + system) of process `pid` so far.
fn cpu_seconds(pid: u32) -> f64 {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap();
    // Fields after the command name's closing parenthesis; utime and stime are 14 and 15.
    let rest = &stat[stat.rfind(')').unwrap() + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f[11].parse::<f64>().unwrap() + f[12].parse::<f64>().unwrap();
    // SAFETY: sysconf has no memory effects.
    let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) } as f64;
    ticks / hz
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i]
}

async fn latency(dir: &std::path::Path) {
    let fleet = ScriptedFleet::start("latency", 4).await;
    let view = ViewProcess::start(
        &["--connect", &fleet.endpoint, "--fleet", "latency"],
        &dir.join("latency-view.log"),
    );
    let mut page = Browser::open(&view.url, &dir.join("latency-profile"));
    page.wait_stats("s.snapshots === '1'", Duration::from_secs(30));
    let f = fleet.fleet.clone();
    let mut every = tokio::time::interval(Duration::from_millis(100));
    for k in 0..200u32 {
        every.tick().await;
        for r in 0..4u32 {
            let t = tile(&fleet, r, (k % 60) as i32, r as i32, u64::from(k) + 1);
            fleet
                .put(&keys::robot(&f, r, RobotTopic::MapTiles), &t)
                .await;
        }
    }
    // The last tiles drawn.
    page.wait_stats("+s.tiles >= 240", Duration::from_secs(30));
    let lat = page.eval("JSON.stringify(window.cairnLatency)");
    let mut v: Vec<f64> = serde_json::from_str(lat.as_str().unwrap()).unwrap();
    v.sort_by(f64::total_cmp);
    println!(
        "| tile publication → drawn | {} tiles | p50 {:.1} ms | p99 {:.1} ms | max {:.1} ms |",
        v.len(),
        1e3 * percentile(&v, 0.5),
        1e3 * percentile(&v, 0.99),
        1e3 * v.last().copied().unwrap_or(f64::NAN)
    );
    drop(page);
    view.stop();
}

async fn scale(dir: &std::path::Path) {
    const ROBOTS: u32 = 100;
    const SIDE: i32 = 32; // 32 × 64 = 2048 cells ≥ 2000
    let fleet = ScriptedFleet::start("scale", ROBOTS).await;
    let view = ViewProcess::start(
        &["--connect", &fleet.endpoint, "--fleet", "scale"],
        &dir.join("scale-view.log"),
    );
    let mut page = Browser::open(&format!("{}?animate", view.url), &dir.join("scale-profile"));
    page.wait_stats("s.snapshots === '1'", Duration::from_secs(30));
    let f = fleet.fleet.clone();
    // The whole map first.
    for i in 0..SIDE * SIDE {
        let r = (i as u32) % ROBOTS;
        let t = tile(&fleet, r, i % SIDE, i / SIDE, 1);
        fleet
            .put(&keys::robot(&f, r, RobotTopic::MapTiles), &t)
            .await;
    }
    page.wait_stats(
        &format!("+s.tiles >= {}", SIDE * SIDE),
        Duration::from_secs(120),
    );
    let started = Instant::now();
    let (mut cpu0, mut frames0, mut t_measure) = (None, 0.0, None);
    let mut every = tokio::time::interval(Duration::from_millis(100));
    let mut tick = 0u64;
    let mut fps = f64::NAN;
    let mut cpu = f64::NAN;
    while started.elapsed() < Duration::from_secs(20) {
        every.tick().await;
        tick += 1;
        let t = tick as f64 * 0.1;
        for r in 0..ROBOTS {
            let a = f64::from(r) * 0.0628 + t * 0.05;
            let (x, y) = (50.0 + 40.0 * a.cos(), 50.0 + 40.0 * a.sin());
            let pose = v1::Pose2D {
                x,
                y,
                yaw: cairn_core::geom::wrap_angle(a + std::f64::consts::FRAC_PI_2),
            };
            fleet
                .put(
                    &keys::robot(&f, r, RobotTopic::Pose),
                    &v1::PoseEstimate {
                        header: Some(fleet.link().header("x", unix_now())),
                        robot: r,
                        pose: Some(pose),
                        covariance: Some(v1::Covariance3 {
                            m: vec![0.01, 0.0, 0.0, 0.0, 0.01, 0.0, 0.0, 0.0, 0.01],
                        }),
                    },
                )
                .await;
            if (tick + u64::from(r)).is_multiple_of(5) {
                let i = ((tick as u32 * 7 + r * 13) % (SIDE * SIDE) as u32) as i32;
                let t = tile(&fleet, r, i % SIDE, i / SIDE, tick + 1);
                fleet
                    .put(&keys::robot(&f, r, RobotTopic::MapTiles), &t)
                    .await;
            }
            if (tick + u64::from(r)).is_multiple_of(10) {
                fleet
                    .put(
                        &keys::robot(&f, r, RobotTopic::Status),
                        &v1::RobotStatus {
                            header: Some(fleet.link().header("x", unix_now())),
                            robot: r,
                            state: v1::RobotState::Exploring as i32,
                            mode: v1::DecisionMode::Coordinated as i32,
                            pose: Some(pose),
                            ..Default::default()
                        },
                    )
                    .await;
            }
            if (tick + u64::from(r)).is_multiple_of(20) {
                let targets = (0..20u32)
                    .map(|j| v1::BidTarget {
                        id: j + 1,
                        centroid: Some(v1::Point2D {
                            x: x + f64::from(j),
                            y,
                        }),
                        viewpoint: Some(v1::Point2D {
                            x: x + f64::from(j),
                            y: y + 1.0,
                        }),
                        size: 10,
                        information_gain: 30.0,
                        path_cost: f64::from(j),
                        utility: 30.0 - f64::from(j),
                    })
                    .collect();
                fleet
                    .put(
                        &keys::robot(&f, r, RobotTopic::Bid),
                        &v1::BidReport {
                            header: Some(fleet.link().header("x", unix_now())),
                            robot: r,
                            epoch: 0,
                            round: 0,
                            map_stamp: 1.0,
                            position: Some(v1::Point2D { x, y }),
                            targets,
                            objective: 1,
                        },
                    )
                    .await;
            }
        }
        if tick.is_multiple_of(20) {
            let entries = (0..ROBOTS)
                .map(|r| v1::AssignmentEntry {
                    robot: r,
                    target_id: r,
                    viewpoint: Some(v1::Point2D {
                        x: 50.0,
                        y: 50.0 + f64::from(r) * 0.1,
                    }),
                    centroid: Some(v1::Point2D { x: 51.0, y: 50.0 }),
                })
                .collect();
            fleet
                .put(
                    &keys::assignment(&f),
                    &v1::Assignment {
                        header: Some(fleet.link().header("x", unix_now())),
                        coordinator: 0,
                        epoch: 1,
                        round: tick / 20,
                        entries,
                        unassigned: vec![],
                        released: vec![],
                        targets: ROBOTS,
                    },
                )
                .await;
        }
        // Measure over the last 10 s.
        if started.elapsed() >= Duration::from_secs(10) && cpu0.is_none() {
            cpu0 = Some(cpu_seconds(view.pid()));
            frames0 = page
                .eval("+document.getElementById('stats').dataset.frames")
                .as_f64()
                .unwrap();
            t_measure = Some(Instant::now());
        }
    }
    if let (Some(c0), Some(t0)) = (cpu0, t_measure) {
        let dt = t0.elapsed().as_secs_f64();
        let frames = page
            .eval("+document.getElementById('stats').dataset.frames")
            .as_f64()
            .unwrap();
        fps = (frames - frames0) / dt;
        cpu = (cpu_seconds(view.pid()) - c0) / dt;
    }
    let s = page.wait_stats("true", Duration::from_secs(5));
    page.screenshot(&dir.join("scale.png"));
    println!(
        "| 100 robots, 2000 × 2000 cells | {} tiles, {} robots drawn | {fps:.1} frames/s | view process {:.2} cores |",
        s["tiles"].as_str().unwrap_or("?"),
        s["robotsDrawn"]
            .as_str()
            .unwrap_or("")
            .split(',')
            .filter(|x| !x.is_empty())
            .count(),
        cpu
    );
    drop(page);
    view.stop();
}

#[tokio::main(flavor = "multi_thread", worker_threads = 2)]
async fn main() {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("bench-page");
    std::fs::create_dir_all(&dir).unwrap();
    println!("| what | load | | | |\n|---|---|---|---|---|");
    latency(&dir).await;
    scale(&dir).await;
}
