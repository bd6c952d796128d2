//! Fixed, valid sample messages. The golden tests pin their bytes, `examples/dump_sample.rs`
//! writes them for clients in other languages to decode, and the fuzz corpus starts from them:
//! defined once so the three cannot drift apart. Callers vary a field with struct update syntax
//! (`Odometry { robot: 3, ..samples::odometry() }`).

use crate::v1::*;

/// Robot 7's odometry at stamp 12.5 (sequence 42), without a covariance.
pub fn odometry() -> Odometry {
    Odometry {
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
    }
}

/// A seven-beam scan of robot 7 from the simulator, with one beam of every kind (hits, no
/// return, too close, invalid).
pub fn laser_scan() -> LaserScan {
    LaserScan {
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
    }
}

/// A 4×4 tile of robot 7 at tile (-1, 2), version 5, 5 cm cells, run-length encoded.
pub fn tile() -> TileDelta {
    let mut t = TileDelta {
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
    t.set_cells(&[0, 0, 0, 0, 0, 0, 0, 0, -20, -20, -20, -20, 40, 40, 0, 0]);
    t
}
