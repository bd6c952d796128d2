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
    for sub in ["map", "bench", "world", "demo", "faults", "slam"] {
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
fn an_unwritable_out_fails_before_the_run() {
    let map = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../maps/derived/maze-49-x4.yaml"
    );
    let out = sim()
        .args([
            "bench",
            "--map",
            map,
            "--seeds",
            "1..2",
            "--max-time",
            "3000",
        ])
        .args(["--out", "/proc/cairn-out"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("/proc/cairn-out"), "{err}");
    // The probe's words: refused before the run, not when the report was written.
    assert!(err.contains("not a writable directory"), "{err}");
    let out = sim()
        .args(["world", "--map", map, "--out", "/proc/cairn-out"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("not a writable directory"));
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

#[test]
fn slam_maps_a_log_excerpt_and_names_a_broken_one() {
    let dir = std::env::temp_dir().join(format!("cairn-sim-slam-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let full = std::fs::read_to_string(root.join("datasets/csail/csail.clf")).unwrap();
    // The first 40 scans, and the reference as shipped (only those 40 match).
    let excerpt: String = full
        .lines()
        .filter(|l| l.starts_with("FLASER"))
        .take(40)
        .map(|l| format!("{l}\n"))
        .collect();
    let log = dir.join("excerpt.clf");
    std::fs::write(&log, excerpt).unwrap();
    let out_dir = dir.join("out");
    let out = sim()
        .args(["slam", "--log"])
        .arg(&log)
        .arg("--reference")
        .arg(root.join("datasets/csail/csail.reference.tum"))
        .arg("--out")
        .arg(&out_dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(summary["scans"], 40);
    for f in [
        "trajectory.tum",
        "map.png",
        "map.yaml",
        "map.pgm",
        "slam.json",
        "ate.json",
    ] {
        assert!(out_dir.join(f).is_file(), "{f} missing");
    }
    let ate: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("ate.json")).unwrap()).unwrap();
    assert_eq!(ate["matched"], 40);
    assert!(ate["ate_rmse"].as_f64().unwrap() < ate["odometry_ate_rmse"].as_f64().unwrap());
    let tum = std::fs::read_to_string(out_dir.join("trajectory.tum")).unwrap();
    assert_eq!(tum.lines().filter(|l| !l.starts_with('#')).count(), 40);

    // A broken line is named with its number; nothing is written.
    let bad = dir.join("bad.clf");
    std::fs::write(&bad, "FLASER 3 1.0 2.0\n").unwrap();
    let out = sim()
        .args(["slam", "--log"])
        .arg(&bad)
        .arg("--out")
        .arg(dir.join("bad"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.clf") && err.contains("line 1"), "{err}");
    assert!(!dir.join("bad").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}
