//! The `cairn-sim` binary's command line: help, and mistakes reported before anything starts.
#![allow(clippy::unwrap_used)]

use std::process::Command;

fn sim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_cairn-sim"))
}

#[test]
fn help_lists_the_subcommands() {
    let out = sim().arg("--help").output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for sub in ["map", "bench", "world", "demo", "faults"] {
        assert!(text.contains(sub), "{sub} missing from --help:\n{text}");
    }
}

#[test]
fn a_broken_map_is_named_and_nothing_starts() {
    let dir = std::env::temp_dir().join(format!("cairn-sim-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("broken.yaml");
    std::fs::write(&bad, "image: nowhere.pgm\nresolution: banana\n").unwrap();
    let out = sim()
        .args(["demo", "--quiet", "--map"])
        .arg(&bad)
        .arg("--out")
        .arg(dir.join("out"))
        .arg("--bin-dir")
        .arg(
            std::path::Path::new(env!("CARGO_BIN_EXE_cairn-sim"))
                .parent()
                .unwrap(),
        )
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("broken.yaml"), "{err}");
    let out = sim().args(["world", "--map"]).arg(&bad).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("broken.yaml"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_bad_fault_plan_is_named_and_nothing_starts() {
    let dir = std::env::temp_dir().join(format!("cairn-sim-plan-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (text, needle) in [
        ("[network.default]\nloss = 2.0\n", "default.loss"),
        ("[run]\nrobots = 2\n", "run.map"),
        ("[[kill]]\ntarget = \"robot7\"\nat = 1.0\n", "robot7"),
    ] {
        let plan = dir.join("plan.toml");
        std::fs::write(&plan, text).unwrap();
        let out = sim()
            .args(["faults", "--quiet", "--plan"])
            .arg(&plan)
            .arg("--out")
            .arg(dir.join("out"))
            .output()
            .unwrap();
        assert!(!out.status.success(), "{text}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{needle}: {err}");
        assert!(
            !dir.join("out").join("logs").exists(),
            "something started for {text}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_config_files_are_named_and_nothing_runs() {
    let dir = std::env::temp_dir().join(format!("cairn-sim-cfg-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let map = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../maps/derived/maze-49-x4.yaml"
    );
    let file = dir.join("cfg.toml");
    // Runs `cmd` with the config file holding `text`; it must fail naming `needle` and the file.
    let refused = |cmd: &mut Command, text: &str, needle: &str| {
        std::fs::write(&file, text).unwrap();
        let out = cmd.arg(&file).output().unwrap();
        assert!(!out.status.success(), "{text}");
        let err = String::from_utf8_lossy(&out.stderr).into_owned();
        assert!(
            err.contains(needle) && err.contains("cfg.toml"),
            "{needle}: {err}"
        );
    };
    let out = dir.join("out");
    for (flag, text, needle) in [
        ("--world-config", "[laser]\nbeams = 0\n", "laser.beams"),
        ("--world-config", "scan_rate = 100.0\n", "scan_rate"),
        ("--world-config", "[lazer]\n", "lazer"),
        ("--agent-config", "[agent]\nalpha = -1.0\n", "alpha"),
    ] {
        let mut bench = sim();
        bench.args(["bench", "--quiet", "--seeds", "1", "--map", map, "--out"]);
        refused(bench.arg(&out).arg(flag), text, needle);
        assert!(!out.exists(), "bench ran for {text}");
    }
    let beams = "[laser]\nbeams = 0\n";
    refused(
        sim().args(["world", "--map", map, "--world-config"]),
        beams,
        "laser.beams",
    );
    let mut demo = sim();
    demo.args(["demo", "--quiet", "--map", map, "--out"]);
    refused(demo.arg(&out).arg("--world-config"), beams, "laser.beams");
    assert!(!out.join("logs").exists(), "the demo started");
    std::fs::remove_dir_all(&dir).unwrap();
}
