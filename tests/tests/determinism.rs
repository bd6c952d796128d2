//! The lockstep simulator is deterministic: the same bench twice gives byte-identical
//! `report.json` once the wall-clock field is removed, whatever the number of worker threads,
//! runs side by side or one run's agents side by side.
#![allow(clippy::unwrap_used)]

use std::path::PathBuf;

use cairn_coordinator::logic::{CoordinatorConfig, Strategy};
use cairn_lockstep::bench::{BenchConfig, run};
use cairn_lockstep::report::strip_wall_clock;

fn repo_map(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(rel)
}

/// A bench on the repository map `map` on two threads into `out`, as the tests below share it.
fn bench_on(
    map: &str,
    out: PathBuf,
    (robots, strategies, seeds): (usize, Vec<Strategy>, Vec<u64>),
    max_time: f64,
    command: &str,
) -> BenchConfig {
    BenchConfig {
        robots,
        strategies,
        seeds,
        max_time,
        threads: 2,
        command: command.to_owned(),
        ..BenchConfig::new(repo_map(map), out)
    }
}

/// The runs of the bench written into `dir`, as JSON.
fn runs_in(dir: &std::path::Path) -> Vec<serde_json::Value> {
    let report = std::fs::read_to_string(dir.join("report.json")).unwrap();
    serde_json::from_str(&report).unwrap()
}

fn bench_into(dir: &std::path::Path, threads: usize) -> String {
    bench_of(
        dir,
        threads,
        2,
        vec![Strategy::Hungarian, Strategy::Nearest],
        vec![3, 4],
    )
}

fn bench_of(
    dir: &std::path::Path,
    threads: usize,
    robots: usize,
    strategies: Vec<Strategy>,
    seeds: Vec<u64>,
) -> String {
    bench_with(dir, threads, robots, strategies, seeds, None)
}

fn bench_with(
    dir: &std::path::Path,
    threads: usize,
    robots: usize,
    strategies: Vec<Strategy>,
    seeds: Vec<u64>,
    coordinator: Option<CoordinatorConfig>,
) -> String {
    let cfg = BenchConfig {
        robots,
        strategies,
        seeds,
        // 20 sim seconds keep the test fast.
        max_time: 20.0,
        threads,
        command: "determinism test".to_owned(),
        coordinator,
        // A real office map (384×384 at 0.05 m).
        ..BenchConfig::new(
            repo_map("maps/turtlebot3/maps/map_office_raw.yaml"),
            dir.to_owned(),
        )
    };
    run(&cfg).unwrap();
    std::fs::read_to_string(dir.join("report.json")).unwrap()
}

#[test]
fn same_bench_twice_gives_the_same_report() {
    let base = std::env::temp_dir().join(format!("cairn-determinism-{}", std::process::id()));
    let a = bench_into(&base.join("a"), 1);
    let b = bench_into(&base.join("b"), 2);
    let (a, b) = (strip_wall_clock(&a).unwrap(), strip_wall_clock(&b).unwrap());
    assert_eq!(a, b);
    // The report is about something: the robots moved and saw part of the map.
    let runs: Vec<serde_json::Value> = serde_json::from_str(&a).unwrap();
    assert_eq!(runs.len(), 4);
    for r in &runs {
        assert!(r["coverage"].as_f64().unwrap() > 0.05, "{r}");
        assert!(r["distance"].as_f64().unwrap() > 0.1, "{r}");
    }
    std::fs::remove_dir_all(&base).unwrap();
}

#[test]
fn one_runs_agents_side_by_side_give_the_same_report() {
    // One run and three threads: its three robots step in blocks of two and one.
    let base =
        std::env::temp_dir().join(format!("cairn-determinism-agents-{}", std::process::id()));
    let one = |dir: &str, threads| {
        bench_of(
            &base.join(dir),
            threads,
            3,
            vec![Strategy::Hungarian],
            vec![5],
        )
    };
    let (a, b) = (one("a", 1), one("b", 3));
    let (a, b) = (strip_wall_clock(&a).unwrap(), strip_wall_clock(&b).unwrap());
    assert_eq!(a, b);
    let runs: Vec<serde_json::Value> = serde_json::from_str(&a).unwrap();
    assert_eq!(runs.len(), 1);
    assert!(runs[0]["distance"].as_f64().unwrap() > 0.1, "{}", runs[0]);
    std::fs::remove_dir_all(&base).unwrap();
}

#[test]
fn a_coordinator_config_reaches_every_run() {
    // `bench --coordinator-config`: rounds every 8 s instead of 2 (and no early ones) give a
    // 20 s run fewer rounds.
    let base =
        std::env::temp_dir().join(format!("cairn-determinism-config-{}", std::process::id()));
    let rounds = |dir: &str, coordinator| {
        let r = bench_with(
            &base.join(dir),
            1,
            2,
            vec![Strategy::Hungarian],
            vec![3],
            coordinator,
        );
        let runs: Vec<serde_json::Value> = serde_json::from_str(&r).unwrap();
        runs[0]["rounds"].as_u64().unwrap()
    };
    let slow = CoordinatorConfig {
        round_period: 8.0,
        min_round_interval: 8.0,
        ..CoordinatorConfig::default()
    };
    let (default, slowed) = (rounds("a", None), rounds("b", Some(slow)));
    assert!(slowed <= 3 && default > slowed, "{default} {slowed}");
    std::fs::remove_dir_all(&base).unwrap();
}

