//! The deployment files that cannot run on this machine are at least parsed and checked
//! against what they drive (issue 27):
//! - `deploy/systemd/*.service`: `systemd-analyze verify` in a scratch root holding the
//!   system's own units and the binaries the units start (where systemd-analyze exists; CI's
//!   machine has it); and on every machine, each `ExecStart` of a Cairn binary is accepted by
//!   that binary's command line (the same arguments with `--help` appended exit 0, while an
//!   unknown flag fails).
//! - `deploy/zenoh/router-site.json5`: zenoh's own config parser accepts it; it is a router with
//!   scouting off.
//! - `deploy/compose.yaml` and `deploy/oci/Containerfile`: the compose file parses, its build
//!   names the Containerfile, its command is accepted by `cairn-coordinator`; the Containerfile
//!   builds a workspace package and runs the binary it copies.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

use cairn_tests::{bin, workspace};

fn deploy() -> PathBuf {
    workspace().join("deploy")
}

/// `args` (after the program) are accepted by `program`'s command line: appending `--help`
/// exits 0 only when every flag before it is known and takes what it is given.
fn accepted(program: &Path, args: &[String]) -> Result<(), String> {
    let out = Command::new(program)
        .args(args)
        .arg("--help")
        .output()
        .map_err(|e| e.to_string())?;
    if out.status.success() {
        Ok(())
    } else {
        Err(String::from_utf8_lossy(&out.stderr).into_owned())
    }
}

#[test]
fn a_flag_the_binary_does_not_know_is_caught() {
    // The check below must be able to fail.
    let agent = bin("cairn-agent");
    assert!(accepted(&agent, &["--robot-id".into(), "3".into()]).is_ok());
    assert!(accepted(&agent, &["--no-such-flag".into()]).is_err());
}

/// `KEY=value` lines of a unit's `[Service]` section.
fn service_entries(unit: &str) -> Vec<(String, String)> {
    let mut section = String::new();
    let mut out = Vec::new();
    for line in unit.lines().map(str::trim) {
        if line.is_empty() || line.starts_with('#') || line.starts_with(';') {
            continue;
        }
        if line.starts_with('[') {
            section = line.to_owned();
            continue;
        }
        let (k, v) = line
            .split_once('=')
            .unwrap_or_else(|| panic!("not KEY=value: {line}"));
        if section == "[Service]" {
            out.push((k.trim().to_owned(), v.trim().to_owned()));
        }
    }
    out
}

#[test]
fn systemd_units_start_what_the_binaries_accept() {
    let units = [
        "cairn-coordinator.service",
        "cairn-agent@.service",
        "cairn-zenohd.service",
    ];
    for name in units {
        let text = std::fs::read_to_string(deploy().join("systemd").join(name)).unwrap();
        assert!(
            text.contains("[Install]") && text.contains("WantedBy="),
            "{name}"
        );
        let service = service_entries(&text);
        let exec = service
            .iter()
            .find(|(k, _)| k == "ExecStart")
            .unwrap_or_else(|| panic!("{name}: no ExecStart"))
            .1
            .clone();
        let mut words = exec.split_whitespace().map(|w| {
            // The instance (robot id) and the optional per-robot arguments.
            w.replace("%i", "3")
        });
        let program = words.next().unwrap();
        let args: Vec<String> = words.filter(|w| w != "$CAIRN_AGENT_ARGS").collect();
        let file = Path::new(&program)
            .file_name()
            .unwrap()
            .to_string_lossy()
            .into_owned();
        match file.as_str() {
            "cairn-coordinator" | "cairn-agent" => {
                accepted(&bin(&file), &args).unwrap_or_else(|e| panic!("{name}: {exec}: {e}"));
            }
            "zenohd" => assert!(args.iter().any(|a| a.ends_with(".json5")), "{exec}"),
            other => panic!("{name} starts {other}"),
        }
        if file != "zenohd" {
            let kill = service.iter().find(|(k, _)| k == "KillSignal");
            assert_eq!(
                kill.map(|(_, v)| v.as_str()),
                Some("SIGINT"),
                "{name}: the daemons shut down cleanly on SIGINT"
            );
        }
    }
    // The agent's per-robot arguments: what the README tells ROS 2 users to put there.
    accepted(
        &bin("cairn-agent"),
        &["--robot-id", "3", "--ros2", "--ros-namespace", "/robot3"].map(String::from),
    )
    .unwrap();

    let Ok(analyze) = which("systemd-analyze") else {
        eprintln!("systemd-analyze not on this machine: the units were checked without it");
        return;
    };
    // A scratch root: the system's units (for the targets the units name), the binaries.
    let root = std::env::temp_dir().join(format!("cairn-systemd-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let units_dir = root.join("etc/systemd/system");
    let bins = root.join("usr/local/bin");
    std::fs::create_dir_all(&units_dir).unwrap();
    std::fs::create_dir_all(&bins).unwrap();
    let system = Path::new("/usr/lib/systemd/system");
    copy_dir(system, &root.join("usr/lib/systemd/system"));
    for b in ["cairn-coordinator", "cairn-agent"] {
        std::fs::copy(bin(b), bins.join(b)).unwrap();
    }
    // zenohd is eclipse-zenoh's, not built here: verify needs an executable at its path, so
    // the scratch root holds a copy of another binary under its name.
    std::fs::copy(bin("cairn-coordinator"), bins.join("zenohd")).unwrap();
    for name in units {
        std::fs::copy(deploy().join("systemd").join(name), units_dir.join(name)).unwrap();
    }
    for unit in [
        "cairn-coordinator.service",
        "cairn-agent@3.service",
        "cairn-zenohd.service",
    ] {
        let out = Command::new(&analyze)
            .arg("verify")
            .arg(format!("--root={}", root.display()))
            .arg(unit)
            .current_dir(&root)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            out.status.success() && err.trim().is_empty(),
            "{unit}: {err}"
        );
    }
    std::fs::remove_dir_all(&root).unwrap();
}

fn which(name: &str) -> Result<PathBuf, ()> {
    std::env::var_os("PATH")
        .into_iter()
        .flat_map(|p| std::env::split_paths(&p).collect::<Vec<_>>())
        .map(|d| d.join(name))
        .find(|p| p.is_file())
        .ok_or(())
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let ty = e.file_type().unwrap();
        let dest = to.join(e.file_name());
        if ty.is_dir() {
            copy_dir(&e.path(), &dest);
        } else if ty.is_symlink() {
            let target = std::fs::read_link(e.path()).unwrap();
            let _ = std::os::unix::fs::symlink(target, dest);
        } else {
            std::fs::copy(e.path(), dest).unwrap();
        }
    }
}

