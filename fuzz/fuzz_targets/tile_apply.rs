//! Wire tiles into an occupancy map, as an agent takes them: `decode_at` on a `map/tiles` or
//! `map/pull` key, `tile_from_wire` (the transport's grid check), `apply_delta`; the map is
//! compared with a reference model after every tile (`src/map.rs`). At the end every held tile
//! goes back over the wire bit-exact, and replaying everything into an empty map gives the
//! same map.
#![no_main]

use cairn_core::occupancy::TILE_CELLS;
use cairn_fuzz::input::{split_tiles, tile_limits};
use cairn_fuzz::map::CheckedMap;
use cairn_fuzz::wire::{RESOLUTION, WireError, tile_from_wire, tile_to_wire};
use cairn_proto::{decode_at, encode_checked, v1};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some((config, records)) = split_tiles(data) else {
        return;
    };
    let mut map = CheckedMap::new(tile_limits(config));
    for r in &records {
        let Ok(t) = decode_at::<v1::TileDelta>(&r.key, r.payload) else {
            continue;
        };
        let d = match tile_from_wire(&t, RESOLUTION) {
            Ok(d) => d,
            Err(WireError::Geometry { .. }) => continue,
            Err(WireError::Cells(e)) => panic!("a validated tile's cells do not decode: {e}"),
        };
        assert_eq!(d.cells.len(), TILE_CELLS);
        let _ = map.apply(&d);
    }
    map.check_all();
    for e in map.map.digest() {
        let d = map.map.tile_delta(e.robot, e.tile).expect("held tile");
        let header = v1::Header::new(v1::SenderKind::Robot, 9, 1, 1.0);
        let bytes = encode_checked(&tile_to_wire(&d, header, RESOLUTION))
            .unwrap_or_else(|err| panic!("a held tile does not go on the wire: {err}"));
        let key = format!("cairn/f/robot/{}/map/tiles", e.robot.0);
        let back = decode_at::<v1::TileDelta>(&key, &bytes)
            .unwrap_or_else(|err| panic!("a held tile is rejected on the wire: {err}"));
        assert_eq!(
            tile_from_wire(&back, RESOLUTION),
            Ok(d),
            "tile changed on the wire"
        );
    }
});
