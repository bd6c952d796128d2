//! End to end: the real binaries as separate processes over zenoh on loopback.
//!
//! `cairn-sim demo` starts the coordinator (embedded router on a free port), three agents and
//! the world on a small shipped map; the fleet must reach 95 % coverage within the time limits,
//! and every process must exit cleanly after the demo's SIGINT. The binaries are the ones cargo
//! built next to this test (`cargo test --workspace` builds every package's binaries).
//!
//! The run also checks the key table against reality: with `CAIRN_DECLARATIONS` set every
//! process prints each zenoh declaration it makes, and each must be one the table
//! (`keys::KEY_SPECS`) gives that process, and every subscription, queryable and token the table
//! gives it must be declared.
#![allow(clippy::unwrap_used)]

use std::process::Command;
use std::time::{Duration, Instant};

use cairn_proto::keys::Party;
use cairn_tests::declarations::check_declarations;
use cairn_tests::{bin, workspace};
use cairn_transport::DECLARATIONS_ENV;

/// `cairn-sim demo` on the small sandbox map with `extra` flags: at most 200 sim s and 300 s of
/// wall clock, 95 % coverage to succeed, output in `out`, the binaries from `bins`.
fn demo(
    sim: &std::path::Path,
    bins: &std::path::Path,
    out: &std::path::Path,
    extra: &[&str],
) -> Command {
    let mut c = Command::new(sim);
    c.current_dir(workspace())
        .args([
            "demo",
            "--map",
            "maps/navigation2/nav2_bringup/maps/tb3_sandbox.yaml",
            "--max-time",
            "200",
            "--min-coverage",
            "0.95",
            "--wall-limit",
            "300",
            "--quiet",
        ])
        .args(extra)
        .arg("--out")
        .arg(out)
        .arg("--bin-dir")
        .arg(bins);
    c
}

