//! A recording of a scripted fleet (every message kind of the contract, liveliness coming and
//! going) is read by the independent Python readers `mcap` and `mcap-protobuf-support`: every
//! message must decode with the schema embedded in the file.
//!
//! Built only with the `mcap-python` feature, and then it must pass: `CAIRN_MCAP_PYTHON` names
//! a Python with both packages (`.ci/run` makes the venv). Without it the test fails.
#![cfg(feature = "mcap-python")]
#![allow(clippy::unwrap_used)]

mod support;

use std::process::Command;

use support::{Events, ScriptedFleet, ViewProcess, publish_until_seen};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_recorded_message_decodes_with_its_embedded_schema() {
    let python = std::env::var("CAIRN_MCAP_PYTHON")
        .expect("CAIRN_MCAP_PYTHON must name a Python with mcap and mcap-protobuf-support");
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("mcap-python");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("recording.mcap");

    let mut fleet = ScriptedFleet::start("recorded", 3).await;
    let view = ViewProcess::start(
        &[
            "--connect",
            &fleet.endpoint,
            "--fleet",
            "recorded",
            "--record",
            file.to_str().unwrap(),
        ],
        &dir.join("view.log"),
    );
    let mut events = Events::open(&view.addr());
    publish_until_seen(&mut fleet, &mut events, 4).await;
    fleet.lose(2);
    events.wait_for("\"id\":2,\"alive\":false");
    view.stop();

    let out = Command::new(&python)
        .arg(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/scripts/check_mcap.py"
        ))
        .arg(&file)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "the Python readers refused the recording:\n{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let counts = &report["counts"];
    // Every kind the fleet published is in the file, decoded.
    for kind in [
        "Odometry",
        "LaserScan",
        "VelocityCommand",
        "PoseEstimate",
        "RobotStatus",
        "TileDelta",
        "MapDigest",
        "BidReport",
        "Assignment",
        "Intent",
        "GroundTruth",
    ] {
        let n = counts[format!("cairn.v1.{kind}")].as_u64().unwrap_or(0);
        assert!(n >= 1, "no {kind} decoded: {report}");
    }
    // Three robots came (history), one went.
    assert_eq!(
        counts["cairn.view.Liveliness"].as_u64(),
        Some(4),
        "{report}"
    );
    assert!(report["subjects_checked"].as_u64().unwrap() > 0);
}
