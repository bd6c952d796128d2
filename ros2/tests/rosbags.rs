//! The cross-check with a live rosbags: rosbags decodes what Cairn encodes (and re-encodes it
//! to the same bytes), recomputes the type hashes, GIDs and attachments, and `gen.py` rewrites
//! the committed fixtures identically (so they cannot go stale).
//!
//! It needs a Python with rosbags, xxhash and eclipse-zenoh, named by `CAIRN_ROSBAGS_PYTHON`,
//! so it is built only with the crate's `rosbags` feature, which CI turns on (`.ci/run` creates
//! the venv): `CAIRN_ROSBAGS_PYTHON=venv/bin/python cargo test -p cairn-ros2 --features
//! rosbags --test rosbags`. Built, it fails when the variable is unset or the Python side
//! fails; it never skips.

#![cfg(feature = "rosbags")]

mod support;

use std::path::{Path, PathBuf};
use std::process::Command;

use cairn_ros2::Gid;
use cairn_ros2::msg::ALL_TYPES;
use support::{golden_dir, hex, json};

fn python() -> String {
    std::env::var("CAIRN_ROSBAGS_PYTHON").unwrap_or_else(|_| {
        panic!(
            "CAIRN_ROSBAGS_PYTHON is not set: point it at a python with rosbags, xxhash and \
             eclipse-zenoh (.ci/run shows how)"
        )
    })
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cairn-ros2-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("cdr")).expect("scratch dir");
    dir
}

fn run(args: &[&str]) -> String {
    let out = Command::new(python())
        .arg(golden_dir().join("gen.py"))
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot run CAIRN_ROSBAGS_PYTHON: {e}"));
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "gen.py {args:?} failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

fn write_json(path: &Path, v: &serde_json::Value) {
    std::fs::write(path, serde_json::to_string_pretty(v).expect("json")).expect("write");
}

#[test]
fn rosbags_decodes_what_cairn_encodes() {
    let dir = scratch("check");
    for s in support::samples::all() {
        let bytes = (s.encode)().expect("encode");
        std::fs::write(dir.join("cdr").join(format!("{}.cdr", s.name)), bytes).expect("write");
    }
    let hashes: serde_json::Map<String, serde_json::Value> = ALL_TYPES
        .iter()
        .map(|t| (t.type_name.to_string(), t.type_hash.into()))
        .collect();
    write_json(&dir.join("hashes.json"), &hashes.into());
    // Our GIDs for the fixture tokens, and our attachments for the fixture values.
    let tokens: Vec<serde_json::Value> = json("tokens.json")
        .as_array()
        .expect("list")
        .iter()
        .map(|t| {
            let key = t["key"].as_str().expect("key");
            serde_json::json!({"key": key, "gid": Gid::from_token_key(key).to_hex()})
        })
        .collect();
    write_json(&dir.join("tokens.json"), &tokens.into());
    let attachments: Vec<serde_json::Value> = json("attachments.json")
        .as_array()
        .expect("list")
        .iter()
        .map(|a| {
            let gid: [u8; 16] = support::unhex(a["gid"].as_str().expect("gid"))
                .try_into()
                .expect("16");
            let att = cairn_ros2::Attachment {
                sequence_number: a["sequence_number"].as_i64().expect("seq"),
                source_timestamp: a["source_timestamp"].as_i64().expect("ts"),
                source_gid: Gid(gid),
            };
            serde_json::json!({
                "sequence_number": att.sequence_number,
                "source_timestamp": att.source_timestamp,
                "gid": hex(&gid),
                "bytes": hex(&att.encode()),
            })
        })
        .collect();
    write_json(&dir.join("attachments.json"), &attachments.into());
    let report = run(&["check", dir.to_str().expect("utf-8 path")]);
    println!("{report}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn committed_fixtures_are_what_gen_py_writes() {
    let dir = scratch("regen");
    run(&["write", dir.to_str().expect("utf-8 path")]);
    let mut compared = 0;
    for sub in [".", "cdr", "cdr/be"] {
        for entry in std::fs::read_dir(dir.join(sub)).expect("read dir") {
            let path = entry.expect("entry").path();
            if path.is_dir() {
                continue;
            }
            let name = path.strip_prefix(&dir).expect("prefix").to_path_buf();
            // The package versions are recorded for reference, not pinned by the fixtures.
            if name == Path::new("./versions.json") || name == Path::new("versions.json") {
                continue;
            }
            let committed = std::fs::read(golden_dir().join(&name))
                .unwrap_or_else(|e| panic!("{name:?} is not committed: {e}"));
            assert!(
                std::fs::read(&path).expect("read") == committed,
                "{name:?} differs from what gen.py writes now; rerun gen.py write ros2/tests/golden"
            );
            compared += 1;
        }
    }
    assert!(compared > 30, "only {compared} fixture files compared");
    std::fs::remove_dir_all(&dir).ok();
}
