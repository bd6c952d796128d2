//! Agents with their own SLAM in the lockstep simulator: the simulator gives each robot its
//! start once and no localisation after; the fleet still maps the office, its pose errors are
//! reported (and small), and the run is as deterministic as any other.
#![allow(clippy::unwrap_used)]

use std::path::PathBuf;

use cairn_agent::logic::Localization;
use cairn_coordinator::logic::Strategy;
use cairn_lockstep::bench::{BenchConfig, run};
use cairn_lockstep::report::strip_wall_clock;

fn bench(dir: &std::path::Path, threads: usize, localization: Localization) -> String {
    let cfg = BenchConfig {
        robots: 2,
        strategies: vec![Strategy::Hungarian],
        seeds: vec![3],
        max_time: 30.0,
        threads,
        command: "slam test".to_owned(),
        localization: Some(localization),
        ..BenchConfig::new(
            PathBuf::from(env!("CARGO_MANIFEST_DIR"))
                .join("../maps/turtlebot3/maps/map_office_raw.yaml"),
            dir.to_owned(),
        )
    };
    run(&cfg).unwrap();
    std::fs::read_to_string(dir.join("report.json")).unwrap()
}

#[test]
fn a_fleet_on_its_own_slam_maps_the_office_and_reports_its_pose_errors() {
    let base = std::env::temp_dir().join(format!("cairn-slam-{}", std::process::id()));
    let a = bench(&base.join("a"), 1, Localization::Slam);
    let b = bench(&base.join("b"), 2, Localization::Slam);
    let (a, b) = (strip_wall_clock(&a).unwrap(), strip_wall_clock(&b).unwrap());
    assert_eq!(a, b, "deterministic");
    let runs: Vec<serde_json::Value> = serde_json::from_str(&a).unwrap();
    let r = &runs[0];
    assert_eq!(r["localization"], "slam");
    assert!(r["coverage"].as_f64().unwrap() > 0.5, "{r}");
    // Measured: coverage 0.975, fleet ATE 0.006 m (the simulator's localisation, truth plus
    // its noise, is 0.029 m off), RPE 0.006 m, map accuracy 0.980 (0.950 on that localisation).
    let ate = r["ate_rmse"].as_f64().unwrap();
    assert!(ate < 0.05, "{r}");
    assert_eq!(r["ate_rmse_robots"].as_array().unwrap().len(), 2, "{r}");
    assert!(r["rpe_rmse"].as_f64().unwrap() < 0.05, "{r}");
    let accuracy = r["map_accuracy"].as_f64().unwrap();
    assert!(accuracy > 0.95, "{r}");
    // The same seed on the simulator's localisation: its noise is what the agents map with.
    let t = bench(&base.join("t"), 2, Localization::External);
    let t: Vec<serde_json::Value> = serde_json::from_str(&t).unwrap();
    assert_eq!(t[0]["localization"], "truth");
    assert!(t[0]["ate_rmse"].as_f64().unwrap() > ate, "{}", t[0]);
    std::fs::remove_dir_all(&base).unwrap();
}
