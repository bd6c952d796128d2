//! The tile conversions the agents run (`cairn_transport::wire`, built without zenoh): the path
//! a peer's tile takes from `decode_at` into `OccupancyMap::apply_delta` in every agent.

pub use cairn_transport::wire::{WireError, tile_from_wire, tile_geometry, tile_to_wire};

/// The cell resolution the fuzz targets' receivers use, metres (the agents' default).
pub const RESOLUTION: f64 = 0.05;
