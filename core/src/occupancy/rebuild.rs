//! Rebuilding a layer from scratch: what a robot does when its SLAM moved the poses its scans
//! were inserted at (a loop closure).
//!
//! The layer's content becomes exactly what inserting the given scans into an empty layer
//! gives ([`OccupancyMap::insert_scan`]'s rules, in the given order); every tile whose content
//! changed, and every tile the new content no longer reaches (now all unknown), gets one new
//! version, the layer clock plus one. Peers keep the highest version of a tile, so they replace
//! their copies as for any scan, and a tile the robot's map no longer reaches is cleared in
//! theirs instead of keeping the wall where the robot once wrongly put it.
//!
//! Restart tracking (see [`super::rejoin`]): a rebuilt tile's record of this process's updates
//! is the rebuild's, so a copy of an earlier start's tile that arrives later is combined with
//! the rebuilt content. A copy merged *before* the rebuild is not kept in it: the rebuild knows
//! only the scans it is given.

use super::store::{FusedTile, LayerTile, zeroed};
use super::{CellRect, OccupancyError, OccupancyMap, RobotId, Scan, ScanUpdate, TileKey};
use crate::occupancy::merge::replace_cells;

/// What [`OccupancyMap::rebuild_layer`] did.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct LayerRebuild {
    /// The changed tiles, their new version and changed cells (as for a scan).
    pub update: ScanUpdate,
    /// Scans that could not be inserted (a non-finite pose, a bad header, beyond the map's
    /// range): left out of the rebuilt layer, as they were refused when first inserted.
    pub refused: usize,
}

