//! The lockstep simulator is deterministic: the same bench twice gives byte-identical
//! `report.json` once the wall-clock field is removed, whatever the number of worker threads.
#![allow(clippy::unwrap_used)]

use std::path::PathBuf;

use cairn_coordinator::logic::Strategy;
use cairn_sim::bench::{BenchConfig, run};
use cairn_sim::report::strip_wall_clock;

fn repo_map(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(rel)
}

fn bench_into(dir: &std::path::Path, threads: usize) -> String {
    let cfg = BenchConfig {
        // A real office map (384×384 at 0.05 m); 20 sim seconds keep the test fast.
        map: repo_map("maps/turtlebot3/maps/map_office_raw.yaml"),
        resolution: None,
        robots: 2,
        strategies: vec![Strategy::Hungarian, Strategy::Nearest],
        seeds: vec![3, 4],
        out: dir.to_owned(),
        max_time: 20.0,
        threads,
        progress: false,
        command: "determinism test".to_owned(),
        net: Default::default(),
        trace: false,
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
