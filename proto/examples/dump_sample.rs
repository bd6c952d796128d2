//! Writes the descriptor set and a few sample messages to a directory, for clients in other
//! languages to decode (see `scripts/python_check.py`).
//!
//! Usage: `cargo run -p cairn-proto --example dump_sample -- <out dir>`

use std::path::PathBuf;
use std::{env, fs};

use cairn_proto::v1::*;
use cairn_proto::{FILE_DESCRIPTOR_SET, ProtoError, encode_checked};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = PathBuf::from(env::args().nth(1).ok_or("usage: dump_sample <out dir>")?);
    fs::create_dir_all(&dir)?;
    fs::write(dir.join("cairn_v1.binpb"), FILE_DESCRIPTOR_SET)?;

    let odom = Odometry {
        header: Some(Header::new(SenderKind::Robot, 7, 42, 12.5)),
        robot: 7,
        pose: Some(Pose2D {
            x: 1.25,
            y: -3.5,
            yaw: 0.75,
        }),
        v: 0.4,
        w: -0.2,
        covariance: None,
    };
    let scan = LaserScan {
        header: Some(Header::new(SenderKind::Simulator, 0, 3, 12.5)),
        robot: 7,
        angle_min: -1.5,
        angle_increment: 0.5,
        range_min: 0.1,
        range_max: 12.0,
        ranges: vec![
            1.0,
            f32::INFINITY,
            f32::NAN,
            11.5,
            f32::NEG_INFINITY,
            0.25,
            3.0,
        ],
        sensor_offset: None,
    };
    let mut tile = TileDelta {
        header: Some(Header::new(SenderKind::Robot, 7, 9, 12.5)),
        layer: 7,
        tile_x: -1,
        tile_y: 2,
        version: 5,
        geometry: Some(TileGeometry {
            resolution: 0.05,
            tile_size: 4,
            origin_x: 0.0,
            origin_y: 0.0,
            logodds_scale: 0.05,
        }),
        ..Default::default()
    };
    tile.set_cells(&[0, 0, 0, 0, 0, 0, 0, 0, -20, -20, -20, -20, 40, 40, 0, 0]);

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