impl OccupancyMap {
    /// Replaces `robot`'s layer by what `scans` (robot pose `[x, y, yaw]` and scan) make from
    /// an empty layer; see the [module docs](self). Nothing changes on an error: the tile limit
    /// (the rebuilt layer may reach tiles the old one did not), or a layer clock at `u64::MAX`.
    pub fn rebuild_layer<'a>(
        &mut self,
        robot: RobotId,
        scans: impl IntoIterator<Item = ([f64; 3], &'a Scan)>,
    ) -> Result<LayerRebuild, OccupancyError> {
        let mut fresh =
            OccupancyMap::with_model(self.resolution, self.origin, self.model, self.limits)?;
        if self.is_tracked(robot) {
            fresh.track_restarts(robot)?;
        }
        let mut refused = 0;
        for (pose, scan) in scans {
            if fresh.insert_scan(robot, pose, scan).is_err() {
                refused += 1;
            }
        }
        let mut new_tiles = fresh
            .layers
            .remove(&robot)
            .map(|l| l.tiles)
            .unwrap_or_default();
        let old = self.layers.get(&robot);
        let added = new_tiles
            .keys()
            .filter(|k| !old.is_some_and(|l| l.tiles.contains_key(k)))
            .count();
        if added > 0 && self.layer_tiles + added > self.limits.max_layer_tiles {
            return Err(OccupancyError::TooManyTiles {
                limit: self.limits.max_layer_tiles,
            });
        }
        self.check_room(robot, false)?;
        let layer = self.layers.entry(robot).or_default();
        if layer.clock == u64::MAX {
            return Err(OccupancyError::ClockExhausted { robot });
        }
        let version = layer.clock + 1;
        let mut keys: Vec<TileKey> = layer
            .tiles
            .keys()
            .chain(new_tiles.keys())
            .copied()
            .collect();
        keys.sort_unstable();
        keys.dedup();
        let mut update = ScanUpdate {
            version,
            ..ScanUpdate::default()
        };
        let mut dirty: Option<CellRect> = None;
        for key in keys {
            let new = new_tiles.remove(&key);
            let tile = layer.tiles.entry(key).or_insert_with(|| LayerTile {
                version: 0,
                cells: zeroed(),
                own: None,
            });
            let fused = self.fused.entry(key).or_insert_with(FusedTile::new);
            let mask = match &new {
                Some(n) => replace_cells(&mut tile.cells, &n.cells[..], fused),
                None => replace_cells(&mut tile.cells, &zeroed::<i16>()[..], fused),
            };
            if layer.tracked {
                let first = tile.own.as_ref().map_or(0, |o| o.first);
                let base = tile.own.as_ref().map_or(0, |o| o.base);
                let pre_last = tile.own.as_ref().map_or(0, |o| o.pre_last);
                tile.own = new.and_then(|n| n.own);
                if let Some(o) = tile.own.as_deref_mut() {
                    o.base = base;
                    o.first = if first == 0 { version } else { first };
                    o.pre_last = if layer.learned_at == 0 {
                        version
                    } else {
                        pre_last
                    };
                }
            }
            // A tile whose content stayed keeps its version: nothing to send.
            if mask.is_empty() && tile.version != 0 {
                continue;
            }
            tile.version = version;
            let r = key.rect();
            dirty = Some(dirty.map_or(r, |d| d.union(&r)));
            update.tiles.push(key);
            update.cells.push(mask);
        }
        self.layer_tiles += added;
        if update.tiles.is_empty() {
            update.version = layer.clock;
        } else {
            layer.clock = version;
        }
        update.dirty = dirty.unwrap_or_default();
        Ok(LayerRebuild { update, refused })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::occupancy::SensorModel;

    fn scan() -> Scan {
        Scan {
            angle_min: -1.0,
            angle_increment: 0.05,
            range_min: 0.0,
            range_max: 8.0,
            ranges: vec![3.0; 41],
        }
    }

    fn map() -> OccupancyMap {
        OccupancyMap::with_model(0.05, [0.0, 0.0], SensorModel::default(), Default::default())
            .expect("valid")
    }

    /// The rebuilt layer equals a fresh map's layer with the scans inserted at the new poses,
    /// every changed tile is named at one new version, and a peer holding the old tiles ends up
    /// with the new content.
    #[test]
    fn a_rebuilt_layer_is_what_the_scans_make_at_their_new_poses() {
        let me = RobotId(3);
        let s = scan();
        let old_poses = [[1.0, 1.0, 0.0], [1.5, 1.0, 0.1], [2.0, 1.2, 0.2]];
        let new_poses = [[1.0, 1.0, 0.0], [1.5, 1.3, 0.15], [2.1, 1.6, 0.3]];
        let mut m = map();
        m.track_restarts(me).expect("room");
        let mut peer = map();
        for p in old_poses {
            m.insert_scan(me, p, &s).expect("inserted");
        }
        for d in m.deltas_since(me, 0) {
            peer.apply_delta(&d).expect("valid");
        }
        let before = m.layer_clock(me);
        let r = m
            .rebuild_layer(me, new_poses.iter().map(|p| (*p, &s)))
            .expect("rebuilt");
        assert_eq!(r.refused, 0);
        assert_eq!(r.update.version, before + 1);
        assert_eq!(m.layer_clock(me), before + 1);
        assert!(!r.update.tiles.is_empty());
        let mut want = map();
        for p in new_poses {
            want.insert_scan(me, p, &s).expect("inserted");
        }
        let rect = m
            .bounds()
            .expect("cells")
            .union(&want.bounds().expect("cells"));
        for y in rect.y0..rect.y1 {
            for x in rect.x0..rect.x1 {
                assert_eq!(m.fused_fixed(x, y), want.fused_fixed(x, y), "cell {x},{y}");
            }
        }
        for key in &r.update.tiles {
            let d = m.tile_delta(me, *key).expect("held");
            assert_eq!(d.version, before + 1);
            peer.apply_delta(&d).expect("valid");
        }
        for y in rect.y0..rect.y1 {
            for x in rect.x0..rect.x1 {
                assert_eq!(
                    peer.fused_fixed(x, y),
                    want.fused_fixed(x, y),
                    "peer {x},{y}"
                );
            }
        }
        // The same poses again change nothing and send nothing.
        let again = m
            .rebuild_layer(me, new_poses.iter().map(|p| (*p, &s)))
            .expect("rebuilt");
        assert!(again.update.tiles.is_empty());
        assert_eq!(m.layer_clock(me), before + 1);
    }

    /// Tiles the new content does not reach are cleared at the new version; bad scans are
    /// counted and left out; other layers are untouched.
    #[test]
    fn a_rebuild_clears_what_the_new_poses_no_longer_reach() {
        let me = RobotId(0);
        let other = RobotId(1);
        let s = scan();
        let mut m = map();
        m.insert_scan(me, [1.0, 1.0, 0.0], &s).expect("inserted");
        m.insert_scan(other, [1.0, 1.0, 0.0], &s).expect("inserted");
        let far = [40.0, 40.0, 0.0];
        let r = m
            .rebuild_layer(me, [(far, &s), ([f64::NAN, 0.0, 0.0], &s)])
            .expect("rebuilt");
        assert_eq!(r.refused, 1);
        let old_cell = m.world_to_cell(3.5, 1.0);
        assert_eq!(m.layer_logodds_at(me, old_cell.0, old_cell.1), 0.0);
        assert!(m.layer_logodds_at(other, old_cell.0, old_cell.1) != 0.0);
        let far_cell = m.world_to_cell(42.0, 40.0);
        assert!(m.layer_logodds_at(me, far_cell.0, far_cell.1) != 0.0);
        let old_tile = TileKey::of_cell(old_cell.0, old_cell.1);
        assert!(r.update.tiles.contains(&old_tile));
        let d = m.tile_delta(me, old_tile).expect("kept, cleared");
        assert!(d.cells.iter().all(|&c| c == 0));
    }
}
