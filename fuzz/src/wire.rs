//! The tile conversions of `cairn-transport` (`transport/src/wire.rs`: `tile_geometry`,
//! `tile_to_wire`, `tile_from_wire`), copied here so that the fuzz package does not build zenoh.
//!
//! Keep these in step with the transport's: they are the path a peer's tile takes from
//! `decode_at` into `OccupancyMap::apply_delta` in every agent.

use cairn_core::fleet::RobotId;
use cairn_core::occupancy::{LOGODDS_SCALE, TILE_CELLS, TILE_SIZE, TileDelta, TileKey};
use cairn_proto::{ProtoError, v1};

/// The cell resolution the fuzz targets' receivers use, metres (the agents' default).
pub const RESOLUTION: f64 = 0.05;

/// Why a validated tile does not fit the receiver (the transport's `WireError`).
#[derive(Debug, Clone, PartialEq)]
pub enum WireError {
    /// The tile grid is not the receiver's.
    Geometry,
    /// The cells could not be decoded.
    Cells(ProtoError),
}

/// The tile grid every Cairn agent of a fleet shares.
pub fn tile_geometry(resolution: f64) -> v1::TileGeometry {
    v1::TileGeometry {
        resolution,
        tile_size: TILE_SIZE as u32,
        origin_x: 0.0,
        origin_y: 0.0,
        logodds_scale: 1.0 / LOGODDS_SCALE,
    }
}

/// A tile of a layer on the wire: the fixed-point cells, bit-exact (int16 encodings).
pub fn tile_to_wire(d: &TileDelta, header: v1::Header, resolution: f64) -> v1::TileDelta {
    let mut t = v1::TileDelta {
        header: Some(header),
        layer: d.robot.0,
        tile_x: d.tile.x,
        tile_y: d.tile.y,
        version: d.version,
        geometry: Some(tile_geometry(resolution)),
        encoding: 0,
        cells: Vec::new(),
    };
    t.set_cells_i16(&d.cells);
    t
}

/// A validated tile as a core [`TileDelta`], if its grid is the receiver's.
pub fn tile_from_wire(t: &v1::TileDelta, resolution: f64) -> Result<TileDelta, WireError> {
    let want = tile_geometry(resolution);
    let got = t.geometry.unwrap_or_default();
    let same_grid = got.tile_size == want.tile_size
        && (got.resolution - want.resolution).abs() <= 1e-9 * want.resolution
        && got.origin_x == want.origin_x
        && got.origin_y == want.origin_y;
    let encoding = v1::CellEncoding::try_from(t.encoding).unwrap_or_default();
    let wide = matches!(encoding, v1::CellEncoding::I16 | v1::CellEncoding::I16Rle);
    let same_scale = !wide || got.logodds_scale == want.logodds_scale;
    if !same_grid || !same_scale {
        return Err(WireError::Geometry);
    }
    let cells: Vec<i16> = if wide {
        t.cells_i16().map_err(WireError::Cells)?
    } else {
        let per_q = f64::from(got.logodds_scale) * f64::from(LOGODDS_SCALE);
        t.cells_i8()
            .map_err(WireError::Cells)?
            .into_iter()
            .map(|q| (f64::from(q) * per_q).round().clamp(-32767.0, 32767.0) as i16)
            .collect()
    };
    debug_assert_eq!(cells.len(), TILE_CELLS);
    Ok(TileDelta {
        robot: RobotId(t.layer),
        tile: TileKey {
            x: t.tile_x,
            y: t.tile_y,
        },
        version: t.version,
        cells: cells.into_boxed_slice(),
    })
}