#[test]
fn no_run_beats_the_coverage_bound() {
    // The bound is what any fleet could do at best (`World::coverage_bound`); real runs, which
    // turn, avoid each other and must find the maze's dead ends, take longer. Both seeds start
    // in the maze's largest region (15 602 reachable cells); the agents map at the maze's own
    // 0.15 m, which keeps the runs short (all four reach 99 % in 220-400 s).
    let base = std::env::temp_dir().join(format!("cairn-bound-{}", std::process::id()));
    let cfg = BenchConfig {
        agent_resolution: Some(0.15),
        ..bench_on(
            "maps/derived/maze-49-x4.yaml",
            base.clone(),
            (4, vec![Strategy::Hungarian, Strategy::Nearest], vec![7, 3]),
            600.0,
            "bound test",
        )
    };
    run(&cfg).unwrap();
    let runs = runs_in(&base);
    assert_eq!(runs.len(), 4);
    for r in &runs {
        for level in ["t50", "t90", "t99"] {
            let t = r[level].as_f64().unwrap();
            let bound = r[format!("{level}_bound").as_str()].as_f64().unwrap();
            assert!(bound > 0.0 && t >= bound, "{level}: {r}");
        }
    }
    let md = std::fs::read_to_string(base.join("report.md")).unwrap();
    assert!(md.contains("## Against the lower bound"), "{md}");
    std::fs::remove_dir_all(&base).unwrap();
}

#[test]
fn config_files_reach_every_run() {
    // A slower vehicle (world file) halves the speed the bound assumes, so every bound doubles
    // exactly; slower agents (agent file) drive less; fewer beams at a lower rate see less.
    let base = std::env::temp_dir().join(format!("cairn-cfgfiles-{}", std::process::id()));
    let bench = |dir: &str, agent: Option<&str>, world: Option<&str>| -> Vec<serde_json::Value> {
        let agent = agent.map(|t| cairn_agent::config::AgentFile::parse(t, dir).unwrap());
        let cfg = BenchConfig {
            node: agent.as_ref().map(|f| f.node_config()),
            agent: agent.map(|f| f.agent),
            world: world.map(|t| cairn_lockstep::world::WorldFile::parse(t, dir).unwrap()),
            ..bench_on(
                "maps/derived/maze-49-x4.yaml",
                base.join(dir),
                (2, vec![Strategy::Hungarian], vec![3]),
                30.0,
                "config files test",
            )
        };
        run(&cfg).unwrap();
        runs_in(&base.join(dir))
    };
    let plain = &bench("plain", None, None)[0];
    // The agents' default speed limit is 0.5 m/s, the vehicles' 1.0: the bound uses 0.5.
    let slow_vehicle = &bench("vehicle", None, Some("[vehicle]\nmax_v = 0.25\n"))[0];
    for level in ["t50_bound", "t90_bound", "t99_bound"] {
        let (a, b) = (
            plain[level].as_f64().unwrap(),
            slow_vehicle[level].as_f64().unwrap(),
        );
        assert_eq!(b, 2.0 * a, "{level}");
    }
    let slow_agents = &bench("agent", Some("[agent.motion]\nmax_v = 0.2\n"), None)[0];
    let (d_plain, d_slow) = (
        plain["distance"].as_f64().unwrap(),
        slow_agents["distance"].as_f64().unwrap(),
    );
    let limit = 2.0 * 0.2 * slow_agents["sim_seconds"].as_f64().unwrap();
    assert!(
        d_slow <= limit + 1e-9 && d_slow < d_plain,
        "{d_slow} {d_plain} {limit}"
    );
    let weak_laser = &bench(
        "laser",
        None,
        Some("scan_rate = 5.0\n[laser]\nbeams = 30\n"),
    )[0];
    let (c_plain, c_weak) = (
        plain["coverage"].as_f64().unwrap(),
        weak_laser["coverage"].as_f64().unwrap(),
    );
    assert!(c_weak < c_plain, "{c_weak} {c_plain}");
    std::fs::remove_dir_all(&base).unwrap();
}

#[test]
fn a_coarse_world_is_mapped_at_the_agents_resolution() {
    // Moving AI rooms of 7 × 7 cells with one-cell doors, drawn at 0.8 m per cell: 0.8 m doors,
    // twice a robot's diameter. Mapped at the world's cell size any inflation closed them and
    // the robots ended "explored" in their first room at 4 % coverage; at the agents' own 0.05 m
    // a door is 16 cells and the fleet moves on from room to room.
    let base = std::env::temp_dir().join(format!("cairn-coarse-{}", std::process::id()));
    let cfg = BenchConfig {
        resolution: Some(0.8),
        ..bench_on(
            "maps/pibt2_movingai/map/room-64-64-8.map",
            base.clone(),
            (4, vec![Strategy::Hungarian], vec![1]),
            60.0,
            "coarse world test",
        )
    };
    run(&cfg).unwrap();
    let runs = runs_in(&base);
    let r = &runs[0];
    assert_eq!(r["ended"], "max_time", "{r}");
    // One room of the 64 is under 2 % of the map; the fleet saw a third of it in 60 s.
    assert!(r["coverage"].as_f64().unwrap() > 0.2, "{r}");
    std::fs::remove_dir_all(&base).unwrap();
}
