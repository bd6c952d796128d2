//! A ROS 2 robot joins without code of its own: one `cairn-agent --ros2` explores a shipped
//! map (the small house) by talking to a scripted ROS 2 robot on rmw_zenoh keys (`tests/ros2/scripted_robot.py`:
//! rosbags for CDR, zenoh's Python package, xxhash for GIDs, numpy; no Cairn code). The robot
//! publishes `/robot0/scan`, `/robot0/odom`, `/robot0/tf` (map → odom, as AMCL would) and
//! `/robot0/tf_static` (its laser 5 cm behind the body origin), obeys `/robot0/cmd_vel`, and judges
//! the `/robot0/map` it receives against the world: coverage of the reachable free space
//! ≥ 95 %, agreement of the known cells with the world ≥ 97 % (issue 27's shared test). It
//! also reads the ROS graph from the liveliness tokens as rmw_zenoh's graph cache does: the
//! agent's node and its cmd_vel, map, scan and odom entities with the right types and hashes,
//! and the GID in every cmd_vel attachment equal to its publisher token's.
//!
//! It needs a Python with those packages, named by `CAIRN_ROSBAGS_PYTHON`, so it is built only
//! with the `ros2-robot` feature, which CI turns on (`.ci/run`; the same venv as the rosbags
//! cross-check): `cargo test --workspace --features cairn-tests/ros2-robot --test ros2_robot`. Built,
//! it fails when the variable is unset or the Python side breaks; it never skips.
#![cfg(feature = "ros2-robot")]
#![allow(clippy::unwrap_used)]

use std::time::Duration;

use cairn_sim::supervise::{Spec, Supervisor};
use cairn_tests::{bin, workspace};

const STOP: Duration = Duration::from_secs(10);

fn python() -> String {
    std::env::var("CAIRN_ROSBAGS_PYTHON").expect(
        "CAIRN_ROSBAGS_PYTHON is not set: point it at a python with rosbags, numpy, xxhash and \
         eclipse-zenoh (.ci/run makes one)",
    )
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_scripted_ros2_robot_is_explored_by_one_agent() {
    let python = python();
    let dir = std::env::temp_dir().join(format!("cairn-ros2-robot-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("metrics")).unwrap();
    let port = cairn_sim::supervise::free_port().unwrap();
    let ep = format!("tcp/127.0.0.1:{port}");
    let mut sup = Supervisor::new(dir.join("logs")).unwrap();
    let spec = |program: std::path::PathBuf, args: &[&str]| Spec {
        program,
        args: args.iter().map(|s| s.to_string()).collect(),
        metrics_dir: Some(dir.join("metrics")),
    };
    sup.spawn(
        "coordinator",
        spec(
            bin("cairn-coordinator"),
            &["run", "--listen", &ep, "--clock", "system"],
        ),
    )
    .unwrap();
    sup.ready("coordinator", Duration::from_secs(60))
        .await
        .unwrap();
    sup.spawn(
        "agent-0",
        spec(
            bin("cairn-agent"),
            &[
                "--robot-id",
                "0",
                "--ros2",
                "--ros-namespace",
                "/robot0",
                "--ros-domain-id",
                "0",
                "--connect",
                &ep,
            ],
        ),
    )
    .unwrap();
    sup.ready("agent-0", Duration::from_secs(60)).await.unwrap();

    let result = dir.join("robot.json");
    let script = workspace().join("tests/ros2/scripted_robot.py");
    // The small house (rooms, doors, furniture): one robot needs about a minute for 97 %.
    let map =
        workspace().join("maps/aws-robomaker-small-house-world/maps/turtlebot3_waffle_pi/map.yaml");
    sup.spawn(
        "robot",
        Spec {
            program: python.into(),
            args: vec![
                script.display().to_string(),
                "--connect".into(),
                ep.clone(),
                "--map".into(),
                map.display().to_string(),
                "--namespace".into(),
                "/robot0".into(),
                "--duration".into(),
                "240".into(),
                "--out".into(),
                result.display().to_string(),
            ],
            metrics_dir: None,
        },
    )
    .unwrap();
    let robot = tokio::time::timeout(Duration::from_secs(300), sup.wait("robot"))
        .await
        .expect("the scripted robot did not finish within 300 s");
    let exits = sup.stop_all(STOP).await;
    let logs = sup.logs().display().to_string();
    let robot = robot.expect("the robot's exit");
    assert!(robot.success(), "scripted robot: {robot} (logs in {logs})");
    for e in &exits {
        assert!(e.stopped_cleanly(), "{e} (logs in {logs})");
    }

    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&result).unwrap()).unwrap();
    eprintln!("scripted robot: {r}");
    let f = |k: &str| r[k].as_f64().unwrap_or_else(|| panic!("{k} in {r}"));
    assert!(f("maps") >= 1.0, "no /map reached the robot: {r}");
    assert!(
        f("commands") >= 10.0,
        "the agent hardly drove the robot: {r}"
    );
    assert!(
        f("coverage") >= 0.95,
        "coverage {} < 95 %: {r}",
        f("coverage")
    );
    assert!(
        f("agreement") >= 0.97,
        "agreement {} < 97 %: {r}",
        f("agreement")
    );
    assert_eq!(
        f("collisions"),
        0.0,
        "the agent drove the robot into a wall: {r}"
    );

    // The agent accepted the robot's streams and refused none of them.
    let metrics = std::fs::read_dir(dir.join("metrics"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| {
            p.file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with("agent-0")
        })
        .expect("the agent's metrics file");
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&metrics).unwrap()).unwrap();
    let counters = m.get("counters").unwrap_or(&m);
    let count = |k: &str| counters[k].as_u64().unwrap_or(0);
    for topic in [
        "/robot0/scan",
        "/robot0/odom",
        "/robot0/tf",
        "/robot0/tf_static",
    ] {
        assert!(
            count(&format!("received.ros2.{topic}")) > 0,
            "nothing received on {topic}: {m}"
        );
    }
    assert!(count("sent.ros2./robot0/cmd_vel") > 0, "{m}");
    assert!(count("sent.ros2./robot0/map") > 0, "{m}");
    let refused: Vec<_> = counters
        .as_object()
        .unwrap()
        .iter()
        .filter(|(k, v)| k.starts_with("rejected.ros2") && v.as_u64() != Some(0))
        .collect();
    assert!(
        refused.is_empty(),
        "the agent refused the robot's messages: {refused:?}"
    );
}
