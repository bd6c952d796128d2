//! Writes the descriptor set and a few sample messages to a directory, for clients in other
//! languages to decode (see `scripts/python_check.py`).
//!
//! Usage: `cargo run -p cairn-proto --example dump_sample -- <out dir>`

use std::path::PathBuf;
use std::{env, fs};

use cairn_proto::{FILE_DESCRIPTOR_SET, ProtoError, encode_checked, samples};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = PathBuf::from(env::args().nth(1).ok_or("usage: dump_sample <out dir>")?);
    fs::create_dir_all(&dir)?;
    fs::write(dir.join("cairn_v1.binpb"), FILE_DESCRIPTOR_SET)?;

    let (odom, scan, tile) = (samples::odometry(), samples::laser_scan(), samples::tile());

    let write = |name: &str,
                 bytes: Result<Vec<u8>, ProtoError>|
     -> Result<(), Box<dyn std::error::Error>> {
        fs::write(dir.join(name), bytes?)?;
        Ok(())
    };
    write("odometry.bin", encode_checked(&odom))?;
    write("laser_scan.bin", encode_checked(&scan))?;
    write("tile_delta.bin", encode_checked(&tile))?;
    println!("wrote descriptor set and samples to {}", dir.display());
    Ok(())
}
