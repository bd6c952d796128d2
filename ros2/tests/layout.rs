//! The crate speaks ROS 2 without zenoh: neither zenoh nor an async runtime is anywhere in its
//! normal dependency tree (checked by cargo itself), so it stays a pure codec the transport
//! wraps.

use std::process::Command;

#[test]
fn no_zenoh_and_no_runtime_in_the_tree() {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_owned());
    let out = Command::new(cargo)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args([
            "tree",
            "--offline",
            "--locked",
            "-e",
            "normal",
            "--prefix",
            "none",
        ])
        .args(["--format", "{p}", "-p", "cairn-ros2"])
        .output()
        .expect("cargo runs");
    assert!(
        out.status.success(),
        "cargo tree failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let deps: Vec<String> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| l.split_whitespace().next().map(str::to_owned))
        .collect();
    // Not vacuous: the tree holds the CDR crate.
    assert!(deps.iter().any(|d| d == "cdr-encoding"), "{deps:?}");
    let impure: Vec<&String> = deps
        .iter()
        .filter(|d| d.as_str() == "tokio" || d.starts_with("zenoh"))
        .collect();
    assert!(
        impure.is_empty(),
        "cairn-ros2 must not depend on {impure:?}"
    );
}