#[test]
fn the_site_router_config_is_one_zenoh_accepts() {
    let text = std::fs::read_to_string(deploy().join("zenoh/router-site.json5")).unwrap();
    let config =
        zenoh::Config::from_json5(&text).unwrap_or_else(|e| panic!("zenoh refuses it: {e}"));
    let get = |k: &str| config.get_json(k).unwrap();
    assert_eq!(get("mode"), "\"router\"");
    assert_eq!(get("scouting/multicast/enabled"), "false");
    assert_eq!(get("scouting/gossip/enabled"), "false");
    assert!(get("connect/endpoints").contains("tcp/"));
}

#[test]
fn the_compose_file_builds_the_image_and_runs_a_command_the_coordinator_accepts() {
    let compose: serde_json::Value =
        serde_yaml::from_str(&std::fs::read_to_string(deploy().join("compose.yaml")).unwrap())
            .unwrap();
    let c = &compose["services"]["coordinator"];
    let context = deploy().join(c["build"]["context"].as_str().unwrap());
    let dockerfile = context.join(c["build"]["dockerfile"].as_str().unwrap());
    assert!(dockerfile.is_file(), "{}", dockerfile.display());
    let command: Vec<String> = c["command"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap().to_owned())
        .collect();
    accepted(&bin("cairn-coordinator"), &command).unwrap();
    let ports = c["ports"].as_array().unwrap();
    assert!(
        ports
            .iter()
            .any(|p| p.as_str().unwrap().starts_with("7447:7447"))
    );
    assert!(
        c["volumes"]
            .as_array()
            .unwrap()
            .iter()
            .any(|v| v.as_str().unwrap().ends_with(":/etc/cairn:ro")),
        "the fleet's config is mounted read-only"
    );

    // The Containerfile: builds a workspace package, copies its binary, runs it.
    let text = std::fs::read_to_string(&dockerfile).unwrap();
    let lines: Vec<&str> = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .collect();
    assert!(
        lines.iter().filter(|l| l.starts_with("FROM ")).count() >= 2,
        "a build stage and a runtime stage"
    );
    let build = lines.iter().find(|l| l.contains("cargo build")).unwrap();
    let package = build
        .split_whitespace()
        .skip_while(|w| *w != "-p")
        .nth(1)
        .unwrap();
    assert!(
        workspace()
            .join(package.trim_start_matches("cairn-"))
            .join("Cargo.toml")
            .is_file(),
        "{package} is a workspace package"
    );
    let copy = lines
        .iter()
        .find(|l| l.starts_with("COPY --from="))
        .unwrap();
    assert!(
        copy.contains(&format!("target/release/{package}")),
        "{copy}"
    );
    // The exec form of an instruction: a JSON list.
    let exec_form = |instruction: &str| -> Vec<String> {
        let prefix = format!("{instruction} ");
        let line = lines.iter().find(|l| l.starts_with(&prefix)).unwrap();
        serde_json::from_str(line.trim_start_matches(&prefix)).unwrap()
    };
    assert_eq!(
        exec_form("ENTRYPOINT"),
        vec![format!("/usr/local/bin/{package}")]
    );
    accepted(&bin(package), &exec_form("CMD")).unwrap();
}
