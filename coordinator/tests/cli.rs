//! The `cairn-coordinator` binary's command line: help, and mistakes caught before anything
//! starts.
#![allow(clippy::unwrap_used)]

use std::process::Command;

fn coordinator() -> Command {
    Command::new(env!("CARGO_BIN_EXE_cairn-coordinator"))
}

#[test]
fn help_lists_the_subcommands() {
    let out = coordinator().arg("--help").output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("run") && text.contains("solve"), "{text}");
    let out = coordinator().args(["run", "--help"]).output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for flag in ["--config", "--listen", "--connect", "--clock", "--strategy"] {
        assert!(
            text.contains(flag),
            "{flag} missing from run --help:\n{text}"
        );
    }
}

#[test]
fn bad_settings_are_refused_before_starting() {
    let dir = std::env::temp_dir().join(format!("cairn-coord-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "[logic]\nround_period = 0.0\n").unwrap();
    let out = coordinator()
        .args(["run", "--config"])
        .arg(&bad)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("round_period"), "{err}");

    // A non-loopback endpoint is refused unless the config allows a real network.
    let out = coordinator()
        .args(["run", "--listen", "tcp/10.1.2.3:7447"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("loopback"), "{err}");

    let out = coordinator()
        .args(["run", "--strategy", "nearest"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    std::fs::remove_dir_all(&dir).unwrap();
}
