//! Helpers for Cairn multi-process tests.

use std::path::PathBuf;

/// A workspace binary built next to the running test (`target/<profile>/<name>`); panics with
/// how to build it if it is missing (`cargo test --workspace` builds every package's binaries).
pub fn bin(name: &str) -> PathBuf {
    // target/<profile>/deps/<test>-<hash> -> target/<profile>
    let exe = std::env::current_exe().expect("the test knows its own path");
    let p = exe
        .parent()
        .and_then(|d| d.parent())
        .expect("the test binary lives in target/<profile>/deps")
        .join(format!("{name}{}", std::env::consts::EXE_SUFFIX));
    assert!(
        p.is_file(),
        "{} missing: run the tests with `cargo test --workspace`, which builds every binary",
        p.display()
    );
    p
}

/// The workspace root (where `maps/` is).
pub fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

pub mod declarations;