#[test]
fn three_robots_explore_a_small_map_over_zenoh() {
    let sim = bin("cairn-sim");
    bin("cairn-agent");
    bin("cairn-coordinator");
    let bins = sim.parent().unwrap().to_path_buf();
    let out = std::env::temp_dir().join(format!("cairn-e2e-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let demo_out = std::env::temp_dir().join(format!("cairn-e2e-{}.out", std::process::id()));
    let started = Instant::now();
    let mut child = demo(&sim, &bins, &out, &["--robots", "3", "--rate", "1"])
        .env(DECLARATIONS_ENV, "1")
        .stdout(std::fs::File::create(&demo_out).unwrap())
        .spawn()
        .unwrap();
    // The demo enforces its own wall limit; this is the test's last resort.
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if started.elapsed() > Duration::from_secs(360) {
            let _ = child.kill();
            panic!("cairn-sim demo did not finish within 360 s");
        }
        std::thread::sleep(Duration::from_millis(200));
    };
    let logs = out.join("logs");
    let log_of =
        |name: &str| std::fs::read_to_string(logs.join(format!("{name}.log"))).unwrap_or_default();
    assert!(
        status.success(),
        "demo failed ({status}); world log tail:\n{}",
        log_of("world")
            .lines()
            .rev()
            .take(20)
            .collect::<Vec<_>>()
            .join("\n")
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let run = &report[0];
    let coverage = run["coverage"].as_f64().unwrap();
    assert!(coverage >= 0.95, "coverage {coverage}");
    assert_eq!(run["robots"].as_u64(), Some(3));
    assert!(
        run["rounds"].as_u64().unwrap() > 0,
        "the coordinator published no round"
    );
    for name in ["coordinator", "agent-0", "agent-1", "agent-2", "world"] {
        let log = log_of(name);
        assert!(!log.is_empty(), "no log for {name}");
        assert!(!log.contains("panicked"), "{name} panicked:\n{log}");
    }
    assert!(
        log_of("agent-1").contains("agent stopped"),
        "agent-1 did not shut down cleanly"
    );
    assert!(out.join("report.md").is_file() && out.join("coverage.png").is_file());

    let demo = std::fs::read_to_string(&demo_out).unwrap();
    check_declarations("cairn-sim demo", &demo, &[Party::Demo], None);
    check_declarations(
        "coordinator",
        &log_of("coordinator"),
        &[Party::Coordinator],
        None,
    );
    let world = [Party::Driver, Party::Localizer, Party::SimWorld];
    check_declarations("world", &log_of("world"), &world, None);
    for robot in 0..3 {
        let agents = [Party::OwnAgent, Party::PeerAgents, Party::EveryAgent];
        check_declarations(
            &format!("agent-{robot}"),
            &log_of(&format!("agent-{robot}")),
            &agents,
            Some(robot),
        );
    }
    std::fs::remove_dir_all(&out).unwrap();
    std::fs::remove_file(&demo_out).unwrap();
}

/// The same demo with the agents on their own SLAM: the world publishes only the start poses,
/// and the fleet still maps the map.
/// Runs a short demo into a fresh temporary folder named after `name` with `extra` flags;
/// asserts that it succeeded and returns the folder and its run's row of `report.json`.
fn demo_run(name: &str, extra: &[&str]) -> (std::path::PathBuf, serde_json::Value) {
    let sim = bin("cairn-sim");
    bin("cairn-agent");
    bin("cairn-coordinator");
    let bins = sim.parent().unwrap().to_path_buf();
    let out = std::env::temp_dir().join(format!("cairn-e2e-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let status = demo(&sim, &bins, &out, extra).status().unwrap();
    assert!(
        status.success(),
        "demo failed ({status}):\n{}",
        log_of(&out, "world")
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    (out, report[0].clone())
}

fn log_of(out: &std::path::Path, name: &str) -> String {
    std::fs::read_to_string(out.join("logs").join(format!("{name}.log"))).unwrap_or_default()
}

#[test]
fn two_robots_on_their_own_slam_explore_a_small_map_over_zenoh() {
    let (out, run) = demo_run("slam", &["--robots", "2", "--localization", "slam"]);
    assert_eq!(run["localization"], "slam");
    assert!(run["coverage"].as_f64().unwrap() >= 0.95, "{run}");
    for name in ["agent-0", "agent-1"] {
        assert!(!log_of(&out, name).contains("panicked"), "{name} panicked");
    }
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn a_secured_fleet_explores_with_each_process_as_itself() {
    let (out, run) = demo_run("secure", &["--robots", "2", "--secure"]);
    assert!(run["coverage"].as_f64().unwrap() >= 0.95, "{run}");
    // Each agent logged in as its own robot, the router held the users and the rules.
    for i in 0..2 {
        let cfg = std::fs::read_to_string(out.join(format!("agent-{i}.toml"))).unwrap();
        assert!(cfg.contains(&format!("user = \"robot-{i}\"")), "{cfg}");
    }
    let coordinator = std::fs::read_to_string(out.join("coordinator.toml")).unwrap();
    assert!(coordinator.contains("access_control_file"), "{coordinator}");
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn every_robot_on_ros2_explores_a_small_map() {
    // The world serves the robots as ROS 2 drivers on rmw_zenoh keys; the agents run --ros2.
    let (out, run) = demo_run("ros2", &["--robots", "2", "--ros2"]);
    assert!(run["coverage"].as_f64().unwrap() >= 0.95, "{run}");
    let world = log_of(&out, "world");
    assert!(
        world.contains("serving the robots as ROS 2 drivers"),
        "{world}"
    );
    for i in 0..2 {
        let log = log_of(&out, &format!("agent-{i}"));
        assert!(!log.contains("panicked"), "agent-{i} panicked");
        let stopped = log
            .lines()
            .find(|l| l.contains("agent stopped"))
            .unwrap_or_else(|| panic!("agent-{i} did not stop cleanly:\n{log}"));
        // Its sensors and commands went over the ROS topics, none refused.
        for counter in [
            format!("\"received.ros2./robot{i}/scan\""),
            format!("\"received.ros2./robot{i}/odom\""),
            format!("\"received.ros2./robot{i}/tf\""),
            format!("\"sent.ros2./robot{i}/cmd_vel\""),
        ] {
            assert!(stopped.contains(&counter), "{counter} missing: {stopped}");
        }
        assert!(!stopped.contains("rejected.ros2"), "{stopped}");
        assert!(!stopped.contains("\"received.Odometry\""), "{stopped}");
    }
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn a_secured_fleet_of_ros2_robots_explores() {
    // fleet-init with the ROS 2 domain: robot N's identities may publish in /robotN only.
    let (out, run) = demo_run("ros2-secure", &["--robots", "2", "--ros2", "--secure"]);
    assert!(run["coverage"].as_f64().unwrap() >= 0.95, "{run}");
    let acl = std::fs::read_to_string(out.join("fleet/acl.json5")).unwrap();
    assert!(acl.contains("0/robot1/**"), "{acl}");
    for i in 0..2 {
        let log = log_of(&out, &format!("agent-{i}"));
        let stopped = log.lines().find(|l| l.contains("agent stopped")).unwrap();
        assert!(
            stopped.contains(&format!("\"received.ros2./robot{i}/scan\"")),
            "{stopped}"
        );
    }
    std::fs::remove_dir_all(&out).unwrap();
}
