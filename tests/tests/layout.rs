//! The workspace's layering, checked by cargo itself: the pure crates (the agent and the
//! coordinator without their `live` shells, the lockstep simulation, SLAM, the ROS 2 codec) have neither an async
//! runtime nor zenoh anywhere in their dependency trees, so no code in them can reach the
//! network or the wall clock through those crates.

use std::process::Command;

/// The normal (non-dev, non-build) dependencies of `package`, one crate name per line.
fn normal_deps(package: &str, extra: &[&str]) -> Vec<String> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_owned());
    let out = Command::new(cargo)
        .current_dir(cairn_tests::workspace())
        .args([
            "tree",
            "--offline",
            "--locked",
            "-e",
            "normal",
            "--prefix",
            "none",
        ])
        .args(["--format", "{p}", "-p", package])
        .args(extra)
        .output()
        .expect("cargo runs");
    assert!(
        out.status.success(),
        "cargo tree -p {package} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| l.split_whitespace().next().map(str::to_owned))
        .collect()
}

fn assert_pure(package: &str, extra: &[&str]) {
    assert_pure_holding(package, extra, "cairn-core");
}

/// [`assert_pure`] for a package whose tree must hold `marker` (so the check is not vacuous).
fn assert_pure_holding(package: &str, extra: &[&str], marker: &str) {
    let deps = normal_deps(package, extra);
    assert!(
        deps.iter().any(|d| d == marker),
        "the tree of {package} looks wrong (no {marker}): {deps:?}"
    );
    let impure: Vec<&String> = deps
        .iter()
        .filter(|d| d.as_str() == "tokio" || d.starts_with("zenoh"))
        .collect();
    assert!(
        impure.is_empty(),
        "{package} must not depend on tokio or zenoh, but its tree has {impure:?}"
    );
}

#[test]
fn the_lockstep_simulation_has_no_runtime_and_no_network() {
    assert_pure("cairn-lockstep", &[]);
}

#[test]
fn the_ros2_crate_has_no_runtime_and_no_network() {
    // A pure codec the transport wraps: the tree holds the CDR crate and no zenoh.
    assert_pure_holding("cairn-ros2", &[], "cdr-encoding");
}

#[test]
fn the_slam_crate_has_no_runtime_and_no_network() {
    assert_pure("cairn-slam", &[]);
}

#[test]
fn the_coverage_planner_has_no_runtime_and_no_network() {
    assert_pure("cairn-coverage", &[]);
}

#[test]
fn the_agent_and_coordinator_cores_have_no_runtime_and_no_network() {
    assert_pure("cairn-agent", &["--no-default-features"]);
    assert_pure("cairn-coordinator", &["--no-default-features"]);
}

#[test]
fn the_live_shells_do_use_zenoh() {
    // The check above would pass vacuously if the tree were empty or the names changed.
    for package in ["cairn-agent", "cairn-coordinator", "cairn-sim"] {
        let deps = normal_deps(package, &[]);
        assert!(
            deps.iter().any(|d| d == "zenoh"),
            "{package} should reach zenoh through its live shell: {deps:?}"
        );
    }
}
