//! Compiles `proto/cairn/v1/*.proto` with the pure-Rust `protox` (no system `protoc`), generates the
//! Rust types with prost, and writes the FileDescriptorSet to `OUT_DIR` so the crate can expose it to
//! clients in other languages.

use std::env;
use std::fs;
use std::path::PathBuf;

use prost::Message;

/// Every .proto file of the contract, relative to the include root `proto/`.
const FILES: [&str; 5] = [
    "proto/cairn/v1/common.proto",
    "proto/cairn/v1/robot.proto",
    "proto/cairn/v1/map.proto",
    "proto/cairn/v1/coord.proto",
    "proto/cairn/v1/sim.proto",
];

fn main() -> Result<(), Box<dyn std::error::Error>> {
    for file in FILES {
        println!("cargo:rerun-if-changed={file}");
    }
    println!("cargo:rerun-if-changed=build.rs");

    let fds = protox::compile(FILES, ["proto"])?;
    let out_dir = PathBuf::from(env::var_os("OUT_DIR").ok_or("cargo did not set OUT_DIR")?);
    fs::write(out_dir.join("cairn_v1.binpb"), fds.encode_to_vec())?;
    prost_build::Config::new().compile_fds(fds)?;
    Ok(())
}
