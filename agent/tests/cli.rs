//! The `cairn-agent` binary's command line: help, and mistakes caught before anything starts.
#![allow(clippy::unwrap_used)]

use std::process::Command;

fn agent() -> Command {
    Command::new(env!("CARGO_BIN_EXE_cairn-agent"))
}

#[test]
fn help_names_the_flags() {
    let out = agent().arg("--help").output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for flag in ["--robot-id", "--config", "--connect", "--fleet"] {
        assert!(text.contains(flag), "{flag} missing from --help:\n{text}");
    }
}

#[test]
fn a_missing_robot_id_is_an_error() {
    let out = agent().output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("robot id"), "{err}");
}

#[test]
fn config_mistakes_name_the_file_and_key() {
    let dir = std::env::temp_dir().join(format!("cairn-agent-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "fleet = \"ok\"\n[agent]\nplan_period = -3.0\n").unwrap();
    let out = agent()
        .args(["--robot-id", "1", "--config"])
        .arg(&bad)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("plan_period"), "{err}");

    let out = agent()
        .args(["--robot-id", "1", "--config"])
        .arg(dir.join("missing.toml"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("missing.toml"), "{err}");

    let out = agent().args(["--robot-id", "70000"]).output().unwrap();
    assert!(!out.status.success());
    std::fs::remove_dir_all(&dir).unwrap();
}
